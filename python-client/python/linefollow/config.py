"""Keyword arguments → the server's ``EnvConfig`` JSON, checked against its shipped schema.

``config_schema.json`` (beside this file) is what ``sim-server schema`` prints: every field of
``EnvConfig`` with its type, default, range and doc (a test keeps the two equal). The keywords,
their checks and messages, and the list in the environment's docstring all come from it:

- every top-level field is a keyword (``track``, ``dt``, ``v0``, ...), and so is every field of a
  section by its own name (``hfov_deg`` for ``camera.hfov_deg``, ``lateral_weight`` for
  ``reward.lateral_weight``);
- a section can be given whole as a dict (``camera=dict(tilt_deg=40)``; ``wheel_limits=None`` is
  the ideal unicycle), or the whole configuration as ``config=dict(...)`` (or a JSON string);
- a section's field is also spelled ``<section>_<field>`` (``line_width_m``), a spelling that is
  deprecated (a ``DeprecationWarning``) but for ``reward_version``, which the env id sets;
- a section's sub-sections are walked into: ``gap_rate_per_m`` is
  ``randomization.line.gap_rate_per_m``, and ``randomization="full"`` is
  ``randomization=dict(preset="full")`` (explicit items win over the preset);
- ``resolution=(w, h)`` sets ``camera.width`` and ``camera.height``; the old spelling
  ``max_episode_steps`` is deprecated too.

:mod:`linefollow.keywords` (generated from the schema) types every keyword for editors.

Unknown keywords raise ``TypeError`` in Python's own words (``LineFollowEnv.__init__() got an
unexpected keyword argument 'frameskip'``, which libraries such as TorchRL match), then the
closest options (``did you mean `width`?`` for ``widht``) and the list of the options; values of
the wrong type raise ``TypeError`` too, values outside the schema's range ``ValueError``, each
naming the keyword; rules between fields (the line and the ground of the same grey, a horizon the
camera cannot see) are checked by the server, which names the field.
"""

from __future__ import annotations

import difflib
import json
import math
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

#: The JSON schema of ``EnvConfig``, as ``sim-server schema`` prints it.
SCHEMA: dict[str, Any] = json.loads(
    Path(__file__).with_name("config_schema.json").read_text(encoding="utf-8")
)


def _is_section(field: Mapping[str, Any]) -> bool:
    types = field.get("type")
    return "properties" in field and (
        types == "object" or isinstance(types, list) and "object" in types
    )


#: Section name → its schema (``camera``, ``line``, ..., ``wheel_limits``, ``randomization``).
SECTIONS: dict[str, dict[str, Any]] = {
    k: f for k, f in SCHEMA["properties"].items() if _is_section(f)
}


#: Sections whose sub-sections are walked into, so each item is a keyword of its own
#: (``gap_rate_per_m``); elsewhere a sub-section is one keyword taking a dict (``pan=dict(...)``).
NESTED_SECTIONS = ("randomization",)


def _leaves(path: tuple[str, ...], field: Mapping[str, Any]) -> list[tuple[str, ...]]:
    """The keyword paths under ``field``: its fields, walking into the sub-sections of
    :data:`NESTED_SECTIONS` (``randomization.line.gap_rate_per_m``)."""
    if not _is_section(field) or (len(path) > 1 and path[0] not in NESTED_SECTIONS):
        return [path]
    return [leaf for k, f in field["properties"].items() for leaf in _leaves(path + (k,), f)]


#: Flat keyword → path in EnvConfig (a leaf's own name: ``gap_rate_per_m`` for
#: ``randomization.line.gap_rate_per_m``).
FLAT: dict[str, tuple[str, ...]] = {}
for _name, _field in SCHEMA["properties"].items():
    for _path in _leaves((_name,), _field):
        if _path[-1] in FLAT or _path[-1] in SECTIONS:
            raise RuntimeError(
                f"config_schema.json: the keyword {_path[-1]!r} would name two fields"
            )
        FLAT[_path[-1]] = _path
#: Every section field is also spelled ``<section>_<field>`` (``line_width_m``, ``reward_version``).
PREFIXED: dict[str, tuple[str, ...]] = {
    f"{p[0]}_{p[1]}": p for p in FLAT.values() if len(p) == 2 and f"{p[0]}_{p[1]}" not in FLAT
}
#: Spellings of earlier versions → today's keyword (accepted with a DeprecationWarning).
OLD_SPELLINGS = {"max_episode_steps": "max_steps"}
#: The one ``<section>_<field>`` spelling that is not deprecated: the env id sets it.
ENV_ID_KEYWORDS = ("reward_version",)
#: Until which version the deprecated spellings are accepted.
DEPRECATED_UNTIL = "0.3"
#: Keywords that are not fields of EnvConfig.
OTHER_KEYWORDS = ("config", "resolution")
_UINT_MAX = {"uint8": 2**8 - 1, "uint16": 2**16 - 1, "uint32": 2**32 - 1, "uint64": 2**64 - 1}


def field_schema(path: tuple[str, ...]) -> dict[str, Any]:
    """The schema of the field at ``path`` (``("camera", "width")``)."""
    node = SCHEMA
    for part in path:
        node = node["properties"][part]
    return node


def default_of(dotted: str) -> Any:
    """The server's default of a field (``"termination.max_lateral_m"``), from the schema."""
    return field_schema(tuple(dotted.split(".")))["default"]


def _range_text(field: Mapping[str, Any]) -> str | None:
    lo_open = "exclusiveMinimum" in field
    lo = field.get("exclusiveMinimum", field.get("minimum"))
    hi = field.get("maximum", _UINT_MAX.get(field.get("format", "")))
    if lo is None and hi is None:
        return None
    fmt = (lambda x: repr(x)) if field.get("type") == "integer" else (lambda x: f"{x:g}")
    low = "-inf" if lo is None else fmt(lo)
    high = "inf" if hi is None else fmt(hi)
    return f"{'(' if lo_open else '['}{low}, {high}]"


def _in_range(field: Mapping[str, Any], x: float) -> bool:
    if "exclusiveMinimum" in field and not x > field["exclusiveMinimum"]:
        return False
    if "minimum" in field and not x >= field["minimum"]:
        return False
    hi = field.get("maximum", _UINT_MAX.get(field.get("format", "")))
    return hi is None or x <= hi


def check_value(name: str, field: Mapping[str, Any], value: Any) -> Any:
    """``value`` as the JSON value of ``field``; ``TypeError``/``ValueError`` naming ``name``
    (the keyword and the field's dotted path, like the server's ``invalid `sensor.noise_std```)."""
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", ()) == ():
        value = value.item()  # numpy scalars
    kind = field.get("type")
    if isinstance(kind, list) and "null" in kind:
        # An optional field (a randomization item: None takes the preset's value).
        if value is None:
            return None
        kind = next((k for k in kind if k != "null"), None)
    if isinstance(kind, list) and "array" in kind:
        # One value or a list of them (``track``: one name, or one per env modulo the length).
        if not isinstance(value, (str, bytes, Mapping)) and hasattr(value, "__iter__"):
            items = list(value)
            if not items:
                raise ValueError(f"invalid {name}: the list is empty: give at least one")
            if len(items) > field.get("maxItems", len(items)):
                limit = field["maxItems"]
                raise ValueError(
                    f"invalid {name}: a list of {len(items)}, over the limit of {limit}"
                )
            item = {**field["items"], "description": field.get("description", "")}
            return [check_value(f"{name}[{i}]", item, v) for i, v in enumerate(items)]
        kind = next((k for k in kind if k != "array"), None)
    doc = field.get("description", "").split("\n")[0]
    choices = (
        field.get("enum") or [c["const"] for c in field.get("oneOf", []) if "const" in c] or None
    )
    if choices is not None:
        if value not in choices or isinstance(value, bool) != any(
            isinstance(c, bool) for c in choices
        ):
            raise ValueError(
                f"invalid {name}: {value!r} is not one of {', '.join(map(repr, choices))} ({doc})"
            )
        return value
    if kind == "boolean":
        if not isinstance(value, bool):
            raise TypeError(f"invalid {name}: must be true or false, got {value!r} ({doc})")
        return value
    if kind == "string":
        if not isinstance(value, str):
            raise TypeError(
                f"invalid {name}: must be a string, got {type(value).__name__} {value!r} ({doc})"
            )
        return value
    if kind in ("number", "integer"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(
                f"invalid {name}: must be a{'n integer' if kind == 'integer' else ' number'}, got "
                f"{type(value).__name__} {value!r} ({doc})"
            )
        if not math.isfinite(value):
            raise ValueError(f"invalid {name}: {value!r} is not a finite number ({doc})")
        if kind == "integer":
            if value != int(value):
                raise TypeError(f"invalid {name}: must be an integer, got {value!r} ({doc})")
            value = int(value)
        if not _in_range(field, value):
            raise ValueError(
                f"invalid {name}: {value!r} is outside the allowed range {_range_text(field)} "
                f"({doc})"
            )
        return value
    return value  # a type the schema does not spell out here: the server checks it


def _check_section(
    name: str, section: str, value: Any, schema: Mapping[str, Any] | None = None
) -> dict[str, Any] | None:
    schema = SECTIONS[section] if schema is None else schema
    if section == "randomization" and isinstance(value, str):
        value = {"preset": value}  # randomization="full": the preset alone
    if value is None:
        if "null" not in (schema["type"] if isinstance(schema["type"], list) else [schema["type"]]):
            raise TypeError(f"{name}= must be a dict of {section} settings, got None")
        return None
    if section == "wheel_limits" and value is True:
        return {}  # the default limits
    if not isinstance(value, Mapping):
        raise TypeError(f"{name}= must be a dict of {section} settings, got {type(value).__name__}")
    out = {}
    for key, v in value.items():
        if key not in schema["properties"]:
            raise TypeError(
                f"unknown key {key!r} in {name}={did_you_mean(key, schema['properties'])} "
                f"({section} settings are: {', '.join(schema['properties'])})"
            )
        label = f"`{section}.{key}`" if name == section else f"`{name}[{key!r}]`"
        field = schema["properties"][key]
        if _is_section(field):
            out[key] = _check_section(
                label.strip("`") if name == section else f"{name}[{key!r}]",
                f"{section}.{key}",
                v,
                field,
            )
        else:
            out[key] = check_value(label, field, v)
    return out


def _check_document(doc: Mapping[str, Any]) -> dict[str, Any]:
    """A whole ``config=`` document, checked key by key."""
    out: dict[str, Any] = {}
    for key, value in doc.items():
        if key in SECTIONS:
            out[key] = _check_section(f"config['{key}']", key, value)
        elif key in SCHEMA["properties"]:
            out[key] = check_value(f"`config['{key}']`", SCHEMA["properties"][key], value)
        else:
            raise TypeError(
                f"unknown key {key!r} in config={did_you_mean(key, SCHEMA['properties'])} "
                f"(EnvConfig fields are: {', '.join(SCHEMA['properties'])})"
            )
    return out


def _set(cfg: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    node = cfg
    for part in path[:-1]:
        if node.get(part) is None:
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


def _current_spelling(key: str) -> str:
    """``key`` as today's keyword; an old or ``<section>_<field>`` spelling warns (it goes in
    version :data:`DEPRECATED_UNTIL`)."""
    new = OLD_SPELLINGS.get(key)
    if new is None and key in PREFIXED and key not in ENV_ID_KEYWORDS:
        new = PREFIXED[key][-1]
        if FLAT.get(new) != PREFIXED[key]:
            return key  # its own name is taken by another field: this spelling stays
    if new is None:
        return key
    warnings.warn(
        f"the keyword `{key}` is deprecated and goes in linefollow {DEPRECATED_UNTIL}: use `{new}`",
        DeprecationWarning,
        stacklevel=4,
    )
    return new


def build_config(options: Mapping[str, Any], owner: str = "LineFollowEnv") -> dict[str, Any]:
    """The EnvConfig document (only the keys given; the server fills in its defaults). Keywords
    that are no option raise :func:`unknown_keywords_error`, in the words of ``owner``'s
    ``__init__``."""
    cfg: dict[str, Any] = {}
    base = options.get("config")
    if base is not None:
        if isinstance(base, str):
            try:
                base = json.loads(base)
            except json.JSONDecodeError as e:
                raise ValueError(f"config= is not a JSON document: {e}") from None
        if not isinstance(base, Mapping):
            raise TypeError("config= must be a dict (or a JSON string) of EnvConfig")
        cfg = _check_document(base)
        # The env id sets reward_version; a config= that says otherwise is a contradiction, not an
        # override.
        asked, given = options.get("reward_version"), (cfg.get("reward") or {}).get("version")
        if asked is not None and given is not None and asked != given:
            raise ValueError(
                f"config= has reward.version {given!r} but reward_version is {asked!r} "
                f"(reward_version comes from the env id: use LineFollow-{given} for reward "
                f"{given!r})"
            )
    unknown = []
    given_by: dict[
        tuple[str, ...], tuple[str, Any]
    ] = {}  # path → (keyword, value) of the flat keywords
    for key, value in options.items():
        if key == "config":
            continue
        if key == "resolution":
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
                raise TypeError(f"resolution must be a (width, height) pair, got {value!r}")
            for part, v in zip(("width", "height"), value):
                _set(
                    cfg,
                    ("camera", part),
                    check_value(f"`resolution` (camera.{part})", field_schema(("camera", part)), v),
                )
            continue
        key = _current_spelling(key)
        if key in SECTIONS:
            section = _check_section(key, key, value)
            if section is None or not isinstance(cfg.get(key), dict):
                cfg[key] = section
            else:
                cfg[key].update(section)
            continue
        path = FLAT.get(key) or PREFIXED.get(key)
        if path is None:
            unknown.append(key)
            continue
        label = f"`{key}`" if len(path) == 1 else f"`{key}` ({'.'.join(path)})"
        checked = check_value(label, field_schema(path), value)
        # Two spellings of one field (``version`` and ``reward_version``) must agree: neither wins
        # silently.
        if path in given_by and given_by[path][1] != checked:
            other, before = given_by[path]
            raise ValueError(
                f"`{other}`={before!r} and `{key}`={checked!r} both set {'.'.join(path)}: give one"
            )
        given_by[path] = (key, checked)
        _set(cfg, path, checked)
    if unknown:
        raise unknown_keywords_error(owner, unknown)
    return cfg


def is_keyword(key: str) -> bool:
    """Whether ``key`` is an environment option (a field, a section, an old spelling, ...)."""
    key = OLD_SPELLINGS.get(key, key)
    return key in FLAT or key in PREFIXED or key in SECTIONS or key in OTHER_KEYWORDS


def _close(word: str, options: Iterable[str]) -> str:
    """The options closest to a mistyped name (:func:`difflib.get_close_matches`), as
    ``"`width`"`` or ``"`width` or `height`"``; empty where none is close."""
    return " or ".join(f"`{c}`" for c in difflib.get_close_matches(word, list(options), n=3))


def did_you_mean(word: str, options: Iterable[str]) -> str:
    """``"; did you mean `width`?"`` for ``widht``; empty where no option is close."""
    close = _close(word, options)
    return f"; did you mean {close}?" if close else ""


def unknown_keywords_error(owner: str, unknown: list[str]) -> TypeError:
    """The ``TypeError`` for keywords that are no option, in Python's own wording for the first
    (``LineFollowEnv.__init__() got an unexpected keyword argument 'frameskip'``: libraries match
    it), then the others, the closest options (``did you mean `width`?``), and the list of the
    options in today's spellings (the deprecated ``<section>_<field>`` ones are left out)."""
    known = sorted([*FLAT, *SECTIONS, *OTHER_KEYWORDS])
    others = f" (and {', '.join(map(repr, unknown[1:]))})" if len(unknown) > 1 else ""
    if len(unknown) == 1:
        hint = did_you_mean(unknown[0], known)
    else:
        close = [f"{c} for {key!r}" for key in unknown if (c := _close(key, known))]
        hint = f"; did you mean {', '.join(close)}?" if close else ""
    return TypeError(
        f"{owner}.__init__() got an unexpected keyword argument {unknown[0]!r}{others}{hint} "
        f"(environment options are: {', '.join(known)})"
    )


def _describe(keyword: str, field: Mapping[str, Any]) -> str:
    kind = field.get("type")
    choices = field.get("enum") or [c["const"] for c in field.get("oneOf", []) if "const" in c]
    if choices:
        bits = ["one of " + "/".join(json.dumps(c) for c in choices)]
    else:
        bits = [kind if isinstance(kind, str) else "/".join(kind or ["any"])]
    if "default" in field:
        bits.append(f"default {json.dumps(field['default'])}")
    rng = _range_text(field) if kind in ("number", "integer") else None
    if rng:
        bits.append(rng)
    doc = " ".join(field.get("description", "").split())
    return f"- ``{keyword}`` ({', '.join(bits)}): {doc}"


def keywords_doc() -> str:
    """The list of environment keywords, with types, defaults, ranges and docs (reST)."""
    lines: list[str] = [
        "Environment options (from ``config_schema.json``, as ``sim-server schema`` prints it):",
        "",
    ]
    for name, field in SCHEMA["properties"].items():
        if name not in SECTIONS:
            lines.append(_describe(name, field))
    for name, section in SECTIONS.items():
        lines += [
            "",
            f"``{name}=dict(...)``, or each of its fields as a keyword: "
            f"{' '.join(section.get('description', '').split())}",
            "",
        ]
        lines += [_describe(path[-1], field_schema(path)) for path in _leaves((name,), section)]
    lines += [
        "",
        "Also: ``resolution=(width, height)`` and ``config=dict(...)`` (a whole EnvConfig "
        f"document). Deprecated (accepted with a warning until {DEPRECATED_UNTIL}): each section "
        "field as ``<section>_<field>`` (``line_width_m``: use ``width_m``), and "
        + ", ".join(f"``{old}`` (``{new}``)" for old, new in OLD_SPELLINGS.items())
        + ".",
    ]
    return "\n".join(lines)
