"""A grid of camera frames from each condition of the benchmark suite (rows) and a few seeds
(columns).

    python examples/randomization_grid.py --out docs/randomization-grid.png

Each frame is what the robot's camera sees a few steps after a seeded reset on the paper track,
driven by the paper's k·Z law (the server's reference law), under the condition's settings
(``linefollow.evaluation.suite.CONDITIONS``: the clean world, sensor noise, lighting, then the
randomized world's distractors, gaps, camera-lens and full).
"""

from __future__ import annotations

import argparse

import numpy as np


def frames_of(condition, seeds, steps: int, track: str):
    import gymnasium as gym
    import linefollow  # noqa: F401  (registers the envs)
    from linefollow.evaluation.suite import DEFAULT_SUITE

    opts = DEFAULT_SUITE.env_options(track, max_steps=0, condition=condition)
    env = gym.make("LineFollow-v1", **opts)
    out = []
    try:
        for seed in seeds:
            obs, info = env.reset(seed=seed)
            for _ in range(steps):
                omega = info["reference_omega"] if np.isfinite(info["reference_omega"]) else 0.0
                obs, _, terminated, truncated, info = env.step(
                    np.array([omega / 2.0], dtype=np.float32)
                )  # max_omega = 2 rad/s
                if terminated or truncated:
                    break
            out.append(obs[..., 0])
    finally:
        env.close()
    return out


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="docs/randomization-grid.png")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    p.add_argument(
        "--steps", type=int, default=40, help="steps after the reset before the frame is taken"
    )
    p.add_argument("--track", default="paper")
    a = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from linefollow.evaluation.suite import CONDITIONS

    fig, axes = plt.subplots(
        len(CONDITIONS),
        len(a.seeds),
        figsize=(2.2 * len(a.seeds), 1.75 * len(CONDITIONS)),
        squeeze=False,
    )
    for row, condition in zip(axes, CONDITIONS):
        for col, (ax, frame) in enumerate(
            zip(row, frames_of(condition, a.seeds, a.steps, a.track))
        ):
            ax.imshow(frame, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if col == 0:
                ax.set_ylabel(condition.name, fontsize=9)
            if row is axes[0]:
                ax.set_title(f"seed {a.seeds[col]}", fontsize=9)
    fig.suptitle(f"camera frames on the {a.track} track, suite conditions (rows)", fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
