"""Fault scenarios of the shared-memory link, each repeated N times, each returning what happened.

Used by tests/test_reliability.py (a few runs, as an unprivileged user when the tests run as
root, so that the files counted belong to the scenario alone) and by scripts/kill_loops.py (100
runs). Run as ``python scenarios.py NAME [RUNS]`` (with ``linefollow`` importable, as in a
sandbox): prints one JSON document.

Files are counted in this user's iceoryx2 namespace only: ``/dev/shm/<prefix>*`` and the node and
service records under its root path.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import queue
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import linefollow
import numpy as np
from linefollow import _protocol as P
from linefollow._server import process_alive

SMALL = dict(track="circle:radius=0.8", width=80, height=60)


def child_env() -> dict[str, str]:
    """The environment of a child Python: it imports the same linefollow as this process."""
    env = dict(os.environ)
    here = str(Path(linefollow.__file__).resolve().parents[1])
    env["PYTHONPATH"] = here + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def own_files() -> set:
    """Every iceoryx2 file of this user's namespace (shared memory and records)."""
    ns = P.namespace(os.geteuid())
    found = {f"/dev/shm/{f}" for f in os.listdir("/dev/shm") if f.startswith(ns["prefix"])}
    for sub in ("nodes", "services"):
        top = os.path.join(ns["root_path"], sub)
        for dirpath, _, files in os.walk(top):
            found |= {os.path.join(dirpath, f) for f in files}
    return found


def settle(baseline: set, timeout: float) -> set:
    """What is left beyond ``baseline`` once ``timeout`` has passed or nothing is left."""
    deadline = time.monotonic() + timeout
    while True:
        extra = own_files() - baseline
        if not extra or time.monotonic() > deadline:
            return extra
        time.sleep(0.02)


def warm_baseline() -> set:
    """The namespace's files at rest (after one env, so iceoryx2's one-off files exist)."""
    env = linefollow.LineFollowVectorEnv(num_envs=1, **SMALL)
    env.close()
    return own_files()


def start_env_at_once(baseline: set) -> dict[str, Any]:
    """A new env after a fault: how long it takes to start and reset, and what it leaves."""
    t0 = time.monotonic()
    env = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
    env.reset(seed=1)
    started = time.monotonic() - t0
    env.close()
    return {"start_s": started, "left": sorted(own_files() - baseline)}


class Tally:
    """Counts of outcomes and the worst figures over the runs of one scenario."""

    def __init__(self, name: str, runs: int) -> None:
        self.doc: dict[str, Any] = {"scenario": name, "runs": runs, "ok": 0, "failures": []}

    def worst(self, key: str, value: float) -> None:
        self.doc[key] = max(self.doc.get(key, 0.0), value)

    def count(self, key: str) -> None:
        self.doc[key] = self.doc.get(key, 0) + 1

    def run(self, i: int, body: Callable[[], list[str]]) -> None:
        problems = body()
        if problems:
            self.doc["failures"].append({"run": i, "problems": problems})
        else:
            self.doc["ok"] += 1


def server_killed(
    runs: int, sig: int = signal.SIGKILL, latency_limit: float = 1.0
) -> dict[str, Any]:
    """The server gets ``sig`` while the client steps: the client raises within ``latency_limit``;
    ``close()`` leaves nothing behind; a new env starts at once."""
    baseline = warm_baseline()
    tally = Tally(f"server {signal.Signals(sig).name}", runs)
    rng = random.Random(0)

    def one() -> list[str]:
        problems = []
        env = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
        env.reset(seed=0)
        pid = env._conn.server_pid
        killed_at: list[float] = []

        def kill() -> None:
            time.sleep(rng.uniform(0.005, 0.05))
            killed_at.append(time.monotonic())
            os.kill(pid, sig)

        killer = threading.Thread(target=kill)
        killer.start()
        error = None
        try:
            for _ in range(1_000_000):
                env.step(np.zeros((2, 1)))
        except Exception as e:  # noqa: BLE001 - which one is the finding
            error = e
        raised_at = time.monotonic()
        killer.join()
        latency = raised_at - killed_at[0]
        tally.worst("max_latency_s", latency)
        if not isinstance(error, linefollow.ServerDiedError):
            problems.append(f"raised {type(error).__name__}: {error}")
        if latency > latency_limit:
            problems.append(f"raised {latency:.3f} s after the signal")
        status = env._conn.proc.wait(timeout=5)
        if sig != signal.SIGKILL and status != 0:
            problems.append(f"server exit status {status} after {signal.Signals(sig).name}")
        env.close()
        del env, error
        left = own_files() - baseline  # at once: close() must have released everything
        if left:
            problems.append(f"left after close(): {sorted(left)}")
            settle(baseline, 2.0)
        return problems + restart_problems(baseline, tally)

    for i in range(runs):
        tally.run(i, one)
    return tally.doc


# A child that stays silent this long is hung: every round of a scenario takes a few seconds.
SILENCE_LIMIT_S = 60.0


class ChildLines:
    """A scenario child's stdout, line by line, never waited on forever: a child silent for
    ``SILENCE_LIMIT_S`` is reported as hung, with its threads' Python stacks (the child registers
    ``faulthandler`` on SIGUSR1 and writes its stderr to ``child.stderr_file``), its kernel state
    and its
    children's (its server's)."""

    def __init__(self, child: subprocess.Popen) -> None:
        self.child = child
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        try:
            for line in self.child.stdout:
                self.lines.put(line)
        except (OSError, ValueError):  # the pipe was closed under us by reap()
            pass
        self.lines.put("")

    def next(self, timeout: float = SILENCE_LIMIT_S) -> str:
        """The next line ("" at the end of the output); raises ``ChildHung`` with the diagnosis."""
        try:
            return self.lines.get(timeout=timeout)
        except queue.Empty:
            raise ChildHung(
                f"the child said nothing for {timeout:.0f} s; " + self.diagnose()
            ) from None

    def diagnose(self) -> str:
        pid = self.child.pid
        states = {p: _proc_state(p) for p in [pid, *_children(pid)]}
        if self.child.poll() is None:
            self.child.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
        self.child.stderr_file.seek(0)
        said = self.child.stderr_file.read().decode("utf-8", "replace")[-6000:]
        return f"processes (pid: state, wchan): {states}; its stderr (stacks last):\n{said}"


class ChildHung(RuntimeError):
    pass


def _proc_state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
        with open(f"/proc/{pid}/wchan") as f:
            wchan = f.read()
        with open(f"/proc/{pid}/status") as f:
            caught = int(next(line for line in f if line.startswith("SigCgt:")).split()[1], 16)
        # Python catches SIGINT (and faulthandler SIGUSR1), not SIGTERM: a process that catches
        # SIGTERM has had iceoryx2's own signal handler installed, which swallows Ctrl-C.
        handlers = f"SigCgt {caught:#x}" + (
            ", catches SIGTERM" if caught & (1 << (signal.SIGTERM - 1)) else ""
        )
        state = stat[stat.rindex(")") + 2]
        command = stat[stat.index("(") + 1 : stat.rindex(")")]
        return f"{state} {wchan} ({command}; {handlers})"
    except OSError as e:
        return f"gone ({e.strerror})"


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(c) for c in f.read().split()]
    except OSError:
        return []


def spawn_child(code: str, *args: str) -> tuple[subprocess.Popen, ChildLines]:
    """A child Python running ``code`` (its stdout read through ``ChildLines``; SIGUSR1 dumps its
    stacks)."""
    stderr = tempfile.TemporaryFile()
    prelude = (
        "import faulthandler, signal; faulthandler.register(signal.SIGUSR1, all_threads=True)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", prelude + code, *args],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=stderr,
        text=True,
        env=child_env(),
    )
    child.stderr_file = stderr  # type: ignore[attr-defined]  # closed by reap()
    return child, ChildLines(child)


def reap(child: subprocess.Popen) -> None:
    """A scenario's child is gone for good afterwards, and its pipe closed."""
    if child.poll() is None:
        child.kill()
        child.wait()
    child.stdout.close()
    if getattr(child, "stderr_file", None) is not None:
        child.stderr_file.close()


def restart_problems(baseline: set[str], tally: Tally) -> list[str]:
    """A new env must start at once after a fault and leave nothing behind when closed."""
    again = start_env_at_once(baseline)
    tally.worst("max_restart_s", again["start_s"])
    return [f"left after a new env: {again['left']}"] if again["left"] else []


CLIENT_LOOP = """
import sys, numpy as np, linefollow
envs = linefollow.LineFollowVectorEnv(num_envs=2, track="circle:radius=0.8", width=80, height=60)
envs.reset(seed=0)
print(envs._conn.server_pid, flush=True)
while True:
    envs.step(np.zeros((2, 1)))
"""


def client_killed(runs: int, sig: int = signal.SIGKILL, exit_limit: float = 2.0) -> dict[str, Any]:
    """The client process gets ``sig`` mid-step: its server exits within ``exit_limit`` and the
    namespace returns to its baseline; a new env starts at once."""
    baseline = warm_baseline()
    tally = Tally(f"client {signal.Signals(sig).name}", runs)
    rng = random.Random(1)

    def one() -> list[str]:
        problems = []
        child, lines = spawn_child(SIGINT_AS_KEYBOARD_INTERRUPT + CLIENT_LOOP)
        try:
            server_pid = int(lines.next())
            time.sleep(rng.uniform(0.01, 0.05))
            child.send_signal(sig)
            t0 = time.monotonic()
            while process_alive(server_pid) and time.monotonic() - t0 < 5.0:
                time.sleep(0.005)
            took = time.monotonic() - t0
            tally.worst("max_server_exit_s", took)
            if took > exit_limit:
                problems.append(
                    f"server still alive {took:.2f} s after the client's {signal.Signals(sig).name}"
                )
            child.wait(timeout=5)
        finally:
            reap(child)
        left = settle(baseline, 1.0)
        if left:
            problems.append(f"left after the server exited: {sorted(left)}")
        return problems + restart_problems(baseline, tally)

    for i in range(runs):
        tally.run(i, one)
    return tally.doc


# A child started from a shell's background job inherits SIGINT ignored (POSIX), and Python then
# installs no KeyboardInterrupt handler: the children that are sent SIGINT install it themselves.
SIGINT_AS_KEYBOARD_INTERRUPT = (
    "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
)

CTRL_C_CHILD = (
    SIGINT_AS_KEYBOARD_INTERRUPT
    + """
import json, sys, numpy as np, linefollow
runs = int(sys.argv[1])
envs = linefollow.LineFollowVectorEnv(num_envs=8, track="circle:radius=0.8", width=160, height=120,
max_steps=100000)
_, info = envs.reset(seed=0)
last = int(info["step"][0])
print(json.dumps({"ready": True}), flush=True)
seen = 0
while seen < runs:
    # The whole step loop inside the try: an interrupt that lands after step() returned is raised
    # at the next bytecode that checks for signals, the loop's jump back too (a `continue` out of
    # the try once let it escape and end this child).
    try:
        while True:
            _, _, term, trunc, info = envs.step(np.zeros((8, 1)))
            last = int(info["step"][0])
    except KeyboardInterrupt:
        seen += 1
    except BaseException as e:
        print(json.dumps({"error": f"{type(e).__module__}.{type(e).__name__}: {e}"}), flush=True)
        seen += 1
        continue
    # What the env last returned (an interrupt may land in this loop after step() returned,
    # before `last` was stored: that transition was delivered, the caller just lost it).
    rec = envs._last_reply.records[0]
    delivered = int(rec["step"])
    # After an episode's end the next step is the autoreset (NEXT_STEP), which starts at step 0.
    expected = 0 if (rec["terminated"] or rec["truncated"]) else delivered + 1
    outcome = {}
    try:
        _, _, _, _, info = envs.step(np.zeros((8, 1)))
        now = int(info["step"][0])
        outcome = {"next": "continued", "gap": now != expected, "last": delivered, "now": now,
        "after_return": delivered != last}
        last = now
    except linefollow.StepInterruptedError as e:
        outcome = {"next": "refused", "says_reset": "reset()" in str(e)}
        _, info = envs.reset(seed=seen)
        last = int(info["step"][0])
    except BaseException as e:
        outcome = {"next": "error", "error": f"{type(e).__module__}.{type(e).__name__}: {e}"}
    print(json.dumps(outcome), flush=True)
envs.close()
print(json.dumps({"done": True}), flush=True)
"""
)


def ctrl_c(runs: int) -> dict[str, Any]:
    """SIGINT lands while a child steps: it raises KeyboardInterrupt (never iceoryx2's
    ListenerWaitError), and the next step either continues without a gap or is refused until
    reset."""
    tally = Tally("client SIGINT (Ctrl-C) in a step loop", runs)
    child, lines = spawn_child(CTRL_C_CHILD, str(runs))
    rng = random.Random(2)
    try:
        assert json.loads(lines.next()).get("ready"), "the child did not start"
        for i in range(runs):
            time.sleep(rng.uniform(0.02, 0.08))
            child.send_signal(signal.SIGINT)
            try:
                line = lines.next()
            except ChildHung as e:
                tally.doc["failures"].append({"run": i, "problems": [str(e)]})
                return tally.doc
            doc = json.loads(line) if line else {"error": "the child died"}

            def judge(doc: dict[str, Any] = doc) -> list[str]:
                if "error" in doc:
                    return [doc["error"]]
                tally.count(f"next_{doc['next']}")
                if doc.get("after_return"):
                    tally.count("landed_after_step_returned")
                if doc["next"] == "continued" and doc["gap"]:
                    return [f"skipped transition: step {doc['last']} then {doc['now']}"]
                if doc["next"] == "refused" and not doc["says_reset"]:
                    return ["the refusal does not say to call reset()"]
                return []

            tally.run(i, judge)
        end = json.loads(lines.next() or "{}")
        if not end.get("done"):
            tally.doc["failures"].append(
                {"run": runs, "problems": ["the child did not finish cleanly"]}
            )
        child.wait(timeout=10)
    finally:
        reap(child)
    return tally.doc


def _touch_inherited(env: Any, queue: Any) -> None:
    try:
        env.step(np.zeros((2, 1)))
        queue.put("stepped without an error")
    except RuntimeError as e:
        queue.put("ok" if "fork" in str(e) else f"unclear error: {e}")
    except BaseException as e:  # noqa: BLE001
        queue.put(f"{type(e).__name__}: {e}")
    env.close()  # must not touch the parent's ports


def forked_child(runs: int) -> dict[str, Any]:
    """A child forked by multiprocessing touches the parent's env: a clear error; the parent's env
    goes on giving the same frames as an untouched env of the same seed."""
    tally = Tally("forked child uses an inherited env", runs)
    ctx = multiprocessing.get_context("fork")
    env = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
    twin = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
    env.reset(seed=3)
    twin.reset(seed=3)
    try:
        for i in range(runs):

            def one() -> list[str]:
                queue = ctx.Queue()
                p = ctx.Process(target=_touch_inherited, args=(env, queue))
                p.start()
                said = queue.get(timeout=20)
                p.join(timeout=20)
                problems = [] if said == "ok" else [f"the child: {said}"]
                a = env.step(np.full((2, 1), 0.1))
                b = twin.step(np.full((2, 1), 0.1))
                if not (np.array_equal(a[0], b[0]) and np.array_equal(a[4]["step"], b[4]["step"])):
                    problems.append("the parent's env diverged from its twin after the fork")
                return problems

            tally.run(i, one)
    finally:
        env.close()
        twin.close()
    return tally.doc


def other_user(server_name: str, owner_uid: int) -> dict[str, Any]:
    """Run by a second user while ``owner_uid`` serves ``server_name``: this user's own env works,
    attaching to the other's server is refused with a message that says whose it is, and none of
    the other user's shared memory or iceoryx2 records can be read."""
    doc: dict[str, Any] = {"uid": os.geteuid()}
    env = linefollow.LineFollowVectorEnv(num_envs=2, **SMALL)
    obs, _ = env.reset(seed=0)
    env.step(np.zeros((2, 1)))
    doc["own_env_frames"] = list(obs.shape)
    env.close()
    try:
        linefollow.LineFollowVectorEnv(
            num_envs=1, server_name=server_name, connect_timeout=3.0
        ).close()
        doc["attach"] = "attached"
    except Exception as e:  # noqa: BLE001
        doc["attach"] = f"{type(e).__name__}: {e}"
    theirs = P.namespace(owner_uid)
    # iceoryx2's 16-byte node-id counter (`*.global_mgmt`) is world-writable by design; every
    # other file (the services, the data segments) is the owner's alone.
    files = [
        f"/dev/shm/{f}"
        for f in os.listdir("/dev/shm")
        if f.startswith(theirs["prefix"]) and not f.endswith(".global_mgmt")
    ]
    doc["their_files"] = len(files)
    doc["their_modes"] = sorted({oct(os.stat(f).st_mode & 0o777) for f in files})
    doc["their_owners"] = sorted({os.stat(f).st_uid for f in files})
    readable = []
    for f in files:
        try:
            with open(f, "rb") as fh:
                fh.read(1)
            readable.append(f)
        except PermissionError:
            pass
    doc["readable"] = readable
    try:
        os.listdir(os.path.join(theirs["root_path"], "services"))
        doc["their_records"] = "listable"
    except PermissionError:
        doc["their_records"] = "permission denied"
    return doc


SCENARIOS: dict[str, Callable[[int], dict[str, Any]]] = {
    "server-sigkill": lambda n: server_killed(n, signal.SIGKILL),
    "server-sigterm": lambda n: server_killed(n, signal.SIGTERM),
    "server-sigint": lambda n: server_killed(n, signal.SIGINT),
    "client-sigkill": lambda n: client_killed(n, signal.SIGKILL),
    "client-sigterm": lambda n: client_killed(n, signal.SIGTERM),
    "client-sigint": lambda n: client_killed(n, signal.SIGINT),
    "ctrl-c": ctrl_c,
    "fork": forked_child,
}


if __name__ == "__main__":
    name = sys.argv[1]
    if name == "other-user":
        print(json.dumps(other_user(sys.argv[2], int(sys.argv[3]))))
    else:
        print(json.dumps(SCENARIOS[name](int(sys.argv[2]) if len(sys.argv) > 2 else 20)))
