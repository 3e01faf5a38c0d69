"""``python -m linefollow.benchmark``: evaluate policies on the suite and write the report."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

from ..evaluation import CONDITIONS, DEFAULT_SUITE, SUITE_VERSION
from ..evaluation.suite import RACE_SUITE, RACE_VERSION
from . import run_benchmark, run_in_processes, write_outputs
from .listing import policies_epilog, policy_help, suite_table
from .loaders import TORCH_HINT


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m linefollow.benchmark",
        description=f"Benchmark line-following policies on suite v{SUITE_VERSION}.",
        epilog=policies_epilog(DEFAULT_NAMED),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--policy", action="append", default=None, help=policy_help(default_set_in_words())
    )
    p.add_argument(
        "--out", default="runs/benchmark", help="output directory (results.md/.csv/.json and PNGs)"
    )
    p.add_argument(
        "--tracks", nargs="+", default=None, help="only these tracks (default: the whole suite)"
    )
    p.add_argument(
        "--conditions",
        nargs="+",
        default=None,
        help=f"only these conditions ({', '.join(c.name for c in CONDITIONS)})",
    )
    p.add_argument("--seeds", type=int, default=None, help="only the first N seeds of the suite")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="episode length in seconds (default: the suite's)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="run the conditions in this many processes at once (tables only: no pictures)",
    )
    p.add_argument("--plot-track", default="paper", help="track of the trajectory picture")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument(
        "--record-lost",
        metavar="DIR",
        default=None,
        help="replay every lost episode and write a video of its last 10 s up to the loss under"
        " DIR (viz extra); results.md links each one from its row",
    )
    p.add_argument(
        "--race",
        action="store_true",
        help=f"run the race ({RACE_VERSION}: wheels <= 2 m/s, speed ceiling 2 m/s, clean;"
        f" default policies {', '.join(RACE_NAMED)}) instead of suite v{SUITE_VERSION}",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--list", action="store_true", help="print the suite as a table and exit")
    return p.parse_args(argv)


#: The default learned contender, where the command runs from a clone (``models/`` is not in the
#: wheel).
PIXEL_AGENT = Path("models/pixel_agent.pt")
#: The named policies run by default, and where the pixel agent joins them when it can.
DEFAULT_NAMED = ("kz", "section6", "paper", "paper-exact", "random")
#: The race's law rows by default.
RACE_NAMED = ("section6-race", "paper-race", "paper-race-exact")
PIXEL_AGENT_AT = 4


def default_set_in_words() -> list[str]:
    """The default policies as ``--help`` names them."""
    names: list[str] = list(DEFAULT_NAMED)
    names.insert(PIXEL_AGENT_AT, f"{PIXEL_AGENT} where torch is installed")
    return names


def default_policies() -> list[str]:
    """The laws, their exact-perception ceiling, random actions and, where torch is installed and
    the file is at hand, the shipped pixel agent (otherwise stderr says why it is left out)."""
    policies = list(DEFAULT_NAMED)
    if not PIXEL_AGENT.is_file():
        print(
            f"python -m linefollow.benchmark: no {PIXEL_AGENT} here (run from a clone of the"
            " repository for the default learned contender)",
            file=sys.stderr,
        )
    elif importlib.util.find_spec("torch") is None:
        print(
            f"python -m linefollow.benchmark: {PIXEL_AGENT} left out: {TORCH_HINT}", file=sys.stderr
        )
    else:
        policies.insert(PIXEL_AGENT_AT, str(PIXEL_AGENT))
    return policies


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args[:1] == ["replay"]:  # python -m linefollow.benchmark replay RESULTS --episode K
        from . import replay

        return replay.main(args[1:])
    a = parse_args(argv)
    suite = RACE_SUITE if a.race else DEFAULT_SUITE
    if a.list:
        print(suite_table(suite))
        return 0
    changes = {} if a.duration is None else {"duration_s": a.duration}
    seeds = None if a.seeds is None else suite.seeds[: a.seeds]
    suite = suite.subset(tracks=a.tracks, seeds=seeds, conditions=a.conditions, **changes)
    policies = a.policy or (list(RACE_NAMED) if a.race else default_policies())
    if a.jobs < 1:
        print(f"python -m linefollow.benchmark: --jobs must be >= 1, got {a.jobs}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        if a.jobs > 1:
            res = run_in_processes(policies, suite, a.jobs)
        else:
            res = run_benchmark(
                policies,
                suite,
                progress=not a.quiet,
                centre_lines=[] if a.no_plots else [a.plot_track],
            )
    except (
        ImportError
    ) as exc:  # a policy needs an extra (e.g. sb3 for a .zip): say which, no traceback
        print(f"python -m linefollow.benchmark: {exc}", file=sys.stderr)
        return 2
    lost = {}
    if a.record_lost is not None:
        from .replay import record_lost

        try:
            lost = record_lost(res.rows, a.record_lost)
        except (ImportError, ValueError) as exc:
            print(f"python -m linefollow.benchmark: {exc}", file=sys.stderr)
            return 2
    paths = write_outputs(
        res, a.out, plot_track=a.plot_track, pictures=not a.no_plots, lost_videos=lost
    )
    print((paths["markdown"]).read_text())
    print(
        f"{len(res.rows)} episodes in {time.perf_counter() - t0:.1f} s; wrote "
        + ", ".join(str(p) for p in paths.values()),
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
