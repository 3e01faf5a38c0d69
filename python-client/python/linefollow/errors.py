"""The errors the package raises for what goes wrong with the server, the wire, a snapshot or a
missing optional package.

Every class here derives from :class:`LineFollowError` and keeps a built-in parent too, so both
``except LineFollowError`` and the older ``except RuntimeError`` (``ValueError``,
``FileNotFoundError``, ``ImportError``) catch it. Bad options are ``TypeError`` (an unknown
keyword, in Python's own wording) or ``ValueError`` (a value out of range: the message names the
field and the allowed range); bad actions are ``ValueError``. These classes are the rest,
importable from here and from :mod:`linefollow`; :func:`optional_dependency` is how the package
imports an optional package.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from gymnasium.error import DependencyNotInstalled

__all__ = [
    "LineFollowError",
    "MissingDependencyError",
    "ProtocolMismatchError",
    "ServerBusyError",
    "ServerDiedError",
    "ServerError",
    "ServerNotFoundError",
    "SnapshotError",
    "StepInterruptedError",
]


class LineFollowError(Exception):
    """The base of every error this package defines."""


class ServerDiedError(LineFollowError, RuntimeError):
    """The simulation server exited or was killed."""


class ProtocolMismatchError(LineFollowError, RuntimeError):
    """Client and server speak different protocol versions (the message names both)."""


class ServerError(LineFollowError, RuntimeError):
    """The server refused a request (the message says why; nothing was changed)."""


class SnapshotError(LineFollowError, ValueError):
    """A state snapshot cannot be restored here (the message says why: another configuration,
    version, a truncated or corrupt blob); no environment was changed."""


class ServerBusyError(LineFollowError, RuntimeError):
    """The server already serves another client (one client per server)."""


class StepInterruptedError(LineFollowError, RuntimeError):
    """A request was interrupted (Ctrl-C) after it was sent: the server executed it, its reply was
    dropped, and only a reset can continue without a silently skipped transition."""


class ServerNotFoundError(LineFollowError, FileNotFoundError):
    """No ``sim-server`` binary was found; the message lists every place that was searched."""


class MissingDependencyError(LineFollowError, DependencyNotInstalled, ImportError):
    """An optional package is not installed: gymnasium's ``DependencyNotInstalled`` (and an
    ``ImportError``, as before), its message naming the package whose import failed and the
    extra that installs it. ``package`` and ``extra`` hold both."""

    def __init__(self, message: str, package: str, extra: str) -> None:
        super().__init__(message)
        self.package, self.extra = package, extra


@contextmanager
def optional_dependency(extra: str, needed_by: str) -> Iterator[None]:
    """Turns an ``ImportError`` of the imports inside the block into
    :class:`MissingDependencyError`, naming the top-level package that failed, ``needed_by`` (the
    module or feature that needs it) and the extra (``pip install 'linefollow[EXTRA]'``)::

        with optional_dependency("train", "linefollow.learn.ppo_torchrl"):
            import torch
            from torchrl.objectives import ClipPPOLoss
    """
    try:
        yield
    except MissingDependencyError:
        raise
    except ImportError as exc:
        package = (exc.name or str(exc)).split(".")[0]
        raise MissingDependencyError(
            f"{needed_by} needs {package}: pip install 'linefollow[{extra}]' ({exc})",
            package=package,
            extra=extra,
        ) from exc
