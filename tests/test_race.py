"""The race condition (evaluation.suite.RACE_SUITE): its settings beside suite v3, its figures,
the speed ceiling of speed-setting contenders, and the bad input it refuses. Real server."""

import dataclasses

import numpy as np
import pytest
from linefollow.benchmark.loaders import check_action_size, env_controls
from linefollow.evaluation import DEFAULT_SUITE, run_suite
from linefollow.evaluation.contenders import Contender, section6_race
from linefollow.evaluation.metrics import Trace, race_metrics
from linefollow.evaluation.suite import RACE_SUITE, Suite


def full_throttle(control_speed=True, **extra):
    """ω = 0 and the speed action at its top (a₁ = 1)."""

    def bind(envs):
        dim = envs.action_space.shape[-1]
        return lambda obs, info: np.tile(np.r_[0.0, 1.0, [0.0] * (dim - 2)], (len(obs), 1))

    return Contender("throttle", bind, {}, {"control_speed": control_speed, **extra})


def test_the_race_is_the_fast_run_on_the_suites_tracks_and_seeds_beside_an_unchanged_v3():
    r = RACE_SUITE
    assert r.version == "race-2" and r.is_race() and r.max_omega == 8.0
    assert (r.v0, r.max_wheel_speed(), r.width, r.height) == (2.0, 2.0, 320, 240)
    assert [c.name for c in r.conditions] == ["clean"]
    assert r.tracks == DEFAULT_SUITE.tracks and r.seeds == DEFAULT_SUITE.seeds == tuple(range(8))
    opts = r.env_options("paper", 10, r.conditions[0])
    assert opts["wheel_limits"] == {"axle_m": 0.074, "max_wheel_speed": 2.0}
    # v3 is as it was: no wheel limits, V0 0.2 m/s, not a race
    assert DEFAULT_SUITE.version == "3" and not DEFAULT_SUITE.is_race()
    assert DEFAULT_SUITE.v0 == 0.2 and DEFAULT_SUITE.max_wheel_speed() is None
    assert "wheel_limits" not in DEFAULT_SUITE.env_options("paper", 10, DEFAULT_SUITE.conditions[0])


def test_a_race_faster_than_its_wheels_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"v0 \(the speed ceiling\) is 2.5 m/s.*max_wheel_speed"):
        RACE_SUITE.subset(v0=2.5)
    with pytest.raises(ValueError, match="v0"):
        dataclasses.replace(RACE_SUITE, v0=-3.0)
    assert RACE_SUITE.subset(v0=1.0).v0 == 1.0  # slower is fine


def test_a_speed_setting_contender_never_exceeds_the_standard_ceiling():
    # the env alone maps a₁ = 1 to 2·v0 = 0.4 m/s; under the suite V stays at v0 = 0.2 m/s
    suite = DEFAULT_SUITE.subset(tracks=["straight"], seeds=[0], conditions=["clean"])
    res = run_suite([full_throttle()], suite, progress=False)
    v = res.traces[("throttle", "straight", "clean", 0)].v
    assert v.max() == pytest.approx(suite.v0, rel=1e-9)
    assert res.rows[0]["mean_speed_m_s"] <= suite.v0 + 1e-9


def test_a_contender_asking_for_more_than_the_ceiling_is_refused():
    with pytest.raises(ValueError, match=r"max_speed 0.5 m/s is above the suite's speed ceiling"):
        DEFAULT_SUITE.contender_env_options({"control_speed": True, "max_speed": 0.5})
    slower = DEFAULT_SUITE.contender_env_options({"control_speed": True, "max_speed": 0.1})
    assert slower["max_speed"] == 0.1
    # the laws replay the server's V (capped at v0 there) through the env's own mapping
    assert "max_speed" not in DEFAULT_SUITE.contender_env_options(
        {"control_speed": True, "reference_law": "paper"}
    )


def test_race_rows_carry_the_progress_rate_and_the_first_lap_and_v3_rows_do_not():
    race = RACE_SUITE.subset(tracks=["circle:radius=0.6", "straight"], seeds=[0], v0=0.8)
    rows = {r["track"]: r for r in run_suite(["section6"], race, progress=False).rows}
    lap = 2 * np.pi * 0.6 / 0.8  # one lap at V0
    circle = rows["circle:radius=0.6"]
    assert circle["lost_at_s"] is None
    assert circle["first_lap_s"] == pytest.approx(lap, rel=0.05)
    assert circle["progress_rate_m_s"] == pytest.approx(0.8, rel=0.05)
    assert rows["straight"]["first_lap_s"] is None  # an open track has no lap
    v3 = DEFAULT_SUITE.subset(tracks=["straight"], seeds=[0], conditions=["clean"])
    row = run_suite(["section6"], v3, progress=False).rows[0]
    assert "first_lap_s" not in row and "progress_rate_m_s" not in row


def test_the_first_lap_is_the_first_state_at_a_tracks_length():
    t = np.arange(6) * 0.5
    tr = Trace(t, t, t, t * 0, progress=np.array([0, 1, 2, 3, 4, 5.0]), omega=t[1:], v=t[1:],
               terminated=False)  # fmt: skip
    assert race_metrics(tr, 3.0, closed=True) == {"progress_rate_m_s": 2.0, "first_lap_s": 1.5}
    assert race_metrics(tr, 6.0, closed=True)["first_lap_s"] is None
    assert race_metrics(tr, 3.0, closed=False)["first_lap_s"] is None


def test_a_driver_whose_action_size_does_not_fit_the_controls_is_refused_naming_both():
    assert env_controls({}) == ["ω"]
    assert env_controls({"control_speed": True, "control_pan": True}) == ["ω", "V", "pan"]
    check_action_size("d.pt", 2, {"control_speed": True})
    with pytest.raises(ValueError, match=r"network gives 2 action.*takes 1 \(ω"):
        check_action_size("d.pt", 2, {})
    with pytest.raises(ValueError, match=r"gives 1 action.*takes 3 \(ω, V, pan"):
        check_action_size("d.pt", 1, {"control_speed": True, "control_pan": True})


def test_the_suite_is_still_a_plain_frozen_dataclass():
    assert Suite().version == "3" and hash(RACE_SUITE) == hash(dataclasses.replace(RACE_SUITE))


def test_a_contender_faster_than_the_suite_is_refused_and_the_race_row_runs_at_its_own_speed():
    with pytest.raises(ValueError, match=r"v0 2.0 m/s is above the suite's speed ceiling"):
        run_suite(["section6-race"], DEFAULT_SUITE.subset(tracks=["straight"], seeds=[0]))
    race = RACE_SUITE.subset(tracks=["circle:radius=0.6"], seeds=[0])
    row = run_suite([section6_race(0.8)], race, progress=False).rows[0]
    assert row["mean_speed_m_s"] == pytest.approx(0.8, rel=1e-6)
    assert row["lost_at_s"] is None


def test_the_race_report_adds_its_columns_its_rows_replay_and_the_v3_report_keeps_its_own(tmp_path):
    from linefollow.benchmark.__main__ import main

    args = ["--tracks", "circle:radius=0.6", "--seeds", "1", "--no-plots", "--quiet"]
    assert main([*args, "--race", "--policy", "section6-race", "--out", str(tmp_path / "r")]) == 0
    md = (tmp_path / "r" / "results.md").read_text()
    assert "Suite vrace-2" in md and "progress rate (m/s)" in md and "(1/1 lapped)" in md
    # a race row replays bit for bit
    from linefollow.benchmark import replay as rp

    again = rp.replay(rp.load_rows(tmp_path / "r" / "results.json"), 0)
    assert again.same_figures and again.same_trace
    assert (
        main([*args, "--conditions", "clean", "--policy", "section6", "--out", str(tmp_path)]) == 0
    )
    assert "progress rate" not in (tmp_path / "results.md").read_text()


def test_the_races_full_system_row_drives_at_its_lateral_acceleration_bound():
    race = RACE_SUITE.subset(tracks=["circle:radius=0.6"], seeds=[0])
    crawl, fast = run_suite(["paper", "paper-race"], race, progress=False).rows
    assert fast["policy"] == "paper-race" and fast["lost_at_s"] is None
    # V = √(a·R): 0.30 m/s at the law's default a = 0.15 m/s²; at a = 16 m/s² the outer wheel's
    # 2 m/s binds first (V·(1 + axle/(2R)) ≤ 2: about 1.88 m/s on the 0.6 m circle)
    assert crawl["mean_speed_m_s"] < 0.35
    assert 1.8 < fast["mean_speed_m_s"] < 1.9


def test_a_lateral_acceleration_bound_for_a_law_without_speed_modulation_is_refused():
    import linefollow

    with pytest.raises(ValueError, match=r"reference_law.*reference_lateral_accel.*\"paper\""):
        linefollow.LineFollowEnv(reference_law="section6", reference_lateral_accel=16.0)
    with pytest.raises(ValueError, match=r"reference_lateral_accel"):
        linefollow.LineFollowEnv(reference_law="paper", reference_lateral_accel=0.0)
