"""Watching episodes: the server's picture through ``render()`` (single and vector env), its
keywords and their errors, and the videos (RecordVideo, ``linefollow.viz.write_video``,
``sim-server run --video``) decoded back: frame count, size and fps."""

import subprocess
import sys

import gymnasium as gym
import linefollow
import numpy as np
import pytest
from conftest import SMALL
from linefollow import LineFollowEnv
from linefollow._server import find_server
from linefollow.viz import RecordVideo, write_video


def steps(env, n, omega=0.3):
    for _ in range(n):
        env.step(np.array([omega], np.float32))


def test_render_is_the_servers_picture_at_render_width_and_the_same_bytes_for_the_same_seed():
    pictures = []
    for width in (640, 640, 1280):
        env = LineFollowEnv(render_mode="rgb_array", render_width=width, **SMALL)
        try:
            assert env.metadata["render_fps"] == pytest.approx(25.0)  # 1 / dt: real time
            env.reset(seed=5)
            steps(env, 12)
            p = env.render()
            assert p.dtype == np.uint8 and p.flags.writeable  # a fresh array of its own
            pictures.append(p)
            steps(env, 1)
            assert not np.array_equal(env.render(), p)  # the robot moved
        finally:
            env.close()
    assert pictures[0].shape == (320, 640, 3) and pictures[2].shape == (640, 1280, 3)
    assert np.array_equal(pictures[0], pictures[1])
    # the inset's left column holds the 80x60 camera frame scaled 4x: the frame's pixels
    cam = pictures[0][: 60 * 4 : 4, 320 : 320 + 80 * 4 : 4]
    assert (cam[..., 0] == cam[..., 2]).mean() > 0.9  # grey (the horizon row's tint aside)


def test_render_view_track_shows_the_whole_track():
    env = LineFollowEnv(render_mode="rgb_array", render_view="track", **SMALL)
    follow = LineFollowEnv(render_mode="rgb_array", **SMALL)
    try:
        for e in (env, follow):
            e.reset(seed=1)
        assert not np.array_equal(env.render(), follow.render())
    finally:
        env.close()
        follow.close()


@pytest.mark.parametrize("bad", [100, 641, 4000, 640.0, "640", True])
def test_a_bad_render_width_is_refused_naming_the_field_and_range(bad):
    with pytest.raises(ValueError, match=r"render_width.*even numbers in \[320, 3840\]"):
        LineFollowEnv(render_mode="rgb_array", render_width=bad, **SMALL)


def test_a_bad_render_view_and_bad_render_envs_are_refused_by_name():
    with pytest.raises(ValueError, match="render_view.*'follow', 'track'"):
        LineFollowEnv(render_view="side", **SMALL)
    with pytest.raises(ValueError, match=r"render_envs.*\[0, 2\]"):
        linefollow.LineFollowVectorEnv(num_envs=3, render_envs=[0, 3], **SMALL)


def test_render_without_a_render_mode_warns_and_returns_none():
    env = LineFollowEnv(**SMALL)
    try:
        env.reset(seed=0)
        with pytest.warns(UserWarning, match="render_mode"):
            assert env.render() is None
    finally:
        env.close()


def test_vector_render_gives_each_envs_picture_the_single_envs_and_render_envs_limits_it():
    seeds = [4, 9, 2]
    singles = []
    for s in seeds:
        env = LineFollowEnv(render_mode="rgb_array", **SMALL)
        try:
            env.reset(seed=s)
            steps(env, 8)
            singles.append(env.render())
        finally:
            env.close()
    for render_envs, want in ((None, [0, 1, 2]), ([2, 0], [2, 0])):
        envs = gym.make_vec(
            "LineFollow-v1", num_envs=3, render_mode="rgb_array", render_envs=render_envs, **SMALL
        )
        try:
            envs.reset(seed=seeds)
            for _ in range(8):
                envs.step(np.full((3, 1), 0.3, np.float32))
            got = envs.render()
            assert isinstance(got, tuple) and len(got) == len(want)
            for picture, i in zip(got, want, strict=True):
                assert np.array_equal(picture, singles[i]), f"env {i}"
        finally:
            envs.close()


def test_record_video_writes_an_mp4_of_the_episode_at_the_control_rate(tmp_path):
    env = RecordVideo(
        gym.make("LineFollow-v1", render_mode="rgb_array", max_steps=20, **SMALL),
        str(tmp_path / "videos"),
        episode_trigger=lambda e: e == 0,
        disable_logger=True,
    )
    try:
        env.reset(seed=3)
        done = False
        while not done:
            *_, terminated, truncated, _ = env.step(np.array([0.2], np.float32))
            done = terminated or truncated
    finally:
        env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    # the reset's picture and 20 steps' (gymnasium keeps the last step's: 21)
    assert _mp4_frames(video) == ((640, 320), pytest.approx(25.0), 21)


def _mp4_frames(path):
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    count = sum(1 for _ in reader)
    return meta["size"], meta["fps"], count


def test_write_video_writes_mp4_and_gif_that_decode_to_the_frames_size_and_fps(tmp_path):
    from PIL import Image

    env = LineFollowEnv(render_mode="rgb_array", dt=0.05, **SMALL)
    try:
        env.reset(seed=2)
        pictures = [env.render()]
        for _ in range(9):
            env.step(np.array([0.3], np.float32))
            pictures.append(env.render())
        fps = env.metadata["render_fps"]
    finally:
        env.close()
    size, got_fps, count = _mp4_frames(write_video(tmp_path / "a.mp4", pictures, fps))
    assert (size, got_fps, count) == ((640, 320), pytest.approx(20.0), 10)
    with Image.open(write_video(tmp_path / "a.gif", pictures, fps)) as gif:
        assert gif.n_frames == 10 and gif.size == (640, 320)
        assert gif.info["duration"] == 50  # ms: 20 fps
        gif.seek(3)
        assert np.abs(np.asarray(gif.convert("RGB"), int) - pictures[3]).mean() < 8
    with pytest.raises(ValueError, match="path.*.mp4 or .gif"):
        write_video(tmp_path / "a.avi", pictures, fps)
    with pytest.raises(ValueError, match=r"frames\[1\]"):
        write_video(tmp_path / "b.gif", [pictures[0], pictures[1][:10]], fps)


def test_without_the_viz_extra_record_video_and_write_video_name_the_extra(tmp_path):
    # a fresh interpreter where moviepy, imageio_ffmpeg and PIL cannot be imported
    code = (
        "import sys\n"
        "for m in ('moviepy', 'imageio_ffmpeg', 'PIL', 'PIL.Image'):\n"
        "    sys.modules[m] = None\n"
        "import gymnasium as gym, numpy as np\n"
        "from linefollow.viz import RecordVideo, write_video\n"
        "for call in (lambda: RecordVideo(gym.make('CartPole-v1', render_mode='rgb_array'), "
        f"{str(tmp_path)!r}),\n"
        f"             lambda: write_video({str(tmp_path / 'v.mp4')!r}, "
        "[np.zeros((4, 4, 3), np.uint8)], 25)):\n"
        "    try:\n"
        "        call()\n"
        "    except gym.error.DependencyNotInstalled as e:\n"
        "        print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 2, out
    assert all("pip install 'linefollow[viz]'" in line for line in lines), lines
    assert "RecordVideo needs moviepy" in lines[0]


@pytest.mark.parametrize("suffix", ["mp4", "gif"])
def test_sim_server_run_video_writes_every_state_of_the_run(tmp_path, suffix):
    import os

    import imageio_ffmpeg

    video = tmp_path / f"run.{suffix}"
    env = {**os.environ, "IMAGEIO_FFMPEG_EXE": imageio_ffmpeg.get_ffmpeg_exe()}
    subprocess.run(
        [find_server(), "run", "--duration", "0.8", "--quiet", "--out", str(tmp_path)]
        + ["--video", str(video)],
        check=True,
        env=env,
        capture_output=True,
    )
    if suffix == "mp4":
        assert _mp4_frames(video) == ((640, 320), pytest.approx(25.0), 21)
    else:
        from PIL import Image

        with Image.open(video) as gif:
            assert (gif.n_frames, gif.size, gif.info["duration"]) == (21, (640, 320), 40)


def test_the_server_refuses_a_bad_picture_request_by_name_and_changes_nothing():
    # past the client's own checks, straight on the wire
    from linefollow.errors import ServerError

    env = LineFollowEnv(render_mode="rgb_array", **SMALL)
    try:
        env.reset(seed=1)
        before = env.render()
        conn, rec, frame = env._conn, env._record.tobytes(), env._frame.tobytes()
        with pytest.raises(ServerError, match=r"render_width.*\[320, 3840\]"):
            conn.render(0, 100, 0, None, rec, frame)
        with pytest.raises(ServerError, match=r"env 1 is outside the allowed range \[0, 0\]"):
            conn.render(1, 640, 0, None, rec, frame)
        with pytest.raises(ServerError, match="record and frame take"):
            conn.render(0, 640, 0, None, rec, frame[:-1])
        with pytest.raises(ServerError, match="unknown framing 7"):
            conn.render(0, 640, 7, None, rec, frame)
        assert np.array_equal(env.render(), before)
    finally:
        env.close()
