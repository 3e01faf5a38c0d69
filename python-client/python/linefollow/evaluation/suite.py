"""The fixed, versioned benchmark suite: tracks × seeds × conditions, spelled out in code.

Change anything that changes the numbers (a track, the seeds, the episode length, the start
perturbation, the camera, the horizon of the built-in laws) and bump :data:`SUITE_VERSION`:
results of different versions are not comparable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from ..config import default_of

#: Version of the suite below; stored with every result row and every saved learned policy.
#: "2": the envs are LineFollow-v1 (reward v1, whose maximum is the line), so learners trained
#: for the suite are trained on another reward than under "1".
#: "3": the randomized-world conditions (distractors, gaps, camera-lens, full), where the laws can
#: fail.
SUITE_VERSION = "3"


@dataclass(frozen=True)
class Condition:
    """A perturbation of what the camera sees, as the simulator's ``sensor`` settings.

    ``sensor_noise_std``: per-pixel Gaussian noise (grey levels, a new draw every frame);
    ``gain_jitter``, ``offset_jitter``, ``ramp_jitter``: lighting drawn once per episode (a gain in
    1 ± gain_jitter, an offset, and a left-to-right shadow ramp in grey levels).
    ``randomization``: the randomized world's settings (``EnvConfig.randomization``: a preset and
    items, as ``(key, value)`` pairs, e.g. ``(("preset", "full"),)`` or
    ``(("line", (("gap_rate_per_m", 1.0),)),)``), drawn per episode. All are drawn from
    the env's seeded RNG, so a (track, seed, condition) is one reproducible episode.
    """

    name: str
    sensor_noise_std: float = 0.0
    gain_jitter: float = 0.0
    offset_jitter: float = 0.0
    ramp_jitter: float = 0.0
    randomization: tuple[tuple[str, Any], ...] = ()
    note: str = ""

    def env_options(self) -> dict[str, Any]:
        """Environment keywords for this condition."""
        opts: dict[str, Any] = {
            "sensor": dict(
                noise_std=self.sensor_noise_std,
                gain_jitter=self.gain_jitter,
                offset_jitter=self.offset_jitter,
                ramp_jitter=self.ramp_jitter,
            )
        }
        if self.randomization:
            opts["randomization"] = {
                k: dict(v) if isinstance(v, tuple) else v for k, v in self.randomization
            }
        return opts


CLEAN = Condition("clean", note="the rendered frame as is")
SENSOR_NOISE = Condition(
    "sensor-noise", sensor_noise_std=20.0, note="Gaussian pixel noise, σ = 20 grey levels"
)
LIGHTING = Condition(
    "lighting",
    gain_jitter=0.3,
    offset_jitter=20.0,
    ramp_jitter=60.0,
    note="per-episode gain 1 ± 0.3, offset ± 20, shadow ramp ± 60 grey levels",
)
DISTRACTORS = Condition(
    "distractors",
    randomization=(
        (
            "line",
            (
                ("crossing_rate_per_m", 0.5),
                ("distractor_rate_per_m", 0.5),
                ("patch_rate_per_m", 0.5),
            ),
        ),
    ),
    note="other white objects in view (section 7): crossing lines and junctions, parallel lines,"
    " paper, tape and glare, 0.5 of each per metre",
)
GAPS = Condition(
    "gaps",
    randomization=(("line", (("gap_rate_per_m", 1.0), ("gap_length_m", 0.1))),),
    note="a worn line: 1 gap per metre, each 3-10 cm long",
)
CAMERA_LENS = Condition(
    "camera-lens",
    randomization=(
        (
            "camera",
            (
                ("height_jitter_m", 0.01),
                ("tilt_jitter_deg", 3.0),
                ("pan_offset_jitter_deg", 3.0),
                ("hfov_jitter_deg", 3.0),
                ("k1_jitter", 0.1),
                ("k2_jitter", 0.02),
            ),
        ),
    ),
    note="the camera mounted a little off (height ± 1 cm, tilt, pan and field of view ± 3°) with a"
    " distorting lens (k1 ± 0.1, k2 ± 0.02)",
)
LATENCY = Condition(
    "latency",
    randomization=(("robot", (("latency_min_steps", 1), ("latency_max_steps", 3))),),
    note="the action applies 1-3 control periods late (40-120 ms, drawn per episode)",
)
FULL = Condition(
    "full",
    randomization=(("preset", "full"),),
    note='randomization="full": every item of the randomized world at its moderate value',
)
#: Every condition of the suite, in order.
CONDITIONS: tuple[Condition, ...] = (
    CLEAN,
    SENSOR_NOISE,
    LIGHTING,
    DISTRACTORS,
    GAPS,
    CAMERA_LENS,
    LATENCY,
    FULL,
)


@dataclass(frozen=True)
class TrackCase:
    """One track of the suite, with its group (for summaries)."""

    track: str
    group: str


TRACKS: tuple[TrackCase, ...] = (
    TrackCase("straight", "straight"),
    TrackCase("circle:radius=0.4", "circle"),
    TrackCase("circle:radius=0.6", "circle"),
    TrackCase("circle:radius=1.0", "circle"),
    TrackCase("s-curve", "s-curve"),
    TrackCase("paper", "paper"),
    *(TrackCase(f"random:seed={i}", "random") for i in range(10)),
)


def under_speed_ceiling(options: dict[str, Any], ceiling: float) -> dict[str, Any]:
    """A contender's own env options under a suite's speed ceiling (m/s, the suite's V0).

    The rule: V never exceeds the ceiling. A contender that sets its speed (``control_speed``)
    may slow down, never go faster, so its action's full range maps to [0, ceiling]
    (``max_speed = ceiling``; the env's own default is 2·v0). The paper's laws replay the
    server's V, already capped at v0 (``reference_v``), and keep the env's mapping so that their
    rows stay bit-identical. A contender that asks for more than the ceiling (its own ``v0`` or
    ``max_speed``) is refused.
    """
    opts = dict(options)
    if "v0" in opts and abs(float(opts["v0"])) > ceiling:
        raise ValueError(
            f"v0 {opts['v0']} m/s is above the suite's speed ceiling v0 = {ceiling} m/s:"
            " a contender may drive slower than the suite, never faster"
        )
    if not opts.get("control_speed"):
        return opts
    asked = opts.get("max_speed")
    if asked is not None and float(asked) > ceiling:
        raise ValueError(
            f"max_speed {asked} m/s is above the suite's speed ceiling v0 = {ceiling} m/s;"
            f" a contender that sets its speed may slow down, never exceed it"
        )
    if "reference_law" not in opts:
        opts.setdefault("max_speed", ceiling)
    return opts


@dataclass(frozen=True)
class Suite:
    """Everything that fixes the conditions of a benchmark run.

    Episodes last ``duration_s`` (``max_steps`` = duration/dt) on closed tracks; on open tracks
    they stop ``open_track_margin_m`` before an ideal follower at ``v0`` would reach the end (the
    camera sees up to 0.57 m ahead, so the line's end never enters the picture). Each seed is one
    episode; the start perturbation is drawn by the env's RNG from the seed
    (``lateral_std_m``, ``heading_std_rad``).
    """

    version: str = SUITE_VERSION
    tracks: tuple[TrackCase, ...] = TRACKS
    seeds: tuple[int, ...] = tuple(range(8))
    conditions: tuple[Condition, ...] = CONDITIONS
    duration_s: float = 60.0
    dt: float = default_of("dt")
    v0: float = default_of("v0")
    width: int = default_of("camera.width")
    height: int = default_of("camera.height")
    lateral_std_m: float = 0.02
    heading_std_rad: float = 0.1
    max_omega: float = 2.0
    #: Horizon of the built-in laws (m ahead of P); k·Z uses k = 4·V0/H² at the row's effective H.
    horizon_m: float = default_of("reference_horizon_m")
    open_track_margin_m: float = 0.6
    extra_env: tuple[tuple[str, Any], ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        limit = self.max_wheel_speed()
        if limit is not None and abs(self.v0) > limit:
            raise ValueError(
                f"v0 (the speed ceiling) is {abs(self.v0)} m/s, above"
                f" wheel_limits.max_wheel_speed = {limit} m/s: no wheel can drive that fast;"
                f" give v0 in (0, {limit}]"
            )

    def max_wheel_speed(self) -> float | None:
        """The wheel-speed limit of this suite's envs (m/s), None without wheel limits."""
        wheels = dict(self.extra_env).get("wheel_limits")
        return None if not wheels else float(dict(wheels)["max_wheel_speed"])

    def is_race(self) -> bool:
        """Whether this is the race (its rows carry the race figures: progress rate, first lap)."""
        return self.version.startswith(RACE_PREFIX)

    def contender_env_options(self, options: dict[str, Any]) -> dict[str, Any]:
        """A contender's own env options under this suite's speed ceiling
        (:func:`under_speed_ceiling` at ``v0``)."""
        return under_speed_ceiling(options, abs(self.v0))

    def env_options(self, track: str, max_steps: int, condition: Condition) -> dict[str, Any]:
        """The keywords of ``gym.make_vec("LineFollow-v1", ...)`` for one track of this suite."""
        opts: dict[str, Any] = dict(
            track=track,
            width=self.width,
            height=self.height,
            dt=self.dt,
            v0=self.v0,
            max_steps=int(max_steps),
            lateral_std_m=self.lateral_std_m,
            heading_std_rad=self.heading_std_rad,
            reference_horizon_m=self.horizon_m,
        )
        # a section given as (key, value) pairs (the suite is frozen, so hashable) goes as a dict
        opts.update({k: dict(v) if k == "wheel_limits" else v for k, v in self.extra_env})
        opts.update(condition.env_options())
        return opts

    def max_steps(self, length_m: float, closed: bool) -> int:
        """Episode length in steps on a track of this length."""
        steps = int(round(self.duration_s / self.dt))
        if not closed:
            steps = min(
                steps, int((length_m - self.open_track_margin_m) / (abs(self.v0) * self.dt))
            )
        return max(steps, 1)

    def subset(
        self,
        tracks: Sequence[str] | None = None,
        seeds: Sequence[int] | None = None,
        conditions: Sequence[str] | None = None,
        **changes: Any,
    ) -> Suite:
        """A smaller (or changed) suite; its rows still say exactly what ran."""
        s = self
        if conditions is not None:
            by_name = {c.name: c for c in self.conditions}
            unknown = [c for c in conditions if c not in by_name]
            if unknown:
                raise ValueError(f"unknown condition(s) {unknown}; known: {sorted(by_name)}")
            s = replace(s, conditions=tuple(by_name[c] for c in conditions))
        if tracks is not None:
            known = {t.track: t for t in self.tracks}
            s = replace(s, tracks=tuple(known.get(t, TrackCase(t, "other")) for t in tracks))
        if seeds is not None:
            s = replace(s, seeds=tuple(int(x) for x in seeds))
        # anything but a subset of tracks and seeds changes the numbers: say so in the version
        return replace(s, version=f"{self.version}+custom", **changes) if changes else s

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description of the suite."""
        d = asdict(self)
        d["tracks"] = [t.track for t in self.tracks]
        d["extra_env"] = dict(self.extra_env)
        return d


#: The suite of version :data:`SUITE_VERSION`.
DEFAULT_SUITE = Suite()

#: Versions of the race start with this.
RACE_PREFIX = "race-"
#: Version of the race below; its rows are never compared with the standard suite's. race-2:
#: ω up to :data:`RACE_MAX_OMEGA` (race-1 kept suite v3's 2 rad/s, which no law can lap the race's
#: bends under: the full system at a = 16 m/s² lost the 0.6 m circle in 0.96 s).
RACE_VERSION = f"{RACE_PREFIX}2"
#: The race's wheels: the paper's axle, each wheel at most 2 m/s (docs/paper.md's fast run).
RACE_WHEEL_LIMITS = (("axle_m", 0.074), ("max_wheel_speed", 2.0))
#: The race's ω range (rad/s): the suite's tightest bend (0.4 m) at the 2 m/s ceiling needs 5
#: rad/s, and the corrections on top of it some more; the wheels alone would allow 54.
RACE_MAX_OMEGA = 8.0

#: The race: the fast run of docs/paper.md on the suite's 16 tracks × 8 seeds, clean world,
#: 320×240, wheels ≤ 2 m/s, a speed ceiling v0 = 2 m/s and ω up to 8 rad/s. Its rows add the
#: progress rate along the centre line and the first-lap time on closed tracks (see
#: docs/benchmark.md, "Race").
RACE_SUITE = Suite(
    version=RACE_VERSION,
    conditions=(CLEAN,),
    v0=2.0,
    max_omega=RACE_MAX_OMEGA,
    extra_env=(("wheel_limits", RACE_WHEEL_LIMITS),),
)
