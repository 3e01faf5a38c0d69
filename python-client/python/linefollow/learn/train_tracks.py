"""The tracks of :mod:`linefollow.learn.train` and of the pixel agent, without torch (the
PuffeRL rate measurement reads them in a venv of its own). Disjoint from the validation tracks
(:data:`linefollow.learn.ppo_core.VALIDATION_TRACKS`) and the suite's: checked at every start."""

#: Training tracks: per-episode random tracks (half the envs) and tight bends both ways, which
#: random tracks alone rarely hold. None of them is a suite, validation or held-out track.
TRAIN_TRACKS: tuple[str, ...] = (
    "random",
    "circle:radius=0.35",
    "random",
    "circle:radius=0.45,clockwise=true",
    "random",
    "s-curve:radius=0.4,arc_deg=120",
    "random",
    "circle:radius=0.75,clockwise=true",
)
#: Held-out tracks: used by no training, validation or suite run; reported, never tuned on.
HELD_OUT_TRACKS: tuple[str, ...] = (
    "circle:radius=0.38,clockwise=true",
    "circle:radius=0.8",
    "s-curve:radius=0.45,arc_deg=100",
    "s-curve:radius=0.6,arc_deg=170",
    *(f"random:seed={5000 + i}" for i in range(6)),
)
