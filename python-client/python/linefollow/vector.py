"""The native vector env: ``gym.make_vec("LineFollow-v1", num_envs=N)`` steps N robots in ONE
server."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _protocol as P
from ._client import guard_transition
from ._session import ActionMap, open_connection, per_env_seeds, vector_infos
from .render import DEFAULT_RENDER_WIDTH, RenderSettings, centre_line_of, no_render_mode

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .keywords import EnvKeywords

_MODES = {
    AutoresetMode.NEXT_STEP: P.AUTORESET_NEXT_STEP,
    AutoresetMode.SAME_STEP: P.AUTORESET_SAME_STEP,
    AutoresetMode.DISABLED: P.AUTORESET_DISABLED,
}


def _mode(value: str | AutoresetMode) -> AutoresetMode:
    if isinstance(value, AutoresetMode):
        return value
    try:
        return (
            AutoresetMode(str(value).lower())
            if str(value).lower() in {m.value for m in AutoresetMode}
            else AutoresetMode[str(value).upper()]
        )
    except KeyError:
        raise ValueError(
            f"autoreset_mode must be one of {[m.name for m in AutoresetMode]}, got {value!r}"
        ) from None


#: Each env's name for an attribute the vector env has batched (``get_attr("observation_space")``).
_PER_ENV_NAMES = {
    "observation_space": "single_observation_space",
    "action_space": "single_action_space",
}
#: The methods whose result is one value per env (for :meth:`LineFollowVectorEnv.call`).
_PER_ENV_METHODS = ("get_state",)


def _same(a: Any, b: Any) -> bool:
    """``a == b``, for values whose ``==`` is elementwise (numpy arrays) too."""
    try:
        return bool(np.all(a == b))
    except (TypeError, ValueError):
        return False


class LineFollowVectorEnv(VectorEnv):
    """N line-following robots stepped together by one server (see
    :class:`linefollow.LineFollowEnv`).

    Spaces are the single env's, batched: observations ``(N, H, W, 1) uint8``, actions ``(N, 1)``
    (``(N, 2)`` with ``control_speed``) in [-1, 1] (clipped). Rewards ``(N,) float64``,
    terminations and truncations ``(N,) bool`` (never folded together); infos are dicts of arrays
    with a boolean mask ``_key`` per key: the single env's keys (see its docstring: all finite,
    ``z_exact_valid``, ``laps_valid``, ``reference_valid``) and ``episode_index``, integers as
    int64, ``line_visible``, ``end_of_track`` and the ``*_valid`` keys as bool, the rest float64.

    ## Rendering, ``call``, ``get_attr``, ``set_attr``
    With ``render_mode="rgb_array"``, :meth:`render` returns each env's picture (the single
    env's: top view, camera frame, caption), a tuple of ``(H, W, 3) uint8`` arrays, one per env
    of ``render_envs`` (every env by default; ``np.stack`` it for ``(N, H, W, 3)``). ``call``,
    ``get_attr`` and ``set_attr`` answer as gymnasium's Sync/AsyncVectorEnv do, a tuple of N
    per-env results, for a batch whose envs share one configuration: ``call("render")`` is
    :meth:`render`'s pictures, ``call("get_state")`` the N snapshots, an attribute its one value
    N times (``observation_space`` and ``action_space`` are each env's); ``set_attr`` takes one
    value or N equal ones.

    ## Autoreset (``autoreset_mode``, also in ``metadata["autoreset_mode"]``)
    - ``NEXT_STEP`` (default): the step after an episode ended resets that env instead (its action
      is ignored, reward 0, both flags False).
    - ``SAME_STEP``: the env is reset inside the step that ended it; its last observation and info
      are in ``infos["final_obs"]`` (object array) and ``infos["final_info"]``, masked by
      ``infos["_final_obs"]`` / ``infos["_final_info"]``.
    - ``DISABLED``: call ``reset(options={"reset_mask": mask})`` yourself; the other envs keep
      their observation.

    ## Seeds
    ``reset(seed=s)`` gives env i the seed ``s + i`` (like Sync/AsyncVectorEnv); a list gives one
    seed per env (``None`` entries continue their stream). The same seed gives bit-identical frames
    and trajectories whatever N.

    ## Zero copy (``copy=False``)
    With ``copy=True`` (default) observations are fresh arrays. With ``copy=False`` the observations
    (and ``final_obs``) are read-only numpy views straight into the server's shared-memory reply:
    valid until the next ``step``/``reset``; they keep their buffer alive while referenced (using
    them after ``close()`` is safe), but each one kept pins a buffer, so keeping more than a few
    raises: copy what you keep (``np.array(obs)``).

    ## Arguments
    ``num_envs``, ``autoreset_mode``, ``copy``, ``render_mode`` (``"rgb_array"``: each env's
    picture, as the single env draws it), ``render_envs`` (None: every env; a list of env
    indices: only those envs' pictures, in that order), and every keyword of
    :class:`linefollow.LineFollowEnv` (``render_width``, ``render_view`` included).
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 25,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        render_mode: str | None = None,
        control_speed: bool = False,
        max_omega: float = 2.0,
        max_speed: float | None = None,
        control_pan: bool = False,
        render_width: int = DEFAULT_RENDER_WIDTH,
        render_view: str = "follow",
        render_envs: Sequence[int] | None = None,
        **kwargs: Unpack[EnvKeywords],
    ) -> None:
        if render_mode is not None and render_mode != "rgb_array":
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._render = RenderSettings.of(render_width, render_view)
        self._conn = None
        mode = _mode(autoreset_mode)
        self._conn = open_connection(int(num_envs), "LineFollowVectorEnv", **kwargs)
        self.num_envs = self._conn.num_envs
        self.autoreset_mode = mode
        self._mode = _MODES[mode]
        self.copy = bool(copy)
        self.render_mode = render_mode
        cfg = self._conn.config
        self.config: dict[str, Any] = cfg
        self.metadata = {
            **self.metadata,
            "render_fps": 1.0 / float(cfg["dt"]),
            "autoreset_mode": mode,
        }
        self._actions = ActionMap(cfg, control_speed, max_omega, max_speed, control_pan)
        h, w = self._conn.height, self._conn.width
        self.single_observation_space = spaces.Box(0, 255, (h, w, 1), np.uint8)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self._actions.dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.reference_k = self._conn.hello.get("reference_k")
        #: The served reference law's parameters as the server built it (None: no reference).
        self.reference: dict[str, Any] | None = self._conn.hello.get("reference")
        self.reference_law = None if self.reference is None else self.reference["controller"]
        #: Env 0's track's length (m); NaN when each episode draws its own (``track="random"``).
        self.track_length_m = float(self._conn.hello["track_length_m"] or math.nan)
        #: The track list's entries (env i runs entry i % len): name, ``per_episode``,
        #: ``length_m`` (None when drawn per episode) and ``closed``.
        self.tracks: list[dict[str, Any]] = list(self._conn.hello["tracks"])
        self.track_closed = bool(self._conn.hello["track_closed"])
        self._last_obs: np.ndarray | None = None
        self._ones = np.ones(self.num_envs, dtype=bool)
        self.render_envs = self._check_render_envs(render_envs)
        #: Each env's episode seed (None: reset without one, or autoreset).
        self._episode_seeds: list[int | None] = [None] * self.num_envs

    def _check_render_envs(self, render_envs: Sequence[int] | None) -> list[int]:
        n = self.num_envs
        if render_envs is None:
            return list(range(n))
        envs = list(render_envs)
        bad = [
            e
            for e in envs
            if isinstance(e, bool) or not isinstance(e, (int, np.integer)) or not 0 <= e < n
        ]
        if bad or not envs:
            self.close()
            raise ValueError(
                f"invalid `render_envs`: {render_envs!r}; allowed: a non-empty list of env "
                f"indices in [0, {n - 1}]"
            )
        return [int(e) for e in envs]

    # -- helpers -----------------------------------------------------------------------------
    def _conn_or_raise(self) -> Any:
        if self._conn is None or self._conn.closed:
            raise RuntimeError("this LineFollowVectorEnv is closed")
        return self._conn

    def _infos(self, records: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
        # One fresh mask per call, shared by the keys of this info dict.
        return vector_infos(records, self._ones.copy() if mask is None else mask.copy())

    def _obs(self, frames: np.ndarray) -> np.ndarray:
        return np.array(frames) if self.copy else frames

    # -- API ---------------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        seeds = per_env_seeds(seed, n)
        if isinstance(seed, (int, np.integer)):
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(seed))
        mask = self._ones
        options = dict(options or {})
        if "reset_mask" in options:
            mask = options.pop("reset_mask")
            if self.autoreset_mode != AutoresetMode.DISABLED:
                raise ValueError("options['reset_mask'] is only for autoreset_mode=DISABLED")
            if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(
                    f"options['reset_mask'] must be a bool numpy array of shape ({n},)"
                )
            if not mask.any():
                raise ValueError("options['reset_mask'] must contain at least one True value")
        if options:
            raise ValueError(f"unknown reset options {sorted(options)} (known: reset_mask)")
        has = np.array([s is not None for s in seeds], dtype=bool)
        vals = np.array([0 if s is None else int(s) for s in seeds], dtype=np.uint64)

        def fill(cmds: np.ndarray) -> None:
            cmds["op"] = np.where(mask, P.OP_RESET, P.OP_KEEP)
            cmds["has_seed"] = has
            cmds["seed"] = vals

        reply = self._conn_or_raise().request(fill, self._mode, keep=not self.copy)
        for i in np.flatnonzero(mask):
            self._episode_seeds[i] = seeds[i]
        return self._finish(reply)

    def _finish(self, reply: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs = self._obs(reply.frames)
        self._last_obs = obs
        infos = self._infos(reply.records)
        self._last_reply = reply
        return obs, infos

    @guard_transition
    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, rewards, terminations, truncations, reply, final = self._step_outcome(actions)
        infos = self._infos(reply.records)
        if final is not None:
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(final):
                final_obs[i] = (
                    np.array(reply.final_frames[i]) if self.copy else reply.final_frames[i]
                )
            infos["final_obs"] = final_obs
            infos["_final_obs"] = final
            infos["final_info"] = self._infos(reply.final_records, final)
            infos["_final_info"] = final.copy()
        return obs, rewards, terminations, truncations, infos

    @guard_transition
    def step_records(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any, np.ndarray | None]:
        """:meth:`step` without its info dicts, for adapters that build their own (the SB3 one
        builds one dict per env from the records, not 40-odd arrays): ``(obs, rewards,
        terminated, truncated, reply, final)``. ``reply.records`` is the step's record array;
        in ``SAME_STEP`` mode ``final`` masks the envs whose episode ended in this step (their
        outcome is in the arrays, their last frame and record in ``reply.final_frames`` and
        ``reply.final_records``), else it is None. The reply's arrays are valid until the next
        step."""
        return self._step_outcome(actions)

    def send_step(self, actions: Any) -> None:
        """:meth:`step_records` in two halves, so that one process can keep several servers busy at
        once: this sends the actions and returns; :meth:`wait_step` returns the step's outcome."""
        a = self._actions.check(actions, self.num_envs, batched=True)
        self._conn_or_raise().begin_request(
            lambda cmds: self._actions.fill(cmds, a), self._mode, keep=not self.copy
        )

    def wait_step(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any, np.ndarray | None]:
        """The outcome of the step :meth:`send_step` sent (as :meth:`step_records`)."""
        conn = self._conn_or_raise()
        try:
            return self._outcome(conn.end_request())
        except Exception:
            raise
        except BaseException:
            # interrupted while its request was out: the caller never saw this transition
            conn._needs_reset = True
            raise

    def _step_outcome(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any, np.ndarray | None]:
        self.send_step(actions)
        return self._outcome(self._conn_or_raise().end_request())

    def _outcome(
        self, reply: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any, np.ndarray | None]:
        rec = reply.records
        rewards = rec["reward"].astype(np.float64)
        terminations = rec["terminated"].astype(bool)
        truncations = rec["truncated"].astype(bool)
        obs = self._obs(reply.frames)
        self._last_obs = obs
        self._last_reply = reply
        if self.render_mode is not None:
            # An env the server reset (autoreset) runs an episode without a seed of its own.
            for i in np.flatnonzero(reply.flags & (P.FLAG_RESET | P.FLAG_FINAL)):
                self._episode_seeds[i] = None
        final = None
        if self._mode == P.AUTORESET_SAME_STEP:
            mask = (reply.flags & P.FLAG_FINAL) != 0
            if mask.any():
                final = mask
                idx = np.flatnonzero(mask)
                fin = reply.final_records
                # the step's outcome is that of the episode that ended
                rewards[idx] = fin["reward"][idx]
                terminations[idx] = fin["terminated"][idx].astype(bool)
                truncations[idx] = fin["truncated"][idx].astype(bool)
        return obs, rewards, terminations, truncations, reply, final

    def get_state(self) -> list[bytes]:
        """One opaque snapshot per env (see :meth:`linefollow.LineFollowEnv.get_state`)."""
        return self._conn_or_raise().get_states(list(range(self.num_envs)))

    def set_state(self, states: Sequence[bytes | None]) -> None:
        """Restores env i from ``states[i]`` (``None``: leave env i as it is). Snapshots of any env
        with the same configuration fit, a single env's too. All or nothing: a snapshot that does
        not fit raises :class:`linefollow.SnapshotError` naming its index and what differs, and no
        env changes."""
        states = list(states)
        if len(states) != self.num_envs:
            raise ValueError(
                f"set_state needs {self.num_envs} states (None for an env to leave), got "
                f"{len(states)}"
            )
        pairs = [(i, s) for i, s in enumerate(states) if s is not None]
        if pairs:
            self._conn_or_raise().set_states(pairs)

    @property
    def track_centre_line(self) -> np.ndarray:
        """The track's centre line as ``(M, 2)`` world points (m), sent by the server at connect."""
        return centre_line_of(self._conn_or_raise().hello)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """The picture of each env of ``render_envs`` (every env by default), as the single env
        draws it: a tuple of ``(H, W, 3) uint8`` arrays (``np.stack`` makes it ``(N, H, W, 3)``),
        a sequence like Sync/AsyncVectorEnv's, which gymnasium's vector ``RecordVideo`` and
        ``HumanRendering`` take (``render_envs=[3]`` records sub-env 3 alone). Env i's picture is
        the single env's with the same seed. One request per picture, only when called. None
        (with gymnasium's warning) without ``render_mode``."""
        if self.render_mode is None:
            no_render_mode()
            return None
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        conn = self._conn_or_raise()
        records, frames = self._last_reply.records, self._last_obs
        return tuple(
            self._render.picture(conn, i, self._episode_seeds[i], records[i], frames[i])
            for i in self.render_envs
        )

    def _attr(self, name: str) -> Any:
        # The per-env spelling of the spaces, as a sub-env of Sync/AsyncVectorEnv has them.
        try:
            return getattr(self, _PER_ENV_NAMES.get(name, name))
        except AttributeError:
            raise AttributeError(
                f"{type(self).__name__} (and each of its envs) has no attribute {name!r}"
            ) from None

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Each env's result of its method ``name`` (or its attribute, if not callable), as a tuple
        of N, like Sync/AsyncVectorEnv's ``call``. The N envs are one batch in one server, with one
        configuration, so: ``call("render")`` is :meth:`render`'s N frames (N ``None`` without a
        render mode); the per-env methods of this class (``get_state``) give their N results; an
        attribute gives its one value N times (see :meth:`get_attr`). Other methods act on the
        whole batch, not on one env: they raise ``NotImplementedError`` (``call("step")``: use
        ``step``)."""
        if name == "render":
            frames = self.render()
            return (None,) * self.num_envs if frames is None else frames
        if name in _PER_ENV_METHODS:
            return tuple(getattr(self, name)(*args, **kwargs))
        value = self._attr(name)
        if callable(value):
            raise NotImplementedError(
                f"call({name!r}): {type(self).__name__} runs its envs as one batch, so only the "
                f"per-env methods can be called ({', '.join(['render', *_PER_ENV_METHODS])}); "
                f"call envs.{name}(...) on the batch"
            )
        return (value,) * self.num_envs

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each env's attribute ``name``, as a tuple of N (Sync/AsyncVectorEnv's ``get_attr``). The
        envs share one configuration, so the N values are this vector env's one value;
        ``observation_space`` and ``action_space`` are each env's (``single_observation_space``,
        ``single_action_space``). A missing attribute raises ``AttributeError``."""
        return (self._attr(name),) * self.num_envs

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Sets attribute ``name`` of the envs: ``values`` is one value for all, or a list or tuple
        of N (Sync/AsyncVectorEnv's ``set_attr``), which must then be N times the same value (the
        envs share their attributes; a different value per env raises ``ValueError``). It sets a
        Python attribute only: the server's configuration is fixed when it starts."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of environments. "
                f"Got `{len(values)}` values for {self.num_envs} environments."
            )
        if name in _PER_ENV_NAMES or name in _PER_ENV_NAMES.values():
            raise ValueError(f"set_attr({name!r}): the spaces are fixed by the server")
        first = values[0]
        if any(v is not first and not _same(v, first) for v in values[1:]):
            raise ValueError(
                f"set_attr({name!r}): the {self.num_envs} envs of one {type(self).__name__} share "
                f"their attributes, so the values must be equal, got {list(values)!r}"
            )
        setattr(self, name, first)

    def close_extras(self, **kwargs: Any) -> None:
        if self._conn is not None:
            self._last_reply = None
            self._last_obs = None  # a copy=False observation pins a reply buffer
            self._conn.close(shutdown=getattr(self._conn, "owns_server", True))
