import os
import signal
import subprocess
import sys
import textwrap
import time

import linefollow
import linefollow._protocol as proto
import numpy as np
import pytest
from conftest import ROOT, SMALL, shm_files
from linefollow import LineFollowEnv, LineFollowVectorEnv
from linefollow._server import process_alive

#: Every flat keyword of the env: where it must land in the server's EnvConfig, and a valid
#: non-default value (written out here, not read from linefollow.config, so a wrong mapping fails).
EVERY_OPTION = {
    "track": (("track",), "circle:radius=0.6"),
    "dt": (("dt",), 0.05),
    "v0": (("v0",), 0.15),
    "max_steps": (("max_steps",), 77),
    "reference_horizon_m": (("reference_horizon_m",), 0.3),
    "reference_law": (("reference_law",), "paper"),
    "reference_lateral_accel": (("reference_lateral_accel",), 16.0),
    "reference_perception": (("reference_perception",), "exact"),
    "width": (("camera", "width"), 64),
    "height": (("camera", "height"), 48),
    "mount_height_m": (("camera", "mount_height_m"), 0.18),
    "mount_forward_m": (("camera", "mount_forward_m"), 0.15),
    "tilt_deg": (("camera", "tilt_deg"), 40.0),
    "hfov_deg": (("camera", "hfov_deg"), 50.0),
    "pan": (("camera", "pan"), {"range_deg": 45.0, "rate_deg_s": 90.0}),
    "width_m": (("line", "width_m"), 0.03),
    "line_level": (("line", "line_level"), 220),
    "ground_level": (("line", "ground_level"), 30),
    "version": (("reward", "version"), "v0"),
    "progress_weight": (("reward", "progress_weight"), 2.0),
    "lateral_weight": (("reward", "lateral_weight"), 0.5),
    "lost_timeout_s": (("termination", "lost_timeout_s"), 0.5),
    "max_lateral_m": (("termination", "max_lateral_m"), 0.2),
    "lateral_std_m": (("start", "lateral_std_m"), 0.01),
    "heading_std_rad": (("start", "heading_std_rad"), 0.05),
    "random_progress": (("start", "random_progress"), True),
    "lateral_offset_m": (("start", "lateral_offset_m"), 0.01),
    "heading_offset_rad": (("start", "heading_offset_rad"), 0.02),
    "noise_std": (("sensor", "noise_std"), 1.0),
    "gain_jitter": (("sensor", "gain_jitter"), 0.1),
    "offset_jitter": (("sensor", "offset_jitter"), 2.0),
    "ramp_jitter": (("sensor", "ramp_jitter"), 3.0),
    "max_wheel_speed": (("wheel_limits", "max_wheel_speed"), 0.5),
    "axle_m": (("wheel_limits", "axle_m"), 0.08),
    "slip": (("randomization", "robot", "slip"), 0.1),
    "speed_noise_std": (("randomization", "robot", "speed_noise_std"), 0.01),
    "omega_noise_std": (("randomization", "robot", "omega_noise_std"), 0.05),
    "latency_min_steps": (("randomization", "robot", "latency_min_steps"), 1),
    "latency_max_steps": (("randomization", "robot", "latency_max_steps"), 2),
    "k1": (("camera", "k1"), 0.05),
    "k2": (("camera", "k2"), -0.01),
    "preset": (("randomization", "preset"), "full"),
    "width_jitter": (("randomization", "line", "width_jitter"), 0.1),
    "brightness_jitter": (("randomization", "line", "brightness_jitter"), 5.0),
    "contrast_jitter": (("randomization", "line", "contrast_jitter"), 0.1),
    "gap_rate_per_m": (("randomization", "line", "gap_rate_per_m"), 0.2),
    "gap_length_m": (("randomization", "line", "gap_length_m"), 0.05),
    "crossing_rate_per_m": (("randomization", "line", "crossing_rate_per_m"), 0.1),
    "distractor_rate_per_m": (("randomization", "line", "distractor_rate_per_m"), 0.1),
    "patch_rate_per_m": (("randomization", "line", "patch_rate_per_m"), 0.1),
    "texture_contrast": (("randomization", "ground", "texture_contrast"), 5.0),
    "shadow_rate_per_m": (("randomization", "ground", "shadow_rate_per_m"), 0.1),
    "shadow_depth": (("randomization", "ground", "shadow_depth"), 0.2),
    "height_jitter_m": (("randomization", "camera", "height_jitter_m"), 0.005),
    "tilt_jitter_deg": (("randomization", "camera", "tilt_jitter_deg"), 1.0),
    "pan_offset_jitter_deg": (("randomization", "camera", "pan_offset_jitter_deg"), 1.0),
    "hfov_jitter_deg": (("randomization", "camera", "hfov_jitter_deg"), 1.0),
    "k1_jitter": (("randomization", "camera", "k1_jitter"), 0.02),
    "k2_jitter": (("randomization", "camera", "k2_jitter"), 0.01),
    "exposure_ms": (("randomization", "camera", "exposure_ms"), 4.0),
    "exposure_jitter_stops": (("randomization", "camera", "exposure_jitter_stops"), 0.2),
    "gain_jitter_db": (("randomization", "camera", "gain_jitter_db"), 6.0),
}


def test_every_option_is_a_keyword_and_unknown_ones_are_refused():
    from linefollow.config import FLAT

    assert set(EVERY_OPTION) == set(FLAT), "every flat keyword needs an entry in EVERY_OPTION"
    env = LineFollowEnv(**{key: value for key, (_, value) in EVERY_OPTION.items()})
    try:
        for key, (path, value) in EVERY_OPTION.items():
            node = env.config
            for part in path:
                node = node[part]
            if key == "track":
                assert node.startswith(value), node
            else:
                assert node == value, (key, node)
        assert env.observation_space.shape == (48, 64, 1)
    finally:
        env.close()
    # the sections as dicts, and resolution=(w, h)
    env = LineFollowEnv(
        track="straight", resolution=(40, 30), camera=dict(tilt_deg=42.0), line=dict(width_m=0.025)
    )
    try:
        assert (
            env.config["camera"]["width"],
            env.config["camera"]["height"],
            env.config["camera"]["tilt_deg"],
        ) == (40, 30, 42.0)
        assert env.config["line"]["width_m"] == 0.025 and env.observation_space.shape == (30, 40, 1)
    finally:
        env.close()
    with pytest.raises(TypeError, match="'speeed'"):
        LineFollowEnv(speeed=3, **SMALL)
    with pytest.raises(ValueError, match="dt"):
        LineFollowEnv(dt=-1.0, **SMALL)
    with pytest.raises(ValueError, match="camera.hfov_deg|hfov"):
        LineFollowEnv(camera=dict(hfov_deg=500), **SMALL)


def test_missing_binary_lists_where_it_looked(monkeypatch):
    monkeypatch.setenv("LINEFOLLOW_SERVER", "/nonexistent/sim-server")
    with pytest.raises(linefollow.ServerNotFoundError, match="/nonexistent/sim-server"):
        LineFollowEnv(**SMALL)
    monkeypatch.delenv("LINEFOLLOW_SERVER")
    monkeypatch.setattr(
        linefollow._server, "_candidates", lambda: [linefollow._server.Path("/nowhere/sim-server")]
    )
    monkeypatch.setenv("PATH", "/nowhere-bin")
    with pytest.raises(linefollow.ServerNotFoundError) as e:
        linefollow.find_server()
    assert (
        "/nowhere/sim-server" in str(e.value)
        and "PATH" in str(e.value)
        and "LINEFOLLOW_SERVER" in str(e.value)
    )


def test_version_mismatch_names_both_versions(monkeypatch):
    server_version = proto.PROTOCOL_VERSION
    monkeypatch.setattr(proto, "PROTOCOL_VERSION", 999)
    with pytest.raises(linefollow.ProtocolMismatchError) as e:
        LineFollowEnv(**SMALL)
    msg = str(e.value)
    assert "999" in msg and f"version {server_version}" in msg, msg


def test_server_killed_mid_run_raises_within_one_second():
    envs = LineFollowVectorEnv(num_envs=2, **SMALL)
    try:
        envs.reset(seed=0)
        envs.step(np.zeros((2, 1)))
        os.kill(envs._conn.server_pid, signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(linefollow.ServerDiedError):
            for _ in range(1000):
                envs.step(np.zeros((2, 1)))
        assert time.monotonic() - t0 < 1.0
    finally:
        envs.close()


def test_server_killed_while_a_step_waits_raises_within_one_second():
    envs = LineFollowVectorEnv(num_envs=1, server_name=None, **SMALL)
    try:
        envs.reset(seed=0)
        pid = envs._conn.server_pid
        os.kill(pid, signal.SIGSTOP)  # the next request is never answered...
        killer = subprocess.Popen(
            [
                sys.executable,
                "-c",
                f"import os,time,signal; time.sleep(0.3); os.kill({pid}, signal.SIGKILL)",
            ]
        )
        t0 = time.monotonic()
        with pytest.raises(linefollow.ServerDiedError):
            envs.step(np.zeros((1, 1)))  # ...and the server dies while we wait
        assert time.monotonic() - t0 < 1.3
        killer.wait()
    finally:
        envs.close()


CLIENT = textwrap.dedent(
    """
    import sys, time, numpy as np
    sys.path.insert(0, sys.argv[1])
    import linefollow
    envs = linefollow.LineFollowVectorEnv(num_envs=4, track="circle:radius=0.8", width=80,
    height=60)
    envs.reset(seed=0)
    envs.step(np.zeros((4, 1)))
    print(envs._conn.server_pid, flush=True)
    time.sleep(60)
    """
)


def test_client_killed_server_exits_and_frees_shared_memory(shm_snapshot):
    client = subprocess.Popen(
        [sys.executable, "-c", CLIENT, str(ROOT / "python-client" / "python")],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        server_pid = int(client.stdout.readline())
        assert process_alive(server_pid)
        assert shm_files() - shm_snapshot, "the server should have created shared memory"
        client.kill()
        client.wait()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and (
            process_alive(server_pid) or shm_files() - shm_snapshot
        ):
            time.sleep(0.05)
        assert not process_alive(server_pid), "server still running 5 s after its client died"
        assert not (shm_files() - shm_snapshot), f"left behind: {shm_files() - shm_snapshot}"
    finally:
        if client.poll() is None:
            client.kill()


def _server_bin():
    return linefollow.find_server()


def test_attach_by_name_and_sigterm_exits_cleanly(shm_snapshot):
    name = f"attach-{os.getpid()}"
    proc = subprocess.Popen(
        [
            _server_bin(),
            "serve",
            "--name",
            name,
            "--num-envs",
            "2",
            "--track",
            "circle:radius=0.8",
            "--resolution",
            "80x60",
            "--quiet",
        ]
    )
    try:
        envs = LineFollowVectorEnv(num_envs=2, server_name=name)
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, 60, 80, 1)
        envs.step(np.zeros((2, 1)))
        envs.close()  # attached: the server keeps running
        time.sleep(0.2)
        assert proc.poll() is None
        again = LineFollowVectorEnv(num_envs=2, server_name=name)  # a second client after the first
        again.reset(seed=0)
        again.close()
        with pytest.raises(ValueError, match="serves 2 envs"):
            LineFollowVectorEnv(num_envs=3, server_name=name)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=3) == 0
        deadline = time.monotonic() + 3
        while shm_files() - shm_snapshot and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not (shm_files() - shm_snapshot)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_close_stops_the_server_and_using_a_closed_env_raises():
    env = LineFollowEnv(**SMALL)
    proc = env._conn.proc
    env.reset(seed=0)
    env.close()
    assert proc.poll() is not None
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(1))


def test_two_servers_side_by_side():
    a, b = LineFollowVectorEnv(num_envs=1, **SMALL), LineFollowVectorEnv(num_envs=3, **SMALL)
    try:
        assert a._conn.server_pid != b._conn.server_pid
        assert a.reset(seed=0)[0].shape[0] == 1 and b.reset(seed=0)[0].shape[0] == 3
        # stepped in turn, each keeps its own robots: a's env 0 and b's env 0 (same seed) stay equal
        for _ in range(3):
            oa, *_ = a.step(np.full((1, 1), 0.2))
            ob, *_ = b.step(np.full((3, 1), 0.2))
            assert np.array_equal(oa[0], ob[0])
    finally:
        a.close()
        b.close()


def test_sensor_noise_and_lighting_keywords_reach_the_frames_and_stay_seeded():
    clean = LineFollowEnv(**SMALL)
    noisy = LineFollowEnv(
        noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0, **SMALL
    )
    again = LineFollowEnv(
        noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0, **SMALL
    )
    try:
        assert noisy.config["sensor"] == dict(
            noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0
        )
        o_clean, _ = clean.reset(seed=5)
        o_noisy, _ = noisy.reset(seed=5)
        o_again, _ = again.reset(seed=5)
        assert not np.array_equal(o_clean, o_noisy)
        assert np.array_equal(o_noisy, o_again)
        for _ in range(5):
            a, b = (
                noisy.step(np.array([0.1], np.float32))[0],
                again.step(np.array([0.1], np.float32))[0],
            )
            assert np.array_equal(a, b)
    finally:
        for e in (clean, noisy, again):
            e.close()
    with pytest.raises(ValueError, match="sensor.noise_std"):
        LineFollowEnv(noise_std=-1.0, **SMALL)


def test_a_client_whose_wire_constants_differ_from_the_servers_is_refused(monkeypatch):
    # The ctypes mirror is checked against the server's constants at connect time.
    monkeypatch.setattr(proto, "OP_RESET", 9)
    with pytest.raises(linefollow.ProtocolMismatchError, match="OP_RESET"):
        LineFollowEnv(**SMALL)
