"""RerunRecorder: what it logs, read back from the .rrd with Rerun's own reader, equals what the
env returned: every scalar its info (and reward), every image its frame; the vector env's chosen
sub-envs only; the error without the viz extra names it."""

import gc
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import rerun.chunk as rerun_chunk  # the viz extra, which the test extra takes
from linefollow.policies import Reference
from linefollow.viz import RerunRecorder, RerunVectorRecorder


def read_rrd(path):
    """Entity path → column → the values of its rows in `step` order (static entities: their
    one row)."""
    out = {}
    for chunk in rerun_chunk.RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        cols = out.setdefault(chunk.entity_path, {})
        for name in batch.schema.names:
            if name == "step" or (":" in name and not name.startswith("RecordingInfo")):
                cols.setdefault(name, []).extend(batch.column(name).to_pylist())
    for cols in out.values():
        if "step" in cols:
            order = np.argsort(cols["step"], kind="stable")
            for name in cols:
                cols[name] = [cols[name][i] for i in order]
    return out


def scalars(log, entity):
    return [v[0] for v in log[entity]["Scalars:scalars"]]


def images(log, entity):
    shapes = [f[0] for f in log[entity]["Image:format"]]
    return [
        np.asarray(b[0], np.uint8).reshape(s["height"], s["width"], -1)
        for b, s in zip(log[entity]["Image:buffer"], shapes, strict=True)
    ]


def test_the_single_envs_recording_holds_its_frames_infos_and_rewards(tmp_path, small):
    path = tmp_path / "run.rrd"
    env = RerunRecorder(gym.make("LineFollow-v1", **small), save=path)
    policy = Reference(env)
    obs, info = env.reset(seed=7)
    frames, infos, rewards = [obs], [info], []
    for _ in range(30):
        obs, reward, term, trunc, info = env.step(policy(obs, info))
        frames.append(obs)
        infos.append(info)
        rewards.append(reward)
    centre = env.unwrapped.track_centre_line
    env.close()
    log = read_rrd(path)
    for key in ("lateral_error", "omega", "v"):
        assert scalars(log, f"/scalars/{key}") == [i[key] for i in infos], key
    assert scalars(log, "/scalars/z_exact") == [i["z_exact"] for i in infos if i["z_exact_valid"]]
    assert scalars(log, "/scalars/reward") == rewards
    got = images(log, "/camera")
    assert len(got) == len(frames)
    assert all(np.array_equal(g, f) for g, f in zip(got, frames, strict=True))
    # the top view: the track once (static), in Rerun's y-down 2D space; P where the info says
    (strip,) = log["/top/track"]["LineStrips2D:strips"][0]
    assert np.allclose(np.asarray(strip), centre * [1, -1], atol=1e-6)
    robot = [p[0] for p in log["/top/robot"]["Points2D:positions"]]
    assert np.allclose(robot, [[i["x"], -i["y"]] for i in infos], atol=1e-6)
    assert [t[0] for t in log["/episode"]["TextLog:text"]] == ["episode 0 starts, seed 7"]


def test_the_footprint_is_the_cameras_ground_trapezoid_ahead_of_the_robot(tmp_path, small):
    path = tmp_path / "run.rrd"
    env = RerunRecorder(gym.make("LineFollow-v1", **small), save=path)
    _, info = env.reset(seed=1)
    env.close()
    assert info["pan"] == 0.0
    (ring,) = read_rrd(path)["/top/footprint"]["LineStrips2D:strips"][0]
    ring = np.asarray(ring) * [1, -1]  # back to the world's y-up
    assert np.allclose(ring[0], ring[-1])  # closed
    c, s = np.cos(info["theta"]), np.sin(info["theta"])
    rel = ring - [info["x"], info["y"]]
    ahead = rel @ [c, s]
    # the image's bottom and top edges, by the pinhole's angles: the camera 17 cm up and 14.2 cm
    # ahead of P, tilted 45°, 60° across 80 px (so 2·atan(30/f) down 60 px)
    cam = env.unwrapped.config["camera"]
    f = (small["width"] / 2) / np.tan(np.radians(cam["hfov_deg"] / 2))
    half = np.arctan(small["height"] / 2 / f)
    tilt = np.radians(cam["tilt_deg"])
    near, far = (
        cam["mount_forward_m"] + cam["mount_height_m"] / np.tan(tilt + s * half) for s in (1, -1)
    )
    assert ahead.min() == pytest.approx(near, abs=1e-5)
    assert ahead.max() == pytest.approx(far, abs=1e-5)
    # and symmetric about the heading, the far edge wider than the near one
    side = rel @ [-s, c]
    assert side.max() == pytest.approx(-side.min(), abs=1e-5)
    assert np.ptp(side[np.isclose(ahead, far, atol=1e-5)]) > np.ptp(
        side[np.isclose(ahead, near, atol=1e-5)]
    )


def test_the_vector_recorder_logs_the_chosen_sub_envs_and_each_episodes_start(tmp_path, small):
    path = tmp_path / "vec.rrd"
    envs = gym.make_vec("LineFollow-v1", num_envs=3, **{**small, "max_steps": 12})
    rec = RerunRecorder(envs, envs=[0, 2], save=path)
    assert isinstance(rec, RerunVectorRecorder)
    obs, info = rec.reset(seed=[4, 5, 6])
    frames, infos, rewards = [obs.copy()], [info], []
    for _ in range(20):  # past the truncation at 12: next-step autoreset starts a new episode
        obs, reward, _, _, info = rec.step(np.zeros((3, 1), np.float32))
        frames.append(obs.copy())
        infos.append(info)
        rewards.append(reward)
    rec.close()
    log = read_rrd(path)
    assert not any(k.startswith("/env1/") for k in log)
    for i in (0, 2):
        assert scalars(log, f"/env{i}/scalars/lateral_error") == [
            float(inf["lateral_error"][i]) for inf in infos
        ]
        assert scalars(log, f"/env{i}/scalars/reward") == [float(r[i]) for r in rewards]
        got = images(log, f"/env{i}/camera")
        assert all(np.array_equal(g, f[i]) for g, f in zip(got, frames, strict=True))
        starts = [t[0] for t in log[f"/env{i}/episode"]["TextLog:text"]]
        assert starts[0] == f"episode 0 starts, seed {4 + i}"
        assert starts[1:] == ["episode 1 starts, seed the env's own stream"]


def test_bad_sub_env_indices_are_refused_naming_the_range(small):
    envs = gym.make_vec("LineFollow-v1", num_envs=2, **small)
    try:
        with pytest.raises(ValueError, match=r"envs must be distinct sub-env indices in \[0, 1\]"):
            RerunRecorder(envs, envs=[2], save=os.devnull)
    finally:
        envs.close()


@pytest.mark.parametrize("vector", [False, True])
def test_a_refused_recorder_leaves_the_env_open_and_raises_nothing_when_collected(small, vector):
    # gymnasium 1.2.2's VectorEnv.__del__ closes a wrapper: a refused one had no log to close
    env = (
        gym.make_vec("LineFollow-v1", num_envs=2, **small)
        if vector
        else gym.make("LineFollow-v1", **small)
    )
    seen: list = []
    hook, sys.unraisablehook = sys.unraisablehook, seen.append
    try:
        with pytest.raises(ValueError, match="envs must be"):
            RerunRecorder(env, envs=[2], save=os.devnull)
        gc.collect()
    finally:
        sys.unraisablehook = hook
    try:
        assert [str(u.exc_value) for u in seen] == []
        env.reset(seed=0)
        env.step(env.action_space.sample())  # still open: the refused recorder closed nothing
    finally:
        env.close()


def test_without_the_viz_extra_the_recorder_names_it():
    code = (
        "import sys; sys.modules['rerun'] = None\n"
        "import gymnasium as gym, linefollow\n"
        "from linefollow.viz import RerunRecorder\n"
        "env = gym.make('LineFollow-v1', width=80, height=60)\n"
        "try:\n"
        "    RerunRecorder(env, save='x.rrd')\n"
        "except ImportError as e:\n"
        "    print(e)\n"
        "finally:\n"
        "    env.close()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'linefollow[viz]'" in out.stdout, out.stderr
