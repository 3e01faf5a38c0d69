"""The pictures of docs/watching.md: the default picture on the paper track under ``clean`` and
``full`` (the reference law driving, seed 3, 4.8 s in), and the README's GIF of the paper's full
system lapping the paper track (``sim-server run --video``: V up to 2 m/s, a = 4 m/s², wheels
≤ 2 m/s, as in docs/paper.md's fastest row).

    python examples/watching_pictures.py [--out docs]
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import numpy as np
from linefollow import LineFollowEnv
from linefollow._server import find_server
from PIL import Image


def picture(preset: str, seed: int = 3, steps: int = 120) -> np.ndarray:
    env = LineFollowEnv(render_mode="rgb_array", track="paper", randomization={"preset": preset})
    try:
        _, info = env.reset(seed=seed)
        for _ in range(steps):
            # the served reference law's ω, as an action in [-1, 1] of max_omega = 2 rad/s
            action = np.array([info["reference_omega"] / 2.0], np.float32)
            _, _, _, _, info = env.step(action)
        return env.render()
    finally:
        env.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--gif-seconds", type=float, default=7.2)
    args = ap.parse_args()
    for preset, name in (("none", "clean"), ("full", "full")):
        Image.fromarray(picture(preset)).save(args.out / f"watching-{name}.png", optimize=True)
    gif = args.out / "watching-paper.gif"
    subprocess.run(
        [find_server(), "run", "--controller", "paper", "--track", "paper", "--quiet"]
        + ["--v0", "2", "--lateral-accel", "4", "--max-wheel-speed", "2"]
        + ["--duration", str(args.gif_seconds), "--out", "/tmp/watching-paper"]
        + ["--video", str(gif)],
        check=True,
    )
    print(f"wrote {args.out}/watching-clean.png, watching-full.png, {gif.name}")


if __name__ == "__main__":
    main()
