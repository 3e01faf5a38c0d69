"""Keyword arguments → the server's ``EnvConfig`` JSON (``protocol/src/config.rs``).

Every option of the environment is reachable as a keyword: the sections as dicts
(``camera=dict(tilt_deg=40)``, ``reward=dict(lateral_weight=2)``) or the flat names below
(``hfov_deg=50``, ``lateral_weight=2``). Unknown keywords raise ``TypeError`` naming them; bad
values are refused by the server with the field's dotted name.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Mapping, Tuple

#: Flat keyword → path in EnvConfig.
FLAT: Dict[str, Tuple[str, ...]] = {
    "track": ("track",),
    "dt": ("dt",),
    "v0": ("v0",),
    "max_steps": ("max_steps",),
    "reference_horizon_m": ("reference_horizon_m",),
    "reference_law": ("reference_law",),
    "width": ("camera", "width"),
    "height": ("camera", "height"),
    "mount_height_m": ("camera", "mount_height_m"),
    "mount_forward_m": ("camera", "mount_forward_m"),
    "tilt_deg": ("camera", "tilt_deg"),
    "hfov_deg": ("camera", "hfov_deg"),
    "line_width_m": ("line", "width_m"),
    "line_level": ("line", "line_level"),
    "ground_level": ("line", "ground_level"),
    "reward_version": ("reward", "version"),
    "progress_weight": ("reward", "progress_weight"),
    "lateral_weight": ("reward", "lateral_weight"),
    "lost_timeout_s": ("termination", "lost_timeout_s"),
    "max_lateral_m": ("termination", "max_lateral_m"),
    "lateral_std_m": ("start", "lateral_std_m"),
    "heading_std_rad": ("start", "heading_std_rad"),
    "random_progress": ("start", "random_progress"),
    "lateral_offset_m": ("start", "lateral_offset_m"),
    "heading_offset_rad": ("start", "heading_offset_rad"),
    "noise_std": ("sensor", "noise_std"),
    "gain_jitter": ("sensor", "gain_jitter"),
    "offset_jitter": ("sensor", "offset_jitter"),
    "ramp_jitter": ("sensor", "ramp_jitter"),
}
#: Whole sections, given as dicts (``wheel_limits=None`` is the ideal unicycle).
SECTIONS = ("camera", "line", "reward", "termination", "start", "sensor", "wheel_limits")


def build_config(options: Mapping[str, Any]) -> Dict[str, Any]:
    """The EnvConfig document (only the keys given; the server fills in its defaults)."""
    cfg: Dict[str, Any] = {}
    base = options.get("config")
    if base is not None:
        if isinstance(base, str):
            base = json.loads(base)
        if not isinstance(base, Mapping):
            raise TypeError("config= must be a dict (or a JSON string) of EnvConfig")
        cfg = json.loads(json.dumps(dict(base)))
        # The env id sets reward_version; a config= that says otherwise is a contradiction, not an override.
        asked, given = options.get("reward_version"), (cfg.get("reward") or {}).get("version")
        if asked is not None and given is not None and asked != given:
            raise ValueError(f"config= has reward.version {given!r} but reward_version is {asked!r} "
                             f"(reward_version comes from the env id: use LineFollow-{given} for reward {given!r})")
    unknown = []
    for key, value in options.items():
        if key == "config":
            continue
        if key == "resolution":
            w, h = value
            cfg.setdefault("camera", {}).update(width=int(w), height=int(h))
            continue
        key = "max_steps" if key == "max_episode_steps" else key
        if key in SECTIONS:
            if value is None or key == "wheel_limits" and value is True:
                cfg[key] = None if value is None else {}
            elif isinstance(value, Mapping):
                cfg.setdefault(key, {}).update(dict(value))
            else:
                raise TypeError(f"{key}= must be a dict of {key} settings, got {type(value).__name__}")
            continue
        path = FLAT.get(key)
        if path is None:
            unknown.append(key)
            continue
        node = cfg
        for part in path[:-1]:
            node = node.setdefault(part, {})
        if hasattr(value, "item"):
            value = value.item()
        node[path[-1]] = value
    if unknown:
        known = sorted([*FLAT, *SECTIONS, "config", "resolution", "max_episode_steps"])
        raise TypeError(f"unknown keyword argument(s) {', '.join(map(repr, sorted(unknown)))}; environment options are: {', '.join(known)}")
    return cfg
