"""Benchmark the paper's laws against learned controllers on a fixed, versioned suite.

Python::

    from linefollow.benchmark import run_benchmark, DEFAULT_SUITE, write_outputs
    res = run_benchmark(["kz", "section6", "random", "cem.npz", my_callable], DEFAULT_SUITE)
    write_outputs(res, "runs/bench")        # results.md, results.csv, results.json, PNGs

Command line: ``python -m linefollow.benchmark --policy kz --policy section6 --policy cem.npz --out
runs/bench``.

A policy is a name (``kz``: ω = k·Z with k = 4·V0/H²; ``section6``: the curvature-adaptive law of
section 6; ``paper``: the full system of sections 6-8, which drives V and the camera pan too; all
three replay the server's per-frame reference law, the code of ``sim-server run``;
``random``; ``zero``), a saved :class:`linefollow.learn.linear.LinearPixelPolicy` (``.npz``), or
any
callable ``policy(obs, info) -> actions`` on batched observations. All run through the same vector
env.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from .. import evaluation
from ..evaluation import *  # noqa: F403 - the benchmark's API is the evaluation core's and more
from ..evaluation import DEFAULT_SUITE, Contender, Results, Suite, run_suite
from .loaders import from_file, from_sb3_file, resolve

__all__ = [
    *evaluation.__all__,
    "from_file",
    "from_sb3_file",
    "run_benchmark",
    "run_in_processes",
    "write_outputs",
]


def run_benchmark(policies: Sequence[Any], suite: Suite = DEFAULT_SUITE, **options: Any) -> Results:
    """Evaluates every policy on every track × seed × condition of ``suite``: names, saved policy
    files (``.npz``, a PPO ``.zip``), contenders or callables (see :func:`resolve`); ``options``
    as :func:`linefollow.evaluation.run_suite` (``progress``, ``keep_traces``, ``centre_lines``)."""
    return run_suite(distinct_names(policies, [resolve(p) for p in policies]), suite, **options)


def distinct_names(specs: Sequence[Any], contenders: list[Contender]) -> list[Contender]:
    """The contenders, those of saved files whose names (the files' stems) repeat renamed by
    their folder, ``teacher/best`` and ``driver/best`` for ``runs/teacher/best.pt`` and
    ``runs/driver/best.pt`` (by the whole path given where the folders repeat too); other
    names as they are (a repeated law's name is still refused by ``run_suite``)."""
    names = [c.name for c in contenders]
    for spec, c in zip(specs, contenders, strict=True):
        if names.count(c.name) > 1 and isinstance(spec, (str, Path)) and Path(spec).is_file():
            path = Path(spec)
            c.name = f"{path.parent.name}/{path.stem}" if path.parent.name else path.stem
    names = [c.name for c in contenders]
    for spec, c in zip(specs, contenders, strict=True):
        if names.count(c.name) > 1 and isinstance(spec, (str, Path)) and Path(spec).is_file():
            c.name = str(spec)
    return contenders


def _exit_with_parent(parent: int) -> None:
    """A worker's watch: a process pool's workers outlive a parent that is killed, each still
    stepping its servers; this ends the worker once its parent is gone."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _run_conditions(policies: Sequence[Any], suite: Suite) -> list[dict[str, Any]]:
    return run_benchmark(policies, suite, progress=False, keep_traces=False).rows


def run_in_processes(policies: Sequence[Any], suite: Suite, jobs: int) -> Results:
    """Every condition in a process of its own (policies given by name or file: they cross the
    process boundary), ``jobs`` at once (each starts its own servers;
    an episode's row is the same whichever process runs it), merged in the suite's order."""
    context = multiprocessing.get_context("spawn")  # no fork of a process holding servers
    parts = [suite.subset(conditions=[c.name]) for c in suite.conditions]
    with ProcessPoolExecutor(
        max_workers=jobs,
        mp_context=context,
        initializer=_exit_with_parent,
        initargs=(os.getpid(),),
    ) as pool:
        rows = list(pool.map(_run_conditions, [policies] * len(parts), parts))
    return Results(suite, rows=[r for part in rows for r in part])


def write_outputs(
    results: Results,
    out: str | Path,
    plot_track: str | None = "paper",
    pictures: bool = True,
    lost_videos: Mapping[int, Path] | None = None,
) -> dict[str, Path]:
    """Writes ``results.md``, ``results.csv``, ``results.json`` and (with ``pictures``, and
    matplotlib from the ``bench`` extra) the PNGs ``errors-<condition>.png`` and
    ``trajectories-<track>.png`` under ``out``; returns the paths by kind. Without matplotlib it
    writes the tables and says on stderr what to install. ``lost_videos`` (row index → video, from
    :func:`linefollow.benchmark.replay.record_lost`) adds the lost episodes' table to results.md,
    each row with its video."""
    from . import plots, report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    md = out / "results.md"
    md.write_text(report.markdown(results, lost_videos=lost_videos, base=out))
    paths["markdown"] = md
    paths["csv"] = report.write_csv(results.rows, out / "results.csv")
    paths["json"] = report.write_json(results, out / "results.json")
    if pictures and results.traces and not plots.available():
        print(
            f"linefollow.benchmark: no pictures, they need matplotlib: {plots.INSTALL_HINT}",
            file=sys.stderr,
        )
    elif pictures and results.traces:
        for cond in results.suite.conditions:
            paths[f"errors-{cond.name}"] = plots.error_boxes(
                results, out / f"errors-{cond.name}.png", cond.name
            )
        tracks = [t.track for t in results.suite.tracks]
        if plot_track is not None:
            track = plot_track if plot_track in tracks else tracks[0]
            safe = track.replace(":", "-").replace("=", "").replace(",", "-").replace("/", "-")
            paths["trajectories"] = plots.trajectories(
                results, track, out / f"trajectories-{safe}.png"
            )
    return paths
