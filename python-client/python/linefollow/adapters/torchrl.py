"""A native TorchRL environment: N robots of one server as one ``EnvBase`` of ``batch_size=[N]``
(needs ``pip install linefollow[torchrl]``; ``import linefollow`` never imports torch).

    from linefollow.adapters.torchrl import LineFollowEnv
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

``step`` and ``step_and_maybe_reset`` (what ``rollout`` and the collectors call) take a fast path
in the plain case (a CPU TensorDict of the env's batch, no partial step, no hooks): the step's
output tensors and TorchRL's ``step_mdp`` are made while the server steps, and EnvBase's generic
checks, which the outputs pass by construction, are skipped. The outputs are EnvBase's own, key
for key (``tests_rl/test_torchrl.py::test_the_fast_step_matches_envbase_step``).

Seeds: ``set_seed(s)`` then ``reset()`` gives env i the seed ``s + i``, like gymnasium's vector
envs, so the same seed gives the same frames whatever N.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..errors import optional_dependency

with optional_dependency("torchrl", "linefollow.adapters.torchrl"):
    import torch
    from tensordict import TensorDict, TensorDictBase
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase

from ._batch import Batch

__all__ = ["LineFollowEnv"]


def _new_td(fields: dict[str, torch.Tensor], batch_size: torch.Size) -> TensorDictBase:
    """A TensorDict of fields made here, whose shapes are right by construction: without
    tensordict's per-entry checks where its version has the unchecked constructor."""
    unchecked = getattr(TensorDict, "_new_unsafe", None)
    if unchecked is not None:
        return unchecked(fields, batch_size=batch_size)
    return TensorDict(fields, batch_size=batch_size)


#: From this many bytes on, a frame batch's two copies (after a step that ended episodes) run
#: on two threads: the server is idle then, each copy is memory-bound and numpy's copy releases
#: the GIL. Below it (N = 64 at 80×60: 300 KB) handing a copy to a thread costs more than it saves
#: (measured with python-client/perf/bench.py --clients).
_TWO_THREADS_BYTES = 1 << 20
_copier: list[ThreadPoolExecutor] = []  # one thread for every env of the process, made on demand


def _copy_twice(src: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """Copies ``src`` into both ``a`` and ``b``."""
    if src.nbytes < _TWO_THREADS_BYTES:
        np.copyto(a, src)
        np.copyto(b, a)  # from the copy just made, in cache
        return
    if not _copier:
        _copier.append(ThreadPoolExecutor(1, thread_name_prefix="linefollow-copy"))
    job = _copier[0].submit(np.copyto, b, src)
    np.copyto(a, src)
    job.result()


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
        # the new episodes' frames after a step that ended some (a list: EnvBase is a Module,
        # whose attribute assignment costs a step's worth of microseconds)
        self._first_pixels: list[torch.Tensor | None] = [None]
        self._cpu = self.device is None or self.device.type == "cpu"

    # -- EnvBase --------------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        if seed is not None and seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        self._seed = seed  # used by the next reset: env i gets seed + i

    def _out(self, fields: dict[str, torch.Tensor]) -> TensorDictBase:
        td = _new_td(fields, self.batch_size)
        return td if self._cpu else td.to(self.device, non_blocking=True)

    def _infos(self, fields: dict[str, torch.Tensor], records: np.ndarray) -> None:
        fields.update(self._info_tensors())
        self._fill_infos(fields, records)

    def _info_tensors(self) -> dict[str, torch.Tensor]:
        """New ``(N, 1)`` tensors for the ``info_keys``, to be filled by :meth:`_fill_infos`."""
        return {k: torch.empty((self.num_envs, 1), dtype=dt) for k, dt in self._info_dtypes.items()}

    def _fill_infos(self, fields: dict[str, torch.Tensor], records: np.ndarray) -> None:
        for k in self._info_dtypes:
            np.copyto(fields[k].numpy()[:, 0], records[k], casting="unsafe")

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        n = self.num_envs
        mask = None
        if tensordict is not None:
            r = tensordict.get("_reset", None)
            if r is not None:
                mask = r.reshape(n).cpu().numpy()
        seed, self._seed = self._seed, None
        self._first_pixels[0] = None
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
        return self._first_fields(pixels, reply)

    def _first_fields(
        self, pixels: torch.Tensor, reply: Any, zeros: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        if zeros is None:
            zeros = torch.zeros((3, self.num_envs, 1), dtype=torch.bool)
        done, terminated, truncated = zeros.unbind(0)
        fields = {"pixels": pixels, "done": done, "terminated": terminated, "truncated": truncated}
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
        if batch.reply is None or not np.array_equal(
            done.reshape(-1).numpy(force=True), batch.pending
        ):
            return super().maybe_reset(tensordict)
        batch.pending[:] = False
        # new tensors (update replaces entries): the step's ("next", ...) ones stay as they are;
        # the step left the new episodes' frames ready, copied from shared memory once
        pixels, self._first_pixels[0] = self._first_pixels[0], None
        fields = (
            self._first(batch.reply, None)
            if pixels is None
            else self._first_fields(pixels, batch.reply)
        )
        if not self._cpu:
            tensordict.update(self._out(fields))
        else:
            self._put(tensordict, fields)
        return tensordict

    @staticmethod
    def _put(tensordict: TensorDictBase, fields: dict[str, torch.Tensor]) -> None:
        """Sets CPU ``fields`` (new tensors) into ``tensordict``: straight into a plain
        TensorDict, their shapes and device right by construction; by ``update`` otherwise."""
        if type(tensordict) is TensorDict and not tensordict.is_locked:
            for key, value in fields.items():
                tensordict._set_str(key, value, validated=True, inplace=False)
        else:
            tensordict.update(fields)

    def _plain(self, tensordict: TensorDictBase) -> bool:
        """Whether ``step`` on ``tensordict`` is the plain case, where EnvBase's generic checks and
        completions have nothing to do: a TensorDict of the env's batch size on the CPU, no partial
        step (``"_step"``), no preset ``"next"``, and no hooks, compilation or native autoreset set
        on the env. Everything else takes EnvBase's own path."""
        d = self.__dict__
        if not (self._cpu and type(tensordict) is TensorDict):
            return False
        keys = tensordict.keys()
        return (
            tensordict.batch_size == self.batch_size
            and tensordict.device == self.device
            and "_step" not in keys
            and "next" not in keys
            and self._post_step_mdp_hooks is None
            and d.get("_compiled_step_and_maybe_reset") is None
            and not d.get("_torchrl_native_autoreset", False)
        )

    def step(self, tensordict: TensorDictBase) -> TensorDictBase:
        """EnvBase's ``step``; in the plain case (:meth:`_plain`) without its generic checks and
        done completion, which ``_step``'s output passes by construction (every done key, the
        reward's ``(N, 1)``, the specs' dtypes: ``test_the_fast_step_matches_envbase_step``)."""
        if not self._plain(tensordict):
            return super().step(tensordict)
        fields = self._send(tensordict)
        try:
            tensordict._set_str("next", self._out(fields), validated=True, inplace=False)
        except BaseException:
            tensordict.pop("next", None)  # its tensors were never filled
            self._abandon()
            raise
        self._receive(fields, tensordict)
        return tensordict

    def step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """EnvBase's ``step_and_maybe_reset`` (what the collectors and ``rollout`` call), with the
        same outputs. In the plain case the step's output tensors, ``"next"`` and the following
        root (TorchRL's own ``step_mdp``, which only moves references) are made while the server
        steps; the reply then fills the tensors, and the envs whose episode ended get their new
        first frame, which the server made inside the step, with no reset request."""
        if not self._plain(tensordict):
            return super().step_and_maybe_reset(tensordict)
        fields = self._send(tensordict)
        try:
            tensordict._set_str("next", self._out(fields), validated=True, inplace=False)
            following = self._step_mdp(tensordict)
            # a reset's tensors, in case an episode ends (at N = 64 and random actions, one step
            # in two), made while the server steps
            spare = torch.empty(self._frame_shape, dtype=torch.uint8)
            zeros = torch.zeros((3, self.num_envs, 1), dtype=torch.bool)
        except BaseException:
            tensordict.pop("next", None)  # its tensors were never filled
            self._abandon()
            raise
        pixels = self._receive(fields, tensordict, spare)
        if pixels is None:  # no episode ended in this step: nothing to reset
            return tensordict, following
        # maybe_reset's fast case, known to hold here: the done envs are those the server reset
        # inside this step (Batch.step's pending mask)
        self._first_pixels[0] = None
        self._batch.pending[:] = False
        self._put(following, self._first_fields(pixels, self._batch.reply, zeros))
        return tensordict, following

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        fields = self._send(tensordict)
        self._receive(fields, None)
        return self._out(fields)

    # -- a step in two halves: send, allocate while the server steps, then fill ----------------
    def _send(self, tensordict: TensorDictBase) -> dict[str, torch.Tensor]:
        """Sends the step's actions and returns the step's output tensors, allocated while the
        server steps and filled by :meth:`_receive`."""
        n = self.num_envs
        self._batch.begin_step(tensordict.get("action").numpy(force=True))
        try:
            # terminated, truncated, done: three tensors in one allocation
            terminated, truncated, done = torch.empty((3, n, 1), dtype=torch.bool).unbind(0)
            fields = {
                "pixels": torch.empty(self._frame_shape, dtype=torch.uint8),
                "reward": torch.empty((n, 1), dtype=torch.float32),
                "done": done,
                "terminated": terminated,
                "truncated": truncated,
            }
            fields.update(self._info_tensors())
        except BaseException:
            self._abandon()
            raise
        return fields

    def _abandon(self) -> None:
        """After a failure between :meth:`_send` and :meth:`_receive`: the step's reply is never
        read, so the env refuses to step until a reset (as after an interrupted step)."""
        self._batch.venv._conn_or_raise()._needs_reset = True

    def _receive(
        self,
        fields: dict[str, torch.Tensor],
        tensordict: TensorDictBase | None,
        spare: torch.Tensor | None = None,
    ) -> torch.Tensor | None:
        """Waits for the step :meth:`_send` sent and fills ``fields`` from its reply. Returns the
        new episodes' first frames when some episode ended (else None; in ``spare`` where given),
        also kept for :meth:`maybe_reset`. On failure ``"next"`` is taken out of ``tensordict``
        again."""
        try:
            reply, final = self._batch.end_step(
                fields["reward"].numpy()[:, 0],
                fields["terminated"].numpy()[:, 0],
                fields["truncated"].numpy()[:, 0],
            )
        except BaseException:
            if tensordict is not None:
                tensordict.pop("next", None)
            raise
        np.logical_or(
            fields["terminated"].numpy(), fields["truncated"].numpy(), out=fields["done"].numpy()
        )
        px = fields["pixels"].numpy()
        records = reply.records
        first = None
        if final is None:
            np.copyto(px, reply.frames)  # the one read of the frames from shared memory
        else:
            # the episodes that ended: their last frame (the server has reset them already); the
            # frames as they are now are the new episodes' first ones, which maybe_reset takes
            # (numpy's copies, not clone(): torch would spread one over its threads, which then
            # spin on the cores the server steps on)
            first = torch.empty(self._frame_shape, dtype=torch.uint8) if spare is None else spare
            _copy_twice(reply.frames, px, first.numpy())
            idx = np.flatnonzero(final)
            px[idx] = reply.final_frames[idx]
            if self._info_dtypes:
                records = records.copy()
                records[idx] = reply.final_records[idx]
        self._fill_infos(fields, records)
        self._first_pixels[0] = first
        return first

    def close(self, *, raise_if_closed: bool = True) -> None:
        if "_batch" in self.__dict__:
            self._batch.close()
        super().close(raise_if_closed=raise_if_closed)
