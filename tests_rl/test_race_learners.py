"""The race's learners on short runs (needs torch: scripts/test-rl.sh runs this): the teacher
(PPO on the exact state, correcting the full system) and the pixel driver distilled from it,
what they write, and both in the race and in the standard suite under its speed ceiling."""

import io
import json
from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from linefollow.benchmark.loaders import resolve  # noqa: E402
from linefollow.evaluation import DEFAULT_SUITE, run_suite  # noqa: E402
from linefollow.evaluation.suite import RACE_SUITE  # noqa: E402
from linefollow.learn import dagger, nets, ppo_torchrl, recipes, skill  # noqa: E402

TEACHER_SHORT = dict(
    timesteps=8_192,
    num_envs=32,
    rollout=16,
    minibatch=256,
    eval_every=4_096,
    eval_seeds=1,
    eval_duration_s=4.0,
)
DRIVER_SHORT = dict(
    timesteps=4_096,
    num_envs=8,
    eval_every=2_048,
    eval_seeds=1,
    eval_duration_s=4.0,
    beta_steps=2_048,
    buffer=4_096,
    batch=32,
    eval_conditions=("clean",),
)


@pytest.fixture(scope="module")
def teacher(tmp_path_factory):
    out = tmp_path_factory.mktemp("teacher")
    summary = ppo_torchrl.train(out, recipes.RaceTeacherRecipe(**TEACHER_SHORT), log=io.StringIO())
    return out, summary


@pytest.fixture(scope="module")
def driver(teacher, tmp_path_factory):
    out = tmp_path_factory.mktemp("driver")
    recipe = recipes.DriverRecipe(teacher=str(teacher[0] / "best.pt"), **DRIVER_SHORT)
    summary = dagger.train(out, recipe, log=io.StringIO())
    return out, summary


def one_episode(suite, policy):
    small = suite.subset(tracks=["paper"], seeds=[0])
    return run_suite([policy], replace(small, duration_s=3.0), progress=False).rows


def test_the_teacher_validates_on_the_race_beside_its_laws(teacher):
    out, summary = teacher
    point = summary["curve"][-1]
    assert "progress_rate_m_s" in point and point["episodes"] == 5
    laws = json.loads((out / "laws.json").read_text())
    assert set(laws) == {"section6-race", "paper-race"}
    assert skill.is_race_run(out)


def test_the_teacher_races_and_keeps_the_standard_suites_ceiling(teacher):
    out, _ = teacher
    c = resolve(str(out / "best.pt"))
    assert c.env_options["reference_law"] == "paper" and c.env_options["control_speed"]
    race = one_episode(RACE_SUITE, c)[0]
    assert race["lost_at_s"] is None and race["mean_speed_m_s"] > 1.5
    standard = one_episode(DEFAULT_SUITE.subset(conditions=["clean"]), c)[0]
    assert standard["mean_speed_m_s"] <= DEFAULT_SUITE.v0 + 1e-9


def test_the_driver_learns_two_targets_from_the_teacher_and_loads_with_speed(driver):
    out, summary = driver
    saved = nets.load(out / "best.pt")
    assert saved.recipe["action"] == "drive" and saved.recipe["teacher"].endswith("best.pt")
    assert isinstance(saved.actor, nets.PixelNet) and saved.actor.head[-1].out_features == 2
    c = resolve(str(out / "best.pt"))
    assert c.env_options == {"control_speed": True}
    race = one_episode(RACE_SUITE, c)[0]
    assert race["mean_speed_m_s"] > 0.2  # it races (a short run: it may leave the line)
    standard = one_episode(DEFAULT_SUITE.subset(conditions=["clean"]), c)[0]
    assert 0 < standard["mean_speed_m_s"] <= DEFAULT_SUITE.v0 + 1e-9


def test_the_driver_buffer_keeps_both_targets_in_ring_order():
    buf = dagger.Buffer(4, (2, 2, 1), targets=2)
    buf.add(np.zeros((3, 2, 2, 1), np.uint8), np.arange(6, dtype=np.float32).reshape(3, 2))
    buf.add(np.zeros((2, 2, 2, 1), np.uint8), np.array([[6, 7], [8, 9]], np.float32))
    np.testing.assert_array_equal(buf.target, [[8, 9], [2, 3], [4, 5], [6, 7]])


def test_a_driver_run_with_no_teacher_file_names_the_field_and_exits_2(tmp_path):
    from linefollow.learn import commands

    missing = tmp_path / "nowhere.pt"
    with pytest.raises(ValueError, match=r"DriverRecipe.teacher: no file .*nowhere.pt"):
        dagger.train(tmp_path / "run", recipes.DriverRecipe(teacher=str(missing)))
    assert commands.driver(["--out", str(tmp_path / "r"), "--teacher", str(missing)]) == 2
