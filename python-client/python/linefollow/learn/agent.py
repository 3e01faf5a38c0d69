"""The agent every learner trains and every saved controller runs: its observation, its
action-rate limiter and the benchmark controller around a network (numpy only, tested without
torch).

The agent is a policy network plus a rate limiter. With ``action="target"`` the network proposes
a target ω in [-1, 1] (× ``max_omega``) and the limiter moves the applied command towards it by at
most ``max_rate`` per step; with ``action="rate"`` the network's output in [-1, 1] is the change
of ω itself (× ``max_rate``). Either way the limiter is part of the controller, in training and in
evaluation alike, so the effort |Δω| is bounded by ``max_rate`` by design (the laws' effort is
≈ 0.003 rad/s; the default bound is 0.03), except for an episode's first ``start_steps`` commands,
bounded by ``start_rate`` (the first command is not a change: the env's effort does not count it).
The environment and its reward are not changed.

Two observations (``features``):

- ``"frames"``: ``stack`` consecutive 80×60 frames and one more channel, a constant plane holding
  the applied ω (the limiter's state, so the policy is Markov): ``(60, 80, stack + 1) uint8``, for
  a CNN.
- ``"rows"``: the image as a band of rows, like the paper's law reads one row: each frame's rows
  averaged in blocks of ``row_block`` (60 rows → 15), each row's ground taken out
  (``row_norm``: ``"median"``, minus its median, scaled by 1/64; ``"ramp"``, minus the line
  through its two halves' medians, so a shadow ramp cancels too, scaled by the frame's contrast),
  for ``stack`` frames, then the applied ω / max_omega: a flat ``float32`` vector for an MLP,
  ~20× cheaper to train than the CNN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class AgentSettings:
    """The agent's settings in every learner's recipe: the frames it stacks and its rate limit
    (:class:`RateLimiter`: ``max_omega``, ``max_rate``, and ``start_rate`` for an episode's first
    ``start_steps`` commands, so a robot put down on a tight bend turns at once)."""

    stack: int = 2
    max_rate: float = 0.03
    max_omega: float = 2.0
    start_steps: int = 1
    start_rate: float = 4.0


@dataclass
class RateLimiter:
    """Applied ω moves towards the policy's target by at most ``max_rate`` rad/s per step.

    ``omega`` is the applied command per env (rad/s); :meth:`reset` sets it (to 0 at an episode
    start).
    For the first ``start_steps`` commands of an episode the bound is ``start_rate`` instead: a
    robot put down at rest on a tight bend needs its ω within a few periods, as the laws give it
    (``start_rate = inf``, ``start_steps = 1``: the first command is the target itself). The env's
    effort counts the changes between consecutive applied commands, so the first is not counted.
    """

    num_envs: int
    max_omega: float = 2.0
    max_rate: float = 0.03
    #: "target": the input is a target ω (× max_omega); "rate": the input is Δω (× max_rate)
    mode: str = "target"
    start_steps: int = 0
    start_rate: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in ("target", "rate"):
            raise ValueError(f"action mode must be 'target' or 'rate', got {self.mode!r}")
        if not (self.max_rate > 0 and np.isfinite(self.max_rate)):
            raise ValueError(
                f"max_rate must be a finite number > 0 (rad/s per step), got {self.max_rate!r}"
            )
        if not (self.max_omega > 0 and np.isfinite(self.max_omega)):
            raise ValueError(
                f"max_omega must be a finite number > 0 (rad/s), got {self.max_omega!r}"
            )
        if self.start_steps < 0 or (self.start_steps > 0 and not self.start_rate > 0):
            raise ValueError(
                "start_steps must be >= 0 and start_rate > 0 (rad/s per step), got "
                f"{self.start_steps!r}, {self.start_rate!r}"
            )
        self.omega = np.zeros(self.num_envs, dtype=np.float64)
        #: commands given so far in each env's episode
        self.age = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self, mask: np.ndarray | None = None) -> None:
        if mask is None:
            self.omega[:] = 0.0
            self.age[:] = 0
        else:
            mask = np.asarray(mask, dtype=bool)
            self.omega[mask] = 0.0
            self.age[mask] = 0

    def __call__(self, target: np.ndarray) -> np.ndarray:
        """Target actions (N, 1) or (N,) in [-1, 1] → the env's actions (N, 1) in [-1, 1]."""
        a = np.clip(np.asarray(target, dtype=np.float64).reshape(self.num_envs), -1.0, 1.0)
        if self.mode == "rate":
            step = a * self.max_rate
        else:
            bound = np.where(self.age < self.start_steps, self.start_rate, self.max_rate)
            step = np.clip(a * self.max_omega - self.omega, -bound, bound)
        self.age += 1
        self.omega = np.clip(self.omega + step, -self.max_omega, self.max_omega)
        return (self.omega / self.max_omega).astype(np.float32).reshape(self.num_envs, 1)


class FrameStack:
    """The agent's observation: the last ``stack`` frames, oldest first, and the ω plane.

    ``frames`` (N, H, W, 1) uint8 in; ``(N, H, W, stack + 1)`` uint8 out. At an episode start
    (``reset(mask, frames)``) the history is filled with the first frame.
    """

    def __init__(
        self, num_envs: int, height: int, width: int, stack: int = 2, max_omega: float = 2.0
    ) -> None:
        if stack < 1:
            raise ValueError(f"stack must be >= 1 frame, got {stack}")
        self.stack = stack
        self.max_omega = max_omega
        self.buf = np.zeros((num_envs, height, width, stack + 1), dtype=np.uint8)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.buf.shape[1:])  # type: ignore[return-value]

    def omega_plane(self, omega: np.ndarray) -> np.ndarray:
        """ω (rad/s) → grey level: −max_omega → 0, 0 → 127.5, +max_omega → 255."""
        g = (np.asarray(omega, dtype=np.float64) / self.max_omega + 1.0) * 127.5
        return np.clip(np.rint(g), 0, 255).astype(np.uint8)

    def reset(
        self, frames: np.ndarray, omega: np.ndarray, mask: np.ndarray | None = None
    ) -> np.ndarray:
        idx = slice(None) if mask is None else np.flatnonzero(mask)
        f = np.asarray(frames)[idx, ..., 0]
        self.buf[idx, ..., : self.stack] = f[..., None]
        self.buf[idx, ..., self.stack] = self.omega_plane(np.asarray(omega)[idx])[:, None, None]
        return self.buf.copy()

    def _shift_in(self, buf: np.ndarray, frames: np.ndarray) -> None:
        """Drops the oldest frame of ``buf`` (N, H, W, stack + 1) and appends ``frames`` (N, H, W,
        1)."""
        buf[..., : self.stack - 1] = buf[..., 1 : self.stack]
        buf[..., self.stack - 1] = np.asarray(frames)[..., 0]

    def last_with(self, before: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """The observation one env would have had after ``before`` (its row of buf) and ``frame``
        (its ω plane unchanged: the episode's last action is not applied)."""
        last = before[None].copy()
        self._shift_in(last, np.asarray(frame)[None])
        return last[0]

    def push(self, frames: np.ndarray, omega: np.ndarray) -> np.ndarray:
        self._shift_in(self.buf, frames)
        self.buf[..., self.stack] = self.omega_plane(omega)[:, None, None]
        return self.buf.copy()


class RowStack:
    """The ``"rows"`` observation: ``stack`` frames as row bands, oldest first, then ω / max_omega.

    ``frames`` (N, H, W, 1) uint8 in; ``(N, stack · H/row_block · W/col_block + 1)`` float32
    out. At an episode start (``reset(mask, frames)``) the history is filled with the first frame.
    ``col_block`` > 1 averages each band's columns in blocks too (a smaller input: the renderer's
    pixels are area averages, so the line's sub-pixel position survives as grey levels).

    ``row_norm`` says how a band's ground is taken out:
    - ``"median"``: minus the band's median grey level, / SCALE (a lighting offset cancels);
    - ``"ramp"``: minus the straight line through the medians of the band's left and right halves
      (a left-to-right shadow ramp cancels too), then scaled so that the frame's brightest residual
      is 2 (a lighting gain cancels); a frame whose residuals all stay under SCALE (no line in
      view: only noise) is divided by SCALE / 2 instead, so noise is never blown up.
    """

    #: grey levels per unit of the output (the line stands ≈ 100 levels above the ground)
    SCALE = 64.0
    ROW_NORMS = ("median", "ramp")

    def __init__(
        self,
        num_envs: int,
        height: int,
        width: int,
        stack: int = 2,
        max_omega: float = 2.0,
        row_block: int = 4,
        row_norm: str = "median",
        col_block: int = 1,
    ) -> None:
        if stack < 1:
            raise ValueError(f"stack must be >= 1 frame, got {stack}")
        if row_block < 1 or height % row_block:
            raise ValueError(f"row_block must divide the frame height {height}, got {row_block}")
        if col_block < 1 or width % col_block:
            raise ValueError(f"col_block must divide the frame width {width}, got {col_block}")
        self.col_block = col_block
        width //= col_block
        if row_norm not in self.ROW_NORMS:
            raise ValueError(f"row_norm must be one of {self.ROW_NORMS}, got {row_norm!r}")
        if row_norm == "ramp" and width < 4:
            raise ValueError(f"row_norm 'ramp' needs a frame at least 4 pixels wide, got {width}")
        self.row_norm = row_norm
        # "ramp": each column's weight on the right half's median, the two medians standing at the
        # halves' centres, (half − 1)/2 and W − 1 − (half − 1)/2 (fixed per frame size: made once)
        half = width // 2
        self._ramp_weight = (np.arange(width, dtype=np.float32) - (half - 1) / 2.0) / (width - half)
        self.stack, self.max_omega, self.row_block = stack, max_omega, row_block
        self.rows, self.width = height // row_block, width
        self.per_frame = self.rows * width
        self.buf = np.zeros((num_envs, stack * self.per_frame + 1), dtype=np.float32)

    @property
    def shape(self) -> tuple[int]:
        return (self.buf.shape[1],)

    def features(self, frames: np.ndarray) -> np.ndarray:
        """(N, H, W, 1) uint8 → (N, rows · W / col_block) float32: block-averaged rows (and
        columns, ``col_block`` > 1) with their ground taken out (``row_norm``)."""
        r = block_mean(np.asarray(frames)[..., 0], self.row_block, self.col_block)
        n = r.shape[0]
        if self.row_norm == "median":
            r -= median_last(r)
            return (r / self.SCALE).reshape(n, self.per_frame)
        half = self.width // 2
        left = median_last(r[..., :half])
        right = median_last(r[..., self.width - half :])
        r -= left + (right - left) * self._ramp_weight
        peak = np.maximum(r.max(axis=(1, 2)), self.SCALE)[:, None, None]
        return (2.0 * r / peak).reshape(n, self.per_frame)

    def reset(
        self, frames: np.ndarray, omega: np.ndarray, mask: np.ndarray | None = None
    ) -> np.ndarray:
        idx = np.arange(len(self.buf)) if mask is None else np.flatnonzero(mask)
        f = self.features(np.asarray(frames)[idx])
        self.buf[idx, :-1] = np.tile(f, (1, self.stack))
        self.buf[idx, -1] = np.asarray(omega)[idx] / self.max_omega
        return self.buf.copy()

    def _shift_in(self, buf: np.ndarray, frames: np.ndarray) -> None:
        """Drops the oldest frame's bands of ``buf`` (N, D) and appends those of ``frames``."""
        p = self.per_frame
        buf[:, : (self.stack - 1) * p] = buf[:, p : self.stack * p]
        buf[:, (self.stack - 1) * p : self.stack * p] = self.features(frames)

    def push(self, frames: np.ndarray, omega: np.ndarray) -> np.ndarray:
        self._shift_in(self.buf, frames)
        self.buf[:, -1] = np.asarray(omega) / self.max_omega
        return self.buf.copy()

    def last_with(self, before: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """The observation one env would have had after ``before`` (its row of buf) and
        ``frame``."""
        out = before[None].copy()
        self._shift_in(out, np.asarray(frame)[None])
        return out[0]


def block_mean(frames: np.ndarray, row_block: int, col_block: int) -> np.ndarray:
    """(N, H, W) uint8 → (N, H/row_block, W/col_block) float32 block means, by strided sums (each
    sum of grey levels is exact in float32, so this is bit-identical to ``mean(axis=(2, 4))`` of
    the 5-D reshape, and several times faster)."""
    n, h, w = frames.shape
    x = frames.reshape(n, h // row_block, row_block, w)
    r = x[:, :, 0].astype(np.float32)
    for i in range(1, row_block):
        r += x[:, :, i]
    if col_block > 1:
        c = r[..., 0::col_block].copy()
        for j in range(1, col_block):
            c += r[..., j::col_block]
        r = c
    r /= np.float32(row_block * col_block)
    return r


def median_last(x: np.ndarray) -> np.ndarray:
    """``np.median(x, axis=-1, keepdims=True)`` (the same bits) by one partition."""
    k = x.shape[-1]
    if k % 2:
        return np.partition(x, k // 2, axis=-1)[..., k // 2 : k // 2 + 1]
    p = np.partition(x, (k // 2 - 1, k // 2), axis=-1)
    return (p[..., k // 2 - 1 : k // 2] + p[..., k // 2 : k // 2 + 1]) / np.float32(2)


class AgentState:
    """Frame stack + rate limiter for N envs: what turns the network into the shipped controller.

    :meth:`observe` after every reset/step (``starts``: envs whose episode just began), then
    :meth:`act` on the network's targets.
    """

    def __init__(
        self,
        num_envs: int,
        height: int = 60,
        width: int = 80,
        stack: int = 2,
        max_omega: float = 2.0,
        max_rate: float = 0.03,
        features: str = "frames",
        action: str = "target",
        row_block: int = 4,
        start: tuple[int, float] = (0, 0.0),
        row_norm: str = "median",
        col_block: int = 1,
    ) -> None:
        self.num_envs = num_envs
        self.limiter = RateLimiter(num_envs, max_omega, max_rate, action, *start)
        if features == "frames":
            self.frames: Any = FrameStack(num_envs, height, width, stack, max_omega)
        elif features == "rows":
            self.frames = RowStack(
                num_envs, height, width, stack, max_omega, row_block, row_norm, col_block
            )
        else:
            raise ValueError(f"features must be 'frames' or 'rows', got {features!r}")

    @classmethod
    def from_recipe(cls, num_envs: int, recipe: dict[str, Any]) -> AgentState:
        """The agent of a saved recipe; a key the file lacks takes its original default
        (``features`` frames, ``action`` target, ``start_*`` no start allowance, ``row_norm``
        median)."""
        start = (recipe.get("start_steps", 0), recipe.get("start_rate", 0.0))
        return cls(
            num_envs,
            recipe["env"]["height"],
            recipe["env"]["width"],
            recipe["stack"],
            recipe["max_omega"],
            recipe["max_rate"],
            recipe.get("features", "frames"),
            recipe.get("action", "target"),
            recipe.get("row_block", 4),
            start,
            recipe.get("row_norm", "median"),
            recipe.get("col_block", 1),
        )

    def observe(
        self, frames: np.ndarray, starts: np.ndarray | None = None, info: Any = None
    ) -> np.ndarray:
        """The observation after ``frames`` (``info``, the records, is not read: the frames are
        the observation)."""
        out = self.frames.push(frames, self.limiter.omega)
        if starts is not None and np.any(starts):
            out = self.restart(frames, starts)
        return out

    def restart(self, frames: np.ndarray, starts: np.ndarray, info: Any = None) -> np.ndarray:
        """Begins the episodes of ``starts``: an episode that just began has no history, so it is
        filled with its first frame (``frames``, every env's), and its applied ω is 0."""
        self.limiter.reset(starts)
        return self.frames.reset(frames, self.limiter.omega, starts)

    def act(self, targets: np.ndarray) -> np.ndarray:
        return self.limiter(targets)


class RecipeController:
    """A trained network and the agent of its recipe (:class:`AgentState`: the observation and
    the rate limit) as a benchmark policy: ``policy(obs (N, H, W, 1), info) -> actions (N, 1)``
    (320×240 frames are block-averaged to the recipe's 80×60). Subclasses give
    :meth:`targets`, the network's deterministic output for a batch of observations."""

    def __init__(self, recipe: dict[str, Any], name: str) -> None:
        self.recipe = recipe
        self.__name__ = name
        self.meta: dict[str, Any] = {"recipe": recipe}
        self._agent: Any = None
        #: the env's speed settings (``v0``, ``max_speed``) once bound (:meth:`bind`)
        self._env: dict[str, float] = {}

    def targets(self, observations: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def bind(self, envs: Any) -> RecipeController:
        """This controller for the open vector env ``envs`` (a benchmark binder): the state agent
        and the driver read the env's speed ceiling ``v0``, its ``max_speed`` and ``max_omega``.
        ``None`` (no env) keeps the recipe env's."""
        self._agent = None
        if envs is None:
            self._env = {}
            return self
        base = getattr(envs, "unwrapped", envs)
        acts = base._actions
        self._env = {
            "v0": float(base.config["v0"]),
            "max_speed": float(acts.max_speed),
            "max_omega": float(acts.max_omega),
        }
        return self

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        r = self.recipe
        n = len(obs)
        if self._agent is None or self._agent.num_envs != n:
            self._agent = make_agent(n, r, **self._env)
        if isinstance(self._agent, StateAgent):
            o = self._agent.observe(info=info)
        elif isinstance(self._agent, DriverAgent):
            h, w = r["env"]["height"], r["env"]["width"]
            o = self._agent.observe(downsample(np.asarray(obs), w, h), episode_starts(info))
        else:
            h, w = r["env"]["height"], r["env"]["width"]
            o = self._agent.observe(downsample(np.asarray(obs), w, h), episode_starts(info))
        return self._agent.act(self.targets(o))


#: The env keywords of a saved agent's recipe that its contender takes: the controls it acts
#: with and, for the state agent, the reference law it reads.
CONTROL_KEYS = ("control_speed", "control_pan", "max_speed")
REFERENCE_KEYS = ("reference_law", "reference_perception", "reference_lateral_accel")


def contender_options(recipe: dict[str, Any]) -> dict[str, Any]:
    """The env options a saved agent runs with in a suite: its recipe env's controls (and
    ``max_speed``); for a state agent the reference law it reads instead of ``max_speed`` (the
    suite's ceiling sets V's range; the agent itself never exceeds the suite's ``v0``)."""
    env = recipe.get("env", {})
    if recipe.get("features") == "state":
        keys: tuple[str, ...] = (*CONTROL_KEYS[:2], *REFERENCE_KEYS)
    elif recipe.get("action") == "drive":  # V's share of the suite's ceiling: its own range
        keys = CONTROL_KEYS[:2]
    else:
        keys = CONTROL_KEYS
    return {k: env[k] for k in keys if k in env}


def agent_contender(controller: RecipeController, name: str | None = None) -> Any:
    """A saved agent as a benchmark contender: bound to each env it runs in
    (:meth:`RecipeController.bind`), with its recipe's :func:`contender_options`."""
    from ..evaluation.contenders import Contender, from_callable

    c: Contender = from_callable(controller, name)
    c.binder = controller.bind
    c.env_options.update(contender_options(controller.recipe))
    return c


def make_agent(num_envs: int, recipe: dict[str, Any], **env: float) -> Any:
    """The agent of a recipe: :class:`StateAgent` for ``features="state"``, :class:`DriverAgent`
    for ``action="drive"`` (``env``: the env's ``v0``, ``max_speed`` and ``max_omega``),
    :class:`AgentState` otherwise."""
    if recipe.get("features") == "state":
        return StateAgent.from_recipe(num_envs, recipe, **env)
    if recipe.get("action") == "drive":
        return DriverAgent.from_recipe(num_envs, recipe, **env)
    return AgentState.from_recipe(num_envs, recipe)


def downsample(obs: np.ndarray, width: int = 80, height: int = 60) -> np.ndarray:
    """(N, H, W, 1) uint8 → (N, height, width, 1) uint8 by block means (the renderer's pixels are
    exact area averages, so a 320×240 frame block-averaged is the 80×60 frame up to rounding)."""
    n, h, w, _ = obs.shape
    if (h, w) == (height, width):
        return obs
    if h % height or w % width:
        raise ValueError(f"a {w}×{h} frame does not block-average to {width}×{height}")
    # block_mean: the bits of .mean(axis=(2, 4)) of the 5-D reshape, several times faster
    means = block_mean(obs[..., 0], h // height, w // width)
    return np.rint(means, out=means).astype(np.uint8)[..., None]


def episode_starts(info: dict[str, Any]) -> np.ndarray:
    """Envs whose record is the first of an episode (``step == 0``)."""
    return np.asarray(info["step"]) == 0


def check_positive(owner: str, **values: float) -> None:
    """Raises ValueError naming ``owner``'s first setting that is not a finite number > 0."""
    for name, value in values.items():
        if not (value > 0 and np.isfinite(value)):
            raise ValueError(f"{owner}: {name} must be a finite number > 0, got {value!r}")


#: The record fields :class:`StateAgent` reads (the TorchRL env's ``info_keys``).
STATE_FIELDS = (
    "lateral_error",
    "z_exact",
    "curvature",
    "v",
    "omega",
    "reference_omega",
    "reference_v",
)
#: Metres per unit of the state's lengths (the lateral error and Z: a bend's errors are a few cm).
STATE_LENGTH_M = 0.05
#: Metres per unit of the state's curvature (κ · 0.4: the suite's tightest bend, 0.4 m, is 1).
STATE_RADIUS_M = 0.4


class StateAgent:
    """The privileged teacher's agent: the exact state in, a correction of the paper's full
    system out (``features="state"``, ``action="residual"``).

    The env runs the full system with exact perception as its reference law (``reference_law=
    "paper"``, ``reference_perception="exact"``): its ω and V, computed from the true line on the
    robot's current state, arrive in every record (``reference_omega``, ``reference_v``). The
    observation is that state, from the record's fields (:data:`STATE_FIELDS`):

    ``[e, Z, Z exists, κ, V, ω, ω_ref, V_ref]`` (float32): e the lateral error and Z the true
    line's offset at the law's horizon (/ :data:`STATE_LENGTH_M`; Z is 0 where the horizon misses
    the line), κ the curvature at P (× :data:`STATE_RADIUS_M`), V and ω the robot's command (/
    ``v0``, / ``max_omega``), ω_ref and V_ref the law's.

    The action (two targets in [-1, 1]) corrects the law: ω = ω_ref + a₀·``omega_residual``,
    V = V_ref·(1 + a₁·``speed_residual``), V within [0, ``v0``] (an agent may slow down, never
    exceed the env's speed ceiling), mapped to the env's action range (``max_omega``,
    ``max_speed``). Its actions are (N, 2): ω and V (``control_speed=True``, no pan).
    """

    SIZE = 8

    def __init__(
        self,
        num_envs: int,
        max_omega: float,
        v0: float,
        max_speed: float,
        omega_residual: float = 1.0,
        speed_residual: float = 0.3,
        env_max_omega: float | None = None,
    ) -> None:
        env_max_omega = max_omega if env_max_omega is None else env_max_omega
        check_positive(
            "StateAgent",
            max_omega=max_omega,
            v0=v0,
            max_speed=max_speed,
            env_max_omega=env_max_omega,
        )
        self.num_envs = num_envs
        self.max_omega, self.v0, self.max_speed = float(max_omega), float(v0), float(max_speed)
        #: the env's ω range, which its actions are scaled to (the observation keeps max_omega)
        self.env_max_omega = float(env_max_omega)
        self.omega_residual, self.speed_residual = float(omega_residual), float(speed_residual)
        self.obs = np.zeros((num_envs, self.SIZE), dtype=np.float32)
        #: the law's command on each env's current record (rad/s, m/s)
        self.ref_omega = np.zeros(num_envs)
        self.ref_v = np.zeros(num_envs)

    @property
    def shape(self) -> tuple[int]:
        return (self.SIZE,)

    @classmethod
    def from_recipe(cls, num_envs: int, recipe: dict[str, Any], **env: float) -> StateAgent:
        """The agent of a saved recipe; ``env`` (``v0``, ``max_speed``, ``max_omega``) overrides
        the recipe env's (the env it runs in: a suite sets its own ceiling and ω range)."""
        e = recipe["env"]
        v0 = env.get("v0", e.get("v0", 0.2))
        return cls(
            num_envs,
            recipe["max_omega"],
            v0,
            env.get("max_speed", e.get("max_speed", 2.0 * v0)),
            recipe.get("omega_residual", 1.0),
            recipe.get("speed_residual", 0.3),
            env.get("max_omega", e.get("max_omega", recipe["max_omega"])),
        )

    def _fill(self, info: Any, rows: np.ndarray | slice) -> None:
        def field(name: str) -> np.ndarray:
            return np.asarray(info[name], dtype=np.float64).reshape(self.num_envs)[rows]

        z = field("z_exact")
        valid = np.isfinite(z)
        dtype = getattr(info, "dtype", None)  # a step's records (a structured array) or a dict
        keys = dtype.names if dtype is not None else info.keys()
        if "z_exact_valid" in keys:  # gymnasium's infos: Z is 0 where it does not exist
            valid &= np.asarray(info["z_exact_valid"]).reshape(self.num_envs)[rows]
        ref_w = np.nan_to_num(field("reference_omega"))
        ref_v = np.nan_to_num(field("reference_v"))
        o = self.obs[rows]
        o[:, 0] = field("lateral_error") / STATE_LENGTH_M
        o[:, 1] = np.where(valid, np.nan_to_num(z), 0.0) / STATE_LENGTH_M
        o[:, 2] = valid
        o[:, 3] = field("curvature") * STATE_RADIUS_M
        o[:, 4] = field("v") / self.v0
        o[:, 5] = field("omega") / self.max_omega
        o[:, 6] = ref_w / self.max_omega
        o[:, 7] = ref_v / self.v0
        self.obs[rows] = o
        self.ref_omega[rows] = ref_w
        self.ref_v[rows] = ref_v

    def observe(
        self, frames: Any = None, starts: np.ndarray | None = None, info: Any = None
    ) -> np.ndarray:
        """The observation of every env's current record (``info``: record fields → (N,) or (N, 1)
        arrays); ``frames`` and ``starts`` are not read (the state has no history)."""
        if info is None:
            raise ValueError("StateAgent.observe needs the records' fields (info)")
        self._fill(info, slice(None))
        return self.obs.copy()

    def restart(self, frames: Any, starts: np.ndarray, info: Any = None) -> np.ndarray:
        """The observation after the episodes of ``starts`` began (their first records in
        ``info``)."""
        rows = np.flatnonzero(starts)
        if len(rows):
            self._fill(info, rows)
        return self.obs.copy()

    def act(self, targets: np.ndarray) -> np.ndarray:
        """Targets (N, 2) in [-1, 1] → the env's actions (N, 2): ω and V."""
        t = np.clip(np.asarray(targets, dtype=np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        omega = self.ref_omega + t[:, 0] * self.omega_residual
        v = np.clip(self.ref_v * (1.0 + t[:, 1] * self.speed_residual), 0.0, self.v0)
        out = np.empty((self.num_envs, 2), dtype=np.float32)
        out[:, 0] = np.clip(omega / self.env_max_omega, -1.0, 1.0)
        out[:, 1] = np.clip(2.0 * v / self.max_speed - 1.0, -1.0, 1.0)
        return out


#: The driver's sharpest curvature command (1/m): a 0.2 m radius, twice the tightest track's
#: curvature, so the corrections on top of a bend fit.
DRIVE_MAX_CURVATURE = 5.0
#: The speed (m/s) under which a teacher's ω is not turned into a curvature (a robot at rest).
DRIVE_MIN_SPEED = 0.05


class DriverAgent:
    """The pixel driver's agent (``action="drive"``): the frame stack in (:class:`FrameStack`, as
    the pixel agent's), a curvature and a speed out, so that one driver runs at any speed
    ceiling.

    Targets t (N, 2) in [-1, 1]: V = (t₁ + 1)/2 · ``v0`` (the env's speed ceiling: the driver may
    slow down, never exceed it) and ω = t₀ · :data:`DRIVE_MAX_CURVATURE` · V (the path's
    curvature, whatever the speed: the laws' gains scale with V alike), mapped to the env's
    action range (``max_omega``, ``max_speed``): actions (N, 2), ω and V. :meth:`targets_of` turns
    a teacher's (ω, V) into the same targets.
    """

    def __init__(
        self,
        num_envs: int,
        height: int,
        width: int,
        stack: int,
        max_omega: float,
        v0: float,
        max_speed: float,
    ) -> None:
        check_positive("DriverAgent", max_omega=max_omega, v0=v0, max_speed=max_speed)
        self.num_envs = num_envs
        self.max_omega, self.v0, self.max_speed = float(max_omega), float(v0), float(max_speed)
        self.frames = FrameStack(num_envs, height, width, stack, max_omega)
        self._zero = np.zeros(num_envs)

    @classmethod
    def from_recipe(cls, num_envs: int, recipe: dict[str, Any], **env: float) -> DriverAgent:
        """The agent of a saved recipe; ``env`` (``v0``, ``max_speed``, ``max_omega``) overrides
        the recipe env's (the env it runs in)."""
        e = recipe["env"]
        v0 = env.get("v0", e.get("v0", 0.2))
        return cls(
            num_envs,
            e["height"],
            e["width"],
            recipe["stack"],
            env.get("max_omega", e.get("max_omega", recipe["max_omega"])),
            v0,
            env.get("max_speed", e.get("max_speed", 2.0 * v0)),
        )

    def observe(
        self, frames: np.ndarray, starts: np.ndarray | None = None, info: Any = None
    ) -> np.ndarray:
        out = self.frames.push(frames, self._zero)
        if starts is not None and np.any(starts):
            out = self.restart(frames, starts)
        return out

    def restart(self, frames: np.ndarray, starts: np.ndarray, info: Any = None) -> np.ndarray:
        return self.frames.reset(frames, self._zero, starts)

    def act(self, targets: np.ndarray) -> np.ndarray:
        """Targets (N, 2) in [-1, 1] → the env's actions (N, 2): ω and V."""
        t = np.clip(np.asarray(targets, dtype=np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        v = (t[:, 1] + 1.0) * 0.5 * self.v0
        out = np.empty((self.num_envs, 2), dtype=np.float32)
        out[:, 0] = np.clip(t[:, 0] * DRIVE_MAX_CURVATURE * v / self.max_omega, -1.0, 1.0)
        out[:, 1] = np.clip(2.0 * v / self.max_speed - 1.0, -1.0, 1.0)
        return out

    def targets_of(self, omega: np.ndarray, v: np.ndarray) -> np.ndarray:
        """A teacher's ω (rad/s) and V (m/s) as this agent's targets (N, 2) float32: the curvature
        ω/V (0 under :data:`DRIVE_MIN_SPEED`) and V's share of ``v0``."""
        omega, v = np.asarray(omega, dtype=np.float64), np.asarray(v, dtype=np.float64)
        k = np.where(v > DRIVE_MIN_SPEED, omega / np.maximum(v, DRIVE_MIN_SPEED), 0.0)
        out = np.empty((len(v), 2), dtype=np.float32)
        out[:, 0] = np.clip(k / DRIVE_MAX_CURVATURE, -1.0, 1.0)
        out[:, 1] = np.clip(2.0 * v / self.v0 - 1.0, -1.0, 1.0)
        return out
