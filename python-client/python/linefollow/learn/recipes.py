"""The learners' settings, one class per learner, all named ``<Learner>Recipe``: every field has
its default, is checked when the recipe is made (a ValueError names the field and the allowed
range) and is saved with the model, so a saved model says how it was trained.

- :class:`PPOTorchRLRecipe`: :mod:`~linefollow.learn.ppo_torchrl`;
- :class:`DAggerRecipe`: :mod:`~linefollow.learn.dagger`;
- :class:`PPOSB3Recipe`: :mod:`~linefollow.learn.ppo_sb3`;
- :class:`CEMRecipe`: :mod:`~linefollow.learn.cem`.

The first three share :class:`~linefollow.learn.agent.AgentSettings` (the frame stack and the
rate limit) and :class:`RunSettings` (the seed, the validation's size, the episodes' env). numpy
only: the torch learners' recipes are read and checked without torch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import InitVar, asdict, dataclass, field
from typing import Any, ClassVar

from ..evaluation.contenders import RACE_PAPER_LATERAL_ACCEL
from ..evaluation.suite import RACE_MAX_OMEGA, RACE_SUITE, RACE_WHEEL_LIMITS
from .agent import AgentSettings
from .tracks import SB3_TRAIN_TRACKS, TRAIN_TRACKS, TRAINING_ENV


@dataclass
class RunSettings:
    """What every learner's recipe has besides its algorithm: the seed and the validation's size
    (seeds × episodes of ``eval_duration_s``); the checks of the settings and their saved form."""

    seed: int = 0
    eval_seeds: int = 2
    eval_duration_s: float = 20.0
    #: the env keywords of the training episodes (besides the tracks)
    env: dict[str, Any] = field(default_factory=lambda: dict(TRAINING_ENV))

    #: checked by :meth:`check` wherever a recipe has them: integers >= 1, finite numbers > 0
    COMMON_INTEGERS: ClassVar = (
        "timesteps",
        "num_envs",
        "eval_every",
        "eval_seeds",
        "torch_threads",
    )
    COMMON_POSITIVE: ClassVar = ("learning_rate", "max_rate", "max_omega", "eval_duration_s")

    def check(
        self,
        integers: Sequence[str] = (),
        positive: Sequence[str] = (),
        non_negative: Sequence[str] = (),
        widths: Sequence[str] = (),
    ) -> None:
        """Raises ValueError naming the recipe's field and the allowed range: ``integers`` (and
        those of :data:`COMMON_INTEGERS` it has) must be integers >= 1, ``positive`` (and those
        of :data:`COMMON_POSITIVE`) finite numbers > 0, ``non_negative`` finite numbers >= 0,
        ``widths`` non-empty sequences of integers >= 1."""
        cls = type(self).__name__
        integers = [*(f for f in self.COMMON_INTEGERS if hasattr(self, f)), *integers]
        positive = [*(f for f in self.COMMON_POSITIVE if hasattr(self, f)), *positive]
        for name in integers:
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{cls}.{name} must be an integer >= 1, got {v!r}")
        for name in positive:
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{cls}.{name} must be a finite number > 0, got {v!r}")
        for name in non_negative:
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{cls}.{name} must be a finite number >= 0, got {v!r}")
        for name in widths:
            v = getattr(self, name)
            if not v or min(v) < 1:
                raise ValueError(f"{cls}.{name} must be widths >= 1, got {v!r}")

    def as_dict(self) -> dict[str, Any]:
        """Every setting, tuples as lists (the form saved with the model, JSON)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass
class PPOTorchRLRecipe(AgentSettings, RunSettings):
    """Every setting of a :mod:`~linefollow.learn.ppo_torchrl` run (saved with the model)."""

    #: env-steps of the learning-rate schedule (the run stops there or at ``max_wall_s``)
    timesteps: int = 3_000_000
    max_wall_s: float = 0.0
    #: robots of the one server (the runs behind this choice: docs/results/training.md)
    num_envs: int = 256
    #: env-steps per env per update
    rollout: int = 32
    epochs: int = 4
    minibatch: int = 2048
    learning_rate: float = 1e-3
    gamma: float = 0.98
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coef: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    reward_scale: float = 0.1
    reward_peak_m: float = 0.05
    net_arch: tuple[int, ...] = (64, 64)
    log_std_init: float = -1.5
    row_block: int = 4
    col_block: int = 4
    row_norm: str = "ramp"
    features: str = "rows"
    action: str = "target"
    train_tracks: tuple[str, ...] = TRAIN_TRACKS
    eval_every: int = 200_000
    #: torch's threads in the update (the server waits while torch computes and vice versa:
    #: they share cores)
    torch_threads: int = 2
    #: torch's threads in the rollout, where the server steps between the policy's small forward
    #: passes: a second thread, left spinning after each pass, takes a core from the server
    rollout_threads: int = 1
    device: str = "cpu"
    #: the state agent's corrections of the full system (``features="state"``,
    #: :class:`~linefollow.learn.agent.StateAgent`): ω by up to this many rad/s, V by up to this
    #: share of the law's
    omega_residual: float = 1.0
    speed_residual: float = 0.3

    def __post_init__(self) -> None:
        self.check(
            integers=("rollout", "epochs", "minibatch", "rollout_threads"),
            positive=("reward_scale", "reward_peak_m", "omega_residual", "speed_residual"),
            widths=("net_arch",),
        )
        state = self.features == "state"
        if self.features not in ("rows", "state") or (self.action == "residual") != state:
            raise ValueError(
                "PPOTorchRLRecipe.features must be 'rows' (with action 'target' or 'rate') or"
                f" 'state' (with action 'residual'), got {self.features!r} and {self.action!r}"
            )
        if state and not (
            self.env.get("reference_law") == "paper"
            and self.env.get("reference_perception") == "exact"
            and self.env.get("control_speed")
        ):
            raise ValueError(
                "PPOTorchRLRecipe.env must run the full system with exact perception"
                " (reference_law 'paper', reference_perception 'exact') and control_speed for"
                " features 'state': the agent corrects the law's ω and V"
            )
        if not (0 < self.gamma <= 1 and 0 <= self.gae_lambda <= 1):
            raise ValueError(
                f"PPOTorchRLRecipe.gamma must be in (0, 1] and gae_lambda in [0, 1], got "
                f"{self.gamma!r}, {self.gae_lambda!r}"
            )
        if self.device not in ("cpu", "cuda"):
            raise ValueError(
                f"PPOTorchRLRecipe.device must be 'cpu' or 'cuda', got {self.device!r}"
            )


#: the fewest rows a :class:`DAggerRecipe` may crop to (the network's first layer reads 4×4 patches)
PIXEL_MIN_ROWS = 8

#: The settings of ``models/pixel_agent.pt``'s 45-minute recipe where they differ from
#: :class:`DAggerRecipe`'s defaults (its run: ``python -m linefollow.learn.pixel --seed 2
#: --max-wall-s 2700 --batch 128 --eval-every 250000 --eval-seeds 2 --eval-conditions clean
#: distractors --weight-average 0``, before ``later_wins_ties``).
SHIPPED_PIXEL_AGENT: dict[str, Any] = dict(
    seed=2,
    max_wall_s=2700.0,
    batch=128,
    eval_every=250_000,
    eval_seeds=2,
    eval_conditions=("clean", "distractors"),
    weight_average=0.0,
    later_wins_ties=False,
)


@dataclass
class DAggerRecipe(AgentSettings, RunSettings):
    """Every setting of a :mod:`~linefollow.learn.dagger` run (saved with the model). The
    defaults are the two-minute recipe (docs/pixel-agent.md, "The two-minute recipe"); the
    shipped agent's 45-minute recipe is these with :data:`SHIPPED_PIXEL_AGENT`'s settings."""

    max_wall_s: float = 120.0
    #: env-steps at most (the run stops there or at ``max_wall_s``)
    timesteps: int = 5_000_000
    #: robots per server
    num_envs: int = 32
    #: one server per entry, each a training world (:func:`~linefollow.learn.dagger.worlds`):
    #: ``full`` (the randomized world) or ``mild`` (lighting and noise)
    worlds: tuple[str, ...] = ("full", "mild")
    #: white objects per metre of each kind (crossing lines, parallel lines, patches) in training
    distractor_rate: float = 0.7
    #: gaps in the line per metre added to both training worlds, and their longest length (0:
    #: none added, the full world keeping its preset's own, rarer ones)
    gap_rate: float = 0.0
    gap_length_m: float = 0.1
    hidden: int = 64
    learning_rate: float = 1e-3
    #: frames per update: 64 robots' frames per step, so each frame is in one update on average
    batch: int = 64
    updates_per_step: int = 1
    buffer: int = 150_000
    #: env-steps over which the teacher's share of episodes goes from 1 to 0
    beta_steps: int = 200_000
    huber_delta: float = 0.05
    #: the decay per update of the moving average of the student's weights that is validated
    #: and saved (0: the student's own weights, as the shipped agent's recipe); the student that
    #: acts keeps its own
    weight_average: float = 0.999
    train_tracks: tuple[str, ...] = TRAIN_TRACKS
    eval_every: int = 60_000
    #: the validation's seeds per track and condition: 5 tracks × 4 seeds × 3 conditions, 60
    #: episodes (about 6 s at 80×60), enough to rank a run's points and its seeds
    eval_seeds: int = 4
    #: the validation's conditions (the best model has the fewest lost over them, then the lowest
    #: mean |e|)
    eval_conditions: tuple[str, ...] = ("clean", "distractors", "full")
    #: a validation point with as few lost as the best is the new best (the averaged weights of
    #: later points have seen more; :class:`~linefollow.learn.runs.Run`); False: the lower mean
    #: |e| wins a tie, as in the shipped agent's recipe
    later_wins_ties: bool = True
    torch_threads: int = 1
    server_threads: int = 1
    #: the convolutions' output channels (:class:`~linefollow.learn.nets.PixelNet`): their
    #: number is the network's depth, each the width of its layer
    channels: tuple[int, ...] = (16, 32, 32)
    #: the rows of the frame the network reads, (first, past the last): () all of them; saved
    #: with the model, so the benchmark's loader crops as training did
    crop_rows: tuple[int, ...] = ()
    #: where the network runs, "cpu" or "cuda" (the envs and the validation stay on the CPU)
    device: str = "cpu"
    #: the teacher: "" section 6 with exact perception (the server's ω, per frame); or the path
    #: of a race teacher (``python -m linefollow.learn.teacher``'s ``best.pt``), whose ω and V
    #: the student learns as a curvature and a speed (:class:`DriverRecipe`)
    teacher: str = ""
    #: the frame (width, height) the agent sees, set into ``env`` when the recipe is made (not a
    #: field: ``env`` keeps the size); () keeps ``env``'s. The suite's 320×240 frames are
    #: block-averaged to it, so it must divide them by one factor: 80×60, 40×30, 160×120 ...
    frame: InitVar[tuple[int, ...]] = ()

    #: the suite's frame, which the agent's frame must block-average from
    SUITE_FRAME: ClassVar = (320, 240)

    def __post_init__(self, frame: tuple[int, ...] = ()) -> None:
        self.check(
            integers=(
                *("stack", "hidden", "batch", "buffer", "beta_steps", "server_threads"),
                "updates_per_step",
            ),
            positive=("huber_delta",),
            non_negative=("gap_rate", "gap_length_m", "distractor_rate"),
            widths=("channels",),
        )
        if frame:
            if len(frame) != 2:
                raise ValueError(f"DAggerRecipe.frame must be (width, height), got {frame!r}")
            self.env = {**self.env, "width": frame[0], "height": frame[1]}
        w, h = self.env["width"], self.env["height"]
        sw, sh = self.SUITE_FRAME
        if not (w >= 8 and sw % w == 0 and sh % h == 0 and sw // w == sh // h):
            raise ValueError(
                f"DAggerRecipe.frame must be the suite's {sw}×{sh} divided by one integer (80×60,"
                f" 40×30 ...; at least 8 wide), got {w}×{h}"
            )
        rows = self.crop_rows
        if rows and not (
            len(rows) == 2 and 0 <= rows[0] and rows[0] + PIXEL_MIN_ROWS <= rows[1] <= h
        ):
            raise ValueError(
                f"DAggerRecipe.crop_rows must be () or (first, end) with 0 <= first, first +"
                f" {PIXEL_MIN_ROWS} <= end <= the frame's height {h}, got {rows!r}"
            )
        if self.batch > self.buffer:
            raise ValueError(
                f"DAggerRecipe.batch must be <= buffer ({self.buffer}), got {self.batch!r}"
            )
        if not 0.0 <= self.weight_average < 1.0:
            raise ValueError(
                "DAggerRecipe.weight_average must be in [0, 1) (0: no average), got"
                f" {self.weight_average!r}"
            )
        if not self.worlds or any(w not in ("full", "mild") for w in self.worlds):
            raise ValueError(
                "DAggerRecipe.worlds must be one or more of 'full' and 'mild' (one server each),"
                f" got {self.worlds!r}"
            )
        if self.device not in ("cpu", "cuda"):
            raise ValueError(f"DAggerRecipe.device must be 'cpu' or 'cuda', got {self.device!r}")
        from ..evaluation.suite import CONDITIONS

        known = {c.name for c in CONDITIONS}
        if not self.eval_conditions or not set(self.eval_conditions) <= known:
            raise ValueError(
                f"DAggerRecipe.eval_conditions must name conditions of {sorted(known)}, got "
                f"{self.eval_conditions!r}"
            )

    def as_dict(self) -> dict[str, Any]:
        d = super().as_dict()
        # what the benchmark's loader reads (nets.load)
        d.update(network="cnn", features="frames", action="drive" if self.teacher else "target")
        return d


@dataclass
class PPOSB3Recipe(AgentSettings, RunSettings):
    """Every setting of a :mod:`~linefollow.learn.ppo_sb3` run (saved with the model)."""

    timesteps: int = 1_200_000
    train_tracks: tuple[str, ...] = SB3_TRAIN_TRACKS
    #: envs per (track, condition) server: 8 tracks × 3 conditions × 1 = 24 envs
    envs_per_track: int = 1
    n_steps: int = 256
    batch_size: int = 512
    n_epochs: int = 10
    learning_rate: float = 3e-4
    #: "constant", or "linear": decays to 0 at ``timesteps`` (finer steps late, when precision is
    #: what is left)
    lr_schedule: str = "linear"
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    target_kl: float = 0.03
    features_dim: int = 128
    #: the observation: "frames" (stacked 80×60 frames, CnnPolicy) or "rows" (row bands, MlpPolicy)
    features: str = "rows"
    #: the network's output: "target" (a target ω, rate-limited) or "rate" (Δω itself)
    action: str = "target"
    row_block: int = 4
    #: "rows" only: how a band's ground is taken out, "median" (an offset cancels) or "ramp" (an
    #: offset, a gain and a shadow ramp cancel) (``agent.RowStack``)
    row_norm: str = "ramp"
    #: hidden layers of the MLP policy and value networks ("rows" only)
    net_arch: tuple[int, ...] = (256, 256)
    #: log of the initial exploration std: −2 is 0.135 × max_omega
    log_std_init: float = -2.0
    #: benchmark conditions the training servers render (one server per track and condition)
    train_conditions: tuple[str, ...] = ("clean", "lighting", "sensor-noise")
    #: 0: the env's reward; > 0: :func:`~linefollow.learn.reward.peaked_reward` with this peak
    #: (m), the env then run with ``reward.lateral_weight = 0`` (its reward is the progress term
    #: alone)
    reward_peak_m: float = 0.05
    #: benchmark conditions of the validation runs
    eval_conditions: tuple[str, ...] = ("clean", "lighting")
    #: torch's thread count: with more threads than free cores torch's OpenMP spins
    torch_threads: int = 1
    eval_every: int = 60_000
    #: stop (keeping the best model) after this many seconds of training; 0: no limit
    max_wall_s: float = 0.0


@dataclass(frozen=True)
class CEMRecipe:
    """The budget and set-up of a :mod:`~linefollow.learn.cem` run (stored in the saved policy)."""

    #: Training tracks: none of them is in the benchmark suite (held out: all suite tracks).
    tracks: tuple[str, ...] = (
        "random:seed=1000",
        "random:seed=1001",
        "circle:radius=0.5,clockwise=true",
    )
    iterations: int = 20
    population: int = 24
    elite: int = 6
    episodes_per_track: int = 2
    episode_steps: int = 375
    #: Penalty per unit of |Δaction| between steps (smooth steering generalises better).
    effort_weight: float = 0.5
    #: The env's ``lateral_weight`` while training: (e / 0.25 m)² per step is tiny at the default 1,
    #: so the learner would ignore a 4 cm error; 20 makes it cost 0.5 per step.
    lateral_weight: float = 20.0
    init_std: float = 1.0
    min_std: float = 0.05
    rows: int = 3
    cols: int = 16
    width: int = 80
    height: int = 60
    max_omega: float = 2.0
    lateral_std_m: float = 0.02
    heading_std_rad: float = 0.1
    seed: int = 0


#: The race teacher's training env (:class:`RaceTeacherRecipe`): the race's wheels, ceiling and ω
#: range (:data:`~linefollow.evaluation.suite.RACE_SUITE`), the full system with exact perception
#: at the race's bound a as the reference law, and small frames (the teacher reads no pixels).
RACE_TEACHER_ENV: dict[str, Any] = dict(
    TRAINING_ENV,
    width=40,
    height=30,
    v0=RACE_SUITE.v0,
    max_speed=RACE_SUITE.v0,
    max_omega=RACE_MAX_OMEGA,
    wheel_limits=dict(RACE_WHEEL_LIMITS),
    control_speed=True,
    reference_law="paper",
    reference_perception="exact",
    reference_lateral_accel=RACE_PAPER_LATERAL_ACCEL,
)


@dataclass
class RaceTeacherRecipe(PPOTorchRLRecipe):
    """The race's privileged teacher (``python -m linefollow.learn.teacher``): PPO on the exact
    state (:class:`~linefollow.learn.agent.StateAgent`), correcting the full system's ω and V in
    the race's settings; validated on the race's settings too."""

    max_wall_s: float = 300.0
    timesteps: int = 5_000_000
    features: str = "state"
    action: str = "residual"
    max_omega: float = RACE_MAX_OMEGA
    net_arch: tuple[int, ...] = (64, 64)
    log_std_init: float = -1.0
    eval_every: int = 500_000
    env: dict[str, Any] = field(default_factory=lambda: dict(RACE_TEACHER_ENV))


#: The driver's training env (:class:`DriverRecipe`): the race teacher's (the race's wheels,
#: ceiling and ω range, the full system with exact perception serving the teacher's inputs) at
#: the pixel agent's 80×60.
DRIVER_ENV: dict[str, Any] = dict(RACE_TEACHER_ENV, width=80, height=60)


@dataclass
class DriverRecipe(DAggerRecipe):
    """The pixel driver (``python -m linefollow.learn.driver``): DAgger from the race teacher in
    the randomized worlds at the race's speeds, the student commanding a curvature and a speed
    (:class:`~linefollow.learn.agent.DriverAgent`); validated on the race's settings."""

    teacher: str = "models/race_teacher.pt"
    max_wall_s: float = 300.0
    max_omega: float = RACE_MAX_OMEGA
    eval_conditions: tuple[str, ...] = ("clean", "full")
    env: dict[str, Any] = field(default_factory=lambda: dict(DRIVER_ENV))

    def __post_init__(self, frame: tuple[int, ...] = ()) -> None:
        super().__post_init__(frame)
        if not self.teacher:
            raise ValueError(
                "DriverRecipe.teacher must be the path of a race teacher's .pt"
                " (python -m linefollow.learn.teacher)"
            )
