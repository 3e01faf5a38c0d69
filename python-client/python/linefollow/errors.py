"""The errors the package raises for what goes wrong with the server, the wire or a snapshot.

Bad options are ``TypeError`` (an unknown keyword, in Python's own wording) or ``ValueError``
(a value out of range: the message names the field and the allowed range); bad actions are
``ValueError``. These classes are the rest, importable from here and from :mod:`linefollow`.
"""

__all__ = [
    "ProtocolMismatchError",
    "ServerBusyError",
    "ServerDiedError",
    "ServerError",
    "ServerNotFoundError",
    "SnapshotError",
    "StepInterruptedError",
]


class ServerDiedError(RuntimeError):
    """The simulation server exited or was killed."""


class ProtocolMismatchError(RuntimeError):
    """Client and server speak different protocol versions (the message names both)."""


class ServerError(RuntimeError):
    """The server refused a request (the message says why; nothing was changed)."""


class SnapshotError(ValueError):
    """A state snapshot cannot be restored here (the message says why: another configuration,
    version, a truncated or corrupt blob); no environment was changed."""


class ServerBusyError(RuntimeError):
    """The server already serves another client (one client per server)."""


class StepInterruptedError(RuntimeError):
    """A request was interrupted (Ctrl-C) after it was sent: the server executed it, its reply was
    dropped, and only a reset can continue without a silently skipped transition."""


class ServerNotFoundError(FileNotFoundError):
    """No ``sim-server`` binary was found; the message lists every place that was searched."""
