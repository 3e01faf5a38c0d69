"""The run harness every learner shares: the validation figures, the curve with the best model
kept on validation, the summary, the versions, the curve's picture and the command-line wrapper.

A learner makes a :class:`Run` for its folder and calls :meth:`Run.point` once per validation:
that one call appends the point to ``curve.json``, logs it and says whether it is the new best
(fewest lost, then the lowest mean |e|), which the learner then saves in its own format. The
same call logs the point to TensorBoard or CSV (``logger``, :mod:`~linefollow.learn.watch`); at a
new best the learner calls :meth:`Run.best_video`, which records one validation episode when
``capture_video`` is on. numpy only: torch is imported by the learners and the loggers, not here.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissingDependencyError
from .watch import DEFAULT_LOGGER, LOGGERS


def summarize(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Mean |e| (mm), episodes lost, effort (rad/s per step) over benchmark rows; a race's rows
    (which carry it) add the mean progress rate (m/s)."""
    out = {
        "mean_abs_error_mm": 1000.0 * float(np.mean([r["mean_abs_error_m"] for r in rows])),
        "lost": int(sum(r["lost_at_s"] is not None for r in rows)),
        "episodes": len(rows),
        "effort": float(np.mean([r["effort"] for r in rows])),
    }
    if rows and "progress_rate_m_s" in rows[0]:
        out["progress_rate_m_s"] = float(np.mean([r["progress_rate_m_s"] for r in rows]))
    return out


def figures(contender: Any, suite: Any) -> dict[str, float]:
    """:func:`summarize` of one contender (a contender, a law's name or a callable) on ``suite``."""
    from ..evaluation import run_suite

    return summarize(run_suite([contender], suite, progress=False, keep_traces=False).rows)


def law_figures(suite: Any) -> dict[str, dict[str, float]]:
    """k·Z's and section 6's figures on ``suite`` (the learning curves' reference lines); on a
    race, section 6 at its race speed and the full system at its race bound."""
    from ..evaluation import NAMED, run_suite

    names = ("section6-race", "paper-race") if suite.is_race() else ("kz", "section6")
    res = run_suite([NAMED[n]() for n in names], suite, progress=False, keep_traces=False)
    return {name: summarize([r for r in res.rows if r["policy"] == name]) for name in names}


def as_contender(controller: Any) -> Any:
    """A law's name as it is, a saved agent (:class:`~linefollow.learn.agent.RecipeController`)
    as :func:`~linefollow.learn.agent.agent_contender` (its controls and the reference law it
    reads), any other callable by :func:`~linefollow.evaluation.from_callable`."""
    from ..evaluation import from_callable
    from .agent import RecipeController, agent_contender

    if isinstance(controller, str):
        return controller
    if isinstance(controller, RecipeController):
        return agent_contender(controller, "agent")
    return from_callable(controller, "agent")


def figures_by_condition(controller: Any, suite: Any) -> dict[str, dict[str, float]]:
    """:func:`summarize` of a controller (a callable or a law's name) on ``suite``, per
    condition."""
    from ..evaluation import run_suite

    rows = run_suite([as_contender(controller)], suite, progress=False, keep_traces=False).rows
    return {
        c.name: summarize([r for r in rows if r["condition"] == c.name]) for c in suite.conditions
    }


#: The error (mm) at which a race point's score is 0 (:func:`race_score`): the race reward's
#: peak width (:func:`~linefollow.learn.reward.peaked_reward`, 5 cm).
RACE_SCORE_ERROR_MM = 50.0


def race_score(figs: dict[str, Any]) -> float:
    """A race point's score: its progress rate (m/s) × (1 − mean |e| / :data:`RACE_SCORE_ERROR_MM`),
    what the race reward pays per second on average: neither a racer that crawls to cut its
    error nor one that races off the line scores high."""
    return float(
        figs["progress_rate_m_s"] * max(0.0, 1.0 - figs["mean_abs_error_mm"] / RACE_SCORE_ERROR_MM)
    )


def point_key(figs: dict[str, Any]) -> tuple[float, ...]:
    """What ranks validation points, smallest best: (lost, mean |e| in mm); a race's points
    (which carry the progress rate) by (lost, − :func:`race_score`)."""
    if "progress_rate_m_s" in figs:
        return (figs["lost"], -race_score(figs))
    return (figs["lost"], figs["mean_abs_error_mm"])


class Run:
    """One training run: its folder ``out`` (created), its log (default: stdout), the clock its
    wall times count from (``started``, a ``time.perf_counter()``; default: now), the validation
    curve and the best point so far; ``logger`` (one of :data:`~linefollow.learn.watch.LOGGERS`,
    default ``"none"``) also writes the curve under ``out``, and ``capture_video`` makes
    :meth:`best_video` write ``out/videos/``. A missing package for either is an error here,
    before any training. With ``later_wins_ties`` a point as few ``lost`` as the best is the new
    best whatever its mean |e| (a learner whose later weights have seen more, as DAgger's
    averaged ones: the validation's mean |e| differs between such points by less than its
    noise, and the earlier point was once kept over later ones that lost more under ``full``)."""

    def __init__(
        self,
        out: str | Path,
        log: Any = None,
        started: float | None = None,
        logger: str = "none",
        capture_video: bool = False,
        later_wins_ties: bool = False,
    ) -> None:
        from . import watch

        watch.check_logger(logger)
        if capture_video:
            watch.check_video_writer()
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.log = log or sys.stdout
        self.started = time.perf_counter() if started is None else started
        self.curve: list[dict[str, Any]] = []
        #: :func:`point_key` of the best point so far
        self.best: tuple[float, ...] | None = None
        self.logger = watch.CurveLogger(logger, self.out)
        self.capture_video = capture_video
        self.later_wins_ties = later_wins_ties
        if self.logger.where is not None:
            self.say(f"logging the curve to {self.logger.where} ({logger})")

    def elapsed(self) -> float:
        """Seconds since ``started``."""
        return time.perf_counter() - self.started

    def point(self, figs: dict[str, Any], line: str | None = None) -> bool:
        """Records one validation point: appends ``figs`` to the curve, rewrites ``curve.json``,
        logs ``line`` (default: the point and the best as JSON) and returns whether it is the
        new best (the smallest :func:`point_key`: fewest ``lost``, then the lowest
        ``mean_abs_error_mm``; with ``later_wins_ties`` the later point on equal ``lost``)."""
        self.curve.append(figs)
        key = point_key(figs)
        is_best = (
            self.best is None
            or key < self.best
            or (self.later_wins_ties and key[0] == self.best[0])
        )
        if is_best:
            self.best = key
        (self.out / "curve.json").write_text(json.dumps(self.curve, indent=1))
        if line is None:
            line = json.dumps({"eval": figs, "best": self.best})
        print(line, file=self.log, flush=True)
        self.logger.point(figs)
        return is_best

    def best_video(
        self, policy: Callable[[np.ndarray, dict[str, Any]], np.ndarray], suite: Any
    ) -> Path | None:
        """With ``capture_video``: one validation episode of ``suite`` driven by ``policy`` (the
        new best), rendered to ``out/videos/best-ENVSTEPS.mp4`` (the last point's env-steps, as
        the checkpoints are named); None without it."""
        if not self.capture_video:
            return None
        from . import watch

        frames, fps = watch.record_episode(policy, suite)
        path = self.out / "videos" / f"best-{self.curve[-1]['env_steps']:09d}.mp4"
        watch.write_video(path, frames, fps)
        self.say(f"video of the new best: {path} ({len(frames)} frames at {fps:g} fps)")
        return path

    def needs_last_point(self, env_steps: int) -> bool:
        """Whether the run ends with steps no validation has seen (then it validates once more)."""
        return not self.curve or self.curve[-1]["env_steps"] < env_steps

    def rates(self, env_steps: int, env_s: float, update_s: float) -> dict[str, Any]:
        """The summary's common part: wall time, env-steps, their rate, the shares of the wall
        time spent in the envs and in the updates, the best point and the curve."""
        wall = self.elapsed()
        return {
            "wall_s": round(wall, 1),
            "env_steps": env_steps,
            "train_steps_per_s": round(env_steps / wall),
            "env_share": round(env_s / wall, 3),
            "update_share": round(update_s / wall, 3),
            "env_us_per_step": round(1e6 * env_s / max(1, env_steps), 2),
            "best": self.best,
            "curve": self.curve,
        }

    def finish(
        self, summary: dict[str, Any], recipe: dict[str, Any], **more: Any
    ) -> dict[str, Any]:
        """Ends the run: ``summary`` with ``more`` (the learner's own figures) and ``recipe`` into
        ``summary.json``, the curve's picture, and one line of rates in the log. Returns the
        summary."""
        summary.update(more, recipe=recipe)
        self.logger.close()
        self.write("summary.json", summary)
        plot_curve(self.out)
        self.say(
            f"trained {summary['env_steps']:,} env-steps in {summary['wall_s']} s"
            f" ({summary['train_steps_per_s']:,} env-steps/s; env"
            f" {summary['env_us_per_step']:.1f} µs per env-step,"
            f" {100 * summary['env_share']:.0f}% of the wall time); best {summary['best']}"
        )
        return summary

    def write(self, name: str, data: Any) -> Path:
        """Writes ``data`` as JSON to ``out/name``."""
        path = self.out / name
        path.write_text(json.dumps(data, indent=1))
        return path

    def say(self, text: str) -> None:
        print(text, file=self.log, flush=True)


def versions(*modules: str) -> dict[str, str]:
    """linefollow's version and each named module's ``__version__`` (saved with every model)."""
    from .. import __version__

    out = {"linefollow": __version__}
    out.update({m: importlib.import_module(m).__version__ for m in modules})
    return out


def plot_curve(out: Path) -> Path | None:
    """``out/curve.png``: the validation mean |e| (with the laws of ``laws.json``) and the lost
    episodes against the training wall time; None without matplotlib (the ``bench`` extra)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    curve = json.loads((out / "curve.json").read_text())
    laws = json.loads((out / "laws.json").read_text()) if (out / "laws.json").is_file() else {}
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    t = [c["wall_s"] for c in curve]
    ax[0].plot(t, [c["mean_abs_error_mm"] for c in curve], "o-", label="agent")
    for name, f in laws.items():
        ax[0].axhline(f["mean_abs_error_mm"], ls="--", color="grey" if name == "kz" else "k")
        ax[0].annotate(name, (t[0] if t else 0, f["mean_abs_error_mm"]))
    ax[0].set(xlabel="training wall time (s)", ylabel="validation mean |e| (mm)", yscale="log")
    ax[1].plot(t, [c["lost"] for c in curve], "o-")
    ax[1].set(
        xlabel="training wall time (s)", ylabel=f"validation lost (of {curve[0]['episodes']})"
    )
    fig.tight_layout()
    path = out / "curve.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def process_started() -> float:
    """This process's start as a ``time.perf_counter()`` value (Linux: ``/proc``), so that wall
    times count from the command, the interpreter's start and the imports of torch included."""
    with open("/proc/self/stat") as f:
        after_name = f.read().rsplit(")", 1)[1].split()
    start_ticks = int(after_name[19])  # field 22 of proc(5): starttime, in clock ticks after boot
    with open("/proc/uptime") as f:
        uptime = float(f.read().split()[0])
    return time.perf_counter() - (uptime - start_ticks / os.sysconf("SC_CLK_TCK"))


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(x) for x in text.split(",") if x)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be comma-separated integers, got {text!r}"
        ) from None


def _option(p: argparse.ArgumentParser, recipe: type, field: str, help: str | None) -> None:
    """``--FIELD`` of a recipe's field, its default and type the field's: a tuple of ints is
    comma-separated, a tuple of strings is one or more words."""
    default = getattr(recipe, field)
    flag = "--" + field.replace("_", "-")
    if isinstance(default, tuple) and all(isinstance(x, int) for x in default):
        p.add_argument(flag, type=_ints, default=default, help=help)
    elif isinstance(default, tuple):
        p.add_argument(flag, nargs="+", default=list(default), help=help)
    else:
        p.add_argument(flag, type=type(default), default=default, help=help)


def main(
    prog: str,
    description: str,
    recipe: type,
    train: Callable[..., object],
    options: dict[str, str | None],
    argv: list[str] | None = None,
    wall_may_be_0: bool = True,
    choices: dict[str, tuple[str, ...]] | None = None,
) -> int:
    """A learner's command: ``--out``, ``--seed``, ``--max-wall-s``, ``--logger``,
    ``--capture-video`` and one ``--FIELD`` per entry of ``options`` (a recipe field and its
    help), the defaults the recipe's; then ``train(out, recipe(...), started=process_started(),
    logger=..., capture_video=...)``. 0 when it ends; a usage error on a negative seed, an unknown
    logger or a wall time that is not finite, negative, or 0 where ``wall_may_be_0`` is false; 2
    with the message on stderr when the recipe is refused (ValueError), the run cannot go here
    (RuntimeError) or a package it needs is missing (the message names the extra)."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--out", required=True, help="the run's folder")
    p.add_argument(
        "--max-wall-s",
        type=float,
        default=recipe.max_wall_s,  # type: ignore[attr-defined]
        help="stop after S seconds of wall time" + (" (0: none)" if wall_may_be_0 else ""),
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--logger",
        choices=LOGGERS,
        default=DEFAULT_LOGGER,
        help="where the validation curve goes besides the printed lines: DIR/tensorboard/"
        " (tensorboard --logdir DIR), DIR/csv/scalars/, or none (default: %(default)s)",
    )
    p.add_argument(
        "--capture-video",
        action="store_true",
        help="write a video of one validation episode at each new best to DIR/videos/"
        " (the viz extra)",
    )
    for field, help in options.items():
        if choices and field in choices:
            flag = "--" + field.replace("_", "-")
            p.add_argument(flag, choices=choices[field], default=getattr(recipe, field))
        else:
            _option(p, recipe, field, help)
    a = p.parse_args(argv)
    if a.seed < 0:
        p.error(f"--seed must be >= 0, got {a.seed}")
    if wall_may_be_0:
        ok, bound = a.max_wall_s >= 0, ">= 0"
    else:
        ok, bound = a.max_wall_s > 0, "> 0"
    if not (ok and math.isfinite(a.max_wall_s)):
        p.error(f"--max-wall-s must be a finite number {bound}, got {a.max_wall_s}")
    settings = {f: getattr(a, f) for f in options}
    settings.update(
        {f: tuple(v) for f, v in settings.items() if isinstance(getattr(recipe, f), tuple)}
    )
    try:
        train(
            a.out,
            recipe(seed=a.seed, max_wall_s=a.max_wall_s, **settings),
            started=process_started(),
            logger=a.logger,
            capture_video=a.capture_video,
        )
    except (ValueError, RuntimeError, MissingDependencyError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    return 0
