"""Finding and starting the ``sim-server`` binary."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import List, Optional, Sequence

BINARY = "sim-server"
ENV_VAR = "LINEFOLLOW_SERVER"


class ServerNotFoundError(FileNotFoundError):
    """No ``sim-server`` binary was found; the message lists every place that was searched."""


def _candidates() -> List[Path]:
    out: List[Path] = []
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


def find_server(explicit: Optional[str] = None) -> str:
    """Path of the server binary.

    Looks at, in order: ``explicit`` (the ``server_path=`` keyword), the ``LINEFOLLOW_SERVER``
    environment variable, the binary bundled with this package, the workspace's
    ``target/release/sim-server``, and ``PATH``. Raises :class:`ServerNotFoundError` listing them.
    """
    looked: List[str] = []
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


def spawn_server(binary: str, args: Sequence[str]) -> "subprocess.Popen[bytes]":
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


def server_log(proc: "subprocess.Popen[bytes]", limit: int = 4000) -> str:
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
