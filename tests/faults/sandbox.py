"""Running code as real unprivileged users, for the multi-user, security and fault tests.

Root ignores file modes, so what one user may see of another's shared memory can only be tested
as unprivileged users. As root (CI) the helpers create the users with ``useradd`` (idempotently)
and stage what a user needs (the server binary, the ``linefollow`` package and its Python
dependencies) in a world-readable temporary directory, because the repository and the virtual
environment may sit under directories those users cannot read (``/root``).

A sandboxed user also has an iceoryx2 namespace of its own (derived from its uid), so files
counted there belong to the test alone, whatever else runs on the machine.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import pwd
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PACKAGE = ROOT / "python-client" / "python" / "linefollow"
#: What `import linefollow` needs besides the standard library.
DEPENDENCIES = (
    "numpy",
    "iceoryx2",
    "flatbuffers",
    "gymnasium",
    "farama_notifications",
    "cloudpickle",
    "typing_extensions",
)
USERS = ("lf-test-a", "lf-test-b")


def can_switch_users() -> bool:
    return (
        os.geteuid() == 0
        and shutil.which("useradd") is not None
        and shutil.which("setpriv") is not None
    )


def ensure_user(name: str) -> pwd.struct_passwd:
    """The unprivileged user ``name``, created (without a home directory) when missing."""
    try:
        return pwd.getpwnam(name)
    except KeyError:
        pass
    subprocess.run(
        ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", name],
        check=False,
        capture_output=True,
    )
    return pwd.getpwnam(
        name
    )  # raises if useradd failed (a concurrent run may have created it: fine)


def _copy_module(name: str, dest: Path) -> None:
    spec = importlib.util.find_spec(name)
    if spec is None:
        return
    if spec.submodule_search_locations:
        src = Path(list(spec.submodule_search_locations)[0])
        shutil.copytree(src, dest / src.name, ignore=shutil.ignore_patterns("__pycache__", "tests"))
        libs = src.parent / f"{src.name}.libs"  # wheels' vendored shared libraries (numpy.libs)
        if libs.is_dir():
            shutil.copytree(libs, dest / libs.name)
    elif spec.origin:
        shutil.copy2(spec.origin, dest)


class Sandbox:
    """A world-readable copy of what a user needs to run a client or a server."""

    def __init__(self, server_binary: str) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="lf-sandbox-"))
        os.chmod(self.dir, 0o755)
        self.site = self.dir / "site"
        self.site.mkdir()
        for dep in DEPENDENCIES:
            _copy_module(dep, self.site)
        shutil.copytree(
            PACKAGE, self.site / "linefollow", ignore=shutil.ignore_patterns("__pycache__")
        )
        for helper in ("scenarios.py",):
            shutil.copy2(HERE / helper, self.dir / helper)
        self.server = str(self.dir / "sim-server")
        shutil.copy2(server_binary, self.server)
        for path in [self.dir, *self.dir.rglob("*")]:
            mode = 0o755 if path.is_dir() or os.access(path, os.X_OK) else 0o644
            os.chmod(path, mode)
        self.python = self._python_for_others()

    def _python_for_others(self) -> str:
        """An interpreter of this Python version that an unprivileged user can run."""
        version = f"{sys.version_info.major}.{sys.version_info.minor}"
        candidates = [
            f"/usr/bin/python{version}",
            f"/usr/local/bin/python{version}",
            sys.executable,
            os.path.realpath(sys.executable),
        ]
        # The scenarios start child interpreters with sys.executable: that must work too.
        probe = (
            "import subprocess, sys, numpy, iceoryx2, gymnasium; "
            "subprocess.run([sys.executable, '-c', 'import numpy'], check=True); "
            "print(sys.version_info[:2])"
        )
        user = ensure_user(USERS[0]).pw_name
        for python in candidates:
            if not os.path.exists(python):
                continue
            done = self.run(user, [python, "-c", probe], check=False, python=python)
            if done.returncode == 0 and version.replace(".", ", ") in done.stdout:
                return python
        raise RuntimeError(
            f"no Python {version} that user {user} can run with the staged packages (tried "
            f"{candidates})"
        )

    def env(self) -> dict:
        return {
            "PATH": "/usr/bin:/bin",
            "PYTHONPATH": f"{self.site}:{self.dir}",
            "PYTHONDONTWRITEBYTECODE": "1",
            "LINEFOLLOW_SERVER": self.server,
            "HOME": str(self.dir),
        }

    def command(self, user: str, argv: Sequence[str]) -> list[str]:
        pw = ensure_user(user)
        return [
            "setpriv",
            f"--reuid={pw.pw_uid}",
            f"--regid={pw.pw_gid}",
            "--clear-groups",
            "--",
            *argv,
        ]

    def popen(self, user: str, argv: Sequence[str], **kw) -> subprocess.Popen:
        return subprocess.Popen(self.command(user, argv), env=self.env(), cwd=str(self.dir), **kw)

    def run(
        self,
        user: str,
        argv: Sequence[str],
        check: bool = True,
        timeout: float = 600,
        python: str | None = None,
    ) -> subprocess.CompletedProcess:
        done = subprocess.run(
            self.command(user, argv),
            env=self.env(),
            cwd=str(self.dir),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if check and done.returncode != 0:
            raise AssertionError(
                f"{argv} as {user} exited with {done.returncode}:\n{done.stdout}\n{done.stderr}"
            )
        return done

    def scenario(self, user: str, name: str, *args: str, timeout: float = 600) -> dict:
        """Runs ``scenarios.py NAME ARGS`` as ``user``; returns the JSON document it prints
        last."""
        done = self.run(
            user, [self.python, str(self.dir / "scenarios.py"), name, *args], timeout=timeout
        )
        return json.loads(done.stdout.strip().splitlines()[-1])

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def remove_namespace(uid: int) -> None:
    """Deletes what a test user's iceoryx2 namespace holds (between test sessions)."""
    from linefollow import _protocol as P

    ns = P.namespace(uid)
    shutil.rmtree(ns["root_path"], ignore_errors=True)
    for path in glob.glob(f"/dev/shm/{ns['prefix']}*"):
        try:
            os.unlink(path)
        except OSError:
            pass
