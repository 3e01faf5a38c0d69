"""The batch under the native adapters (TorchRL, PufferLib): N envs of one server with same-step
autoreset, read straight from the reply's shared memory, written into the caller's buffers.

No info dicts, no copies of its own: each step is one request, and the caller copies the frames
once into its own memory (a torch tensor, PufferLib's buffers). Torch-free, so CI tests it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from .. import _protocol as P
from .._session import per_env_seeds
from ..vector import LineFollowVectorEnv


class Batch:
    """N robots in one server, stepped with same-step autoreset.

    After :meth:`step`, ``reply.frames`` holds each env's current frame: for an env whose episode
    ended in that step (``final``), the first frame of its next episode, the server having reset it
    inside the step; its last frame and record are in ``reply.final_frames`` and
    ``reply.final_records``. Those envs are *pending*: :meth:`reset` of them sends nothing.
    The reply's arrays are views of shared memory, valid until the next request.
    """

    def __init__(self, num_envs: int = 1, **keywords: Any) -> None:
        for reserved in ("autoreset_mode", "copy"):
            if reserved in keywords:
                raise TypeError(
                    f"this adapter sets {reserved!r} itself (same-step autoreset into its own "
                    f"buffers): drop {reserved}={keywords[reserved]!r}"
                )
        self.venv = LineFollowVectorEnv(
            num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, copy=True, **keywords
        )
        self.num_envs = self.venv.num_envs
        self.single_observation_space = self.venv.single_observation_space
        self.single_action_space = self.venv.single_action_space
        self.config = self.venv.config
        #: One env's frame, ``(H, W, 1)``, and the number of action components.
        self.frame_shape: tuple[int, ...] = (
            self.venv._conn_or_raise().height,
            self.venv._conn_or_raise().width,
            1,
        )
        self.action_dim: int = self.venv._actions.dim
        #: The record's numpy dtype (its field names are the info keys of the vector env).
        self.record_dtype: np.dtype = self.venv._conn_or_raise().record_dtype
        #: Envs the server reset at the end of the last step (their frame starts a new episode).
        self.pending = np.zeros(self.num_envs, dtype=bool)
        self.reply: Any = None
        self._all = np.ones(self.num_envs, dtype=bool)

    @property
    def _conn(self) -> Any:
        return self.venv._conn_or_raise()

    def reset(
        self,
        mask: np.ndarray | None = None,
        seed: int | Sequence[int | None] | None = None,
    ) -> Any:
        """Resets the envs of ``mask`` (all by default) and returns the reply; the others keep their
        episode and frame. ``seed``: an int gives env i the seed ``seed + i``; a sequence gives one
        per env (``None``: the env's own stream). Envs already reset by the last step are not reset
        again unless a seed is given for them; when that leaves none, nothing is sent."""
        n = self.num_envs
        mask = self._all if mask is None else np.asarray(mask, dtype=bool).reshape(n)
        seeds = per_env_seeds(seed, n)
        has = np.array([s is not None for s in seeds], dtype=bool)
        todo = mask & (~self.pending | has)
        self.pending &= ~mask
        if not todo.any() and self.reply is not None:
            return self.reply
        todo = todo if self.reply is not None else self._all  # the first request resets every env
        vals = np.array([0 if s is None else int(s) for s in seeds], dtype=np.uint64)

        def fill(cmds: np.ndarray) -> None:
            cmds["op"] = np.where(todo, P.OP_RESET, P.OP_KEEP)
            cmds["has_seed"] = has & todo
            cmds["seed"] = vals

        self.reply = self._conn.request(fill, P.AUTORESET_SAME_STEP)
        return self.reply

    def step(
        self,
        actions: Any,
        rewards: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
    ) -> tuple[Any, np.ndarray | None]:
        """Steps every env, writes the step's rewards and flags into the given ``(N,)`` arrays (any
        numeric or bool dtype) and returns ``(reply, final)``: ``final`` masks the envs whose
        episode ended in this step (None when none did); their outcome is that of the episode that
        ended."""
        self.begin_step(actions)
        return self.end_step(rewards, terminated, truncated)

    def begin_step(self, actions: Any) -> None:
        """:meth:`step`'s first half: checks and sends the actions and returns at once, so that the
        caller can prepare its buffers while the server steps; :meth:`end_step` waits."""
        if self.reply is None:
            raise RuntimeError("reset() before the first step()")
        conn = self._conn
        a = self.venv._actions.check(actions, self.num_envs, batched=True)
        sent = conn._sequence
        try:
            conn.begin_request(lambda cmds: self.venv._actions.fill(cmds, a), P.AUTORESET_SAME_STEP)
        except Exception:
            raise
        except BaseException:
            if conn._sequence != sent:
                conn._needs_reset = True  # the transition was lost: refuse to step until a reset
            raise

    def end_step(
        self, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray
    ) -> tuple[Any, np.ndarray | None]:
        """:meth:`step`'s second half: waits for the step :meth:`begin_step` sent (as
        :meth:`step`)."""
        conn = self._conn
        try:
            reply = conn.end_request()
        except Exception:
            raise
        except BaseException:
            conn._needs_reset = True  # interrupted while its request was out
            raise
        self.reply = reply
        rec = reply.records
        np.copyto(rewards, rec["reward"], casting="unsafe")
        np.copyto(terminated, rec["terminated"], casting="unsafe")
        np.copyto(truncated, rec["truncated"], casting="unsafe")
        final_mask = (reply.flags & P.FLAG_FINAL) != 0
        if not final_mask.any():
            self.pending[:] = False
            return reply, None
        idx = np.flatnonzero(final_mask)
        fin = reply.final_records
        rewards[idx] = fin["reward"][idx]
        terminated[idx] = fin["terminated"][idx]
        truncated[idx] = fin["truncated"][idx]
        self.pending[:] = final_mask
        return reply, final_mask

    def close(self) -> None:
        self.reply = None
        self.venv.close()
