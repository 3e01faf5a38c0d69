"""``RerunRecorder``: log what an env does to Rerun (``rerun-sdk``, the ``viz`` extra), the viewer
robotics users keep their episodes in.

Per step, for each logged env: the camera image (``camera``), the top view as 2D primitives
(``top/track``, the track's centre line once, static; ``top/robot``, P and its heading;
``top/trail``, the last seconds of P's path; ``top/footprint``, the ground the camera sees) and
the scalars ``scalars/lateral_error``, ``scalars/z_exact`` (where the line crosses the horizon),
``scalars/omega``, ``scalars/v`` and ``scalars/reward``; each episode's start, with its seed, as a
text log (``episode``). Everything is on the ``step`` timeline (the recorder's count of resets and
steps). A vector env's sub-env ``i`` logs under ``env{i}/``.

The top view is in world metres with y pointing down the screen (Rerun's 2D convention): points
are logged as (x, -y), so the view is the world seen from above, not mirrored.
The centre line and the camera's ground footprint come from the server's handshake (the track
model and the camera model, ``CameraModel::ground_outline``); the footprint is the configured
camera's, turned with the pan joint.
"""

from __future__ import annotations

import collections
import os
import shutil
import sys
from collections.abc import Sequence
from typing import Any
from urllib.parse import quote

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from ..errors import optional_dependency

#: The scalars logged per step, under ``scalars/`` (reward after a step only, z_exact where the
#: line crosses the horizon).
SCALARS = ("lateral_error", "z_exact", "omega", "v", "reward")


def _import_rerun() -> Any:
    with optional_dependency("viz", "RerunRecorder"):
        import rerun
    return rerun


def _flip(points: Any) -> np.ndarray:
    """World (x, y) → Rerun's 2D space, whose y points down."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([p[:, 0], -p[:, 1]])


class _Log:
    """The recording and what it logs for each env (shared by the single and the vector
    wrapper)."""

    def __init__(
        self,
        base: Any,
        envs: Sequence[int],
        prefixes: Sequence[str],
        *,
        save: str | os.PathLike[str] | None = None,
        app_id: str = "linefollow",
        trail_s: float = 10.0,
        jpeg_quality: int | None = None,
        web_port: int = 9090,
        grpc_port: int = 9876,
    ) -> None:
        rr = _import_rerun()
        self.rr = rr
        self.rec = rr.RecordingStream(app_id)
        self.live = save is None
        #: The web viewer's address, when the recorder serves one (headless, live).
        self.url: str | None = None
        self.layout = self._layout(prefixes[0])
        if save is not None:
            self.rec.save(os.fspath(save), default_blueprint=self.layout)
        else:
            self._go_live(web_port, grpc_port)
        cfg = base.config
        self.dt = float(cfg["dt"])
        self.mount_forward_m = float(cfg["camera"]["mount_forward_m"])
        hello = base._conn_or_raise().hello  # the handshake: the server's track and camera
        self.footprint = np.asarray(hello.get("camera_footprint", []), np.float64).reshape(-1, 2)
        self.envs = list(envs)
        self.prefix = dict(zip(self.envs, prefixes, strict=True))
        self.jpeg_quality = jpeg_quality
        keep = max(int(round(trail_s / self.dt)), 2)
        self.trails: dict[int, collections.deque[tuple[float, float]]] = {
            i: collections.deque(maxlen=keep) for i in self.envs
        }
        self.episode = {i: -1 for i in self.envs}  # the env's episode counter, where it has one
        self.started = {i: -1 for i in self.envs}  # episodes this recorder has seen start
        self._fresh: list[bool] = []
        self._seeds: list[int | None] = []
        self.step = 0
        self._log_tracks(base, hello)

    def _layout(self, p: str) -> Any:
        """The viewer's default layout for the first logged env: camera and episode starts, the
        top view, one plot per scalar."""
        rrb = self.rr.blueprint
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial2DView(origin=f"{p}camera", name="camera"),
                    rrb.TextLogView(origin=f"{p}episode", name="episodes"),
                    row_shares=[3, 1],
                ),
                rrb.Spatial2DView(origin=f"{p}top", name="top view (m)"),
                rrb.Vertical(
                    *(rrb.TimeSeriesView(origin=f"{p}scalars/{k}", name=k) for k in SCALARS)
                ),
                column_shares=[2, 2, 1.3],
            ),
            collapse_panels=True,
        )

    def _go_live(self, web_port: int, grpc_port: int) -> None:
        if shutil.which("rerun") and (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            self.rec.spawn(default_blueprint=self.layout)
            print("linefollow.viz: logging to a Rerun viewer on this display", file=sys.stderr)
            return
        # headless: serve the data over gRPC and the web viewer, both on localhost only
        uri = self.rec.serve_relay(
            bind_ip="127.0.0.1", grpc_port=grpc_port, default_blueprint=self.layout
        )
        self.rr.serve_web_viewer(
            bind_ip="127.0.0.1", web_port=web_port, open_browser=False, connect_to=uri
        )
        self.url = f"http://127.0.0.1:{web_port}/?url={quote(uri, safe='')}"
        print(f"linefollow.viz: Rerun web viewer at {self.url}", file=sys.stderr)

    def _log_tracks(self, base: Any, hello: dict[str, Any]) -> None:
        # the handshake carries env 0's track: an env shows it where its track is that one
        tracks = hello.get("tracks") or [{"per_episode": False}]
        centre = _flip(base.track_centre_line)
        for i in self.envs:
            same = len(tracks) == 1 or i % len(tracks) == 0
            if same and len(centre) > 1 and not tracks[0].get("per_episode", False):
                self.rec.log(
                    f"{self.prefix[i]}top/track",
                    self.rr.LineStrips2D([centre], colors=[[90, 90, 90]]),
                    static=True,
                )

    def _footprint_at(self, x: float, y: float, theta: float, pan: float) -> np.ndarray:
        f = self.footprint
        d = self.mount_forward_m
        # the panned camera's ground frame is the robot frame turned by `pan` about the pan axis
        c, s = np.cos(pan), np.sin(pan)
        fx = d + c * (f[:, 0] - d) - s * f[:, 1]
        fy = s * (f[:, 0] - d) + c * f[:, 1]
        ct, st = np.cos(theta), np.sin(theta)
        return np.column_stack([x + ct * fx - st * fy, y + st * fx + ct * fy])

    def begin(self, seeds: Sequence[int | None]) -> None:
        """A reset: every logged env starts an episode."""
        self._fresh = [True] * len(self.envs)
        self._seeds = list(seeds)

    def log(self, frames: np.ndarray, infos: Sequence[dict[str, Any]], rewards: Any) -> None:
        """One reset or step: ``frames[k]``, ``infos[k]``, ``rewards[k]`` of env ``envs[k]``."""
        rr, rec = self.rr, self.rec
        rec.set_time("step", sequence=self.step)
        self.step += 1
        for k, i in enumerate(self.envs):
            p, info = self.prefix[i], infos[k]
            # a reset, or the vector env's autoreset (its episode counter moves on)
            episode = int(info.get("episode_index", 0))
            if self._fresh[k] or episode != self.episode[i]:
                seed = self._seeds[k] if self._fresh[k] else None
                self.episode[i] = episode
                self.started[i] += 1
                self.trails[i].clear()
                said = "the env's own stream" if seed is None else str(seed)
                text = f"episode {self.started[i]} starts, seed {said}"
                rec.log(f"{p}episode", rr.TextLog(text))
                self._fresh[k] = False
            image = rr.Image(np.asarray(frames[k]))
            if self.jpeg_quality is not None:
                image = image.compress(jpeg_quality=self.jpeg_quality)
            rec.log(f"{p}camera", image)
            x, y, th = float(info["x"]), float(info["y"]), float(info["theta"])
            self.trails[i].append((x, y))
            rec.log(
                f"{p}top/robot", rr.Points2D(_flip([[x, y]]), radii=0.015, colors=[[220, 40, 40]])
            )
            rec.log(
                f"{p}top/heading",
                rr.Arrows2D(
                    origins=_flip([[x, y]]),
                    vectors=_flip([[0.08 * np.cos(th), 0.08 * np.sin(th)]]),
                    colors=[[220, 40, 40]],
                ),
            )
            trail = rr.LineStrips2D([_flip(list(self.trails[i]))], colors=[[30, 110, 230]])
            rec.log(f"{p}top/trail", trail)
            if len(self.footprint) > 2:
                ring = self._footprint_at(x, y, th, float(info.get("pan", 0.0)))
                ring = np.vstack([ring, ring[:1]])
                rec.log(f"{p}top/footprint", rr.LineStrips2D([_flip(ring)], colors=[[40, 160, 60]]))
            rec.log(f"{p}scalars/lateral_error", rr.Scalars(float(info["lateral_error"])))
            if bool(info.get("z_exact_valid", True)):
                rec.log(f"{p}scalars/z_exact", rr.Scalars(float(info["z_exact"])))
            rec.log(f"{p}scalars/omega", rr.Scalars(float(info["omega"])))
            rec.log(f"{p}scalars/v", rr.Scalars(float(info["v"])))
            if rewards is not None:
                rec.log(f"{p}scalars/reward", rr.Scalars(float(rewards[k])))

    def close(self) -> None:
        self.rec.flush()
        if not self.live:
            self.rec.disconnect()  # ends the .rrd file


def _check_envs(envs: Sequence[int] | None, n: int) -> list[int]:
    if envs is None:
        return list(range(n))
    out = [int(i) for i in envs]
    bad = [i for i in out if not 0 <= i < n]
    if bad or not out or len(set(out)) != len(out):
        raise ValueError(
            f"envs must be distinct sub-env indices in [0, {n - 1}] (num_envs = {n}), got {envs!r}"
        )
    return out


def _refused(recorder: Any) -> bool:
    """Whether ``recorder``'s construction was refused (it has no log): closing it, as gymnasium's
    ``__del__`` does, then leaves the user's env open and raises nothing."""
    return "_log" not in vars(recorder)


class RerunVectorRecorder(VectorWrapper):
    """:class:`RerunRecorder` for a :class:`~linefollow.LineFollowVectorEnv` (made by
    ``RerunRecorder(envs, ...)``): sub-envs ``envs`` (default all) log under ``env{i}/``."""

    def __init__(self, env: VectorEnv, envs: Sequence[int] | None = None, **options: Any) -> None:
        super().__init__(env)
        self.logged = _check_envs(envs, env.num_envs)
        self._log = _Log(env.unwrapped, self.logged, [f"env{i}/" for i in self.logged], **options)
        self.url = self._log.url

    def _infos(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        return [{k: v[i] for k, v in info.items() if not k.startswith("_")} for i in self.logged]

    def reset(self, *, seed: Any = None, options: Any = None) -> Any:
        obs, info = self.env.reset(seed=seed, options=options)
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = [None if s is None else int(s) for s in seed]
        self._log.begin([seeds[i] for i in self.logged])
        self._log.log(obs[self.logged], self._infos(info), None)
        return obs, info

    def step(self, actions: Any) -> Any:
        obs, reward, term, trunc, info = self.env.step(actions)
        self._log.log(obs[self.logged], self._infos(info), np.asarray(reward)[self.logged])
        return obs, reward, term, trunc, info

    def close(self, **kwargs: Any) -> None:
        if _refused(self):
            return
        self._log.close()
        super().close(**kwargs)


class RerunRecorder(gym.Wrapper):
    """Logs an env's episodes to Rerun: ``RerunRecorder(env, save="run.rrd")`` writes a
    recording; without ``save`` it goes live: a viewer spawned where there is a display and the
    ``rerun`` viewer, else the web viewer served on localhost (gRPC on ``grpc_port``, the page on
    ``web_port``), its URL printed and kept in :attr:`url`.

    Options (keywords): ``save``, ``app_id`` (``"linefollow"``), ``trail_s`` (10), ``jpeg_quality``
    (None), ``web_port`` (9090), ``grpc_port`` (9876).

    Wraps the single env (``LineFollow-v1``) or the vector env (``gym.make_vec``; it returns a
    :class:`RerunVectorRecorder`, ``envs=[0, 3]``: which sub-envs to log). ``trail_s``: the
    seconds of path the top view shows; ``jpeg_quality``: compress the camera images (for long
    runs; default lossless). What it logs: see :mod:`linefollow.viz.rerun_recorder`.
    """

    def __new__(cls, env: Any, *args: Any, **kwargs: Any) -> Any:
        if isinstance(env, VectorEnv):
            return RerunVectorRecorder(env, *args, **kwargs)
        return super().__new__(cls)

    def __init__(
        self, env: gym.Env[Any, Any], envs: Sequence[int] | None = None, **options: Any
    ) -> None:
        super().__init__(env)
        _check_envs(envs, 1)
        self._log = _Log(env.unwrapped, [0], [""], **options)
        self.url = self._log.url

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        obs, info = self.env.reset(seed=seed, options=options)
        self._log.begin([seed])
        self._log.log(obs[None], [info], None)
        return obs, info

    def step(self, action: Any) -> Any:
        obs, reward, term, trunc, info = self.env.step(action)
        self._log.log(obs[None], [info], [reward])
        return obs, reward, term, trunc, info

    def close(self) -> None:
        if _refused(self):
            return
        self._log.close()
        super().close()
