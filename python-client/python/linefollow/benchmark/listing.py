"""What ``python -m linefollow.benchmark`` prints about itself: the policies of ``--help``, built
from the registry of named contenders, and the suite of ``--list`` as a table."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

from ..evaluation import contenders
from ..evaluation.suite import Condition, Suite

#: Width of the text ``--list`` and ``--help``'s policy list wrap to.
WIDTH = 100


def policy_help(defaults: Sequence[str]) -> str:
    """The ``--policy`` option's help: every named policy, and the default set."""
    return (
        f"one of {', '.join(contenders.NAMED)} (described below), or a saved policy file (.npz;"
        " a .pt agent of linefollow.learn.train with the train extra; a PPO model .zip with the"
        f" sb3 extra); repeat it (default: {', '.join(defaults)})"
    )


def _law(name: str) -> str:
    """One named policy in words: its law, and its perception where that is not the frame's."""
    description = contenders.NAMED[name]().description
    perception = description.get("perception")
    return str(description["law"]) + (f"; {perception}" if perception else "")


def policies_epilog(defaults: Sequence[str]) -> str:
    """The named policies, one a line with what each runs; ``*`` marks the default set."""
    names = list(contenders.NAMED)
    width = max(len(n) for n in names)
    pad = 2 + 1 + width + 2  # indent, the default mark, the name, a gap
    lines = ["policies (--policy NAME; * in the default set):"]
    for name in names:
        mark = "*" if name in defaults else " "
        first, *rest = textwrap.wrap(_law(name), WIDTH - pad) or [""]
        lines.append(f"  {mark}{name:<{width}}  {first}")
        lines.extend(" " * pad + line for line in rest)
    return "\n".join(lines)


def _settings(condition: Condition) -> str:
    """A condition's settings that differ from the clean frame's, as ``key=value`` pairs."""
    clean = Condition(condition.name)
    parts = [
        f"{key}={getattr(condition, key)}"
        for key in ("sensor_noise_std", "gain_jitter", "offset_jitter", "ramp_jitter")
        if getattr(condition, key) != getattr(clean, key)
    ]
    for section, items in condition.randomization:
        if isinstance(items, tuple):
            parts.append(f"{section}: " + ", ".join(f"{k}={v}" for k, v in items))
        else:
            parts.append(f"randomization {section}={items!r}")
    return "; ".join(parts)


def _table(rows: Sequence[tuple[str, str]], header: tuple[str, str]) -> list[str]:
    """Two columns, the second wrapped to :data:`WIDTH` and indented under itself."""
    pad = max(len(key) for key, _ in (*rows, header)) + 2
    lines = [f"{header[0]:<{pad}}{header[1]}", f"{'-' * (pad - 2):<{pad}}{'-' * len(header[1])}"]
    for key, text in rows:
        wrapped = textwrap.wrap(text, WIDTH - pad) or [""]
        lines.append(f"{key:<{pad}}{wrapped[0]}")
        lines.extend(" " * pad + line for line in wrapped[1:])
    return lines


def _value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ", ".join(str(v) for v in value)
    return str(value)


def suite_table(suite: Suite) -> str:
    """The suite as ``--list`` prints it: its settings, then one row per condition."""
    described = suite.describe()
    described.pop("conditions")
    settings = [(key, _value(value)) for key, value in described.items()]
    conditions = [
        (c.name, c.note + (f" [{_settings(c)}]" if _settings(c) else "")) for c in suite.conditions
    ]
    return "\n".join(
        [
            f"suite v{suite.version}: {len(suite.tracks)} tracks x {len(suite.seeds)} seeds x"
            f" {len(suite.conditions)} conditions",
            "",
            *_table(settings, ("setting", "value")),
            "",
            *_table(conditions, ("condition", "what changes [its settings]")),
        ]
    )
