"""A native TorchRL environment: N robots of one server as one ``EnvBase`` of ``batch_size=[N]``
(needs ``pip install linefollow[torchrl]``; ``import linefollow`` never imports torch).

    from linefollow.torchrl import LineFollowEnv
    from torchrl.envs.utils import check_env_specs
    env = LineFollowEnv(num_envs=64, track="paper", width=80, height=60)
    check_env_specs(env)
    collector = torchrl.collectors.Collector(env, policy, frames_per_batch=4096, total_frames=-1)

Observations are ``"pixels"`` ``(N, H, W, 1) uint8`` (the key TorchRL's image transforms read:
``ToTensorImage``, ``Resize``, ``GrayScale``), actions ``"action"`` ``(N, 1)`` in [-1, 1]
(``(N, 2)`` with ``control_speed``), ``"reward"`` ``(N, 1) float32``, ``"done"``,
``"terminated"`` and ``"truncated"`` ``(N, 1) bool``. ``info_keys`` adds record fields as
``(N, 1)`` entries (floats as float32, counts as int64, ``line_visible`` as bool).

Each step is one request to the server, which resets the envs whose episode ended inside that
step (same-step autoreset): the step's ``("next", "pixels")`` is the episode's last frame, and the
reset that TorchRL then asks for (``"_reset"``, a mask of the done envs) sends nothing, reading
the new episodes' first frames from that same reply. A reset of envs that are not done is a real
partial reset: one request, the other envs keep their episode. Each call copies the frames once
from shared memory into new tensors, in one batched copy (no per-env Python loop); new ones each
step, because TorchRL's ``rollout`` keeps every step's tensors.

Seeds: ``set_seed(s)`` then ``reset()`` gives env i the seed ``s + i``, like gymnasium's vector
envs, so the same seed gives the same frames whatever N.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

try:
    import torch
    from tensordict import TensorDict, TensorDictBase
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase
except ImportError as e:
    raise ImportError(
        f"linefollow.torchrl needs torchrl (pip install 'linefollow[torchrl]'): {e}"
    ) from None

from ._batch import Batch

__all__ = ["LineFollowEnv"]


def _info_dtype(field: str, np_dtype: np.dtype) -> torch.dtype:
    if field == "line_visible":
        return torch.bool
    return torch.float32 if np_dtype.kind == "f" else torch.int64


class LineFollowEnv(EnvBase):
    """N line-following robots in one server as a TorchRL env of ``batch_size=[num_envs]``.

    Arguments: ``num_envs``, ``device`` (where the tensors are delivered; the copy out of shared
    memory is on the CPU), ``info_keys`` (record fields to add, e.g. ``("lateral_error",)``), and
    every keyword of :class:`linefollow.LineFollowVectorEnv` but ``autoreset_mode`` and ``copy``
    (the adapter sets them).
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        device: Any = None,
        info_keys: Sequence[str] = (),
        **keywords: Any,
    ) -> None:
        batch = Batch(num_envs, **keywords)
        n = batch.num_envs
        super().__init__(device=device, batch_size=torch.Size([n]))
        self._batch = batch
        self.num_envs = n
        self.config: dict[str, Any] = batch.config
        record_dtype = batch.record_dtype
        fields = tuple(record_dtype.names or ())
        unknown = [k for k in info_keys if k not in fields]
        if unknown:
            raise ValueError(f"info_keys {unknown} are not record fields; allowed: {list(fields)}")
        self.info_keys = tuple(info_keys)
        self._info_dtypes = {k: _info_dtype(k, record_dtype[k]) for k in self.info_keys}
        self._frame_shape = (n, *batch.frame_shape)
        specs: dict[str, Any] = {
            "pixels": Bounded(
                low=0, high=255, shape=self._frame_shape, dtype=torch.uint8, device=self.device
            )
        }
        for k, dt in self._info_dtypes.items():
            spec = Categorical(2, shape=(n, 1), dtype=dt) if dt == torch.bool else None
            specs[k] = spec or Unbounded(shape=(n, 1), dtype=dt, device=self.device)
        self.observation_spec = Composite(specs, shape=(n,), device=self.device)
        self.action_spec = Bounded(
            low=-1.0, high=1.0, shape=(n, batch.action_dim), dtype=torch.float32, device=self.device
        )
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=self.device)
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(
            done=flag,
            terminated=flag.clone(),
            truncated=flag.clone(),
            shape=(n,),
            device=self.device,
        )
        self._seed: int | None = None
        self._cpu = self.device is None or self.device.type == "cpu"

    # -- EnvBase --------------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        if seed is not None and seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        self._seed = seed  # used by the next reset: env i gets seed + i

    def _out(self, fields: dict[str, torch.Tensor]) -> TensorDictBase:
        td = TensorDict(fields, batch_size=self.batch_size)
        return td if self._cpu else td.to(self.device, non_blocking=True)

    def _infos(self, fields: dict[str, torch.Tensor], records: np.ndarray) -> None:
        for k, dt in self._info_dtypes.items():
            t = torch.empty((self.num_envs, 1), dtype=dt)
            np.copyto(t.numpy()[:, 0], records[k], casting="unsafe")
            fields[k] = t

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        n = self.num_envs
        mask = None
        if tensordict is not None:
            r = tensordict.get("_reset", None)
            if r is not None:
                mask = r.reshape(n).cpu().numpy()
        seed, self._seed = self._seed, None
        reply = self._batch.reset(mask, seed=seed)
        rows = None if mask is None or mask.all() else np.flatnonzero(mask)
        return self._out(self._first(reply, rows))

    def _first(self, reply: Any, rows: np.ndarray | None) -> dict[str, torch.Tensor]:
        """The fields after a reset: every env's (``rows=None``) or the ``rows`` envs' only (TorchRL
        takes just the reset envs' entries of a partial reset; the others keep theirs)."""
        pixels = torch.empty(self._frame_shape, dtype=torch.uint8)
        if rows is None:
            np.copyto(pixels.numpy(), reply.frames)
        else:
            pixels.numpy()[rows] = reply.frames[rows]
        flags = torch.zeros((self.num_envs, 1), dtype=torch.bool)
        fields = {
            "pixels": pixels,
            "done": flags,
            "terminated": flags.clone(),
            "truncated": flags.clone(),
        }
        if self._info_dtypes:
            self._infos(fields, reply.records)
        return fields

    def maybe_reset(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The reset after a step that ended episodes (``step_and_maybe_reset``, the collectors):
        the server reset those envs inside the step, and the step's reply holds every env's
        current frame, so the next observation is one copy of it, with no request and without
        the generic masked merge of a partial reset. Any other case takes TorchRL's own path."""
        done = tensordict.get("done", None)
        if done is None or not done.any():
            return tensordict
        batch = self._batch
        if batch.reply is None or not np.array_equal(done.reshape(-1).cpu().numpy(), batch.pending):
            return super().maybe_reset(tensordict)
        batch.pending[:] = False
        # new tensors (update replaces entries): the step's ("next", ...) ones stay as they are
        fields = self._first(batch.reply, None)
        tensordict.update(fields if self._cpu else self._out(fields))
        return tensordict

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        n = self.num_envs
        action = tensordict.get("action")
        actions = action.detach().cpu().numpy()
        reward = torch.empty((n, 1), dtype=torch.float32)
        terminated = torch.empty((n, 1), dtype=torch.bool)
        truncated = torch.empty((n, 1), dtype=torch.bool)
        reply, final = self._batch.step(
            actions, reward.numpy()[:, 0], terminated.numpy()[:, 0], truncated.numpy()[:, 0]
        )
        pixels = torch.empty(self._frame_shape, dtype=torch.uint8)
        px = pixels.numpy()
        np.copyto(px, reply.frames)
        records = reply.records
        if final is not None:
            # the episodes that ended: their last frame (the server has reset them already)
            idx = np.flatnonzero(final)
            px[idx] = reply.final_frames[idx]
            if self._info_dtypes:
                records = records.copy()
                records[idx] = reply.final_records[idx]
        fields = {
            "pixels": pixels,
            "reward": reward,
            "done": terminated | truncated,
            "terminated": terminated,
            "truncated": truncated,
        }
        if self._info_dtypes:
            self._infos(fields, records)
        return self._out(fields)

    def close(self, *, raise_if_closed: bool = True) -> None:
        if "_batch" in self.__dict__:
            self._batch.close()
        super().close(raise_if_closed=raise_if_closed)
