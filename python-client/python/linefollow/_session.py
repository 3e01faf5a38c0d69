"""Starting (or attaching to) a server and mapping actions to (ω, V)."""

from __future__ import annotations

import functools
import json
import math
import operator
import os
import secrets
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _protocol as P
from ._client import Connection
from ._server import find_server, reap_child, release_log, server_log, spawn_server
from .config import build_config, is_keyword, unknown_keywords_error
from .errors import ServerDiedError

_counter = 0


def open_connection(
    num_envs: int,
    owner: str,
    /,
    *,
    server_name: str | None = None,
    server_path: str | None = None,
    spin_us: int = 0,
    threads: int = 0,
    reference_k: float | str | None = "auto",
    connect_timeout: float = 20.0,
    **config_kwargs: Any,
) -> Connection:
    """Starts a server of ``num_envs`` envs (or attaches to ``server_name``) and connects; ``owner``
    (the env's class name) speaks in the errors for unknown keywords."""
    unknown = [k for k in config_kwargs if not is_keyword(k)]
    if unknown:
        raise unknown_keywords_error(owner, unknown)
    if server_name is not None:
        return attach(
            server_name,
            num_envs,
            spin_us=spin_us,
            connect_timeout=connect_timeout,
            config_kwargs=config_kwargs,
        )
    _check_num_envs(num_envs)
    return spawn(
        num_envs,
        server_path=server_path,
        spin_us=spin_us,
        threads=threads,
        reference_k=reference_k,
        connect_timeout=connect_timeout,
        config=build_config(config_kwargs, owner),
    )


def per_env_seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """One seed per env (``None``: the env's own stream): an int gives env i ``seed + i``, a
    sequence one per env. ValueError for a negative seed or a sequence of another length."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)):
        if seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed needs {n} entries (one per env), got {len(seeds)}")
    if any(s is not None and s < 0 for s in seeds):
        raise ValueError(f"seeds must be non-negative integers, got {seeds}")
    return seeds


def _check_num_envs(num_envs: Any) -> None:
    if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")


def attach(
    server_name: str,
    num_envs: int,
    *,
    spin_us: int,
    connect_timeout: float,
    config_kwargs: dict[str, Any],
) -> Connection:
    """Connects to a running server of this user, which keeps running after ``close()``."""
    # The env id's reward version (set by the registration) must match the server's.
    reward_version = config_kwargs.pop("reward_version", None)
    if config_kwargs:
        raise TypeError(
            f"server_name={server_name!r} attaches to a running server, whose configuration is "
            "fixed; "
            f"drop {sorted(config_kwargs)}"
        )
    conn = Connection(server_name, proc=None, spin_us=spin_us, connect_timeout=connect_timeout)
    if conn.num_envs != num_envs:
        n = conn.num_envs
        conn.close(shutdown=False)
        raise ValueError(f"server {server_name!r} serves {n} envs, {num_envs} were asked for")
    served = conn.config.get("reward", {}).get("version")
    if reward_version is not None and served != reward_version:
        conn.close(shutdown=False)
        raise ValueError(
            f"server {server_name!r} computes reward.version {served!r}, this env id asks for "
            f"{reward_version!r}"
        )
    conn.owns_server = False
    return conn


def _server_args(
    name: str,
    num_envs: int,
    threads: int,
    spin_us: int,
    config: dict[str, Any],
    reference_k: float | str | None,
) -> list[str]:
    args = [
        "--name",
        name,
        "--num-envs",
        str(int(num_envs)),
        "--threads",
        str(int(threads)),
        "--client-pid",
        str(os.getpid()),
        "--spin-us",
        str(int(spin_us)),
        "--config-json",
        json.dumps(config),
        "--quiet",
    ]
    if reference_k is None:
        args.append("--no-reference")
    elif reference_k != "auto":  # "auto": the server's default, 4·V0/H² as `sim-server run` uses
        args += ["--reference-k", repr(float(reference_k))]
    return args


def spawn(
    num_envs: int,
    *,
    server_path: str | None,
    spin_us: int,
    threads: int,
    reference_k: float | str | None,
    connect_timeout: float,
    config: dict[str, Any],
) -> Connection:
    """Starts a private server (a unique name, watching this process) and connects to it."""
    binary = find_server(server_path)
    global _counter
    _counter += 1
    name = f"lf-{os.getpid()}-{_counter}-{secrets.token_hex(3)}"
    proc = spawn_server(binary, _server_args(name, num_envs, threads, spin_us, config, reference_k))
    try:
        conn = Connection(name, proc=proc, spin_us=spin_us, connect_timeout=connect_timeout)
    except BaseException as e:
        reap_child(proc, grace_s=0.0)
        log = server_log(proc)
        release_log(proc)
        if isinstance(e, ServerDiedError) and log:
            # The server refused to start: most often a bad option, named by its field.
            raise ValueError(
                f"the linefollow server refused the options: {log.replace('error: ', '')}"
            ) from None
        raise
    conn.owns_server = True
    return conn


class ActionMap:
    """[-1, 1] actions → (ω, V, ψ): ω = a₀·max_omega; V = (a₁ + 1)/2·max_speed with
    ``control_speed``; with ``control_pan`` the last component is the camera pan to move to,
    ψ = a·(the pan joint's range)."""

    def __init__(
        self,
        config: dict[str, Any],
        control_speed: bool,
        max_omega: float,
        max_speed: float | None,
        control_pan: bool = False,
    ) -> None:
        if not (np.isfinite(max_omega) and max_omega > 0):
            raise ValueError(f"max_omega must be a positive number of rad/s, got {max_omega!r}")
        self.control_speed = bool(control_speed)
        self.max_omega = float(max_omega)
        self.max_speed = (
            float(max_speed) if max_speed is not None else 2.0 * abs(float(config["v0"]))
        )
        self.control_pan = bool(control_pan)
        self.max_pan = float(np.radians(config["camera"]["pan"]["range_deg"]))
        self.dim = 1 + self.control_speed + self.control_pan

    def check(self, actions: Any, num_envs: int, batched: bool) -> np.ndarray:
        """Validates and clips; returns float64 of shape (num_envs, dim)."""
        if isinstance(actions, (list, tuple)) or np.isscalar(actions):
            actions = np.asarray(actions)
        if not isinstance(actions, np.ndarray):
            raise TypeError(f"actions must be a numpy array, got {type(actions).__name__}")
        if actions.dtype.kind not in "fiu":
            raise TypeError(f"actions must have a real numeric dtype, got {actions.dtype}")
        want = (num_envs, self.dim) if batched else (self.dim,)
        a = actions
        if a.shape != want:
            if batched and self.dim == 1 and a.shape == (num_envs,):
                a = a.reshape(num_envs, 1)
            elif not batched and a.shape == () and self.dim == 1:
                a = a.reshape(1)
            else:
                raise ValueError(f"actions must have shape {want}, got {actions.shape}")
        a = np.asarray(a, dtype=np.float64).reshape(num_envs, self.dim)
        if not np.isfinite(a).all():
            i, j = np.argwhere(~np.isfinite(a))[0]
            where = f"env {i}, " if batched else ""
            raise ValueError(f"action is not finite ({where}component {j}: {a[i, j]})")
        # np.clip's own overhead is twice this on the few values of a step (the same results: no NaN
        # here).
        return np.minimum(np.maximum(a, -1.0), 1.0)

    def fill(self, cmds: np.ndarray, a: np.ndarray) -> None:
        cmds["op"] = P.OP_STEP
        cmds["omega"] = a[:, 0] * self.max_omega
        if self.control_speed:
            cmds["v"] = (a[:, 1] + 1.0) * 0.5 * self.max_speed
            cmds["use_v"] = 1
        else:
            cmds["use_v"] = 0
        if self.control_pan:
            cmds["pan"] = a[:, -1] * self.max_pan
            cmds["use_pan"] = 1
        else:
            cmds["use_pan"] = 0


#: Record fields that are not info: the step's own return values.
NOT_INFO = ("reward", "terminated", "truncated")
#: Record fields (0/1 bytes) that the info carries as bools: the line in the frame, and the
#: reason of a termination that is not a loss (P reached the end of an open track).
FLAG_INFO = ("line_visible", "end_of_track")


@functools.cache
def info_fields(dtype: np.dtype) -> tuple[str, ...]:
    """The record's fields that the info carries, in the record's order: every field of the
    handshake's table (the record's one field list, ``protocol/src/record.rs``) but the step's
    return values."""
    return tuple(k for k in dtype.names or () if k not in NOT_INFO)


@functools.cache
def vector_info_keys(dtype: np.dtype) -> tuple[tuple[str, str], ...]:
    """Record field → the vector env's info key. The episode counter is ``episode_index``:
    gymnasium reserves ``episode`` for RecordEpisodeStatistics (and CleanRL-style
    ``info["episode"]["r"]``)."""
    return tuple((k, "episode_index" if k == "episode" else k) for k in info_fields(dtype))


@functools.cache
def single_info_fields(dtype: np.dtype) -> tuple[str, ...]:
    """The single env's info fields: no episode counter (gymnasium wants equal infos for equal
    seeds)."""
    return tuple(k for k in info_fields(dtype) if k != "episode")


#: Info fields that do not always exist, each with the boolean info key that says whether it does
#: (the same key for the reference law's three): Z at the reference horizon (not when the horizon
#: misses the line), the laps (closed tracks only) and the reference law's command (none with
#: ``reference_k=None``). Where one does not exist, its value is :data:`MISSING`, never NaN.
OPTIONAL_INFO = {
    "z_exact": "z_exact_valid",
    "laps": "laps_valid",
    "reference_omega": "reference_valid",
    "reference_v": "reference_valid",
    "reference_pan": "reference_valid",
}
#: The value of an info field that does not exist (see :data:`OPTIONAL_INFO`).
MISSING = 0.0


def vector_infos(records: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    """The vector env's info dict of a batch of records: one array per key, with ``mask`` as
    every key's ``_key``. Integers are int64, the :data:`FLAG_INFO` keys are bool, and the fields of
    :data:`OPTIONAL_INFO` are :data:`MISSING` where their boolean says they do not exist."""
    infos: dict[str, Any] = {}
    for field, key in vector_info_keys(records.dtype):
        col = records[field]
        if key in FLAG_INFO:
            value = col.astype(bool)
        elif col.dtype.kind in "iu":
            value = col.astype(np.int64)
        elif field in OPTIONAL_INFO:
            ok = np.isfinite(col)
            flag = OPTIONAL_INFO[field]
            infos[flag] = ok & infos[flag] if flag in infos else ok
            infos[f"_{flag}"] = mask
            value = np.where(ok, col, MISSING)
        else:
            value = col.copy()
        infos[key] = value
        infos[f"_{key}"] = mask
    return infos


@functools.cache
def _picker(dtype: np.dtype) -> tuple[tuple[str, ...], Any]:
    """The single env's info fields and what picks them out of a record's ``tolist()`` values
    (built once per dtype)."""
    names = single_info_fields(dtype)
    order = dtype.names or ()
    return names, operator.itemgetter(*(order.index(k) for k in names))


def _info_of(values: Any, pick: tuple[tuple[str, ...], Any]) -> dict[str, Any]:
    names, getter = pick
    info = dict(zip(names, getter(values), strict=True))
    for flag in FLAG_INFO:
        info[flag] = bool(info[flag])
    # as vector_infos does, for Python scalars (the integers are Python ints already)
    for field, flag in OPTIONAL_INFO.items():
        ok = math.isfinite(info[field])
        info[flag] = ok and info.get(flag, True)
        if not ok:
            info[field] = MISSING
    return info


def record_infos(records: np.ndarray) -> list[dict[str, Any]]:
    """:func:`record_info` of every record of a batch, from one ``tolist()`` of the whole array."""
    pick = _picker(records.dtype)
    return [_info_of(values, pick) for values in records.tolist()]


def record_info(rec: np.void) -> dict[str, Any]:
    """The single env's info: Python scalars, read in one ``tolist()`` (not one ``.item()`` per
    key)."""
    return _info_of(rec.tolist(), _picker(rec.dtype))
