"""Reliability of the shared-memory link: kills, signals, Ctrl-C, fork, other users, malformed
requests, several clients and servers, and a soak.

When the tests run as root (CI), the fault scenarios run as an unprivileged test user (see
faults/sandbox.py): its iceoryx2 namespace is its own, so the files counted are the scenario's alone
whatever else runs on the machine, and the per-user namespace is exercised by a real user.
The long forms are scripts/kill_loops.py, scripts/soak.py and scripts/fuzz_wire.py.
"""

import gc
import json
import os
import signal
import subprocess
import time
import warnings

import linefollow
import numpy as np
import pytest
from conftest import SMALL
from faults import fuzz, scenarios, soak
from faults.sandbox import USERS, Sandbox, can_switch_users, ensure_user
from linefollow import _protocol as P


@pytest.fixture(scope="module")
def sandbox():
    if not can_switch_users():
        yield None
        return
    box = Sandbox(linefollow.find_server())
    yield box
    box.remove()


def run_scenario(sandbox, name, runs):
    """The scenario as the first test user when we are root, else as ourselves."""
    if sandbox is not None:
        return sandbox.scenario(USERS[0], name, str(runs))
    return scenarios.SCENARIOS[name](runs)


def assert_all_ok(doc):
    # The message as text, so pytest shows a hung child's stacks whole (a dict's repr is cut short).
    assert doc["ok"] == doc["runs"] and not doc["failures"], json.dumps(doc, indent=1)


# -- kills and signals ---------------------------------------------------------------------


@pytest.mark.slow
def test_server_sigkill_mid_step_raises_within_a_second_and_close_releases_everything_20_times(
    sandbox,
):
    doc = run_scenario(sandbox, "server-sigkill", 20)
    assert_all_ok(doc)
    assert doc["max_latency_s"] < 1.0


@pytest.mark.slow
def test_client_sigkill_mid_step_stops_its_server_within_two_seconds_20_times(sandbox):
    doc = run_scenario(sandbox, "client-sigkill", 20)
    assert_all_ok(doc)
    assert doc["max_server_exit_s"] < 2.0


@pytest.mark.parametrize(
    "name", ["server-sigterm", "server-sigint", "client-sigterm", "client-sigint"]
)
def test_sigterm_and_sigint_on_either_side_leave_nothing_and_a_new_env_starts(sandbox, name):
    assert_all_ok(run_scenario(sandbox, name, 5))


@pytest.mark.slow
def test_ctrl_c_while_stepping_raises_keyboard_interrupt_and_never_skips_a_transition_20_times(
    sandbox,
):
    doc = run_scenario(sandbox, "ctrl-c", 20)
    assert_all_ok(doc)
    # Most interrupts land in the wait for the reply: those must be refused until reset.
    assert doc.get("next_refused", 0) >= 1, doc


def test_a_scenario_child_that_goes_silent_is_reported_hung_with_its_python_stack():
    # The scenarios read their children's lines through ChildLines: a hung child must fail the
    # scenario with a diagnosis, not block it until pytest's own timeout.
    code = (
        "print('ready', flush=True)\nimport time\n"
        "def stuck_in_here():\n    time.sleep(120)\nstuck_in_here()\n"
    )
    child, lines = scenarios.spawn_child(code)
    try:
        assert lines.next() == "ready\n"
        t0 = time.monotonic()
        with pytest.raises(scenarios.ChildHung) as hung:
            lines.next(timeout=1.0)
        assert time.monotonic() - t0 < 30.0
    finally:
        scenarios.reap(child)
    assert "stuck_in_here" in str(hung.value) and "said nothing for 1 s" in str(hung.value), (
        hung.value
    )


def test_a_dead_server_is_noticed_and_close_returns_even_with_popens_waitpid_lock_left_held():
    # A KeyboardInterrupt inside Popen.poll() can leave Popen's waitpid lock held (what hung the
    # Ctrl-C scenario: the child blocked for good in close(), its server a zombie). Run in a child,
    # so that a regression fails here instead of hanging the suite.
    code = (
        "import json, os, signal, time, numpy as np, linefollow\n"
        "env = linefollow.LineFollowVectorEnv(num_envs=2, track='circle:radius=0.8', width=80, "
        "height=60)\n"
        "env.reset(seed=0)\n"
        "env._conn.proc._waitpid_lock.acquire()  # as an interrupted poll() leaves it\n"
        "os.kill(env._conn.proc.pid, signal.SIGKILL)\n"
        "t0 = time.monotonic(); raised = None\n"
        "try:\n"
        "    for _ in range(100000): env.step(np.zeros((2, 1)))\n"
        "except Exception as e: raised = type(e).__name__\n"
        "noticed = time.monotonic() - t0\n"
        "env.close()\n"
        "print(json.dumps({'raised': raised, 'noticed_s': noticed, 'closed_s': time.monotonic() - "
        "t0}), flush=True)\n"
    )
    child, lines = scenarios.spawn_child(code)
    try:
        doc = json.loads(lines.next(timeout=30.0))
    finally:
        scenarios.reap(child)
    assert (
        doc["raised"] == "ServerDiedError" and doc["noticed_s"] < 2.0 and doc["closed_s"] < 10.0
    ), doc


def test_a_forked_child_gets_a_clear_error_and_the_parents_env_is_unharmed(sandbox):
    assert_all_ok(run_scenario(sandbox, "fork", 5))


# -- close() -------------------------------------------------------------------------------


def test_close_leaves_no_resource_warning():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        env = linefollow.LineFollowEnv(**SMALL)
        env.reset(seed=0)
        env.close()
        del env
        gc.collect()
    leaks = [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)]
    assert not leaks, leaks


def test_a_copy_false_view_kept_after_close_stays_readable_and_its_memory_goes_with_it():
    baseline = scenarios.warm_baseline()
    envs = linefollow.LineFollowVectorEnv(num_envs=2, copy=False, **SMALL)
    obs, _ = envs.reset(seed=0)
    expected = np.array(obs)
    envs.close()
    # Reading after close must neither crash nor change: the view pins its reply buffer.
    assert np.array_equal(obs, expected)
    assert int(obs.sum()) == int(expected.sum())
    del obs
    gc.collect()
    assert scenarios.settle(baseline, 2.0) == set()


def test_close_after_the_server_was_killed_releases_the_client_and_the_dead_servers_files():
    baseline = scenarios.warm_baseline()
    envs = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
    envs.reset(seed=0)
    os.kill(envs._conn.server_pid, signal.SIGKILL)
    envs._conn.proc.wait()
    with pytest.raises(linefollow.ServerDiedError) as caught:
        envs.step(np.zeros((2, 1)))
    envs.close()
    # Even with the exception (and its traceback) still referenced, nothing is left.
    assert caught.value is not None
    assert scenarios.own_files() - baseline == set()


def test_close_stops_its_server_at_once_even_when_a_lost_request_holds_the_only_slot():
    # An interrupt that lands right after a request was sent, before its pending response was
    # stored, leaves that pending response alive (in the traceback): the close request cannot be
    # sent then. close() must still stop its own server at once, cleanly.
    envs = linefollow.LineFollowVectorEnv(num_envs=1, **SMALL)
    envs.reset(seed=0)
    conn, proc = envs._conn, envs._conn.proc
    lost = conn._send(
        lambda cmds: cmds.__setitem__("op", P.OP_STEP), P.CMD_APPLY, P.AUTORESET_DISABLED
    )
    t0 = time.monotonic()
    envs.close()
    took = time.monotonic() - t0
    lost.delete()
    assert proc.returncode == 0, "the server should have exited by itself, not been killed"
    assert took < 2.0, f"close() took {took:.2f} s"


# -- other users ---------------------------------------------------------------------------


@pytest.mark.skipif(
    not can_switch_users(), reason="needs root to create and switch to two unprivileged users"
)
def test_two_users_work_side_by_side_and_cannot_read_or_attach_to_each_others_servers(sandbox):
    owner = ensure_user(USERS[0])
    name = f"shared-{os.getpid()}"
    server = sandbox.popen(
        USERS[0],
        [
            sandbox.server,
            "serve",
            "--name",
            name,
            "--num-envs",
            "1",
            "--track",
            "circle:radius=0.8",
            "--resolution",
            "80x60",
            "--quiet",
        ],
    )
    try:
        prefix = P.namespace(owner.pw_uid)["prefix"]
        deadline = time.monotonic() + 10
        while (
            not any(f.startswith(prefix) and f.endswith(".data") for f in os.listdir("/dev/shm"))
            and time.monotonic() < deadline
        ):
            time.sleep(0.02)
        doc = sandbox.scenario(USERS[1], "other-user", name, str(owner.pw_uid))
    finally:
        server.send_signal(signal.SIGTERM)
        status = server.wait(timeout=5)
    assert status == 0
    assert doc["own_env_frames"] == [2, 60, 80, 1], doc  # the second user's own env works
    assert (
        doc["attach"].startswith("PermissionError")
        and USERS[0] in doc["attach"]
        and "your own servers" in doc["attach"]
    ), doc
    assert doc["their_files"] > 0 and doc["their_owners"] == [owner.pw_uid], doc
    assert doc["their_modes"] == ["0o600"], doc  # readable by their owner only
    assert doc["readable"] == [], doc
    assert doc["their_records"] == "permission denied", doc


def test_the_namespace_is_the_same_on_both_sides():
    env = linefollow.LineFollowEnv(**SMALL)
    try:
        assert env._conn.hello["namespace"] == P.namespace(os.geteuid())
    finally:
        env.close()


# -- fuzzing -------------------------------------------------------------------------------


def _serve(name, num_envs):
    return subprocess.Popen(
        [
            linefollow.find_server(),
            "serve",
            "--name",
            name,
            "--num-envs",
            str(num_envs),
            "--track",
            "circle:radius=0.8",
            "--resolution",
            "80x60",
            "--quiet",
        ]
    )


def _wait_for_services(name):
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            return fuzz.RawClient(name, 3)
        except Exception:  # noqa: BLE001 - not up yet
            time.sleep(0.02)
    raise TimeoutError(name)


def test_malformed_requests_are_each_refused_and_a_good_client_still_gets_uncorrupted_frames():
    name = f"fuzz-{os.getpid()}"
    proc = _serve(name, 3)
    try:
        _wait_for_services(name).close()
        result = fuzz.fuzz(name, 3, requests=500, seed=1)
        assert not result["problems"], result
        assert result["requests"] == 500 and result["answered_with_error"] >= 400, result
        assert len(result["cases"]) == 11, result
        assert proc.poll() is None, "the server died under malformed requests"
        attached = linefollow.LineFollowVectorEnv(num_envs=3, server_name=name)
        fresh = linefollow.LineFollowVectorEnv(num_envs=3, **SMALL)
        try:
            a, _ = attached.reset(seed=[4, 5, 6])
            b, _ = fresh.reset(seed=[4, 5, 6])
            assert np.array_equal(a, b)
            for _ in range(5):
                a, *_ = attached.step(np.full((3, 1), 0.2))
                b, *_ = fresh.step(np.full((3, 1), 0.2))
                assert np.array_equal(a, b)
        finally:
            attached.close()
            fresh.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=5)


# -- concurrency ---------------------------------------------------------------------------


def test_a_second_client_of_one_server_gets_a_clear_error():
    name = f"busy-{os.getpid()}"
    proc = _serve(name, 1)
    try:
        first = linefollow.LineFollowEnv(server_name=name)
        try:
            first.reset(seed=0)
            with pytest.raises(linefollow.ServerBusyError, match="already serves another client"):
                linefollow.LineFollowEnv(server_name=name)
            first.step(np.zeros(1))  # the first client is unaffected
        finally:
            first.close()
        second = linefollow.LineFollowEnv(server_name=name)  # once the first is gone, it is free
        second.reset(seed=0)
        second.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=5)


@pytest.mark.slow
def test_sixteen_servers_side_by_side_each_env_gets_its_own_frames():
    seeds = list(range(100, 116))
    servers = [linefollow.LineFollowVectorEnv(num_envs=1, **SMALL) for _ in seeds]
    reference = linefollow.LineFollowVectorEnv(num_envs=16, **SMALL)
    try:
        got = [env.reset(seed=s)[0][0] for env, s in zip(servers, seeds)]
        want, _ = reference.reset(seed=seeds)
        actions = np.linspace(-0.5, 0.5, 16).reshape(16, 1)
        where = [None] * 16
        for _ in range(10):
            for i, env in enumerate(servers):  # interleaved: any cross-talk would mix them up
                obs, _, _, _, info = env.step(actions[i : i + 1])
                got[i], where[i] = obs[0], (info["x"][0], info["y"][0])
            want, _, _, _, info = reference.step(actions)
        for i in range(16):
            assert np.array_equal(got[i], want[i]), f"server {i} got another env's frame"
            assert where[i] == (info["x"][i], info["y"][i]), f"server {i} got another env's record"
        assert len(set(where)) == 16, "the seeds should have put the robots in 16 different places"
    finally:
        for env in servers + [reference]:
            env.close()


def cpu_seconds(pid):
    """User + system CPU time of a process so far (proc(5): fields 14 and 15, in clock ticks)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_idle_servers_use_almost_no_cpu_however_many_run_side_by_side():
    # Each server used to clean up dead nodes every 500 ms, a scan of every node on the machine:
    # 24 idle servers (the SB3 recipe's) took half a core (0.50 cores measured), 24 times one's
    # share. A server started by its client leaves that to the exits and closes; ~0.05 now.
    servers = [linefollow.LineFollowVectorEnv(num_envs=1, **SMALL) for _ in range(24)]
    try:
        for env in servers:
            env.reset(seed=0)
        pids = [env._conn.server_pid for env in servers]
        time.sleep(0.5)
        before, t0 = sum(map(cpu_seconds, pids)), time.perf_counter()
        time.sleep(4.0)
        cores = (sum(map(cpu_seconds, pids)) - before) / (time.perf_counter() - t0)
        assert cores < 0.15, f"24 idle servers used {cores:.2f} cores"
        for env in servers:  # and they still serve
            env.step(np.zeros((1, 1)))
    finally:
        for env in servers:
            env.close()


# -- soak ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_soak_half_a_million_env_steps_rss_flat_fds_and_shm_constant():
    report = soak.soak(500_000, num_envs=64, width=32, height=24, samples=20)
    summary = {k: v for k, v in report.items() if k != "trace"}
    assert report["env_steps"] >= 499_000
    assert report["client_rss_drift"] <= 0.05 and report["server_rss_drift"] <= 0.05, summary
    assert len(report["client_fds"]) == 1 and len(report["server_fds"]) == 1, summary
    assert len(report["shm"]) == 1, summary
