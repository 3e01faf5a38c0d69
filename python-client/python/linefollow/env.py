"""``LineFollow-v1`` (and ``-v0``): one robot following a painted line, seen through its camera."""

from __future__ import annotations

import math
import textwrap
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _protocol as P
from ._client import guard_transition
from ._session import ActionMap, open_connection, record_info
from .config import keywords_doc
from .render import DEFAULT_RENDER_WIDTH, RenderSettings, centre_line_of, no_render_mode

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .keywords import EnvKeywords


class LineFollowEnv(gym.Env):
    """A unicycle robot with a downward-tilted camera follows a painted line (Coulaud et al., 2005).

    ## Description
    The environment reproduces the system of "Vision-based line following" by Coulaud, Campion,
    Bastin and De Wan (IFAC 2005): a unicycle robot (constant speed ``v0`` unless the agent controls
    it) carries a monochrome camera, 17 cm high, tilted 45° down, 320×240 by default, and follows a
    white line painted on a dark ground. The agent sees only the camera frame and sets the turn
    rate ω. The paper's proportional law ω = k·Z (Z the line's lateral offset on one image row, the
    horizon) and its curvature-adaptive successors are served as reference laws on the very frame
    the agent sees (``info["reference_omega"]``, :class:`linefollow.policies.Reference`). Tracks are
    built of straight and circular pieces (``track="paper"``, ``"circle:radius=0.8"``,
    ``"s-curve"``, ``"random:seed=3"``, a JSON or TOML file); the world can be randomized
    (``randomization="full"``: distractors, worn gaps, lighting, texture, shadows, the lens, motion
    blur, latency), each item drawn from the env's seeded RNG.

    The simulation runs in a Rust server (``sim-server serve``) reached through iceoryx2 shared
    memory; the server starts with the environment and stops with :meth:`close` (or at
    interpreter exit). The same seed gives bit-identical frames and infos.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the angular velocity ω = a·``max_omega`` (rad/s). With
    ``control_speed=True``, ``Box(-1, 1, (2,))``: the second component sets the forward speed
    V = (a₁ + 1)/2·``max_speed``. With ``control_pan=True`` one more, last, component turns the
    camera (section 7.1 of the paper): the pan joint moves towards ψ = a·``camera.pan.range_deg``
    at its rate limit (``info["pan"]`` is its angle, rad). Actions outside [-1, 1] are clipped;
    NaN or infinite actions, a wrong shape or a non-numeric dtype raise.

    ## Observation Space
    ``Box(0, 255, (height, width, 1), uint8)``: the camera frame, 8-bit grey, row-major (the line
    is bright on a dark ground). Each observation is a fresh copy.

    ## Rewards
    ``LineFollow-v1`` (``reward_version="v1"``, the default), per step:
    ``progress_weight·Δs·(1 − κ·e)/(v0·dt) − lateral_weight·(e/max_lateral_m)²``, with Δs the
    progress of P's foot along the centre line, κ its curvature (left turns positive) and e the
    lateral error of P (left positive). ``Δs·(1 − κe)`` is the robot's own distance along the
    line's direction, so driving parallel to the line at v0 earns ``progress_weight`` per step at
    any offset, and the lateral term makes the line the maximum on every curve.
    ``LineFollow-v0`` (``reward_version="v0"``) keeps the original reward,
    ``progress_weight·Δs/(v0·dt) − lateral_weight·(e/max_lateral_m)²``, which pays for running
    inside a curve (45 mm inside a 0.4 m circle: 1.094 per step, 1.0 on the line): use it only to
    reproduce old results. Both are computed by the server (``reward`` in
    ``protocol/src/config.rs``).

    ## Starting State
    The start of the track, perturbed laterally by N(0, ``lateral_std_m``) and in heading by
    N(0, ``heading_std_rad``), at a random arc length with ``random_progress=True``; drawn from the
    env's own RNG, seeded by ``reset(seed=...)`` (``reset()`` continues the stream).

    ## Episode End
    Termination: the line out of view for ``lost_timeout_s`` seconds, or the robot farther than
    ``max_lateral_m`` from the line, or P at the end of an open track (``info["end_of_track"]``:
    the line is done, not lost). Truncation: ``max_steps`` steps (0: never), done by the server
    (no ``TimeLimit`` wrapper is needed).

    ## Info
    ``x, y, theta, v, omega, lateral_error, progress, curvature, z_exact, reference_omega,
    reference_v, reference_pan, pan, time, step, line_visible, end_of_track`` (the vector env
    adds ``episode_index``, the env's episode counter), and the episode's figures so far
    (``mean_abs_error, rms_error, max_abs_error, effort, mean_speed, laps``; see
    :mod:`linefollow.evaluation.metrics`), and what the episode's randomized world drew
    (``world_*``: line width and grey levels, counts of gaps, crossings, distractors, patches and
    shadows, texture contrast, the camera's height, tilt, pan offset, field of view, k1, k2,
    exposure, brightness, gain, and the frame's motion blur in pixels; the configured values where
    ``randomization`` leaves an item off). ``reference_omega`` is the ω of the paper's law chosen
    by ``reference_law`` (``"kz"``, gain ``reference_k``, ``"section6"`` or ``"paper"``) on this
    very frame, computed by the server, ``reference_v``/``reference_pan`` its speed and the pan it
    asks for (see :class:`linefollow.policies.Reference`); ``pan`` is the camera's pan angle (rad).
    With the robot randomization (keywords ``slip=..., speed_noise_std=..., omega_noise_std=...,
    latency_min_steps=..., latency_max_steps=...``, or ``randomization=dict(robot=dict(...))``,
    all off by default; the ``"full"`` preset turns them on too): ``v``/``omega`` are the
    command applied (after the latency), ``v_actual``/``omega_actual`` the motion made (after slip
    and noise), ``slip`` and ``latency_steps`` the episode's draws.

    Every value is finite and of one type per key: floats, Python ints (``step``,
    ``latency_steps``; int64 in the vector env's arrays, ``episode_index`` too) and bools
    (``line_visible``, ``end_of_track`` and the three below). A quantity that does not exist
    reads ``0.0``, with a boolean beside it that says whether it does: ``z_exact_valid`` (False
    when none of the line is on the horizon within the view), ``laps_valid`` (False on open tracks;
    :attr:`track_closed`) and ``reference_valid`` (False for ``reference_omega``,
    ``reference_v`` and ``reference_pan`` with ``reference_k=None``). The raw records of
    :meth:`linefollow.LineFollowVectorEnv.step_records` keep NaN there.

    ## State snapshots
    :meth:`get_state` returns the env's whole state as opaque bytes, :meth:`set_state` restores it
    bit-exactly (``env.unwrapped.get_state()`` through gymnasium's wrappers).

    ## Arguments
    - ``render_mode``: ``None`` or ``"rgb_array"``: :meth:`render` returns the server's picture
      (the top view around the robot, the camera frame, a caption; see ``docs/watching.md``),
      ``metadata["render_fps"]`` is the control rate (1/dt), so a video plays in real time.
    - ``render_width`` (640): the picture's width in px, an even number in [320, 3840] (its
      height follows: 320 at 640); ``render_view`` (``"follow"``): the top view follows the
      robot, or ``"track"``: the whole track, fixed.
    - ``control_speed`` (False), ``control_pan`` (False), ``max_omega`` (2.0 rad/s),
      ``max_speed`` (2·v0).
    - Environment options, as keywords: the list below, built from the configuration schema the
      package ships (:mod:`linefollow.config`), e.g. ``track="circle:radius=0.8"``,
      ``resolution=(80, 60)``, ``camera=dict(tilt_deg=40)``, ``lateral_weight=2``, or a whole
      ``config=dict(...)``.
    - ``server_name``: attach to a running ``sim-server serve --name NAME --num-envs 1`` instead.
    - ``spin_us`` (0): busy-poll this many µs for replies before blocking (faster, burns a core).
    - ``threads`` (0: one per core), ``reference_k`` (default ``"auto"``: 4·V0/H² at
      ``reference_horizon_m``, as ``sim-server run`` uses; ``None``: no reference),
      ``server_path``, ``connect_timeout``.

    ## Vectorized environment
    ``gym.make_vec("LineFollow-v1", num_envs=N)`` (``vectorization_mode="vector_entry_point"``,
    the default for this id) steps N robots in ONE server, :class:`linefollow.LineFollowVectorEnv`,
    with gymnasium's autoreset modes and ``copy=False`` zero-copy views; env i of a batch gives the
    frames of a single env with the same seed.

    ## Version History
    - v1: the reward's progress term is the robot's own distance along the line's direction,
      ``Δs·(1 − κ·e)``, so the line is the reward's maximum on every curve (the default). Later
      additions within v1 leave its default episodes unchanged: the randomized world, the robot
      randomization, the camera pan and state snapshots are all off or unused by default.
    - v0: the original reward, progress along the centre line ``Δs``, which pays for running inside
      a curve; kept to reproduce old results (``reward_version="v0"``).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        render_mode: str | None = None,
        control_speed: bool = False,
        max_omega: float = 2.0,
        max_speed: float | None = None,
        control_pan: bool = False,
        render_width: int = DEFAULT_RENDER_WIDTH,
        render_view: str = "follow",
        **kwargs: Unpack[EnvKeywords],
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._render = RenderSettings.of(render_width, render_view)
        self._conn = None
        self._conn = open_connection(1, "LineFollowEnv", **kwargs)
        cfg = self._conn.config
        if isinstance(cfg["track"], list) and len(cfg["track"]) > 1:
            n = len(cfg["track"])
            self.close()
            raise ValueError(
                f"invalid `track`: a list of {n} tracks, but this is one environment, which "
                "would run track[0] only: give one track, or use the vector env "
                "(gym.make_vec('LineFollow-v1', num_envs=N, track=[...]) or "
                "LineFollowVectorEnv), where env i runs track[i % len]"
            )
        self.config: dict[str, Any] = cfg
        self.metadata = {**self.metadata, "render_fps": 1.0 / float(cfg["dt"])}
        self._actions = ActionMap(cfg, control_speed, max_omega, max_speed, control_pan)
        h, w = self._conn.height, self._conn.width
        self.observation_space = spaces.Box(0, 255, (h, w, 1), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (self._actions.dim,), np.float32)
        self.reference_k = self._conn.hello.get("reference_k")
        #: The served reference law's parameters as the server built it (None: no reference).
        self.reference: dict[str, Any] | None = self._conn.hello.get("reference")
        self.reference_law = None if self.reference is None else self.reference["controller"]
        #: The track's length (m); NaN when each episode draws its own (``track="random"``).
        self.track_length_m = float(self._conn.hello["track_length_m"] or math.nan)
        self.track_closed = bool(self._conn.hello["track_closed"])
        self._frame: np.ndarray | None = None
        self._record: np.void | None = None
        #: The seed of this episode's reset (None: the episode continues the env's generator).
        self._episode_seed: int | None = None

    def _finish(self, reply: Any) -> tuple[np.ndarray, np.void]:
        obs = np.array(reply.frames[0])  # fresh copy: gymnasium wants new observation objects
        # The record's bytes, copied as bytes: numpy's copy of a 49-field structured scalar builds a
        # field-by-field transfer each time (about 15 µs, a third of the client's step).
        rec = np.frombuffer(reply.records[:1].tobytes(), dtype=reply.records.dtype)[0]
        self._frame = obs
        self._record = rec
        return obs, rec

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"LineFollowEnv.reset takes no options, got {sorted(options)}")
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")

        def fill(cmds: np.ndarray) -> None:
            cmds["op"] = P.OP_RESET
            cmds["has_seed"] = seed is not None
            cmds["seed"] = 0 if seed is None else int(seed)

        self._episode_seed = None if seed is None else int(seed)
        obs, rec = self._finish(self._conn_or_raise().request(fill, P.AUTORESET_DISABLED))
        return obs, record_info(rec)

    @guard_transition
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._actions.check(action, 1, batched=False)
        obs, rec = self._finish(
            self._conn_or_raise().request(
                lambda cmds: self._actions.fill(cmds, a), P.AUTORESET_DISABLED
            )
        )
        return (
            obs,
            float(rec["reward"]),
            bool(rec["terminated"]),
            bool(rec["truncated"]),
            record_info(rec),
        )

    def get_state(self) -> bytes:
        """The whole state of the environment (pose, RNG, counters, the episode's draws, the
        reference law's memory, pending actions) as an opaque, versioned snapshot. :meth:`set_state`
        restores it bit-exactly: the same actions then give the same frames and infos. Keep the
        observation with it: restoring does not send one."""
        return self._conn_or_raise().get_states([0])[0]

    def set_state(self, state: bytes) -> None:
        """Restores a snapshot from :meth:`get_state` of an environment with the same configuration
        (a vector env's snapshots fit too); anything else raises :class:`linefollow.SnapshotError`
        naming what differs, and changes nothing."""
        self._conn_or_raise().set_states([(0, state)])

    @property
    def track_centre_line(self) -> np.ndarray:
        """The track's centre line as ``(M, 2)`` world points (m), sent by the server at connect."""
        return centre_line_of(self._conn_or_raise().hello)

    def render(self) -> np.ndarray | None:
        """The server's picture of the current state, ``(H, W, 3) uint8`` (a fresh array); None
        (with gymnasium's warning) without ``render_mode``. Drawn only when called: stepping
        costs nothing more with a render mode set."""
        if self.render_mode is None:
            no_render_mode()
            return None
        if self._frame is None or self._record is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self._render.picture(
            self._conn_or_raise(), 0, self._episode_seed, self._record, self._frame
        )

    def _conn_or_raise(self) -> Any:
        if self._conn is None or self._conn.closed:
            raise RuntimeError("this LineFollowEnv is closed")
        return self._conn

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close(shutdown=getattr(self._conn, "owns_server", True))
        super().close()


# The keyword list comes from the shipped schema, at import: help(gym.make(...)) needs no server.
# It closes the Arguments section, before the template's last two sections.
_doc, _sep, _tail = (LineFollowEnv.__doc__ or "").partition("    ## Vectorized environment\n")
LineFollowEnv.__doc__ = (
    _doc.rstrip() + "\n\n" + textwrap.indent(keywords_doc(), "    ") + "\n\n" + _sep + _tail
)
