"""The benchmark's pictures, drawn with matplotlib (the ``bench`` extra) on its Agg canvas:
error distributions per policy and the paths of every policy on one track, seen from above.

The figures are built as :class:`matplotlib.figure.Figure` objects on an explicit
``FigureCanvasAgg``, never through ``pyplot``, so that the caller's own matplotlib backend and
figures are left alone."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..evaluation import Results

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: What to run when matplotlib is missing.
INSTALL_HINT = 'pip install "linefollow[bench]"'

#: The centre line's colour under the paths.
CENTRE_LINE_GREY = "#bebebe"

#: The errors are clipped to this floor (mm) so that an exact zero has a place on the log axis.
_FLOOR_MM = 1e-3


def available() -> bool:
    """Whether matplotlib can be imported (the ``bench`` extra is installed)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _figure(width_in: float, height_in: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _colours(n: int) -> list:
    from matplotlib import colormaps

    return [colormaps["tab10"](i % 10) for i in range(n)]


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    fig.savefig(path, format="png")
    return path


def error_boxes(results: Results, path: str | Path, condition: str = "clean") -> Path:
    """Box plot of |lateral error| (every step of every episode, pooled) per policy on a log axis:
    box = quartiles, whiskers = 5th and 95th percentiles, dot = maximum, number = median."""
    from matplotlib.ticker import FuncFormatter

    policies = results.policies()
    data = []
    for p in policies:
        errs = [
            np.abs(tr.lateral_error)
            for (pol, _, cond, _), tr in results.traces.items()
            if pol == p and cond == condition
        ]
        data.append(
            np.maximum(np.concatenate(errs) * 1e3, _FLOOR_MM) if errs else np.array([np.nan])
        )
    fig = _figure(7.2, 4.4)
    ax = fig.add_subplot()
    colours = _colours(len(policies))
    boxes = ax.boxplot(
        data,
        whis=(5, 95),
        showfliers=False,
        widths=0.5,
        patch_artist=True,
        medianprops={"color": "black"},
    )
    for patch, colour in zip(boxes["boxes"], colours):
        patch.set_facecolor((*colour[:3], 0.35))
        patch.set_edgecolor(colour)
    for i, (e, colour) in enumerate(zip(data, colours), start=1):
        if np.isnan(e).all():
            continue
        ax.plot([i], [np.nanmax(e)], "o", color=colour, markersize=6)
        ax.text(i + 0.3, np.nanmedian(e), f"{np.nanmedian(e):.1f}", fontsize=9, va="center")
    ax.set_xticks(range(1, len(policies) + 1), policies)
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_ylabel("|lateral error| (mm)")
    ax.set_title(f"|lateral error| per policy, {condition}")
    ax.grid(axis="y", which="major", color="0.88")
    ax.set_xlabel(
        "box: quartiles · whiskers: 5–95 % · dot: max · number: median (mm)",
        fontsize=9,
        color="0.35",
    )
    return _save(fig, path)


def top_view(
    ax: Axes,
    centre_line: np.ndarray | None,
    paths: Sequence[tuple[str, np.ndarray, np.ndarray]],
) -> None:
    """The one top view: the centre line as a wide grey band, each ``(label, x, y)`` path as a
    line ending in a dot, equal aspect, metres on both axes."""
    if centre_line is not None and len(centre_line):
        ax.plot(
            centre_line[:, 0],
            centre_line[:, 1],
            color=CENTRE_LINE_GREY,
            linewidth=6,
            solid_capstyle="round",
            label="centre line",
            zorder=1,
        )
    for (label, x, y), colour in zip(paths, _colours(len(paths))):
        ax.plot(x, y, color=colour, linewidth=1.4, label=label, zorder=2)
        if len(x):
            ax.plot(x[-1:], y[-1:], "o", color=colour, markersize=5, zorder=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(color="0.92")


def trajectories(
    results: Results,
    track: str,
    path: str | Path,
    seed: int | None = None,
    condition: str | None = None,
) -> Path:
    """The path of P for every policy on ``track`` (one seed: the first) over the centre line,
    with each policy's mean |e| (and when it lost the line) in the legend, below the map.
    ``condition``: by default "clean", or the suite's first condition where clean was not run."""
    seed = results.suite.seeds[0] if seed is None else seed
    if condition is None:
        names = [c.name for c in results.suite.conditions]
        condition = "clean" if "clean" in names or not names else names[0]
    found = [(p, results.traces.get((p, track, condition, seed))) for p in results.policies()]
    traces = [(p, tr) for p, tr in found if tr is not None]
    if not traces:
        raise ValueError(f"no traces of {track!r}, seed {seed}, {condition}")
    labels = []
    for p, tr in traces:
        lost = f", lost at {tr.t[-1]:.1f} s" if tr.lost and len(tr.t) else ""
        labels.append(
            (f"{p}: mean |e| {np.mean(np.abs(tr.lateral_error)) * 1e3:.1f} mm{lost}", tr.x, tr.y)
        )
    fig = _figure(6.4, 7.4)
    ax = fig.add_subplot()
    top_view(ax, results.centre_lines.get(track), labels)
    ax.set_title(f"{track}, seed {seed}, {condition}: the path of P seen from above")
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=1, frameon=False)
    return _save(fig, path)
