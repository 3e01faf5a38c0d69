"""The benchmark's pictures (numpy + :mod:`.raster`, no matplotlib): error distributions per
policy and the paths of every policy on one track, seen from above."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional, Union

import numpy as np

from .raster import PALETTE, Canvas, write_png
from .runner import Results


def error_boxes(results: Results, path: Union[str, Path], condition: str = "clean", width: int = 720, height: int = 420) -> Path:
    """Box plot of |lateral error| (every step of every episode, pooled) per policy, on a log
    axis from 0.1 mm to 300 mm: box = quartiles, whiskers = 5th and 95th percentiles, dot = max."""
    policies = results.policies()
    cv = Canvas(width, height)
    left, right, top, bottom = 70, 20, 40, 60
    lo, hi = np.log10(0.1), np.log10(300.0)

    def y_of(mm: np.ndarray) -> np.ndarray:
        v = np.clip(np.log10(np.maximum(mm, 1e-3)), lo, hi)
        return top + (hi - v) / (hi - lo) * (height - top - bottom)

    cv.text(left, 10, f"|lateral error| per policy, {condition} (mm, log)", scale=2)
    for mm in (0.1, 1, 10, 100):
        y = float(y_of(np.array(mm)))
        cv.polyline([left, width - right], [y, y], (225, 225, 225))
        label = f"{mm:g}"
        cv.text(left - 8 - Canvas.text_width(label), int(y) - 5, label, (80, 80, 80))
    cv.polyline([left, left], [top, height - bottom], (0, 0, 0))
    slot = (width - left - right) / max(len(policies), 1)
    for i, p in enumerate(policies):
        errs = [np.abs(tr.lateral_error) for (pol, _, cond, _), tr in results.traces.items() if pol == p and cond == condition]
        if not errs:
            continue
        e = np.concatenate(errs) * 1e3
        q5, q25, q50, q75, q95 = np.percentile(e, [5, 25, 50, 75, 95])
        colour = PALETTE[i % len(PALETTE)]
        cx = left + slot * (i + 0.5)
        half = min(slot * 0.3, 40)
        cv.polyline([cx, cx], [y_of(np.array(q95)), y_of(np.array(q5))], colour, 2)
        cv.rect(cx - half, y_of(np.array(q75)), cx + half, y_of(np.array(q25)), (255, 255, 255), fill=True)
        cv.rect(cx - half, y_of(np.array(q75)), cx + half, y_of(np.array(q25)), colour)
        cv.polyline([cx - half, cx + half], [y_of(np.array(q50))] * 2, colour, 3)
        cv.points(np.array([cx]), y_of(np.array([e.max()])), colour, 5)
        cv.text(int(cx - Canvas.text_width(p) / 2), height - bottom + 12, p, colour)
        med = f"{q50:.1f}"
        cv.text(int(cx - Canvas.text_width(med) / 2), height - bottom + 30, med, (60, 60, 60))
    cv.text(left, height - 14, "box: quartiles, whiskers: 5-95 %, dot: max, number: median", (90, 90, 90), scale=1)
    return write_png(path, cv.img)


def trajectories(
    results: Results, track: str, path: Union[str, Path], seed: Optional[int] = None, condition: str = "clean", size: int = 560
) -> Path:
    """The path of P for every policy on ``track`` (one seed: the first), over the centre line."""
    seed = results.suite.seeds[0] if seed is None else seed
    policies = results.policies()
    paths = [(p, results.traces.get((p, track, condition, seed))) for p in policies]
    paths = [(p, tr) for p, tr in paths if tr is not None]
    if not paths:
        raise ValueError(f"no traces of {track!r}, seed {seed}, {condition}")
    centre = results.centre_lines.get(track)
    xs = np.concatenate([tr.x for _, tr in paths] + ([centre[:, 0]] if centre is not None else []))
    ys = np.concatenate([tr.y for _, tr in paths] + ([centre[:, 1]] if centre is not None else []))
    legend_h = 22 * len(paths) + 40
    cv = Canvas(size, size + legend_h)
    pad = 20
    span = max(xs.max() - xs.min(), ys.max() - ys.min(), 1e-6)
    scale = (size - 2 * pad) / span
    ox = pad + ((size - 2 * pad) - (xs.max() - xs.min()) * scale) / 2
    oy = pad + ((size - 2 * pad) - (ys.max() - ys.min()) * scale) / 2

    def to_px(x: np.ndarray, y: np.ndarray) -> List[np.ndarray]:
        return [ox + (x - xs.min()) * scale, legend_h - 10 + size - (oy + (y - ys.min()) * scale)]

    cv.text(10, 8, f"{track}, seed {seed}: path of p, seen from above", scale=2)
    if centre is not None:
        cv.polyline(*to_px(centre[:, 0], centre[:, 1]), (170, 170, 170), 5)
    for i, (p, tr) in enumerate(paths):
        colour = PALETTE[i % len(PALETTE)]
        cv.polyline(*to_px(tr.x, tr.y), colour, 2)
        c, r = to_px(tr.x[-1:], tr.y[-1:])
        cv.points(c, r, colour, 7)
        row = 30 + 22 * i
        cv.rect(10, row, 30, row + 10, colour, fill=True)
        lost = "" if tr.x.size == 0 or not tr.terminated else f", lost at {tr.t[-1]:.1f} s"
        cv.text(40, row, f"{p}: mean |e| {np.mean(np.abs(tr.lateral_error)) * 1e3:.1f} mm{lost}", (0, 0, 0))
    bar_m = 0.5
    c0, r0 = 10, size + legend_h - 16
    cv.polyline([c0, c0 + bar_m * scale], [r0, r0], (0, 0, 0), 3)
    cv.text(int(c0 + bar_m * scale + 8), r0 - 5, f"{bar_m:g} m", (0, 0, 0))
    return write_png(path, cv.img)
