"""The environment keywords come from the shipped configuration schema (``config_schema.json``).

The first tests need no server: the keywords, their checks and the docstring are built from the
schema at import. The last one is a bounded fuzz run (hypothesis) of ``gym.make`` with random
keyword sets against the real server: each either works or raises a clear error naming a keyword.
"""

import json
import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from linefollow import LineFollowEnv, config
from linefollow.evaluation.suite import Suite

ROOT = Path(__file__).resolve().parents[1]


def test_every_schema_field_is_a_keyword_and_no_path_is_typed_by_hand():
    leaves = set()
    todo = [((name,), field) for name, field in config.SCHEMA["properties"].items()]
    while todo:
        path, field = todo.pop()
        if "properties" in field and (
            len(path) == 1 or path[0] == "randomization"
        ):  # a section, or randomization.line
            todo += [(path + (k,), f) for k, f in field["properties"].items()]
        else:
            leaves.add(path)
    assert set(config.FLAT.values()) == leaves
    # the 27 paths of before, wheel_limits' two fields, reward.version, reference_law, camera.pan;
    # camera.k1/k2, randomization.preset and its 8 line, 3 ground, 9 camera and 5 robot items;
    # reference_perception; reference_lateral_accel
    assert len(leaves) == 32 + 2 + 1 + 8 + 3 + 9 + 5 + 1 + 1
    for keyword, path in config.FLAT.items():
        assert keyword == path[-1]


def test_docstring_lists_every_keyword_with_default_and_range_before_any_server_runs():
    doc = linefollow.LineFollowEnv.__doc__
    for keyword, path in config.FLAT.items():
        field = config.field_schema(path)
        line = next((x for x in doc.splitlines() if x.strip().startswith(f"- ``{keyword}``")), None)
        assert line is not None, f"{keyword} is missing from the docstring"
        assert f"default {json.dumps(field['default'])}" in line, line
    assert "``hfov_deg`` (number, default 60.0, [1, 170])" in doc
    assert "``tilt_deg`` (number, default 45.0, (0, 90])" in doc


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (
            dict(width=2),
            ValueError,
            ["invalid `width` (camera.width): 2 is outside the allowed range [8, 4096]"],
        ),
        (dict(tilt_deg=0.0), ValueError, ["`tilt_deg` (camera.tilt_deg): 0.0", "(0, 90]"]),
        (dict(v0=float("nan")), ValueError, ["v0", "finite"]),
        (dict(v0="fast"), TypeError, ["v0", "number"]),
        (dict(max_steps=-1), ValueError, ["`max_steps`: -1", "[0, 4294967295]"]),
        (dict(width=80.5), TypeError, ["width", "integer"]),
        (dict(random_progress=1), TypeError, ["random_progress", "true or false"]),
        (dict(camera=dict(tilt=40)), TypeError, ["'tilt'", "camera"]),
        (dict(camera=dict(tilt_deg=-1)), ValueError, ["invalid `camera.tilt_deg`: -1"]),
        (
            dict(config={"line": {"line_level": 300}}),
            ValueError,
            ["`config['line']['line_level']`: 300", "[0, 255]"],
        ),
        (dict(config={"speed": 1}), TypeError, ["'speed'", "config="]),
        (dict(resolution=(80,)), TypeError, ["resolution"]),
        (dict(speed=3), TypeError, ["'speed'", "environment options are"]),
    ],
)
def test_bad_keywords_are_refused_by_name_with_the_schema_range(kwargs, error, words):
    with pytest.raises(error) as e:
        config.build_config(kwargs)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_every_section_field_is_also_spelled_with_its_section_prefix_which_is_deprecated():
    for path in config.FLAT.values():
        if len(path) == 2:
            value = config.field_schema(path)["default"]
            keyword = f"{path[0]}_{path[1]}"
            if keyword in config.ENV_ID_KEYWORDS:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    assert config.build_config({keyword: value}) == {path[0]: {path[1]: value}}
                continue
            with pytest.warns(
                DeprecationWarning, match=f"`{keyword}` is deprecated.*use `{path[1]}`"
            ):
                assert config.build_config({keyword: value}) == {path[0]: {path[1]: value}}


def test_todays_spellings_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config.build_config(dict(width_m=0.03, max_steps=9, width=96, camera=dict(height=60)))


def test_the_typed_keywords_are_generated_from_the_schema_and_up_to_date():
    from linefollow import keywords

    typed = keywords.ConfigKeywords.__annotations__
    assert set(config.FLAT) | set(config.SECTIONS) | {"config", "resolution"} == set(typed)
    assert not set(config.PREFIXED) & set(typed), "deprecated spellings are not typed"
    if not (ROOT / "scripts" / "gen_keywords.py").exists():
        pytest.skip("the generator is in the source tree")
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_keywords.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr


def test_old_spellings_and_numpy_scalars_are_accepted():
    with pytest.warns(DeprecationWarning) as caught:
        cfg = config.build_config(
            dict(
                line_width_m=0.03,
                max_episode_steps=9,
                width=np.int64(96),
                v0=np.float32(0.25),
                wheel_limits=True,
            )
        )
    assert sorted(str(w.message).split("`")[1] for w in caught) == [
        "line_width_m",
        "max_episode_steps",
    ]
    assert cfg == {
        "line": {"width_m": 0.03},
        "max_steps": 9,
        "camera": {"width": 96},
        "v0": 0.25,
        "wheel_limits": {},
    }
    assert type(cfg["camera"]["width"]) is int


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(dt=config.field_schema(("dt",))["minimum"]),
        dict(
            max_lateral_m=config.field_schema(("termination", "max_lateral_m"))["minimum"],
            lateral_offset_m=0.01,
        ),
    ],
)
def test_the_reward_is_finite_at_the_smallest_allowed_dt_and_max_lateral(small, kwargs):
    # Found by the fuzz run below: dt=5e-324 gave a NaN reward, max_lateral_m=1e-200 gave -inf.
    env = gym.make("LineFollow-v1", **small, **kwargs)
    try:
        env.reset(seed=0)
        _, reward, *_ = env.step(np.zeros(1, np.float32))
        assert math.isfinite(reward), reward
    finally:
        env.close()


def test_defaults_used_by_the_benchmark_are_the_schemas():
    assert Suite().horizon_m == config.default_of("reference_horizon_m") == 0.25
    assert config.default_of("termination.max_lateral_m") == 0.25


def test_handshake_carries_the_shipped_schema(small):
    env = gym.make("LineFollow-v1", **small)
    try:
        assert env.unwrapped._conn.hello["schema"] == config.SCHEMA
    finally:
        env.close()


# ---- fuzzing: random keyword sets against the real server --------------------------------------

_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
    st.integers(min_value=-10, max_value=5000),
)
_VALUES = st.one_of(
    _NUMBERS,
    st.booleans(),
    st.none(),
    st.text(max_size=8),
    st.lists(st.integers(0, 100), max_size=3),
    st.dictionaries(
        st.sampled_from(["tilt_deg", "width", "noise_std", "bogus"]), _NUMBERS, max_size=2
    ),
)
_TRACKS = st.one_of(
    st.sampled_from(
        [
            "straight",
            "circle:radius=0.8",
            "circle:radius=-1",
            "paper",
            "s-curve:radius=0.5",
            "spiral",
            "circle:radius=x",
            "missing.json",
            "",
        ]
    ),
    st.text(max_size=12),
)
_KEYWORDS = (
    sorted(config.FLAT)
    + sorted(config.SECTIONS)
    + ["resolution", "line_width_m", "reward_lateral_weight", "speed", "widht"]
)
# (max_episode_steps is also gym.make's own keyword, so it is not fuzzed through gym.make.)


def _valid(path):
    """Values inside the schema's range (small frames, so the working envs start fast)."""
    field = config.field_schema(path)
    if path[-1] in ("width", "height"):
        return st.integers(8, 128)
    choices = field.get("enum") or [c["const"] for c in field.get("oneOf", []) if "const" in c]
    if choices:
        return st.sampled_from(choices)
    if field["type"] == "boolean":
        return st.booleans()
    if field["type"] == "integer":
        return st.integers(field.get("minimum", 0), min(field.get("maximum", 3000), 3000))
    lo = field.get("minimum", field.get("exclusiveMinimum", -1e6))
    return st.floats(lo, field.get("maximum", 1e6), exclude_min="exclusiveMinimum" in field)


@st.composite
def keyword_sets(draw):
    keys = draw(st.lists(st.sampled_from(_KEYWORDS), min_size=1, max_size=3, unique=True))
    kwargs = {}
    for k in keys:
        if k == "track":
            kwargs[k] = draw(_TRACKS)
        elif k == "resolution":
            kwargs[k] = draw(
                st.one_of(st.tuples(st.integers(0, 200), st.integers(0, 200)), _VALUES)
            )
        elif (k in config.FLAT or k in config.PREFIXED) and draw(
            st.integers(0, 3)
        ) > 0:  # mostly valid values, so many envs work
            kwargs[k] = draw(_valid(config.FLAT.get(k) or config.PREFIXED[k]))
        else:
            kwargs[k] = draw(_VALUES)
    # Small frames by default, so the working envs start fast.
    if not {"resolution", "camera", "width", "height"} & set(kwargs):
        kwargs.update(width=64, height=48)
    return kwargs


def _names_a_keyword(message, kwargs):
    """The message names a keyword given (or the field it sets, or a field that depends on it)."""
    names = set(kwargs)
    for k in kwargs:
        k = config.OLD_SPELLINGS.get(k, k)
        path = config.FLAT.get(k) or config.PREFIXED.get(k)
        if path:
            names.add(".".join(path))
    # Rules between fields: the horizon must stay in the view of the camera that was given.
    if {
        "width",
        "height",
        "resolution",
        "camera",
        "tilt_deg",
        "hfov_deg",
        "mount_height_m",
        "mount_forward_m",
    } & set(kwargs):
        names.add("reference_horizon_m")
    if {"line", "line_level", "ground_level"} & set(kwargs):
        names |= {"line.line_level", "ground_level"}
    return any(n in message for n in names)


#: The message of linefollow's warning for a deprecated keyword spelling.
DEPRECATED = re.compile(r"the keyword `(\w+)` is deprecated and goes in linefollow")


def _make_asserting_deprecations(kwargs):
    """``gym.make("LineFollow-v1", **kwargs)``, where a deprecation warning may come only for a
    deprecated spelling given (``line_width_m``); other warnings pass on as they came."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            return gym.make("LineFollow-v1", **kwargs)
    finally:
        for w in caught:
            named = DEPRECATED.match(str(w.message))
            if named is None:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
                continue
            assert named.group(1) in kwargs, (str(w.message), kwargs)
            assert named.group(1) in config.PREFIXED or named.group(1) in config.OLD_SPELLINGS


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(keyword_sets())
def test_random_keyword_sets_give_a_working_env_or_an_error_naming_a_keyword(kwargs):
    try:
        env = _make_asserting_deprecations(kwargs)
    except (TypeError, ValueError) as e:
        assert _names_a_keyword(str(e), kwargs), f"{kwargs!r}: {type(e).__name__}: {e}"
        event(f"refused: {type(e).__name__}")
        return
    event("a working env")
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape and obs.dtype == np.uint8
        obs, reward, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
        assert math.isfinite(reward)
    finally:
        env.close()


def test_two_spellings_of_one_field_must_agree():
    # reward.version is both `version` and `reward_version` (which the env id sets): a
    # contradiction is refused instead of one of them winning silently.
    with pytest.raises(
        ValueError, match=r"`reward_version`='v1' and `version`='v0' both set reward.version"
    ):
        gym.make("LineFollow-v1", version="v0", **SMALL)
    with (
        pytest.warns(DeprecationWarning, match="`line_width_m` is deprecated"),
        pytest.raises(ValueError, match=r"both set line.width_m"),
    ):
        LineFollowEnv(width_m=0.03, line_width_m=0.02, **SMALL)
