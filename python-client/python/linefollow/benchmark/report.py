"""Writing results: a markdown summary, every row as CSV and JSON (with its full configuration)."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import default_of
from ..evaluation import Results

#: Columns of the summary table: (header, metric, scale, format).
_COLUMNS = (
    ("mean \\|e\\| (mm)", "mean_abs_error_m", 1e3, "{:.1f}"),
    ("RMS e (mm)", "rms_error_m", 1e3, "{:.1f}"),
    ("max \\|e\\| (mm)", "max_abs_error_m", 1e3, "{:.1f}"),
    ("completion", "completion", 1.0, "{:.3f}"),
    ("effort \\|Δω\\| (rad/s)", "effort", 1.0, "{:.4f}"),
    ("speed (m/s)", "mean_speed_m_s", 1.0, "{:.3f}"),
)


#: The race's extra columns (after the others), where the suite is the race.
RACE_HEADERS = ("progress rate (m/s)", "first lap, closed tracks (s)")


def _race_cells(rows: Sequence[dict[str, Any]]) -> list[str]:
    rate = float(np.mean([r["progress_rate_m_s"] for r in rows]))
    closed = [r for r in rows if r["closed"]]
    laps = [r["first_lap_s"] for r in closed if r["first_lap_s"] is not None]
    lap = f"{np.mean(laps):.2f}" if laps else "–"
    if closed:
        lap += f" ({len(laps)}/{len(closed)} lapped)"
    return [f"{rate:.3f}", lap]


def _summary(rows: Sequence[dict[str, Any]], race: bool = False) -> list[str]:
    cells = []
    for _, key, scale, fmt in _COLUMNS:
        cells.append(fmt.format(float(np.mean([r[key] for r in rows])) * scale))
    worst = max(r["max_abs_error_m"] for r in rows)
    cells[2] = f"{cells[2]} (worst {worst * 1e3:.1f})"
    laps = [r["laps"] for r in rows if r["laps"] is not None]
    cells.insert(4, f"{np.mean(laps):.2f}" if laps else "–")
    lost = [r["lost_at_s"] for r in rows if r["lost_at_s"] is not None]
    cells.insert(
        5, f"{len(lost)}/{len(rows)}" + (f" (median {np.median(lost):.1f} s)" if lost else "")
    )
    return cells + (_race_cells(rows) if race else [])


def markdown(
    results: Results,
    by: str = "track_group",
    lost_videos: Mapping[int, Path] | None = None,
    base: Path | None = None,
) -> str:
    """Markdown tables: one line per policy over the whole suite, then one per policy and ``by``
    (``track_group`` or ``track``); numbers are means over episodes. With ``lost_videos`` (row
    index → video file), a table of the lost episodes, each row linking its video (relative to
    ``base``, the report's folder)."""
    headers = [h for h, *_ in _COLUMNS]
    headers.insert(4, "laps (closed)")
    headers.insert(5, "lost")
    s = results.suite
    race = s.is_race()
    if race:
        headers += RACE_HEADERS
    out = [
        f"Suite v{s.version}: {len(s.tracks)} tracks × {len(s.seeds)} seeds, {s.width}×{s.height}, "
        f"{s.duration_s:g} s episodes (open tracks: shorter, see max_steps), start perturbation "
        f"σ_lat = {s.lateral_std_m * 1e3:g} mm, σ_θ = {s.heading_std_rad:g} rad, V0 = {s.v0:g} "
        "m/s.",
        "Conditions run: " + ", ".join(c.name for c in s.conditions) + ".",
        "",
    ]
    for cond in [c.name for c in s.conditions]:
        out += [
            f"**{cond}, whole suite**",
            "",
            "| policy | " + " | ".join(headers) + " |",
            "|---" * (len(headers) + 1) + "|",
        ]
        for p in results.policies():
            rows = results.select(policy=p, condition=cond)
            if rows:
                out.append(f"| {p} | " + " | ".join(_summary(rows, race)) + " |")
        out += [
            "",
            f"**{cond}, by {by.replace('_', ' ')}**",
            "",
            f"| {by.replace('_', ' ')} | policy | " + " | ".join(headers) + " |",
            "|---" * (len(headers) + 2) + "|",
        ]
        groups: dict[str, None] = {}
        for r in results.rows:
            groups.setdefault(r[by], None)
        for g in groups:
            for p in results.policies():
                rows = results.select(policy=p, condition=cond, **{by: g})
                if rows:
                    out.append(f"| {g} | {p} | " + " | ".join(_summary(rows, race)) + " |")
        out.append("")
    out.append(
        "e: lateral error of P; completion: progress / (V0 × episode length); lost: episodes that "
        f"terminated (line out of view for {default_of('termination.lost_timeout_s'):g} s or "
        f"|e| > {default_of('termination.max_lateral_m'):g} m), with the median time."
    )
    if race:
        out.append(
            "Race: wheels ≤ "
            f"{s.max_wheel_speed():g} m/s; progress rate: progress along the centre line /"
            " episode time; first lap: the first time progress reaches the track's length, mean"
            " over the closed-track episodes that lapped."
        )
    if lost_videos:
        out += ["", *lost_table(results.rows, lost_videos, base)]
    return "\n".join(out) + "\n"


def lost_table(
    rows: Sequence[dict[str, Any]], videos: Mapping[int, Path], base: Path | None = None
) -> list[str]:
    """The lost episodes, one line each with its video (its last seconds up to the loss) and the
    command that replays it."""
    out = [
        "**Lost episodes** (each video: the last 10 s up to the loss, replayed bit for bit;"
        " `python -m linefollow.benchmark replay results.json --episode K` runs one again)",
        "",
        "| K | policy | condition | track | seed | lost at (s) | max \\|e\\| (mm) | video |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, path in sorted(videos.items()):
        r = rows[k]
        link = os.path.relpath(path, base) if base is not None else str(path)
        out.append(
            f"| {k} | {r['policy']} | {r['condition']} | {r['track']} | {r['seed']} |"
            f" {r['lost_at_s']:.2f} | {r['max_abs_error_m'] * 1e3:.1f} |"
            f" [{Path(path).name}]({Path(link).as_posix()}) |"
        )
    return out


def write_csv(rows: Iterable[dict[str, Any]], path: Path) -> Path:
    rows = list(rows)
    keys: dict[str, None] = {}
    for r in rows:
        for k in r:
            keys.setdefault(k, None)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(keys))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return path


def write_json(results: Results, path: Path) -> Path:
    doc = {"suite": results.suite.describe(), "rows": results.rows}
    path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    return path
