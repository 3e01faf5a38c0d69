"""What the pixel agent responds to: an occlusion map on a frame with a white patch and a crossing
line, next to the frame (needs torch and matplotlib: pip install './python-client[train,bench]').

    python examples/pixel_saliency.py --policy models/pixel_agent.pt --out docs/pixel-saliency.png

It drives a straight track under dense white marks (patches and crossing lines, 3 per metre each)
with the exact-perception teacher, keeps the first frame (from ``--from-step`` on) that holds both a
patch-sized blob and a crossing line beside the line, and then for every 4×4 window of the 80×60
frame greys it out (the frame's median, in both stacked frames) and records how far the agent's
target ω moves. Bright in the map: pixels the agent's command depends on. The paper's law, for
comparison, thresholds one row and takes the middle of the first and last bright pixel, so
anything bright on its row moves its Z.
"""

from __future__ import annotations

import argparse

import numpy as np


def occlusion_map(controller, stack: np.ndarray, window: int = 4) -> np.ndarray:
    """|Δ target| (rad/s) when each window × window block of the frames is set to the median."""
    import torch

    h, w = stack.shape[:2]
    grey = np.median(stack[..., :-1]).astype(np.uint8)
    probes = []
    for r in range(0, h, window):
        for c in range(0, w, window):
            p = stack.copy()
            p[r : r + window, c : c + window, :-1] = grey
            probes.append(p)
    with torch.no_grad():
        base, _ = controller.actor(torch.from_numpy(stack[None]))
        out, _ = controller.actor(torch.from_numpy(np.stack(probes)))
    max_omega = controller.recipe["max_omega"]
    delta = np.abs(out.numpy()[:, 0] - base.numpy()[0, 0]) * max_omega
    return delta.reshape(h // window, w // window)


def find_frame(from_step: int, seed: int):
    """A frame stack (80×60, the agent's input) with a patch and a crossing line in view."""
    from linefollow.learn.agent import AgentState
    from linefollow.vector import LineFollowVectorEnv

    env = LineFollowVectorEnv(
        num_envs=1,
        track="straight",
        width=80,
        height=60,
        reference_law="section6",
        reference_perception="exact",
        randomization=dict(line=dict(patch_rate_per_m=3.0, crossing_rate_per_m=3.0)),
    )
    agent = AgentState(1, stack=2)
    frames, info = env.reset(seed=seed)
    obs = agent.observe(frames, np.ones(1, dtype=bool))
    try:
        for step in range(2000):
            frame = frames[0, :, :, 0]
            bright = frame > 150
            wide_rows = int((bright.sum(axis=1) > 25).sum())  # a crossing line spans the frame
            blob = int(bright[:, :25].sum() + bright[:, 55:].sum())  # white off the line's path
            if step >= from_step and wide_rows >= 2 and blob >= 60:
                return obs[0], step, float(info["reference_omega"][0])
            target = np.nan_to_num(info["reference_omega"]) / 2.0
            frames, _, term, trunc, info = env.step(agent.act(target[:, None]))
            obs = agent.observe(frames, np.asarray(info["step"]) == 0)
    finally:
        env.close()
    raise RuntimeError("no frame with both marks in 2,000 steps: try another --seed")


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="models/pixel_agent.pt")
    p.add_argument("--out", default="docs/pixel-saliency.png")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--from-step", type=int, default=50)
    a = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch
    from linefollow.learn import nets

    controller = nets.load(a.policy)
    stack, step, teacher = find_frame(a.from_step, a.seed)
    with torch.no_grad():
        loc, _ = controller.actor(torch.from_numpy(stack[None]))
    student = float(loc[0, 0]) * controller.recipe["max_omega"]
    sal = occlusion_map(controller, stack)
    frame = stack[..., -2]
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
    ax[0].imshow(frame, cmap="gray", vmin=0, vmax=255)
    ax[0].set_title(f"the frame (80×60, step {step})")
    ax[1].imshow(sal, cmap="magma", interpolation="nearest")
    ax[1].set_title("occlusion map: |Δ target ω| (rad/s)")
    ax[2].imshow(frame, cmap="gray", vmin=0, vmax=255)
    big = np.kron(sal, np.ones((4, 4)))
    ax[2].imshow(big, cmap="magma", alpha=0.6, interpolation="nearest")
    ax[2].set_title(f"overlay; agent ω {student:+.3f}, teacher {teacher:+.3f} rad/s")
    for x in ax:
        x.set_xticks([])
        x.set_yticks([])
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(f"wrote {a.out}: step {step}, agent ω {student:+.3f}, teacher ω {teacher:+.3f} rad/s")


if __name__ == "__main__":
    main()
