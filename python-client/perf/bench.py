"""Env-steps per second of the linefollow envs, next to a pure-numpy env and the memory bounds,
all measured in this run.

    python python-client/perf/bench.py            # every figure, 5 repetitions (~10 minutes)
    python python-client/perf/bench.py --quick    # shorter repetitions, a smaller sweep
    python python-client/perf/bench.py --table    # the README's table of docs/bench_results.json
    python python-client/perf/bench.py --clients  # RL libraries beside the raw env
    python python-client/perf/bench.py --clients-table  # docs/bench_clients.json
    python python-client/perf/bench.py --training  # SB3 recipe 4 beside linefollow.learn.train

Each figure is measured 5 times (``--reps``): the median, and the spread as min–max. Ratios to
the numpy baseline and to the bounds come from the same run, so they hold on a loaded machine
where the absolute rates do not. Sections need what they measure: the torch loop needs torch,
the SB3 row stable-baselines3, the plot matplotlib; a missing one is reported and skipped.
Writes the scaling plot to ``docs/scaling.png`` and every figure to ``docs/bench_results.json``.

This file is the command line; the tools are the modules beside it: ``bench_rates.py`` (the
measuring tools and the env rates), ``bench_clients.py`` (``--clients``), ``bench_training.py``
(``--training``) and ``bench_tables.py`` (``--table``, ``--clients-table``, the plot).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# the modules beside this script, and the package from the source tree where it is not installed
sys.path.insert(0, str(Path(__file__).resolve().parent))
try:
    import linefollow  # noqa: F401
except ImportError:
    sys.path.insert(0, str(ROOT / "python-client" / "python"))
from bench_clients import clients, save_clients  # noqa: E402
from bench_rates import issue_figures, machine, results, sb3_rate, sweep, torch_loop  # noqa: E402
from bench_tables import clients_table, markdown_table, plot  # noqa: E402
from bench_training import training  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--table",
        nargs="?",
        type=Path,
        const=ROOT / "docs" / "bench_results.json",
        default=None,
        help="print the README's table of a results file (default docs/bench_results.json) and"
        " measure nothing",
    )
    p.add_argument("--quick", action="store_true", help="0.3 s per repetition and a smaller sweep")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument(
        "--only", nargs="*", default=["issue", "torch", "sb3", "sweep"], help="sections to run"
    )
    p.add_argument("--out", type=Path, default=ROOT / "docs", help="where the plot and the JSON go")
    p.add_argument(
        "--clients",
        action="store_true",
        help="only the RL clients beside the raw vector env (N=64 and 1024, 80x60, random "
        "actions); adds this run to docs/bench_clients.json",
    )
    p.add_argument(
        "--training",
        action="store_true",
        help="only the training rates: SB3 recipe 4 beside linefollow.learn.train, the new"
        " path's compute bound and the env's share (needs the sb3 and train extras)",
    )
    p.add_argument(
        "--clients-table",
        nargs="?",
        type=Path,
        const=ROOT / "docs" / "bench_clients.json",
        default=None,
        help="print the adapter table of a clients file (default docs/bench_clients.json)",
    )
    args = p.parse_args()
    if args.table is not None:
        print(markdown_table(json.loads(args.table.read_text())))
        return
    if args.clients_table is not None:
        print(clients_table(json.loads(args.clients_table.read_text())))
        return
    secs = 0.3 if args.quick else 1.0
    start = machine()
    print(
        f"# {start['cpu']}, {start['cores']} cores, load average {start['load_average']}, python "
        f"{start['python']}, numpy {start['numpy']}, gymnasium {start['gymnasium']}",
        flush=True,
    )
    print(f"# {args.reps} repetitions of {secs} s each: median [min – max]", flush=True)
    if args.training:
        training(30.0 * secs)
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / "bench_training.json"
        path.write_text(json.dumps({"machine": start, "results": results}, indent=1))
        print(f"# wrote {path}")
        return
    if args.clients:
        clients(secs, args.reps, [64, 1024])
        args.out.mkdir(parents=True, exist_ok=True)
        save_clients(args.out / "bench_clients.json", start)
        return
    if "issue" in args.only:
        issue_figures(secs, args.reps)
    if "torch" in args.only:
        torch_loop(secs, args.reps)
    if "sb3" in args.only:
        sb3_rate(secs, args.reps)
    if "sweep" in args.only:
        sizes = [1, 16, 256, 4096] if args.quick else [1, 4, 16, 64, 256, 1024, 4096]
        sweep(secs / 3, args.reps, sizes, [0, 1])
    args.out.mkdir(parents=True, exist_ok=True)
    end = machine()
    (args.out / "bench_results.json").write_text(
        json.dumps(
            {
                "machine": start,
                "load_average_end": end["load_average"],
                "seconds_per_rep": secs,
                "results": results,
            },
            indent=1,
        )
    )
    print(
        f"# load average at the end {end['load_average']}; wrote {args.out / 'bench_results.json'}"
    )
    if "sweep" in args.only:
        plot(args.out / "scaling.png")


if __name__ == "__main__":
    main()
