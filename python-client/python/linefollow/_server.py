"""Finding and starting the ``sim-server`` binary."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from .errors import ServerNotFoundError

BINARY = "sim-server"
ENV_VAR = "LINEFOLLOW_SERVER"


def _candidates() -> list[Path]:
    out: list[Path] = []
    # 1. Bundled in the wheel (maturin `bindings = "bin"` installs it among the scripts).
    for scheme_dir in {sysconfig.get_path("scripts"), str(Path(sys.executable).parent)}:
        if scheme_dir:
            out.append(Path(scheme_dir) / BINARY)
    # 2. The workspace's release build, next to the source tree of this package or above the cwd.
    here = Path(__file__).resolve()
    for parent in list(here.parents)[:5]:
        out.append(parent / "target" / "release" / BINARY)
    for parent in [Path.cwd(), *Path.cwd().parents][:4]:
        out.append(parent / "target" / "release" / BINARY)
    seen, unique = set(), []
    for p in out:
        if p not in seen:
            seen.add(p)
            unique.append(p)
    return unique


def find_server(explicit: str | None = None) -> str:
    """Path of the server binary.

    Looks at, in order: ``explicit`` (the ``server_path=`` keyword), the ``LINEFOLLOW_SERVER``
    environment variable, the binary bundled with this package, the workspace's
    ``target/release/sim-server``, and ``PATH``. Raises :class:`ServerNotFoundError` listing them.
    """
    looked: list[str] = []
    for label, value in (("server_path=", explicit), (f"${ENV_VAR}", os.environ.get(ENV_VAR))):
        if value:
            if os.path.isfile(value) and os.access(value, os.X_OK):
                return value
            raise ServerNotFoundError(f"{label} names {value!r}, which is not an executable file")
    for p in _candidates():
        looked.append(str(p))
        if p.is_file() and os.access(p, os.X_OK):
            return str(p)
    found = shutil.which(BINARY)
    looked.append(f"PATH ({os.environ.get('PATH', '')})")
    if found:
        return found
    raise ServerNotFoundError(
        f"cannot find the `{BINARY}` binary. Looked at: ${ENV_VAR} (unset), "
        + ", ".join(looked)
        + f". Install the package with `pip install ./python-client`, build it with "
        f"`cargo build --release -p sim-server`, or set {ENV_VAR}=/path/to/{BINARY}."
    )


def spawn_server(binary: str, args: Sequence[str]) -> subprocess.Popen[bytes]:
    """Starts the server; its stderr goes to a temporary file (read back when it fails)."""
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [binary, "serve", *args],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=log,
        close_fds=True,
    )
    proc._linefollow_log = log  # type: ignore[attr-defined]
    return proc


def child_running(proc: subprocess.Popen[bytes]) -> bool:
    """Whether our server child still runs, asked of the kernel without reaping it.

    Not ``Popen.poll()``: a KeyboardInterrupt that lands inside it, between taking Popen's waitpid
    lock and its ``try``, leaves the lock held for good. Every later ``poll()`` then says
    "running", so a dead server is never noticed, and ``wait()`` blocks forever. ``waitid`` with
    ``WNOWAIT`` takes no lock and leaves the reaping to :func:`reap_child`."""
    if proc.returncode is not None:
        return False
    try:
        return os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None
    except ChildProcessError:  # already reaped
        return False


def reap_child(proc: subprocess.Popen[bytes], grace_s: float) -> None:
    """Gives the server ``grace_s`` to exit, kills it otherwise, and reaps it; always bounded,
    even when Popen's waitpid lock was left held (see :func:`child_running`)."""

    def exited_within(seconds: float) -> bool:
        deadline = time.monotonic() + seconds
        while child_running(proc):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)
        return True

    if not exited_within(grace_s):
        proc.kill()
        exited_within(2.0)
    try:
        proc.wait(timeout=0.05)
    except subprocess.TimeoutExpired:  # the lock is held (or the kill is late): reap it directly
        try:
            pid, status = os.waitpid(proc.pid, os.WNOHANG)
            if pid:
                proc.returncode = os.waitstatus_to_exitcode(status)
        except ChildProcessError:
            pass


def release_log(proc: subprocess.Popen[bytes]) -> None:
    """Closes the server's stderr file (once the server has exited and its log was read)."""
    log = getattr(proc, "_linefollow_log", None)
    if log is not None:
        proc._linefollow_log = None  # type: ignore[attr-defined]
        log.close()


def server_log(proc: subprocess.Popen[bytes], limit: int = 4000) -> str:
    log = getattr(proc, "_linefollow_log", None)
    if log is None:
        return ""
    try:
        log.seek(0)
        text = log.read().decode("utf-8", "replace")
    except (OSError, ValueError):
        return ""
    return text[-limit:].strip()


def process_alive(pid: int) -> bool:
    """False when ``pid`` is gone or a zombie."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
        state = stat.rsplit(b")", 1)[1].split()[0]
        return state not in (b"Z", b"X", b"x")
    except FileNotFoundError:
        return False
    except (OSError, IndexError):
        try:
            os.kill(pid, 0)
            return True
        except ProcessLookupError:
            return False
        except PermissionError:
            return True


def servers_named(name: str) -> list[tuple[int, int]]:
    """``(pid, uid)`` of every running ``sim-server serve --name NAME`` on this machine, whoever
    runs it (``/proc/PID/cmdline`` is readable by everyone), to tell a user whose attach finds
    nothing that the server of that name is another user's."""
    found: list[tuple[int, int]] = []
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
            uid = os.stat(f"/proc/{entry}").st_uid
        except OSError:
            continue
        if b"serve" not in argv:
            continue
        names = {argv[i + 1] for i, a in enumerate(argv[:-1]) if a == b"--name"}
        names |= {a[len(b"--name=") :] for a in argv if a.startswith(b"--name=")}
        if name.encode() in names:
            found.append((int(entry), uid))
    return found
