"""The tables and the plot of ``perf/bench.py``'s files: the README's table of
``docs/bench_results.json``, the adapter table of ``docs/bench_clients.json`` and the scaling
plot."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from bench_rates import RESOLUTIONS, machine, results


def plot(path: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"plot       skipped: {e}")
        return
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for i, (w, h) in enumerate(RESOLUTIONS):
        res, colour = f"{w}x{h}", f"C{i}"
        for t, style in ((0, "-"), (1, ":")):
            rows = sorted(
                (
                    r
                    for r in results
                    if r["section"] == "sweep" and r.get("res") == res and r.get("threads") == t
                ),
                key=lambda r: r["n"],
            )
            if rows:
                ns = [r["n"] for r in rows]
                ax.plot(
                    ns,
                    [r["median"] for r in rows],
                    style,
                    marker="o",
                    ms=3,
                    color=colour,
                    label=f"{res} ({'all threads' if t == 0 else '1 thread'})",
                )
                ax.fill_between(
                    ns, [r["min"] for r in rows], [r["max"] for r in rows], color=colour, alpha=0.15
                )
        for r in results:
            if r["section"] == "bound" and r.get("res") == res:
                ax.axhline(
                    r["median"],
                    color=colour,
                    lw=0.8,
                    ls="--" if r["kind"] == "cold" else "-.",
                    alpha=0.7,
                )
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("N (envs in one server)")
    ax.set_ylabel("env-steps/s (median of repetitions, band: min–max)")
    m = machine()
    ax.set_title(
        f"make_vec(N, copy=False) from Python; {m['cores']} cores, shared machine\n"
        "dashed: write-bandwidth bound (memset out of cache, all cores); dash-dot: memset in cache",
        fontsize=9,
    )
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


def markdown_table(doc: dict[str, Any]) -> str:
    """The README's table of a results file: every figure but the sweep and the bounds (the
    plot's)."""
    rows = [
        "| section | figure | median | min – max | × numpy | target |",
        "|---|---|---:|---:|---:|---|",
    ]
    for r in doc["results"]:
        if r["section"] in ("sweep", "bound"):
            continue
        gb = r["unit"] == "GB/s read"
        fmt = (lambda x: f"{x:.2f}") if gb else (lambda x: f"{x:,.0f}")
        median = fmt(r["median"]) + (" GB/s read" if gb else "")
        x = f"{r['x_numpy']:.1f}" if "x_numpy" in r else ""
        target = (
            f"≥ {r['target']:,}: {'met' if r['median'] >= r['target'] else 'not met'}"
            if "target" in r
            else ""
        )
        name = re.sub(r"(\d+)x(\d+)", "\\1×\\2", r["name"])
        rows.append(
            f"| {r['section']} | {name} | {median} | {fmt(r['min'])} – {fmt(r['max'])} | {x} | "
            f"{target} |"
        )
    return "\n".join(rows)


def clients_table(doc: dict[str, Any]) -> str:
    """The adapter table of a clients results file (docs/bench_clients.json)."""
    rows = [
        "| N | client | env-steps/s (median) | min – max | × raw (median of reps) | target |",
        "|---:|---|---:|---:|---:|---|",
    ]
    for run in doc["runs"]:
        for r in run["results"]:
            if "failed" in r:
                rows.append(f"| {r['n']} | {r['name']} | failed: {r['failed'][:80]} | | | |")
                continue
            target = ""
            if "ratio_target" in r:
                met = "met" if r["ratio"] >= r["ratio_target"] else "not met"
                target = f"≥ {r['ratio_target']}: {met}"
            spread = f"{r['min']:,.0f} – {r['max']:,.0f}"
            ratio = f"{r['ratio']:.2f} ({r['ratio_min']:.2f} – {r['ratio_max']:.2f})"
            rows.append(
                f"| {r['n']} | {r['client']} | {r['median']:,.0f} | {spread} | {ratio} | {target} |"
            )
    return "\n".join(rows)
