"""A raw iceoryx2 client that sends malformed requests to a ``sim-server serve``.

It speaks to the services with the iceoryx2 package directly (not through ``linefollow``'s
client): random header bytes, unknown commands, ops and autoreset modes, wrong env and slot
counts, wrong protocol versions, NaN/inf actions, handshakes that are not JSON, step requests
before any handshake, and replies that are never read. Every request must be answered (an error
for the malformed ones) and the server must stay up. Used by tests/test_reliability.py (a few
hundred requests) and scripts/fuzz_wire.py (as many as asked for).
"""

from __future__ import annotations

import ctypes
import json
import random
import struct
import time
from typing import Any

import iceoryx2 as iox2
from linefollow import _protocol as P
from linefollow._client import iceoryx2_config

#: Slots beyond N that a request may carry (the wrong-count cases).
EXTRA_SLOTS = 8


class RawClient:
    """The step and hello services of one server, opened without any handshake."""

    def __init__(self, name: str, num_envs: int) -> None:
        self.n = num_envs
        names = P.service_names(name)
        self.node = (
            iox2.NodeBuilder.new()
            .config(iceoryx2_config())
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        svc = lambda key: iox2.ServiceName.new(names[key])  # noqa: E731
        self.step_service = (
            self.node.service_builder(svc("step"))
            .request_response(iox2.Slice[P.EnvCommandSlot], iox2.Slice[P.ReplyWord])
            .request_header(P.RequestHeader)
            .response_header(P.ResponseHeader)
            .open()
        )
        self.client = (
            self.step_service.client_builder()
            .initial_max_slice_len(num_envs + EXTRA_SLOTS)
            .allocation_strategy(iox2.AllocationStrategy.Static)
            .create()
        )
        self.hello_service = (
            self.node.service_builder(svc("hello"))
            .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_uint8])
            .open()
        )
        self.hello = (
            self.hello_service.client_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .create()
        )
        self.to_server = self.node.service_builder(svc("to_server")).event().open()
        self.notifier = self.to_server.notifier_builder().create()
        self.unread: Any = None

    def _notify(self, event: int) -> None:
        self.notifier.notify_with_custom_event_id(iox2.EventId.new(event))

    def step(self, slots: int, header: bytes, payload: bytes, read: bool = True) -> Any:
        """Sends one step request of raw bytes; returns (status, message) or None when not read."""
        self.drop_unread()
        request = self.client.loan_slice_uninit(slots)
        ctypes.memmove(request.user_header_ptr, header, ctypes.sizeof(P.RequestHeader))
        ctypes.memmove(request.payload_ptr, payload, len(payload))
        pending = request.assume_init().send()
        self._notify(P.EVENT_DATA)
        if not read:
            self.unread = pending
            return None
        try:
            response = self._wait(pending)
            rh = P.ResponseHeader.from_address(response.user_header_ptr)
            answer = (rh.status, bytes(rh.message[: rh.message_len]).decode("utf-8", "replace"))
            response.delete()
            return answer
        finally:
            pending.delete()

    def handshake(self, doc: bytes) -> dict[str, Any]:
        request = self.hello.loan_slice_uninit(len(doc))
        ctypes.memmove(request.payload_ptr, doc, len(doc))
        pending = request.assume_init().send()
        self._notify(P.EVENT_HELLO)
        try:
            response = self._wait(pending)
            text = ctypes.string_at(response.payload_ptr, response.payload().len()).decode("utf-8")
            response.delete()
            return json.loads(text)
        finally:
            pending.delete()

    def drop_unread(self) -> None:
        """A reply that was never read: drop its pending response without receiving."""
        if self.unread is not None:
            self.unread.delete()
            self.unread = None

    @staticmethod
    def _wait(pending: Any, timeout: float = 2.0) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            response = pending.receive()
            if response is not None:
                return response
            time.sleep(0.0002)
        raise TimeoutError(f"no reply within {timeout} s")

    def close(self) -> None:
        self.drop_unread()
        for port in (self.notifier, self.hello, self.client):
            port.delete()
        del self.to_server, self.hello_service, self.step_service, self.node


def _header(version: int, command: int, mode: int, num_envs: int, sequence: int = 0) -> bytes:
    return struct.pack("<IIIIQ", version, command, mode, num_envs, sequence)


#: One env's command slot, from the client's ctypes mirror of ``EnvCommandSlot`` (no layout typed
#: here).
SLOT_SIZE = ctypes.sizeof(P.EnvCommandSlot)


def _slots(
    rng: random.Random,
    n: int,
    op: int = P.OP_STEP,
    omega: float = 0.0,
    v: float = 0.0,
    use_v: int = 0,
) -> bytes:
    out = b""
    for _ in range(n):
        slot = P.EnvCommandSlot(
            omega=omega,
            v=v,
            seed=rng.getrandbits(64),
            op=op,
            has_seed=rng.getrandbits(1),
            use_v=use_v,
        )
        out += bytes(slot)
    return out


def fuzz(name: str, num_envs: int, requests: int, seed: int = 0) -> dict[str, Any]:
    """Sends ``requests`` malformed requests; returns the counts per case and every problem."""
    rng = random.Random(seed)
    raw = RawClient(name, num_envs)
    n, v = num_envs, P.PROTOCOL_VERSION
    ok_header = lambda: _header(v, P.CMD_APPLY, P.AUTORESET_DISABLED, n)  # noqa: E731

    def random_header() -> bytes:
        while True:
            h = bytes(rng.getrandbits(8) for _ in range(ctypes.sizeof(P.RequestHeader)))
            if struct.unpack_from("<I", h, 4)[0] != P.CMD_CLOSE:  # a real close would be obeyed
                return h

    cases = {
        "random header bytes": lambda: (
            n,
            random_header(),
            bytes(rng.getrandbits(8) for _ in range(n * SLOT_SIZE)),
            True,
        ),
        "unknown command": lambda: (
            n,
            _header(v, rng.choice([0, 3, 7, 2**32 - 1]), 2, n),
            _slots(rng, n),
            True,
        ),
        "unknown op": lambda: (n, ok_header(), _slots(rng, n, op=rng.choice([3, 9, 255])), True),
        "unknown autoreset mode": lambda: (
            n,
            _header(v, P.CMD_APPLY, rng.choice([3, 99, 2**31]), n),
            _slots(rng, n),
            True,
        ),
        "wrong env count in the header": lambda: (
            n,
            _header(v, P.CMD_APPLY, 2, rng.choice([0, n + 1, n + 7, 2**32 - 1])),
            _slots(rng, n),
            True,
        ),
        "wrong number of slots": lambda: (
            m := rng.choice([k for k in range(0, n + EXTRA_SLOTS + 1) if k != n]),
            _header(v, P.CMD_APPLY, 2, n),
            _slots(rng, m),
            True,
        ),
        "wrong protocol version": lambda: (
            n,
            _header(rng.choice([0, v + 1, 999]), P.CMD_APPLY, 2, n),
            _slots(rng, n),
            True,
        ),
        "NaN/inf omega": lambda: (
            n,
            ok_header(),
            _slots(rng, n, omega=rng.choice([float("nan"), float("inf"), -float("inf")])),
            True,
        ),
        "NaN/inf/huge speed": lambda: (
            n,
            ok_header(),
            _slots(rng, n, v=rng.choice([float("nan"), float("inf"), 1e300]), use_v=1),
            True,
        ),
    }
    result: dict[str, Any] = {"requests": 0, "answered_with_error": 0, "cases": {}, "problems": []}
    problems: list[str] = result["problems"]
    # A step request before any handshake, and a valid one, are answered like any other.
    status, msg = raw.step(n, _header(v, P.CMD_APPLY, 2, n), _slots(rng, n, op=P.OP_RESET))
    if status != P.STATUS_OK:
        problems.append(f"a valid reset before the handshake was refused: {msg}")
    names = list(cases)
    for i in range(requests):
        case = (
            names[i % len(names)]
            if i < len(names)
            else rng.choice(names + ["bad handshake", "reply never read"])
        )
        result["cases"][case] = result["cases"].get(case, 0) + 1
        result["requests"] += 1
        try:
            if case == "bad handshake":
                doc = rng.choice(
                    [
                        b"\xff\xfe",
                        b"{",
                        b"[]",
                        json.dumps({"protocol_version": 999}).encode(),
                        bytes(rng.getrandbits(8) for _ in range(64)),
                    ]
                )
                answer = raw.handshake(doc)
                if answer.get("ok") is not False or not answer.get("error"):
                    problems.append(f"{case}: answered {answer}")
                else:
                    result["answered_with_error"] += 1
                continue
            if case == "reply never read":
                raw.step(n, ok_header(), _slots(rng, n), read=False)
                continue
            slots, header, payload, must_fail = cases[case]()
            status, msg = raw.step(slots, header, payload)
            if must_fail and (status != P.STATUS_ERROR or not msg):
                problems.append(f"{case}: status {status}, message {msg!r}")
            elif status == P.STATUS_ERROR:
                result["answered_with_error"] += 1
        except Exception as e:  # noqa: BLE001 - a hang or a broken link is the finding
            problems.append(f"{case}: {type(e).__name__}: {e}")
            if len(problems) > 20:
                break
    raw.close()
    return result
