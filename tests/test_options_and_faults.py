import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import linefollow
import linefollow._protocol as proto
from linefollow import LineFollowEnv, LineFollowVectorEnv
from linefollow._server import process_alive
from conftest import ROOT, SMALL, shm_files


def test_every_option_is_a_keyword_and_unknown_ones_are_refused():
    env = LineFollowEnv(
        track="circle:radius=0.6", resolution=(64, 48), dt=0.05, v0=0.15, max_steps=77,
        progress_weight=2.0, lateral_weight=0.5, lost_timeout_s=0.5, max_lateral_m=0.2,
        lateral_std_m=0.01, heading_std_rad=0.05, camera=dict(tilt_deg=40.0), line=dict(width_m=0.03),
    )
    try:
        c = env.config
        assert (c["camera"]["width"], c["camera"]["height"], c["camera"]["tilt_deg"]) == (64, 48, 40.0)
        assert (c["dt"], c["v0"], c["max_steps"], c["reward"]["progress_weight"]) == (0.05, 0.15, 77, 2.0)
        assert c["track"].startswith("circle:radius=0.6") and c["line"]["width_m"] == 0.03
        assert env.observation_space.shape == (48, 64, 1)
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
    monkeypatch.setattr(linefollow._server, "_candidates", lambda: [linefollow._server.Path("/nowhere/sim-server")])
    monkeypatch.setenv("PATH", "/nowhere-bin")
    with pytest.raises(linefollow.ServerNotFoundError) as e:
        linefollow.find_server()
    assert "/nowhere/sim-server" in str(e.value) and "PATH" in str(e.value) and "LINEFOLLOW_SERVER" in str(e.value)


def test_version_mismatch_names_both_versions(monkeypatch):
    monkeypatch.setattr(proto, "PROTOCOL_VERSION", 999)
    with pytest.raises(linefollow.ProtocolMismatchError) as e:
        LineFollowEnv(**SMALL)
    msg = str(e.value)
    assert "999" in msg and "version 1" in msg, msg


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
        killer = subprocess.Popen([sys.executable, "-c", f"import os,time,signal; time.sleep(0.3); os.kill({pid}, signal.SIGKILL)"])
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
    envs = linefollow.LineFollowVectorEnv(num_envs=4, track="circle:radius=0.8", width=80, height=60)
    envs.reset(seed=0)
    envs.step(np.zeros((4, 1)))
    print(envs._conn.server_pid, flush=True)
    time.sleep(60)
    """
)


def test_client_killed_server_exits_and_frees_shared_memory(shm_snapshot):
    client = subprocess.Popen(
        [sys.executable, "-c", CLIENT, str(ROOT / "python-client" / "python")], stdout=subprocess.PIPE, text=True
    )
    try:
        server_pid = int(client.stdout.readline())
        assert process_alive(server_pid)
        assert shm_files() - shm_snapshot, "the server should have created shared memory"
        client.kill()
        client.wait()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and (process_alive(server_pid) or shm_files() - shm_snapshot):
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
        [_server_bin(), "serve", "--name", name, "--num-envs", "2", "--track", "circle:radius=0.8", "--resolution", "80x60", "--quiet"]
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
        assert a.reset(seed=0)[0].shape[0] == 1 and b.reset(seed=0)[0].shape[0] == 3
    finally:
        a.close()
        b.close()


def test_sensor_noise_and_lighting_keywords_reach_the_frames_and_stay_seeded():
    clean = LineFollowEnv(**SMALL)
    noisy = LineFollowEnv(noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0, **SMALL)
    again = LineFollowEnv(noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0, **SMALL)
    try:
        assert noisy.config["sensor"] == dict(noise_std=8.0, gain_jitter=0.2, offset_jitter=10.0, ramp_jitter=20.0)
        o_clean, _ = clean.reset(seed=5)
        o_noisy, _ = noisy.reset(seed=5)
        o_again, _ = again.reset(seed=5)
        assert not np.array_equal(o_clean, o_noisy)
        assert np.array_equal(o_noisy, o_again)
        for _ in range(5):
            a, b = noisy.step(np.array([0.1], np.float32))[0], again.step(np.array([0.1], np.float32))[0]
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
