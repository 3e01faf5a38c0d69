"""Running contenders over a suite: one vector env per condition and contender, whose envs run
every track × seed of the suite (a track list)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import episodes
from .contenders import Contender, resolve
from .metrics import Trace, episode_metrics, race_metrics, trace_digest
from .progress import Progress
from .suite import DEFAULT_SUITE, Suite


@dataclass
class Results:
    """Rows (one per episode: the full configuration and the metrics) and the traces behind them."""

    suite: Suite
    rows: list[dict[str, Any]] = field(default_factory=list)
    #: (policy, track, condition, seed) → trace
    traces: dict[tuple[str, str, str, int], Trace] = field(default_factory=dict)
    #: track → its centre line (an (M, 2) array), for the pictures
    centre_lines: dict[str, np.ndarray] = field(default_factory=dict)

    def policies(self) -> list[str]:
        seen: dict[str, None] = {}
        for r in self.rows:
            seen.setdefault(r["policy"], None)
        return list(seen)

    def select(self, **where: Any) -> list[dict[str, Any]]:
        return [r for r in self.rows if all(r.get(k) == v for k, v in where.items())]


def run_suite(
    policies: Sequence[Any],
    suite: Suite = DEFAULT_SUITE,
    progress: bool = True,
    keep_traces: bool = True,
    centre_lines: Sequence[str] = (),
) -> Results:
    """Evaluates every policy on every track × seed × condition of ``suite``.

    ``policies``: names (``kz``, ``section6``, ``random``, ...), contenders or callables (see
    :func:`linefollow.evaluation.contenders.resolve`), all run through the vector env; saved
    policy files go through :func:`linefollow.benchmark.run_benchmark`.
    """
    contenders: list[Contender] = [resolve(p) for p in policies]
    names = [c.name for c in contenders]
    if len(set(names)) != len(names):
        raise ValueError(f"policy names must be unique, got {names}")
    conditions = suite.conditions
    res = Results(suite)
    seeds = list(suite.seeds)
    total = len(contenders) * len(suite.tracks) * len(conditions) * len(seeds)
    bar = Progress(total, "benchmark", enabled=progress)
    cases = list(suite.tracks)
    infos = [episodes.track_info(suite.env_options(case.track, 1, conditions[0])) for case in cases]
    limits = [suite.max_steps(info.length_m, info.closed) for info in infos]
    # one server per (condition, contender): env k·S + j runs track k with seed j
    per_env = [(k, seed) for k in range(len(cases)) for seed in seeds]
    tracks = [cases[k].track for k, _ in per_env]
    try:
        for cond in conditions:
            options = {**suite.env_options(cases[0].track, max(limits), cond), "track": tracks}
            for c in contenders:
                bar.set_description(f"{c.name} {cond.name}")
                traces, config = episodes.run_episodes(
                    c.binder,
                    {**options, **suite.contender_env_options(c.env_options)},
                    [seed for _, seed in per_env],
                    [limits[k] for k, _ in per_env],
                    suite.max_omega,
                )
                for i, ((k, seed), tr) in enumerate(zip(per_env, traces, strict=True)):
                    case, info, max_steps = cases[k], infos[k], limits[k]
                    ideal = abs(suite.v0) * max_steps * suite.dt
                    m = episode_metrics(tr.final, terminated=tr.terminated, ideal_progress_m=ideal)
                    if suite.is_race():
                        m.update(race_metrics(tr, info.length_m, info.closed))
                    # the env's own configuration: its entry of the track list, its limit
                    own = {**config, "track": config["track"][i], "max_steps": max_steps}
                    res.rows.append(
                        {
                            "suite_version": suite.version,
                            "policy": c.name,
                            "policy_config": json.dumps(c.description, sort_keys=True, default=str),
                            "track": case.track,
                            "track_group": case.group,
                            "track_length_m": info.length_m,
                            "closed": info.closed,
                            "condition": cond.name,
                            "sensor_noise_std": cond.sensor_noise_std,
                            "gain_jitter": cond.gain_jitter,
                            "offset_jitter": cond.offset_jitter,
                            "ramp_jitter": cond.ramp_jitter,
                            "seed": int(seed),
                            "max_steps": max_steps,
                            "dt": suite.dt,
                            "v0": suite.v0,
                            "width": suite.width,
                            "height": suite.height,
                            "lateral_std_m": suite.lateral_std_m,
                            "heading_std_rad": suite.heading_std_rad,
                            "max_omega": suite.max_omega,
                            "horizon_m": info.horizon_m,
                            "kz_gain": info.kz_gain,
                            "env_config": json.dumps(own, sort_keys=True),
                            # where the episode sat in its batch: a policy may act on the
                            # whole batch at once (random draws one array for all)
                            "env_index": i,
                            "num_envs": len(per_env),
                            # what a replay checks itself against (benchmark.replay)
                            "trace_sha256": trace_digest(tr),
                            **m,
                        }
                    )
                    if keep_traces:
                        res.traces[(c.name, case.track, cond.name, int(seed))] = tr
                bar.update(len(per_env))
        for case in cases:
            if case.track in centre_lines and case.track not in res.centre_lines:
                options = suite.env_options(case.track, 1, conditions[0])
                res.centre_lines[case.track] = episodes.track_centre_line(options)
    finally:
        bar.close()
    return res
