"""Replaying one benchmark episode bit for bit, with a video or a Rerun recording of it, and the
videos of every lost episode of a run (``--record-lost``).

A row of ``results.json`` holds everything its episode depends on: its env's own configuration
(``env_config``), its seed, its policy (``policy``, ``policy_config``: a name, or the file it was
loaded from) and where it sat in its batch (``env_index`` of ``num_envs``), since a policy may act
on the whole batch at once (``random`` draws one array for every env). The replay runs the
episode alone in a vector env of one and hands the policy a batch of the run's size whose every
row is this episode's, then keeps the episode's row: the policy sees the shapes it saw in the run,
so its actions are the run's. ``trace_sha256`` and the figures say whether the replay matched.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import VectorWrapper
from gymnasium.vector.utils import batch_space

from ..evaluation import SUITE_VERSION, episodes
from ..evaluation.contenders import NAMED, Contender
from ..evaluation.metrics import Trace, episode_metrics, trace_digest
from ..evaluation.suite import RACE_VERSION, under_speed_ceiling
from ..viz.video import write_video
from .loaders import resolve

#: How much of a lost episode ``--record-lost`` keeps: the seconds up to the loss.
LOST_TAIL_S = 10.0

PROG = "python -m linefollow.benchmark replay"


class ReplayError(ValueError):
    """A results file or a row that cannot be replayed, with the reason."""


def load_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.json`` of this suite version (``"3"``, or a changed ``"3+custom"``
    suite: each row carries its whole configuration) or of this race (``"race-2"``);
    ReplayError for another version."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ReplayError(f"cannot read the results file {path}: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("rows"), list):
        raise ReplayError(f"{path} is not a benchmark results.json (no 'rows' list)")
    version = str(doc.get("suite", {}).get("version", "?"))
    if version.split("+")[0] not in (SUITE_VERSION, RACE_VERSION):
        raise ReplayError(
            f"{path} holds results of suite version {version!r}; this linefollow replays suite "
            f"version {SUITE_VERSION!r} (its envs and policies differ): rerun the benchmark, or"
            f" replay with the linefollow release of suite {version!r}"
        )
    rows: list[dict[str, Any]] = doc["rows"]
    return rows


def pick(rows: Sequence[dict[str, Any]], episode: int) -> dict[str, Any]:
    """Row ``episode`` (0-based, the order of ``results.json`` and ``results.csv``)."""
    if not rows:
        raise ReplayError("--episode: the results file has no rows")
    if not 0 <= episode < len(rows):
        raise ReplayError(
            f"--episode {episode} is outside the results: give 0 to {len(rows) - 1}"
            f" ({len(rows)} episodes)"
        )
    return dict(rows[episode])


def _place_in_batch(rows: Sequence[dict[str, Any]], row: dict[str, Any]) -> tuple[int, int]:
    """(env_index, num_envs) of a row; files written before the rows said so have them in the
    order of their batch: the rows of one policy and condition, in the suite's order."""
    if "env_index" in row and "num_envs" in row:
        return int(row["env_index"]), int(row["num_envs"])
    batch = [r for r in rows if r["policy"] == row["policy"] and r["condition"] == row["condition"]]
    key = (row["track"], row["seed"])
    return [(r["track"], r["seed"]) for r in batch].index(key), len(batch)


def contender_of(row: dict[str, Any]) -> Contender:
    """The row's policy: a named one, or the file it was loaded from."""
    name = str(row["policy"])
    if name in NAMED:
        return NAMED[name]()
    described = json.loads(row.get("policy_config") or "{}")
    file = described.get("file")
    if file is None:
        raise ReplayError(
            f"policy {name!r} was a Python callable, not a name or a file: replay it from Python"
            " with linefollow.evaluation.episodes.run_episodes"
        )
    if not Path(file).is_file():
        raise ReplayError(
            f"policy {name!r} was loaded from {file}, which is not here: run the replay from the"
            " directory the benchmark ran in"
        )
    c = resolve(file)
    c.name = name
    return c


class _AsBatch:
    """The env as a policy sees it in the run: ``num_envs`` envs (the action space of that many),
    everything else the env's own."""

    def __init__(self, envs: Any, num_envs: int) -> None:
        self._envs = envs
        self.num_envs = num_envs
        self.action_space = batch_space(envs.single_action_space, num_envs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._envs, name)


class _InItsBatch:
    """A batched policy called on ``num_envs`` copies of the one env's observation and infos;
    the actions of row ``index``, the row the episode had in the run."""

    def __init__(self, policy: Callable[..., Any], index: int, num_envs: int) -> None:
        self._policy, self._index, self._n = policy, index, num_envs

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self._n == 1:
            return np.asarray(self._policy(obs, info))
        many = {
            k: np.repeat(v, self._n, axis=0) if isinstance(v, np.ndarray) and v.ndim else v
            for k, v in info.items()
        }
        actions = np.asarray(self._policy(np.repeat(obs, self._n, axis=0), many))
        return actions[self._index : self._index + 1]


class FrameTap(VectorWrapper):
    """Keeps env 0's picture (``render()``) after the reset and after each step: all of them, or
    the last ``keep`` ones."""

    def __init__(self, env: Any, keep: int | None = None) -> None:
        super().__init__(env)
        self.frames: collections.deque[np.ndarray] = collections.deque(maxlen=keep)

    def _grab(self) -> None:
        pictures: Any = self.env.render()  # a tuple of one picture per env
        self.frames.append(np.asarray(pictures[0]))

    def reset(self, **kwargs: Any) -> Any:
        out = self.env.reset(**kwargs)
        self.frames.clear()
        self._grab()
        return out

    def step(self, actions: Any) -> Any:
        out = self.env.step(actions)
        self._grab()
        return out


@dataclass
class Replay:
    """A replayed episode: its trace, its figures, whether both equal the run's, its pictures."""

    row: dict[str, Any]
    trace: Trace
    metrics: dict[str, Any]
    digest: str
    frames: list[np.ndarray] = field(default_factory=list)

    @property
    def same_figures(self) -> bool:
        return all(self.row.get(k) == v for k, v in self.metrics.items())

    @property
    def same_trace(self) -> bool | None:
        """Whether the trace's digest is the row's (None: the row has no digest)."""
        want = self.row.get("trace_sha256")
        return None if want is None else want == self.digest


def replay(
    rows: Sequence[dict[str, Any]],
    episode: int,
    *,
    frames: bool | int = False,
    rerun: str | Path | None = None,
) -> Replay:
    """Runs row ``episode`` of ``rows`` again. ``frames``: keep the pictures (``True``: all of
    them, an int: the last that many); ``rerun``: save a Rerun recording (``.rrd``) of it."""
    row = pick(rows, episode)
    index, num_envs = _place_in_batch(rows, row)
    c = contender_of(row)
    own = under_speed_ceiling(c.env_options, abs(float(row["v0"])))  # as the run did
    options: dict[str, Any] = {"config": json.loads(row["env_config"]), **own}
    if frames is not False:
        options["render_mode"] = "rgb_array"
    wrappers: list[Any] = []

    def wrap(envs: Any) -> Any:
        out = envs
        if frames is not False:
            out = FrameTap(out, keep=None if frames is True else int(frames))
            wrappers.append(out)
        if rerun is not None:
            from ..viz import RerunRecorder

            out = RerunRecorder(out, save=rerun, app_id="linefollow_replay")
        return out

    traces, _ = episodes.run_episodes(
        lambda envs: _InItsBatch(c.binder(_AsBatch(envs, num_envs)), index, num_envs),
        options,
        [int(row["seed"])],
        int(row["max_steps"]),
        float(row["max_omega"]),
        wrap=wrap,
    )
    tr = traces[0]
    ideal = abs(float(row["v0"])) * int(row["max_steps"]) * float(row["dt"])
    m = episode_metrics(tr.final, terminated=tr.terminated, ideal_progress_m=ideal)
    kept = list(wrappers[0].frames) if wrappers else []
    return Replay(row, tr, m, trace_digest(tr), kept)


def _safe(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-._" else "-" for ch in text).strip("-")


def lost_video_name(row: dict[str, Any]) -> str:
    """The file name of a lost episode's video: policy, condition, track and seed."""
    return _safe(f"{row['policy']}_{row['condition']}_{row['track']}_seed{row['seed']}") + ".mp4"


def record_lost(
    rows: Sequence[dict[str, Any]], out: str | Path, tail_s: float = LOST_TAIL_S
) -> dict[int, Path]:
    """A video of every lost episode's last ``tail_s`` seconds up to the loss, replayed, under
    ``out``; returns the paths by row index."""
    out = Path(out)
    paths: dict[int, Path] = {}
    for k, row in enumerate(rows):
        if row.get("lost_at_s") is None:
            continue
        dt = float(row["dt"])
        r = replay(rows, k, frames=int(round(tail_s / dt)) + 1)
        if not r.same_figures or r.same_trace is False:
            raise ReplayError(f"row {k} replayed as another episode than the run's: {row}")
        paths[k] = write_video(out / lost_video_name(row), r.frames, 1.0 / dt)
    return paths


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Re-run one episode of a benchmark run bit for bit (its row's env_config,"
        " seed and policy), and say whether its figures and trace equal the run's.",
    )
    p.add_argument("results", help="a results.json written by python -m linefollow.benchmark")
    p.add_argument(
        "--episode", type=int, required=True, help="the row (0-based, as in results.csv)"
    )
    p.add_argument("--video", default=None, help="write the episode's pictures (.mp4 or .gif)")
    p.add_argument("--rerun", default=None, help="save a Rerun recording of it (.rrd)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    a = _parse(argv)
    try:
        rows = load_rows(a.results)
        r = replay(rows, a.episode, frames=a.video is not None, rerun=a.rerun)
        if a.video is not None:
            write_video(a.video, r.frames, 1.0 / float(r.row["dt"]))
    except (ReplayError, ImportError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    row = r.row
    lost = "" if r.metrics["lost_at_s"] is None else f", lost at {r.metrics['lost_at_s']:.2f} s"
    print(
        f"episode {a.episode}: {row['policy']} on {row['track']} ({row['condition']}), seed"
        f" {row['seed']}: {r.metrics['steps']} steps, mean |e| "
        f"{r.metrics['mean_abs_error_m'] * 1e3:.2f} mm{lost}"
    )
    same = {True: "the run's", False: "NOT the run's", None: "the row has none to compare"}
    print(f"figures: {same[r.same_figures]}")
    print(f"trace sha256 {r.digest}: {same[r.same_trace]}")
    for path in (a.video, a.rerun):
        if path is not None:
            print(f"wrote {path}")
    return 0 if r.same_figures and r.same_trace is not False else 1
