"""The lockstep connection to one ``sim-server serve`` instance over iceoryx2.

One request per call: the client loans a request (``RequestHeader`` + one ``EnvCommandSlot`` per
env), fills it through a numpy view, sends it, notifies the server, and waits for the single reply
buffer (frames, records, final frames/records, flags) in short slices, checking between slices
that the server process is alive: a dead server raises :class:`ServerDiedError` within a second.
"""

from __future__ import annotations

import atexit
import ctypes
import gc
import json
import os
import time
import weakref
from typing import Any, Callable, Dict, List, Optional

import numpy as np

import iceoryx2 as iox2

from . import _protocol as P
from ._server import process_alive, server_log


class ServerDiedError(RuntimeError):
    """The simulation server exited or was killed."""


class ProtocolMismatchError(RuntimeError):
    """Client and server speak different protocol versions (the message names both)."""


class ServerError(RuntimeError):
    """The server refused a request (the message says why; nothing was changed)."""


if "IOX2_LOG_LEVEL" not in os.environ:
    iox2.set_log_level(iox2.LogLevel.Error)

_WAIT_SLICE = iox2.Duration.from_millis(20)
_LIVE: "weakref.WeakSet[Connection]" = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for conn in list(_LIVE):
        try:
            conn.close()
        except Exception:
            pass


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


class Connection:
    """A client of one server instance.

    Args:
        name: the server instance's ``--name``.
        proc: the server's ``Popen`` when this client started it (its exit is then detected at once).
        spin_us: busy-poll this long for a reply before blocking.
        connect_timeout: seconds to wait for the server's services to appear.
    """

    def __init__(self, name: str, proc: Any = None, spin_us: int = 0, connect_timeout: float = 20.0) -> None:
        self.name = name
        self.proc = proc
        self.spin_s = max(0, int(spin_us)) / 1e6
        self.closed = False
        self._sequence = 0
        self._leases: List["weakref.ref[_Lease]"] = []
        self._views_cache: Dict[int, tuple] = {}
        self._cmd_cache: Dict[int, np.ndarray] = {}
        names = P.service_names(name)
        self.names = names
        self._node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"linefollow-client/{name}/{os.getpid()}"))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        _LIVE.add(self)
        deadline = time.monotonic() + connect_timeout
        while True:
            self._check_server(starting=True)
            try:
                self._open_events(names)
                hello = (
                    self._node.service_builder(iox2.ServiceName.new(names["hello"]))
                    .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_uint8])
                    .open()
                )
                break
            except Exception as e:  # the server is not up yet
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no linefollow server named {name!r} appeared within {connect_timeout} s ({e})") from None
                time.sleep(0.005)
        self.hello = self._handshake(hello)
        del hello
        self.server_pid = int(self.hello["server_pid"])
        self._setup_step(names)

    # -- set-up ------------------------------------------------------------------------------
    def _open_events(self, names: dict) -> None:
        to_server = self._node.service_builder(iox2.ServiceName.new(names["to_server"])).event().open()
        to_client = self._node.service_builder(iox2.ServiceName.new(names["to_client"])).event().open()
        self._notifier = to_server.notifier_builder().create()
        self._listener = to_client.listener_builder().create()
        self._ev_data = iox2.EventId.new(P.EVENT_DATA)
        self._ev_hello = iox2.EventId.new(P.EVENT_HELLO)

    def _handshake(self, hello_service: Any) -> dict:
        client = hello_service.client_builder().initial_max_slice_len(4096).allocation_strategy(iox2.AllocationStrategy.PowerOfTwo).create()
        doc = json.dumps({"protocol_version": P.PROTOCOL_VERSION, "client_pid": os.getpid(), "client": "linefollow (python)"}).encode()
        request = client.loan_slice_uninit(len(doc))
        ctypes.memmove(request.payload_ptr, doc, len(doc))
        pending = request.assume_init().send()
        self._notifier.notify_with_custom_event_id(self._ev_hello)
        response = self._wait(pending, deadline=time.monotonic() + 20.0)
        text = ctypes.string_at(response.payload_ptr, response.payload().len()).decode("utf-8")
        response.delete()
        pending.delete()
        client.delete()
        reply = json.loads(text)
        server_version = reply.get("protocol_version")
        if not reply.get("ok"):
            error = reply.get("error", "refused")
            if server_version != P.PROTOCOL_VERSION:
                raise ProtocolMismatchError(
                    f"server {self.name!r} speaks protocol version {server_version}, this client speaks protocol version {P.PROTOCOL_VERSION}: {error}"
                )
            raise ServerError(f"server {self.name!r} refused the connection: {error}")
        if server_version != P.PROTOCOL_VERSION:
            raise ProtocolMismatchError(f"server {self.name!r} speaks protocol version {server_version}, this client speaks protocol version {P.PROTOCOL_VERSION}")
        sizes = reply["sizes"]
        for key, size in P.SIZES.items():
            if sizes.get(key) != size:
                raise ProtocolMismatchError(f"layout mismatch for {key}: server {sizes.get(key)} bytes, client {size} bytes")
        # The ctypes mirror's constants must be the server's (protocol/src/messages.rs is the source).
        for key, value in reply.get("constants", {}).items():
            if getattr(P, key, None) != value:
                raise ProtocolMismatchError(f"wire constant {key}: server {value}, client {getattr(P, key, None)}")
        return reply

    def _setup_step(self, names: dict) -> None:
        h = self.hello
        lay = h["layout"]
        self.layout = lay
        self.num_envs = n = int(h["num_envs"])
        self.width, self.height = int(lay["width"]), int(lay["height"])
        self.frame_len = int(lay["frame_len"])
        self.record_dtype = P.record_dtype(h["record_fields"], int(lay["record_size"]))
        self.config = h["config"]
        self.max_borrowed = int(h.get("max_borrowed_replies", 4))
        step = (
            self._node.service_builder(iox2.ServiceName.new(names["step"]))
            .request_response(iox2.Slice[P.EnvCommandSlot], iox2.Slice[P.ReplyWord])
            .request_header(P.RequestHeader)
            .response_header(P.ResponseHeader)
            .open()
        )
        self._step_service = step
        self._client = step.client_builder().initial_max_slice_len(n).allocation_strategy(iox2.AllocationStrategy.Static).create()

    # -- liveness ----------------------------------------------------------------------------
    def server_alive(self) -> bool:
        if self.proc is not None:
            return self.proc.poll() is None
        pid = getattr(self, "server_pid", None)
        return pid is None or process_alive(pid)

    def _check_server(self, starting: bool = False) -> None:
        if self.server_alive():
            return
        detail = ""
        if self.proc is not None:
            log = server_log(self.proc)
            detail = f" (exit status {self.proc.returncode}{'; it said: ' + log if log else ''})"
        what = "failed to start" if starting else "died"
        raise ServerDiedError(f"the linefollow server {self.name!r} {what}{detail}")

    def _wait(self, pending: Any, deadline: Optional[float] = None) -> Any:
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
            self._listener.timed_wait(_WAIT_SLICE)
            response = pending.receive()
            if response is not None:
                return response
            self._check_server()
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"the linefollow server {self.name!r} did not answer")

    # -- requests ----------------------------------------------------------------------------
    def _commands_view(self, ptr: int) -> np.ndarray:
        view = self._cmd_cache.get(ptr)
        if view is None:
            buf = (ctypes.c_uint8 * (P.COMMAND_DTYPE.itemsize * self.num_envs)).from_address(ptr)
            view = np.frombuffer(buf, dtype=P.COMMAND_DTYPE, count=self.num_envs)
            self._cmd_cache[ptr] = view
        return view

    def _reply_views(self, ptr: int, lease: Optional[_Lease]) -> tuple:
        if lease is None:
            cached = self._views_cache.get(ptr)
            if cached is not None:
                return cached
        lay, n, h, w = self.layout, self.num_envs, self.height, self.width
        buf = (ctypes.c_uint8 * int(lay["total_bytes"])).from_address(ptr)
        if lease is not None:
            buf._iox2_lease = lease  # the views' base chain keeps the response alive
        raw = np.frombuffer(buf, dtype=np.uint8)
        raw.flags.writeable = False
        fl = self.frame_len
        rs = int(lay["record_size"])
        frames = raw[lay["frames_offset"] : lay["frames_offset"] + n * fl].reshape(n, h, w, 1)
        records = raw[lay["records_offset"] : lay["records_offset"] + n * rs].view(self.record_dtype)
        final_frames = raw[lay["final_frames_offset"] : lay["final_frames_offset"] + n * fl].reshape(n, h, w, 1)
        final_records = raw[lay["final_records_offset"] : lay["final_records_offset"] + n * rs].view(self.record_dtype)
        flags = raw[lay["flags_offset"] : lay["flags_offset"] + n]
        views = tuple(_readonly(v) for v in (frames, records, final_frames, final_records, flags))
        if lease is None:
            if len(self._views_cache) > 64:
                self._views_cache.clear()
            self._views_cache[ptr] = views
        return views

    def request(self, fill: Callable[[np.ndarray], None], autoreset_mode: int, keep: bool = False) -> Reply:
        """Sends one request whose per-env commands ``fill`` writes, and returns the reply's views.

        With ``keep=False`` the views are valid until the next request (the response is released
        now, the buffer stays mapped). With ``keep=True`` the views' base holds the response, so
        they stay valid while referenced; at most ``max_borrowed - 1`` such replies may be alive.
        """
        if self.closed:
            raise RuntimeError("this linefollow environment is closed")
        if keep:
            self._leases = [r for r in self._leases if r() is not None]
            if len(self._leases) >= self.max_borrowed - 1:
                raise RuntimeError(
                    f"{len(self._leases)} observations returned with copy=False are still referenced; they pin "
                    f"shared-memory buffers (at most {self.max_borrowed - 1}). Copy what you keep (np.array(obs)) "
                    "or use copy=True."
                )
        self._check_server()
        request = self._client.loan_slice_uninit(self.num_envs)
        cmds = self._commands_view(request.payload_ptr)
        fill(cmds)
        header = P.RequestHeader.from_address(request.user_header_ptr)
        self._sequence += 1
        header.protocol_version = P.PROTOCOL_VERSION
        header.command = P.CMD_APPLY
        header.autoreset_mode = autoreset_mode
        header.num_envs = self.num_envs
        header.sequence = self._sequence
        pending = request.assume_init().send()
        self._notifier.notify_with_custom_event_id(self._ev_data)
        response = self._wait(pending)
        pending.delete()
        rh = P.ResponseHeader.from_address(response.user_header_ptr)
        if rh.status != P.STATUS_OK:
            msg = bytes(rh.message[: rh.message_len]).decode("utf-8", "replace")
            response.delete()
            raise ServerError(msg)
        lease = None
        if keep:
            lease = _Lease(response)
            self._leases.append(weakref.ref(lease))
        views = self._reply_views(response.payload_ptr, lease)
        if not keep:
            # The buffer stays mapped (the client port holds the segment); the server may reuse it.
            response.delete()
        return Reply(*views, lease)

    def close(self, shutdown: bool = True) -> None:
        """Asks an owned server to exit (``shutdown``), then releases every port. Idempotent."""
        if self.closed:
            return
        self.closed = True
        _LIVE.discard(self)
        try:
            if shutdown and hasattr(self, "_client") and self.server_alive():
                request = self._client.loan_slice_uninit(self.num_envs)
                cmds = self._commands_view(request.payload_ptr)
                cmds["op"] = P.OP_KEEP
                header = P.RequestHeader.from_address(request.user_header_ptr)
                header.protocol_version = P.PROTOCOL_VERSION
                header.command = P.CMD_CLOSE
                header.num_envs = self.num_envs
                pending = request.assume_init().send()
                self._notifier.notify_with_custom_event_id(self._ev_data)
                try:
                    self._wait(pending, deadline=time.monotonic() + 2.0).delete()
                except (ServerDiedError, TimeoutError):
                    pass
                pending.delete()
        finally:
            self._views_cache.clear()
            self._cmd_cache.clear()
            pinned = any(r() is not None for r in self._leases)
            for attr in ("_listener", "_notifier", "_client", "_step_service"):
                port = self.__dict__.pop(attr, None)
                # Replies still referenced by copy=False views hold the client's memory: then the
                # client port is only dropped here and freed by the last view.
                if port is not None and hasattr(port, "delete") and not (attr == "_client" and pinned):
                    port.delete()
            self.__dict__.pop("_node", None)
            gc.collect()
            if self.proc is not None:
                try:
                    self.proc.wait(timeout=3.0)
                except Exception:
                    self.proc.kill()
                    self.proc.wait()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
