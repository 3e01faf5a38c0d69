"""ctypes mirrors of the shared-memory layouts in ``protocol/src/messages.rs``.

Every struct has an explicit iceoryx2 type name carrying the protocol version; the sizes and the
constants are checked against the server's handshake, and the numpy dtypes of the command slots
and the records are built from the field lists the handshake sends.
"""

from __future__ import annotations

import ctypes

import numpy as np

#: Version of everything that crosses the process boundary; must equal the server's.
PROTOCOL_VERSION = 7

CMD_APPLY = 1
CMD_CLOSE = 2
CMD_GET_STATE = 3
CMD_SET_STATE = 4

OP_KEEP = 0
OP_STEP = 1
OP_RESET = 2

AUTORESET_NEXT_STEP = 0
AUTORESET_SAME_STEP = 1
AUTORESET_DISABLED = 2

STATUS_OK = 0
STATUS_ERROR = 1

FLAG_FINAL = 1
FLAG_RESET = 2

EVENT_DATA = 1
EVENT_HELLO = 2
EVENT_STATE = 3
EVENT_NOTIFIER_DEAD = 6
EVENT_NOTIFIER_DROPPED = 7
EVENT_ID_MAX = 8

MESSAGE_LEN = 240


def _versioned(name: str) -> str:
    return f"{name}_v{PROTOCOL_VERSION}"


class RequestHeader(ctypes.Structure):
    """Header of a step request (``protocol::messages::RequestHeader``)."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("command", ctypes.c_uint32),
        ("autoreset_mode", ctypes.c_uint32),
        ("num_envs", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return _versioned("linefollow_request_header")


class EnvCommandSlot(ctypes.Structure):
    """One environment's command (``protocol::messages::EnvCommandSlot``)."""

    _fields_ = [
        ("omega", ctypes.c_double),
        ("v", ctypes.c_double),
        ("seed", ctypes.c_uint64),
        ("pan", ctypes.c_double),
        ("op", ctypes.c_uint8),
        ("has_seed", ctypes.c_uint8),
        ("use_v", ctypes.c_uint8),
        ("use_pan", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 4),
    ]

    @staticmethod
    def type_name() -> str:
        return _versioned("linefollow_env_command")


class StateRequestHeader(ctypes.Structure):
    """Header of a state (snapshot) request (``protocol::messages::StateRequestHeader``); the
    payload is ``count`` state entries (dtype from the handshake's ``state_entry_fields``), then
    the blobs."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("command", ctypes.c_uint32),
        ("num_envs", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return _versioned("linefollow_state_request_header")


class ResponseHeader(ctypes.Structure):
    """Header of a step response (``protocol::messages::ResponseHeader``)."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("num_envs", ctypes.c_uint32),
        ("message_len", ctypes.c_uint32),
        ("message", ctypes.c_uint8 * MESSAGE_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        return _versioned("linefollow_response_header")


class ReplyWord(ctypes.Structure):
    """The 8-byte element of the reply buffer (keeps it 8-byte aligned)."""

    _fields_ = [("bits", ctypes.c_uint64)]

    @staticmethod
    def type_name() -> str:
        return _versioned("linefollow_reply_word")


def struct_dtype(fields: list, itemsize: int) -> np.dtype:
    """The numpy dtype of a ``#[repr(C)]`` struct from the handshake's ``(name, offset, code)`` list
    (``record_fields`` for ``EnvRecord``, ``command_fields`` for ``EnvCommandSlot``)."""
    return np.dtype(
        {
            "names": [f[0] for f in fields],
            "formats": [f[2] for f in fields],
            "offsets": [f[1] for f in fields],
            "itemsize": itemsize,
        }
    )


def namespace(uid: int) -> dict:
    """Mirror of ``protocol::messages::IpcNamespace::for_uid``: this user's iceoryx2 root path and
    file prefix (checked against the handshake's ``namespace``)."""
    return {"root_path": f"/tmp/iceoryx2-linefollow-{uid}/", "prefix": f"iox2_lf{uid}_"}


def service_names(name: str) -> dict:
    """Mirror of ``protocol::messages::ServiceNames`` (the hello service is version-agnostic)."""
    v = PROTOCOL_VERSION
    return {
        "hello": f"linefollow/{name}/hello",
        "step": f"linefollow/{name}/v{v}/step",
        "state": f"linefollow/{name}/v{v}/state",
        "to_server": f"linefollow/{name}/to_server",
        "to_client": f"linefollow/{name}/to_client",
        "server_node": f"linefollow-server/{name}",
        "client_node_prefix": f"linefollow-client/{name}/",
    }


SIZES = {
    "request_header": ctypes.sizeof(RequestHeader),
    "env_command": ctypes.sizeof(EnvCommandSlot),
    "response_header": ctypes.sizeof(ResponseHeader),
    "reply_word": ctypes.sizeof(ReplyWord),
    "state_request_header": ctypes.sizeof(StateRequestHeader),
}
