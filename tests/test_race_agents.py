"""The race's agents (numpy only): the teacher's observation of the exact state and its correction
of the full system's command, the driver's curvature and speed, and the recipes that make them."""

from __future__ import annotations

import numpy as np
import pytest
from linefollow.learn.agent import (
    DRIVE_MAX_CURVATURE,
    STATE_FIELDS,
    DriverAgent,
    StateAgent,
    contender_options,
    make_agent,
)
from linefollow.learn.recipes import DriverRecipe, PPOTorchRLRecipe, RaceTeacherRecipe


def _records(n: int, **fields: float) -> dict[str, np.ndarray]:
    base = dict(
        lateral_error=0.01,
        z_exact=0.02,
        curvature=2.5,
        v=1.0,
        omega=4.0,
        reference_omega=5.0,
        reference_v=1.5,
    )
    base.update(fields)
    return {k: np.full((n, 1), base[k]) for k in STATE_FIELDS}


def test_the_state_is_scaled_and_a_missing_z_reads_zero_with_its_flag_off():
    agent = StateAgent(2, max_omega=8.0, v0=2.0, max_speed=2.0)
    rec = _records(2)
    rec["z_exact"][1] = np.nan  # the horizon misses the line: the record holds NaN
    obs = agent.observe(info=rec)
    np.testing.assert_allclose(obs[0], [0.2, 0.4, 1.0, 1.0, 0.5, 0.5, 0.625, 0.75], rtol=1e-6)
    assert obs[1, 1] == 0.0 and obs[1, 2] == 0.0
    assert obs.dtype == np.float32 and np.isfinite(obs).all()


def test_a_zero_action_replays_the_law_and_the_speed_never_exceeds_the_ceiling():
    agent = StateAgent(3, max_omega=8.0, v0=2.0, max_speed=4.0, speed_residual=0.5)
    agent.observe(info=_records(3, reference_v=1.8))
    a = agent.act(np.array([[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0]]))
    # ω = 5 ± 1 rad/s of the 8 rad/s range; V = 1.8 m/s, min(2.7, v0) = 2.0, 0.9 of max_speed 4
    np.testing.assert_allclose(a[:, 0], [5 / 8, 6 / 8, 4 / 8], rtol=1e-6)
    np.testing.assert_allclose(a[:, 1], [2 * 1.8 / 4 - 1, 2 * 2.0 / 4 - 1, 2 * 0.9 / 4 - 1])


def test_a_restart_refreshes_only_the_envs_whose_episode_began():
    agent = StateAgent(2, max_omega=8.0, v0=2.0, max_speed=2.0)
    agent.observe(info=_records(2))
    obs = agent.restart(None, np.array([False, True]), _records(2, lateral_error=-0.05))
    assert obs[0, 0] == pytest.approx(0.2) and obs[1, 0] == pytest.approx(-1.0)


def test_the_race_teacher_recipe_pairs_the_state_with_the_residual_and_the_full_system():
    recipe = RaceTeacherRecipe()
    assert recipe.env["reference_law"] == "paper" and recipe.env["control_speed"]
    agent = make_agent(4, recipe.as_dict())
    assert isinstance(agent, StateAgent) and agent.v0 == 2.0 and agent.max_omega == 8.0
    # the suite's own ceiling, not the recipe's, bounds V where the agent runs
    assert make_agent(1, recipe.as_dict(), v0=0.2, max_speed=0.4).v0 == 0.2
    options = contender_options(recipe.as_dict())
    assert options["reference_law"] == "paper" and "max_speed" not in options
    with pytest.raises(ValueError, match="features must be 'rows'.*'state'"):
        PPOTorchRLRecipe(features="state")
    with pytest.raises(ValueError, match="reference_law 'paper'"):
        RaceTeacherRecipe(env={"width": 40, "height": 30})
    with pytest.raises(ValueError, match="speed_residual"):
        RaceTeacherRecipe(speed_residual=0.0)


def test_the_driver_maps_a_teachers_omega_and_speed_to_targets_and_back():
    driver = DriverAgent(3, 60, 80, 2, max_omega=8.0, v0=2.0, max_speed=2.0)
    omega, v = np.array([5.0, -2.0, 0.3]), np.array([2.0, 1.0, 0.01])
    t = driver.targets_of(omega, v)
    # curvature ω/V of the sharpest command, V's share of the ceiling; at rest no curvature
    np.testing.assert_allclose(t[:, 0], [2.5 / DRIVE_MAX_CURVATURE, -2.0 / DRIVE_MAX_CURVATURE, 0])
    np.testing.assert_allclose(t[:, 1], [1.0, 0.0, -0.99], rtol=1e-6)
    a = driver.act(t)
    np.testing.assert_allclose(a[:2, 0] * 8.0, omega[:2], rtol=1e-5)
    np.testing.assert_allclose((a[:, 1] + 1) / 2 * 2.0, v, rtol=1e-5, atol=1e-6)


def test_the_driver_keeps_its_path_at_a_lower_ceiling_and_never_exceeds_it():
    # the same targets in the standard suite (v0 0.2 m/s, its 2 rad/s, max_speed the ceiling)
    race = DriverAgent(1, 60, 80, 2, max_omega=8.0, v0=2.0, max_speed=2.0)
    suite = DriverAgent(1, 60, 80, 2, max_omega=2.0, v0=0.2, max_speed=0.2)
    t = np.array([[0.4, 1.0]])
    ra, sa = race.act(t), suite.act(t)
    race_w, race_v = ra[0, 0] * 8.0, (ra[0, 1] + 1) / 2 * 2.0
    suite_w, suite_v = sa[0, 0] * 2.0, (sa[0, 1] + 1) / 2 * 0.2
    assert race_w / race_v == pytest.approx(suite_w / suite_v, rel=1e-5)  # the same curvature
    assert suite_v == pytest.approx(0.2)
    assert suite.act(np.array([[0.0, 5.0]]))[0, 1] <= 1.0  # targets beyond [-1, 1] are clipped


def test_the_driver_recipe_saves_its_action_and_needs_a_teacher():
    recipe = DriverRecipe(teacher="runs/teacher/best.pt")
    d = recipe.as_dict()
    assert d["action"] == "drive" and d["env"]["control_speed"] and d["max_omega"] == 8.0
    assert isinstance(make_agent(2, d), DriverAgent)
    # its contender takes V's range from the suite's ceiling, and needs no reference law
    assert contender_options(d) == {"control_speed": True}
    with pytest.raises(ValueError, match="DriverRecipe.teacher must be the path"):
        DriverRecipe(teacher="")


def test_a_controller_binds_to_an_envs_ceiling_or_keeps_its_recipes_without_one():
    from types import SimpleNamespace

    from linefollow.learn.agent import RecipeController

    recipe = DriverRecipe(teacher="t.pt").as_dict()
    ctl = RecipeController(recipe, "driver")
    assert ctl.bind(None) is ctl and ctl._env == {}
    env = SimpleNamespace(
        config={"v0": 0.2}, _actions=SimpleNamespace(max_speed=0.2, max_omega=2.0)
    )
    ctl.bind(env)
    assert ctl._env == {"v0": 0.2, "max_speed": 0.2, "max_omega": 2.0}
    agent = make_agent(3, recipe, **ctl._env)
    assert (agent.v0, agent.max_omega) == (0.2, 2.0)
