"""The lockstep connection to one ``sim-server serve`` instance over iceoryx2.

One request per call: the client loans a request (``RequestHeader`` + one ``EnvCommandSlot`` per
env), fills it through a numpy view, sends it, notifies the server, and waits for the single reply
buffer (frames, records, final frames/records, flags) in short slices, checking between slices
that the server process is alive: a dead server raises :class:`ServerDiedError` within a second.

Every iceoryx2 file lives in this user's namespace (``_protocol.namespace``), the same one the
server derives. :meth:`Connection.close` drops every port, service and the node in order, so the
client's shared memory is gone when it returns (replies pinned by ``copy=False`` views excepted:
those stay mapped, and valid, until the last view is dropped).
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import gc
import json
import os
import pwd
import time
import weakref
from collections.abc import Callable
from typing import Any

import iceoryx2 as iox2
import numpy as np

from . import _protocol as P
from ._server import (
    child_running,
    process_alive,
    reap_child,
    release_log,
    server_log,
    servers_named,
)
from .errors import (
    ProtocolMismatchError,
    ServerBusyError,
    ServerDiedError,
    ServerError,
    SnapshotError,
    StepInterruptedError,
)

if "IOX2_LOG_LEVEL" not in os.environ:
    iox2.set_log_level(iox2.LogLevel.Error)

_WAIT_SLICE = iox2.Duration.from_millis(20)
#: How long the reply of an interrupted request is waited for before it is given up.
_SETTLE_S = 1.0
_LIVE: weakref.WeakSet[Connection] = weakref.WeakSet()
#: Every iceoryx2 attribute of a Connection, in the order close() drops them (ports, services,
#: node).
_IOX2_ATTRS = (
    "_listener",
    "_notifier",
    "_client",
    "_state_client",
    "_step_service",
    "_state_service",
    "_hello_service",
    "_to_server",
    "_to_client",
    "_node",
)


@atexit.register
def _close_all() -> None:
    for conn in list(_LIVE):
        try:
            conn.close()
        except Exception:
            pass


def _after_fork_in_child() -> None:
    # The child's copies of the parent's iceoryx2 objects must never be dropped: their destructors
    # would deregister the parent's ports and remove its node. Pin them forever (a deliberate,
    # bounded leak in the child) and mark the connection unusable there.
    for conn in list(_LIVE):
        conn._forked_from = conn._owner_pid
        for attr in _IOX2_ATTRS:
            obj = conn.__dict__.get(attr)
            if obj is not None:
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
        for ref in conn._leases:
            lease = ref()
            if lease is not None:
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(lease))


os.register_at_fork(after_in_child=_after_fork_in_child)


def iceoryx2_config() -> Any:
    """iceoryx2's config for this user: its own root path and file prefix (see ``P.namespace``)."""
    uid = os.geteuid()
    ns = P.namespace(uid)
    root = ns["root_path"]
    try:
        owner = os.stat(root).st_uid
    except FileNotFoundError:
        owner = uid
    if owner != uid:
        raise PermissionError(
            f"the iceoryx2 directory {root} belongs to uid {owner}, not to this user (uid {uid}): "
            "remove it, it is not this user's"
        )
    config = iox2.config.default()
    config.global_cfg.root_path = iox2.Path.new(root)
    config.global_cfg.prefix = iox2.FileName.new(ns["prefix"])
    return config


def _user_name(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def other_users_server(name: str) -> str | None:
    """Why ``name`` cannot be attached to when it is only another user's server (else None)."""
    mine = os.geteuid()
    found = servers_named(name)
    if not found or any(uid == mine for _, uid in found):
        return None
    pid, uid = found[0]
    return (
        f"the linefollow server {name!r} (pid {pid}) belongs to user {_user_name(uid)} (uid "
        f"{uid}), not to you "
        f"({_user_name(mine)}, uid {mine}): a server's shared memory is readable only by its "
        "owner, so you can attach "
        "only to your own servers; start one of your own (leave out server_name)"
    )


def guard_transition(step: Callable) -> Callable:
    """Wraps an env's ``step``: when it is interrupted (KeyboardInterrupt, SystemExit) after its
    request went out, even after the reply arrived but before ``step`` returned it, the caller
    never saw that transition, so the connection refuses to step until a reset."""

    @functools.wraps(step)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        conn = getattr(self, "_conn", None)
        sent = getattr(conn, "_sequence", None)
        try:
            return step(self, *args, **kwargs)
        except Exception:
            raise
        except BaseException:
            if conn is not None and conn._sequence != sent:
                conn._needs_reset = True
            raise

    return wrapper


class _Lease:
    """Keeps one iceoryx2 response (and so its shared memory) alive while numpy views use it."""

    __slots__ = ("response", "__weakref__")

    def __init__(self, response: Any) -> None:
        self.response = response


class Reply:
    """Views into one reply buffer. Valid until the next request unless ``lease`` is kept."""

    __slots__ = ("frames", "records", "final_frames", "final_records", "flags", "lease")

    def __init__(self, frames, records, final_frames, final_records, flags, lease) -> None:
        self.frames = frames
        self.records = records
        self.final_frames = final_frames
        self.final_records = final_records
        self.flags = flags
        self.lease = lease


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _blob_bytes(blob: Any, where: int) -> bytes:
    """A snapshot as bytes (bytes, bytearray or memoryview); anything else is the caller's
    mistake."""
    if not isinstance(blob, (bytes, bytearray, memoryview)):
        raise TypeError(
            f"state {where} must be the bytes get_state() returned, got {type(blob).__name__}"
        )
    return bytes(blob)


def _does_not_exist(e: Exception) -> bool:
    return "DoesNotExist" in str(e) or "DoesNotExist" in repr(e)


class Connection:
    """A client of one server instance.

    Args:
        name: the server instance's ``--name``.
        proc: the server's ``Popen`` when this client started it (its exit is then detected at
        once).
        spin_us: busy-poll this long for a reply before blocking.
        connect_timeout: seconds to wait for the server's services to appear.
    """

    def __init__(
        self, name: str, proc: Any = None, spin_us: int = 0, connect_timeout: float = 20.0
    ) -> None:
        self.name = name
        self.proc = proc
        #: whether closing this connection stops the server (False when attached to one)
        self.owns_server = True
        self.spin_s = max(0, int(spin_us)) / 1e6
        self.closed = False
        self._owner_pid = os.getpid()
        self._forked_from: int | None = None
        self._sequence = 0
        self._state_sequence = 0
        self._leases: list[weakref.ref[_Lease]] = []
        self._views_cache: dict[int, tuple] = {}
        self._cmd_cache: dict[int, np.ndarray] = {}
        #: A sent request whose reply was never taken (its wait was interrupted).
        self._unanswered: Any = None
        self._keep_reply = False
        #: The server executed a request whose reply the caller never saw: only a reset may follow.
        self._needs_reset = False
        self.names = P.service_names(name)
        try:
            self._node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(f"{self.names['client_node_prefix']}{os.getpid()}"))
                .config(iceoryx2_config())
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
            _LIVE.add(self)
            self._open_services(connect_timeout)
            self.hello = self._handshake()
            self.server_pid = int(self.hello["server_pid"])
            self._setup_step()
        except BaseException:
            self.proc = None  # a server that failed to connect is its starter's to stop and report
            self.close(shutdown=False)
            raise

    # -- set-up ------------------------------------------------------------------------------
    def _open_services(self, connect_timeout: float) -> None:
        """Waits for the server's services (they appear once it is up), then opens the events."""
        if self.proc is None:
            foreign = other_users_server(self.name)
            if foreign:
                raise PermissionError(foreign)
        deadline = time.monotonic() + connect_timeout
        while True:
            self._check_server(starting=True)
            try:
                self._hello_service = (
                    self._node.service_builder(iox2.ServiceName.new(self.names["hello"]))
                    .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_uint8])
                    .open()
                )
                self._to_server = (
                    self._node.service_builder(iox2.ServiceName.new(self.names["to_server"]))
                    .event()
                    .open()
                )
                self._to_client = (
                    self._node.service_builder(iox2.ServiceName.new(self.names["to_client"]))
                    .event()
                    .open()
                )
                break
            except Exception as e:
                if not _does_not_exist(e):
                    raise
                if time.monotonic() > deadline:
                    why = other_users_server(self.name) if self.proc is None else None
                    if why:
                        raise PermissionError(why) from None
                    raise TimeoutError(
                        f"no linefollow server named {self.name!r} appeared within "
                        f"{connect_timeout} s ({e})"
                    ) from None
                time.sleep(0.005)
        self._notifier = self._to_server.notifier_builder().create()
        try:
            self._listener = self._to_client.listener_builder().create()
        except iox2.ListenerCreateError as e:
            raise ServerBusyError(self._busy_message(e)) from None
        self._ev_data = iox2.EventId.new(P.EVENT_DATA)
        self._ev_hello = iox2.EventId.new(P.EVENT_HELLO)
        self._ev_state = iox2.EventId.new(P.EVENT_STATE)

    def _busy_message(self, e: Exception) -> str:
        return (
            f"the linefollow server {self.name!r} already serves another client ({e}); a server "
            "serves one client at a "
            "time: close that env first, or start a server of your own (leave out server_name)"
        )

    def _handshake(self) -> dict:
        client = (
            self._hello_service.client_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .create()
        )
        try:
            doc = json.dumps(
                {
                    "protocol_version": P.PROTOCOL_VERSION,
                    "client_pid": os.getpid(),
                    "client": "linefollow (python)",
                }
            ).encode()
            request = client.loan_slice_uninit(len(doc))
            ctypes.memmove(request.payload_ptr, doc, len(doc))
            pending = request.assume_init().send()
            try:
                self._notifier.notify_with_custom_event_id(self._ev_hello)
                response = self._wait(pending, deadline=time.monotonic() + 20.0)
                text = ctypes.string_at(response.payload_ptr, response.payload().len()).decode(
                    "utf-8"
                )
                response.delete()
            finally:
                pending.delete()
        finally:
            client.delete()
        return self._check_hello(json.loads(text))

    def _check_hello(self, reply: dict) -> dict:
        server_version = reply.get("protocol_version")
        if not reply.get("ok"):
            error = reply.get("error", "refused")
            if server_version != P.PROTOCOL_VERSION:
                raise ProtocolMismatchError(
                    f"server {self.name!r} speaks protocol version {server_version}, this client "
                    f"speaks protocol version {P.PROTOCOL_VERSION}: {error}"
                )
            raise ServerError(f"server {self.name!r} refused the connection: {error}")
        if server_version != P.PROTOCOL_VERSION:
            raise ProtocolMismatchError(
                f"server {self.name!r} speaks protocol version {server_version}, this client "
                f"speaks protocol version {P.PROTOCOL_VERSION}"
            )
        sizes = reply["sizes"]
        for key, size in P.SIZES.items():
            if sizes.get(key) != size:
                raise ProtocolMismatchError(
                    f"layout mismatch for {key}: server {sizes.get(key)} bytes, client {size} bytes"
                )
        # The ctypes mirror's constants must be the server's (protocol/src/messages.rs is the
        # source).
        for key, value in reply.get("constants", {}).items():
            if getattr(P, key, None) != value:
                raise ProtocolMismatchError(
                    f"wire constant {key}: server {value}, client {getattr(P, key, None)}"
                )
        return reply

    def _setup_step(self) -> None:
        h = self.hello
        lay = h["layout"]
        self.layout = lay
        self.num_envs = n = int(h["num_envs"])
        self.width, self.height = int(lay["width"]), int(lay["height"])
        self.frame_len = int(lay["frame_len"])
        self.record_dtype = P.struct_dtype(h["record_fields"], int(lay["record_size"]))
        self.command_dtype = P.struct_dtype(h["command_fields"], int(h["sizes"]["env_command"]))
        self.config = h["config"]
        self.max_borrowed = int(h.get("max_borrowed_replies", 4))
        self._step_service = (
            self._node.service_builder(iox2.ServiceName.new(self.names["step"]))
            .request_response(iox2.Slice[P.EnvCommandSlot], iox2.Slice[P.ReplyWord])
            .request_header(P.RequestHeader)
            .response_header(P.ResponseHeader)
            .open()
        )
        self._state_service = (
            self._node.service_builder(iox2.ServiceName.new(self.names["state"]))
            .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_uint8])
            .request_header(P.StateRequestHeader)
            .response_header(P.ResponseHeader)
            .open()
        )
        self.state_entry_dtype = P.struct_dtype(
            h["state_entry_fields"], int(h["sizes"]["state_entry"])
        )
        try:
            self._client = (
                self._step_service.client_builder()
                .initial_max_slice_len(n)
                .allocation_strategy(iox2.AllocationStrategy.Static)
                .create()
            )
            self._state_client = (
                self._state_service.client_builder()
                .initial_max_slice_len(1 << 16)
                .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
                .create()
            )
        except iox2.ClientCreateError as e:
            raise ServerBusyError(self._busy_message(e)) from None

    # -- liveness ----------------------------------------------------------------------------
    def server_alive(self) -> bool:
        if self.proc is not None:
            return child_running(self.proc)
        pid = getattr(self, "server_pid", None)
        return pid is None or process_alive(pid)

    def _check_server(self, starting: bool = False) -> None:
        if self.server_alive():
            return
        detail = ""
        if self.proc is not None:
            reap_child(self.proc, grace_s=0.0)  # dead already: collects its exit status
            log = server_log(self.proc)
            detail = f" (exit status {self.proc.returncode}{'; it said: ' + log if log else ''})"
        what = "failed to start" if starting else "died"
        raise ServerDiedError(f"the linefollow server {self.name!r} {what}{detail}")

    def _check_usable(self) -> None:
        if self._forked_from is not None or os.getpid() != self._owner_pid:
            raise RuntimeError(
                f"this linefollow environment belongs to process {self._owner_pid}; this process "
                f"({os.getpid()}) "
                "inherited it through fork() and cannot use it (its shared-memory ports are the "
                "parent's): "
                "create a new environment in this process (or use the 'spawn'/'forkserver' start "
                "method)"
            )
        if self.closed:
            raise RuntimeError("this linefollow environment is closed")

    def _listen(self) -> None:
        """One wait slice. Ctrl-C interrupts the wait: return, so that Python's own handler raises
        KeyboardInterrupt at once (iceoryx2 would report it as ``ListenerWaitError:
        InterruptSignal``)."""
        try:
            self._listener.timed_wait(_WAIT_SLICE)
        except iox2.ListenerWaitError as e:
            if "Interrupt" not in str(e) and "Interrupt" not in repr(e):
                raise

    def _wait(self, pending: Any, deadline: float | None = None) -> Any:
        response = pending.receive()
        if response is not None:
            return response
        if self.spin_s:
            until = time.perf_counter() + self.spin_s
            while time.perf_counter() < until:
                response = pending.receive()
                if response is not None:
                    return response
        while True:
            self._listen()
            response = pending.receive()
            if response is not None:
                return response
            self._check_server()
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"the linefollow server {self.name!r} did not answer")

    def _settle_interrupted(self) -> None:
        """Waits briefly for the reply of an interrupted request and drops it, so the wire is in
        step again. The interrupt may have landed just after that reply was taken off the wire:
        then nothing more comes, and a late reply would be told apart by its sequence number."""
        pending, self._unanswered = self._unanswered, None
        if pending is None:
            return
        self._needs_reset = True
        try:
            self._wait(pending, deadline=time.monotonic() + _SETTLE_S).delete()
        except TimeoutError:
            pass
        except ServerDiedError:
            pending.delete()
            raise
        except BaseException:
            self._unanswered = pending  # interrupted again: still unanswered
            raise
        pending.delete()

    # -- requests ----------------------------------------------------------------------------
    def _commands_view(self, ptr: int) -> np.ndarray:
        view = self._cmd_cache.get(ptr)
        if view is None:
            size = self.command_dtype.itemsize * self.num_envs
            block: Any = (ctypes.c_uint8 * size).from_address(ptr)
            view = np.frombuffer(
                block,
                dtype=self.command_dtype,
                count=self.num_envs,
            )
            self._cmd_cache[ptr] = view
        return view

    def _reply_views(self, ptr: int, lease: _Lease | None) -> tuple[Any, Any, Any, Any, Any]:
        if lease is None:
            cached = self._views_cache.get(ptr)
            if cached is not None:
                return cached
        lay, n, h, w = self.layout, self.num_envs, self.height, self.width
        buf: Any = (ctypes.c_uint8 * int(lay["total_bytes"])).from_address(ptr)
        if lease is not None:
            buf._iox2_lease = lease  # the views' base chain keeps the response alive
        raw = np.frombuffer(buf, dtype=np.uint8)
        raw.flags.writeable = False
        fl = self.frame_len
        rs = int(lay["record_size"])
        frames = raw[lay["frames_offset"] : lay["frames_offset"] + n * fl].reshape(n, h, w, 1)
        records = raw[lay["records_offset"] : lay["records_offset"] + n * rs].view(
            self.record_dtype
        )
        final_frames = raw[
            lay["final_frames_offset"] : lay["final_frames_offset"] + n * fl
        ].reshape(n, h, w, 1)
        final_records = raw[
            lay["final_records_offset"] : lay["final_records_offset"] + n * rs
        ].view(self.record_dtype)
        flags = raw[lay["flags_offset"] : lay["flags_offset"] + n]
        views = (
            _readonly(frames),
            _readonly(records),
            _readonly(final_frames),
            _readonly(final_records),
            _readonly(flags),
        )
        if lease is None:
            if len(self._views_cache) > 64:
                self._views_cache.clear()
            self._views_cache[ptr] = views
        return views

    def _send(self, fill: Callable[[np.ndarray], None], command: int, autoreset_mode: int) -> Any:
        """Loans, fills and sends one request; returns its pending response."""
        request = self._client.loan_slice_uninit(self.num_envs)
        try:
            cmds = self._commands_view(request.payload_ptr)
            fill(cmds)
            if (
                self._needs_reset
                and command == P.CMD_APPLY
                and not (cmds["op"] == P.OP_RESET).all()
            ):
                raise StepInterruptedError(
                    "the previous step was interrupted (KeyboardInterrupt) after its request was "
                    "sent: the server "
                    "executed it but its result was never returned, so continuing would silently "
                    "skip a transition. "
                    "Call reset() before stepping again."
                )
            header = P.RequestHeader.from_address(request.user_header_ptr)
            self._sequence += 1
            header.protocol_version = P.PROTOCOL_VERSION
            header.command = command
            header.autoreset_mode = autoreset_mode
            header.num_envs = self.num_envs
            header.sequence = self._sequence
        except BaseException:
            request.delete()
            raise
        pending = request.assume_init().send()
        try:
            self._notifier.notify_with_custom_event_id(self._ev_data)
        except BaseException:
            self._unanswered = pending
            raise
        return pending

    def _receive(self, pending: Any, deadline: float | None = None) -> Any:
        """Waits for the reply to the request just sent (``self._sequence``) and releases the
        pending response; an interrupted wait keeps it for ``_settle_interrupted``. A reply that
        carries another sequence number answers an earlier, interrupted request: dropped."""
        try:
            while True:
                response = self._wait(pending, deadline)
                if (
                    P.ResponseHeader.from_address(response.user_header_ptr).sequence
                    == self._sequence
                ):
                    break
                response.delete()
        except (ServerDiedError, TimeoutError):
            pending.delete()
            raise
        except BaseException:  # KeyboardInterrupt (or anything else) while the server works on it
            self._unanswered = pending
            raise
        pending.delete()
        return response

    def request(
        self, fill: Callable[[np.ndarray], None], autoreset_mode: int, keep: bool = False
    ) -> Reply:
        """Sends one request whose per-env commands ``fill`` writes, and returns the reply's views.

        With ``keep=False`` the views are valid until the next request (the response is released
        now, the buffer stays mapped). With ``keep=True`` the views' base holds the response, so
        they stay valid while referenced; at most ``max_borrowed - 1`` such replies may be alive.
        """
        self.begin_request(fill, autoreset_mode, keep)
        return self.end_request()

    def begin_request(
        self, fill: Callable[[np.ndarray], None], autoreset_mode: int, keep: bool = False
    ) -> None:
        """:meth:`request`'s first half: sends the request and returns at once, so a caller with
        several servers can keep them all busy; :meth:`end_request` waits for the reply. Until
        then the request is the connection's unanswered one: a request begun and never ended is
        settled by the next (and the env must then be reset, as after an interrupted step)."""
        self._check_usable()
        if keep:
            self._leases = [r for r in self._leases if r() is not None]
            if len(self._leases) >= self.max_borrowed - 1:
                raise RuntimeError(
                    f"{len(self._leases)} observations returned with copy=False are still "
                    "referenced; they pin "
                    f"shared-memory buffers (at most {self.max_borrowed - 1}). Copy what you keep "
                    "(np.array(obs)) "
                    "or use copy=True."
                )
        self._check_server()
        self._settle_interrupted()
        self._unanswered = self._send(fill, P.CMD_APPLY, autoreset_mode)
        self._keep_reply = keep

    def end_request(self) -> Reply:
        """:meth:`request`'s second half: waits for the reply of the request :meth:`begin_request`
        sent."""
        pending, self._unanswered = self._unanswered, None
        if pending is None:
            raise RuntimeError("end_request() without a request begun")
        response = self._receive(pending)
        rh = P.ResponseHeader.from_address(response.user_header_ptr)
        if rh.status != P.STATUS_OK:
            msg = bytes(rh.message[: rh.message_len]).decode("utf-8", "replace")
            response.delete()
            raise ServerError(msg)
        self._needs_reset = False
        lease = None
        if self._keep_reply:
            lease = _Lease(response)
            self._leases.append(weakref.ref(lease))
        views = self._reply_views(response.payload_ptr, lease)
        if not self._keep_reply:
            # The buffer stays mapped (the client port holds the segment); the server may reuse it.
            response.delete()
        return Reply(*views, lease)

    # -- state snapshots -----------------------------------------------------------------------
    def get_states(self, envs: list[int]) -> list[bytes]:
        """The opaque state snapshot of each env in ``envs``, made by the server."""
        entries = np.zeros(len(envs), dtype=self.state_entry_dtype)
        entries["env"] = envs
        payload = self._state_request(P.CMD_GET_STATE, entries, b"")
        got = np.frombuffer(payload, dtype=self.state_entry_dtype, count=len(envs))
        ends = np.cumsum(got["len"].astype(np.int64)) + got.nbytes
        return [payload[int(end - size) : int(end)] for end, size in zip(ends, got["len"])]

    def set_states(self, pairs: list[tuple]) -> None:
        """Restores env i from its blob for each ``(i, blob)``: all or nothing
        (:class:`SnapshotError`)."""
        pairs = [(i, _blob_bytes(blob, where)) for where, (i, blob) in enumerate(pairs)]
        entries = np.zeros(len(pairs), dtype=self.state_entry_dtype)
        entries["env"] = [i for i, _ in pairs]
        entries["len"] = [len(b) for _, b in pairs]
        self._state_request(P.CMD_SET_STATE, entries, b"".join(b for _, b in pairs))
        if len(pairs) == self.num_envs:
            self._needs_reset = (
                False  # every env is in a state its caller holds: nothing was skipped
            )

    def render(
        self, env: int, width: int, framing: int, seed: int | None, record: bytes, frame: bytes
    ) -> np.ndarray:
        """The server's picture of env ``env`` (``(H, W, 3) uint8``, a fresh array), drawn from
        its state and the ``record`` and ``frame`` bytes this client holds for it."""
        req = P.RenderRequest(
            env=env, width=width, framing=framing, has_seed=seed is not None, seed=seed or 0
        )
        data = self._state_request(
            P.CMD_RENDER,
            np.zeros(0, dtype=self.state_entry_dtype),
            bytes(req) + record + frame,
            refused=ServerError,
        )
        w, h = (int(x) for x in np.frombuffer(data, "<u4", count=2))
        return np.frombuffer(bytearray(data[8:]), np.uint8).reshape(h, w, 3)

    def _state_request(
        self,
        command: int,
        entries: np.ndarray,
        blobs: bytes,
        refused: type[Exception] = SnapshotError,
    ) -> bytes:
        """Sends one state request and returns its reply's payload (raises ``refused`` with the
        server's reason on a refusal)."""
        self._check_usable()
        self._check_server()
        payload = entries.tobytes() + blobs
        request = self._state_client.loan_slice_uninit(len(payload))
        try:
            ctypes.memmove(request.payload_ptr, payload, len(payload))
            header = P.StateRequestHeader.from_address(request.user_header_ptr)
            self._state_sequence += 1
            header.protocol_version = P.PROTOCOL_VERSION
            header.command = command
            header.num_envs = self.num_envs
            header.count = len(entries)
            header.sequence = self._state_sequence
        except BaseException:
            request.delete()
            raise
        pending = request.assume_init().send()
        try:
            self._notifier.notify_with_custom_event_id(self._ev_state)
            response = self._wait(pending)
            rh = P.ResponseHeader.from_address(response.user_header_ptr)
            status = rh.status
            data = ctypes.string_at(response.payload_ptr, response.payload().len())
            response.delete()
        finally:
            pending.delete()
        if status != P.STATUS_OK:
            raise refused(data.decode("utf-8", "replace"))
        return data

    def close(self, shutdown: bool = True) -> None:
        """Asks an owned server to exit (``shutdown``), then releases every port. Idempotent.

        In a process that inherited this connection through fork() nothing is sent or dropped
        (the iceoryx2 objects are the parent's): the connection is only marked closed.
        """
        if self.closed:
            return
        self.closed = True
        _LIVE.discard(self)
        if self._forked_from is not None or os.getpid() != self._owner_pid:
            return
        try:
            if shutdown and "_client" in self.__dict__ and self.server_alive():
                self._ask_server_to_exit()
        finally:
            self._release()

    def _ask_server_to_exit(self) -> None:
        if (
            self._unanswered is not None
        ):  # its reply is not wanted any more (a late one is told apart)
            self._unanswered.delete()
            self._unanswered = None
        try:
            pending = self._send(
                lambda cmds: cmds.__setitem__("op", P.OP_KEEP), P.CMD_CLOSE, P.AUTORESET_DISABLED
            )
            self._receive(pending, deadline=time.monotonic() + 2.0).delete()
        except Exception:
            # The close request did not go through (the server died, or a request lost to an
            # interrupt still holds the one request slot): stop a server of our own by signal.
            if self.proc is not None and child_running(self.proc):
                self.proc.terminate()

    def _release(self) -> None:
        """Drops ports, services and the node in that order, and cleans up after a dead server."""
        self._views_cache.clear()
        self._cmd_cache.clear()
        if self._unanswered is not None:
            self._unanswered.delete()
            self._unanswered = None
        pinned = any(r() is not None for r in self._leases)
        node = self.__dict__.get("_node")
        for attr in _IOX2_ATTRS:
            obj = self.__dict__.pop(attr, None)
            # A reply still referenced by a copy=False view reads the client's mapping of the
            # server's segment: then the client port is left to the last view to free (dropping
            # it here would unmap memory that a numpy array still points into).
            if obj is not None and hasattr(obj, "delete") and not (attr == "_client" and pinned):
                obj.delete()
            if attr == "_node" and node is not None:
                # A server killed with SIGKILL leaves its files: remove them now, not at the next
                # start.
                node.try_cleanup_dead_nodes()
        del node
        gc.collect()
        if self.proc is not None:
            reap_child(self.proc, grace_s=3.0)
            release_log(self.proc)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
