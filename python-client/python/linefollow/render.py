"""``render_mode="rgb_array"``: the server's picture of an env (``sim-server/src/view/``): the
top view around the robot (the track at its true width, the episode's marks, the robot, its
trail, the camera's footprint, the horizon line, image Z and exact Z), the camera frame scaled
up with the horizon row marked, and a caption (t, e, Z, ω, V, seed, track). The server holds the
geometry, so it draws; it draws only when asked, and the same seed gives the same bytes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from . import _protocol as P

#: ``render_view`` values: the top view following the robot, or the whole track, fixed.
RENDER_VIEWS = {"follow": P.FRAMING_FOLLOW, "track": P.FRAMING_WHOLE_TRACK}
#: The default picture width (px).
DEFAULT_RENDER_WIDTH = 640


@dataclass(frozen=True)
class RenderSettings:
    """The picture's width (px) and framing, checked when the env is made."""

    width: int = DEFAULT_RENDER_WIDTH
    framing: int = P.FRAMING_FOLLOW

    @classmethod
    def of(cls, render_width: Any, render_view: Any) -> RenderSettings:
        """Checks the keywords; errors name the field and the allowed values."""
        lo, hi = P.RENDER_WIDTH_MIN, P.RENDER_WIDTH_MAX
        if (
            isinstance(render_width, bool)
            or not isinstance(render_width, (int, np.integer))
            or not lo <= int(render_width) <= hi
            or int(render_width) % 2
        ):
            raise ValueError(
                f"invalid `render_width`: {render_width!r} is outside the allowed range: even "
                f"numbers in [{lo}, {hi}] px"
            )
        if render_view not in RENDER_VIEWS:
            raise ValueError(
                f"invalid `render_view`: {render_view!r}; allowed: "
                + ", ".join(repr(v) for v in RENDER_VIEWS)
            )
        return cls(int(render_width), RENDER_VIEWS[render_view])

    def picture(
        self, conn: Any, env: int, seed: int | None, record: np.void, frame: np.ndarray
    ) -> np.ndarray:
        """Env ``env``'s picture, ``(H, W, 3) uint8``, from the record and frame last returned."""
        return conn.render(
            env,
            self.width,
            self.framing,
            seed,
            record.tobytes(),
            np.ascontiguousarray(frame, dtype=np.uint8).tobytes(),
        )


def no_render_mode() -> None:
    """What ``render()`` does without a render mode: gymnasium's warning (it returns None)."""
    gym.logger.warn("render() called without render_mode='rgb_array'")


def centre_line_of(hello: Mapping[str, Any]) -> np.ndarray:
    """The track's centre line as ``(M, 2)`` world points (m), from the server's handshake."""
    return np.asarray(hello.get("track_centre_line", []), dtype=np.float64).reshape(-1, 2)
