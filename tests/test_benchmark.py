"""The benchmark end to end against the real server: suite, routes, metrics, reports,
the numpy CEM learner, and the SB3 step semantics (without SB3)."""

import csv
import json
import os
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from linefollow._server import find_server
from linefollow.adapters._sb3_steps import SB3Steps
from linefollow.benchmark import (
    DEFAULT_SUITE,
    SUITE_VERSION,
    episode_metrics,
    run_benchmark,
    run_in_processes,
    write_outputs,
)
from linefollow.benchmark import __main__ as bench_cli
from linefollow.benchmark.report import markdown
from linefollow.evaluation.suite import CONDITIONS
from linefollow.learn.cem import CEMRecipe, train_cem
from linefollow.learn.linear import LinearPixelPolicy, pool


def test_the_suite_is_spelled_out_and_versioned():
    tracks = [t.track for t in DEFAULT_SUITE.tracks]
    assert tracks[:6] == [
        "straight",
        "circle:radius=0.4",
        "circle:radius=0.6",
        "circle:radius=1.0",
        "s-curve",
        "paper",
    ]
    assert tracks[6:] == [f"random:seed={i}" for i in range(10)]
    assert DEFAULT_SUITE.version == SUITE_VERSION and len(DEFAULT_SUITE.seeds) >= 4
    assert [c.name for c in CONDITIONS] == [
        "clean",
        "sensor-noise",
        "lighting",
        "distractors",
        "gaps",
        "camera-lens",
        "latency",
        "full",
    ]
    assert "randomization" not in CONDITIONS[0].env_options() and CONDITIONS[-1].env_options()[
        "randomization"
    ] == {"preset": "full"}
    assert CONDITIONS[4].env_options()["randomization"]["line"]["gap_rate_per_m"] > 0
    assert CONDITIONS[6].env_options()["randomization"]["robot"]["latency_max_steps"] == 3
    assert (
        CONDITIONS[1].env_options()["sensor"]["noise_std"] > 0
        and CONDITIONS[2].env_options()["sensor"]["ramp_jitter"] > 0
    )
    assert (
        DEFAULT_SUITE.subset(duration_s=5).version != SUITE_VERSION
    )  # changed numbers, changed version
    assert DEFAULT_SUITE.subset(tracks=["paper"]).version == SUITE_VERSION


def test_episode_metrics_read_the_final_record():
    final = {
        "step": 2,
        "time": 0.08,
        "progress": 0.02,
        "laps": 0.02,
        "laps_valid": 1.0,
        "end_of_track": 0.0,
        "mean_abs_error": 0.02,
        "rms_error": 0.021,
        "max_abs_error": 0.03,
        "effort": 1.0,
        "mean_speed": 0.2,
    }
    m = episode_metrics(final, terminated=True, ideal_progress_m=0.04)
    assert (m["steps"], m["duration_s"], m["progress_m"], m["laps"]) == (2, 0.08, 0.02, 0.02)
    assert (
        m["mean_abs_error_m"],
        m["rms_error_m"],
        m["max_abs_error_m"],
        m["effort"],
        m["mean_speed_m_s"],
    ) == (0.02, 0.021, 0.03, 1.0, 0.2)
    assert m["completion"] == pytest.approx(0.5) and m["lost_at_s"] == 0.08
    m = episode_metrics(
        {**final, "laps": 0.0, "laps_valid": 0.0}, terminated=False, ideal_progress_m=0.04
    )
    assert m["lost_at_s"] is None and m["laps"] is None  # open track, not lost


#: The episode figures `sim-server run` writes to metrics.json under the benchmark's names.
SHARED_METRICS = (
    "steps",
    "duration_s",
    "mean_abs_error_m",
    "rms_error_m",
    "max_abs_error_m",
    "effort",
    "mean_speed_m_s",
    "progress_m",
    "laps",
)


def test_run_metrics_and_benchmark_rows_agree(tmp_path):
    """Every law through the vector env (the server's per-frame reference) and `sim-server run
    --controller LAW` with the row's config and seed: one metrics implementation, the same episode,
    so the same figures exactly."""
    suite = DEFAULT_SUITE.subset(
        tracks=["paper", "random:seed=4"],
        seeds=[0, 1],
        conditions=["sensor-noise"],
        duration_s=12.0,
    )
    res = run_benchmark(["kz", "section6"], suite, progress=False)
    assert len(res.rows) == 2 * 2 * 2
    for i, row in enumerate(res.rows):
        cfg_path = tmp_path / f"config{i}.json"
        cfg_path.write_text(row["env_config"])
        out = tmp_path / f"run{i}"
        cmd = [
            find_server(),
            "run",
            "--controller",
            row["policy"],
            "--config",
            str(cfg_path),
            "--seed",
            str(row["seed"]),
            "--v0",
            repr(row["v0"]),
            "--duration",
            repr(row["max_steps"] * row["dt"]),
            "--quiet",
            "--out",
            str(out),
        ]
        subprocess.run(cmd, check=True, stdin=subprocess.DEVNULL, capture_output=True)
        results = json.loads((out / "metrics.json").read_text())["results"]
        assert {k: results[k] for k in SHARED_METRICS} == {k: row[k] for k in SHARED_METRICS}, (
            row["policy"],
            row["track"],
            row["seed"],
        )
    # the seeds are real: different starts, different episodes
    by_seed = {
        r["seed"]: r["mean_abs_error_m"] for r in res.select(policy="section6", track="paper")
    }
    assert by_seed[0] != by_seed[1]
    # and the laws differ
    assert res.select(policy="kz", track="paper", seed=0)[0]["mean_abs_error_m"] != by_seed[0]


def test_benchmark_writes_table_csv_json_and_pictures(tmp_path):
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.6", "paper"], seeds=[0, 1], conditions=["clean"], duration_s=20.0
    )
    res = run_benchmark(["kz", "section6", "random"], suite, progress=False, centre_lines=["paper"])
    paths = write_outputs(res, tmp_path, plot_track="paper")
    assert len(res.rows) == 3 * 2 * 2
    with open(paths["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 12 and {r["policy"] for r in rows} == {"kz", "section6", "random"}
    doc = json.loads(paths["json"].read_text())
    for r in doc["rows"]:
        cfg = json.loads(r["env_config"])
        assert cfg["start"]["lateral_std_m"] == suite.lateral_std_m
        # the server's canonical spelling of the track asked for (every parameter given)
        assert (
            cfg["track"]
            == {"circle:radius=0.6": "circle:radius=0.6,clockwise=false", "paper": "paper"}[
                r["track"]
            ]
        )
        assert r["suite_version"] == suite.version and r["condition"] == "clean"
    md = paths["markdown"].read_text()
    for p in ("kz", "section6", "random"):
        assert f"| {p} |" in md
    for key in ("errors-clean", "trajectories"):
        assert_is_a_picture(paths[key])

    # The paper's section 6 puts P on the line where k·Z leaves it inside the circle.
    def mean(p):
        return np.mean(
            [r["mean_abs_error_m"] for r in res.select(policy=p, track="circle:radius=0.6")]
        )

    assert mean("section6") < 0.5 * mean("kz")
    assert all(r["lost_at_s"] is not None for r in res.select(policy="random"))
    assert all(r["lost_at_s"] is None for r in res.select(policy="kz"))


def assert_is_a_picture(path):
    """A PNG of a reasonable size with many colours (anti-aliased lines and text, several
    policies), not a blank or nearly blank canvas."""
    from PIL import Image

    with Image.open(path) as img:
        assert img.format == "PNG"
        w, h = img.size
        colours = img.convert("RGB").getcolors(maxcolors=w * h)
    assert w > 300 and h > 300, (w, h)
    assert len(colours) > 100, f"{path.name}: only {len(colours)} colours"
    white = max(count for count, _ in colours)
    assert white < 0.97 * w * h, f"{path.name} is almost blank"


#: Runs the benchmark's command line with matplotlib and tqdm made unimportable.
_WITHOUT_BENCH_EXTRA = textwrap.dedent("""
    import sys

    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("matplotlib", "tqdm"):
                raise ImportError(f"{name} is blocked by the test")
            return None

    sys.meta_path.insert(0, Block())
    from linefollow.benchmark.__main__ import main
    sys.exit(main(sys.argv[1:]))
""")


def test_without_the_bench_extra_the_benchmark_writes_its_tables_and_says_what_to_install(tmp_path):
    import linefollow

    env = dict(os.environ, PYTHONPATH=str(Path(linefollow.__file__).resolve().parents[1]))
    args = [
        "--policy",
        "kz",
        "--tracks",
        "straight",
        "--seeds",
        "1",
        "--duration",
        "2",
        "--conditions",
        "clean",
        "--out",
        str(tmp_path),
        "--plot-track",
        "straight",
    ]
    done = subprocess.run(
        [sys.executable, "-c", _WITHOUT_BENCH_EXTRA, *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    for name in ("results.md", "results.csv", "results.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert "| kz |" in (tmp_path / "results.md").read_text()
    assert list(tmp_path.glob("*.png")) == []
    hint = [line for line in done.stderr.splitlines() if 'pip install "linefollow[bench]"' in line]
    assert len(hint) == 1, done.stderr
    assert "1/1 ep" in done.stderr  # the plain progress count stands in for tqdm


def test_command_line(tmp_path, capsys):
    assert bench_cli.main(["--list"]) == 0
    assert "random:seed=9" in capsys.readouterr().out
    assert (
        bench_cli.main(
            [
                "--policy",
                "kz",
                "--policy",
                "zero",
                "--tracks",
                "straight",
                "--seeds",
                "1",
                "--duration",
                "4",
                "--conditions",
                "clean",
                "lighting",
                "--out",
                str(tmp_path),
                "--quiet",
                "--plot-track",
                "straight",
            ]
        )
        == 0
    )
    md = (tmp_path / "results.md").read_text()
    assert "| zero |" in md and "**lighting, whole suite**" in md
    assert_is_a_picture(tmp_path / "trajectories-straight.png")
    assert_is_a_picture(tmp_path / "errors-lighting.png")


def test_command_line_without_the_clean_condition_draws_the_trajectories_of_the_first_one(tmp_path):
    """`--conditions full` alone ran the whole suite and then failed to draw: the trajectories
    were looked up under "clean"."""
    assert (
        bench_cli.main(
            [
                "--policy",
                "kz",
                "--tracks",
                "straight",
                "--seeds",
                "1",
                "--duration",
                "4",
                "--conditions",
                "lighting",
                "--out",
                str(tmp_path),
                "--quiet",
                "--plot-track",
                "straight",
            ]
        )
        == 0
    )
    assert_is_a_picture(tmp_path / "trajectories-straight.png")
    assert_is_a_picture(tmp_path / "errors-lighting.png")


def test_pooling_is_resolution_independent():
    frame = np.zeros((240, 320, 1), np.uint8)
    frame[:, 150:170] = 230
    small = frame.reshape(60, 4, 80, 4).mean(axis=(1, 3)).astype(np.uint8)[..., None]
    assert np.allclose(pool(frame[None], 3, 16), pool(small[None], 3, 16), atol=1 / 255)
    with pytest.raises(ValueError, match="equal cells"):
        pool(np.zeros((1, 50, 80, 1), np.uint8), 3, 16)


def test_cem_learns_to_follow_held_out_tracks(tmp_path):
    """Trained on tracks outside the suite, in CI time; on held-out random tracks of the suite it
    must beat random actions by a wide margin. Its standing against k·Z is printed."""
    result = train_cem(CEMRecipe(), log=lambda s: None, stamp={"suite_version": SUITE_VERSION})
    print(f"CEM: {result.wall_s:.1f} s, {result.env_steps} env-steps")
    # The budget is counted in env-steps (deterministic), not seconds: about 35 s on 2 cores.
    assert result.env_steps <= 1_000_000, "the training budget no longer fits CI"
    path = result.policy.save(tmp_path / "cem.npz")
    loaded = LinearPixelPolicy.load(path)
    assert loaded.meta["suite_version"] == SUITE_VERSION and loaded.meta["config"][
        "tracks"
    ] == list(CEMRecipe().tracks)
    probe = np.random.default_rng(0).integers(0, 255, (4, 60, 80, 1), dtype=np.uint8)
    assert np.array_equal(loaded(probe, {}), result.policy(probe, {}))
    held_out = [f"random:seed={i}" for i in range(3)]
    assert not set(held_out) & set(CEMRecipe().tracks)
    suite = DEFAULT_SUITE.subset(
        tracks=held_out, seeds=[0, 1, 2], conditions=["clean"], duration_s=30.0
    )
    res = run_benchmark(["kz", str(path), "random"], suite, progress=False)
    print(markdown(res, by="track"))

    def stat(p, k):
        return float(np.mean([r[k] for r in res.select(policy="cem" if p == "cem" else p)]))

    assert stat("cem", "completion") > stat("random", "completion") + 0.5
    assert stat("cem", "mean_abs_error_m") < 0.7 * stat("random", "mean_abs_error_m")
    assert sum(r["lost_at_s"] is None for r in res.select(policy="cem")) >= 7  # of 9 episodes
    assert all(r["lost_at_s"] is not None for r in res.select(policy="random"))


def test_a_learned_policy_saves_into_a_folder_that_does_not_exist_yet(tmp_path):
    """`examples/train_cem.py` writes runs/cem.npz, and a fresh clone has no runs/."""
    policy = LinearPixelPolicy(
        weights=np.arange(4, dtype=np.float64) / 10, bias=0.5, rows=2, cols=2
    )
    path = policy.save(tmp_path / "runs" / "nested" / "cem.npz")
    loaded = LinearPixelPolicy.load(path)
    assert np.array_equal(loaded.weights, policy.weights) and loaded.bias == policy.bias


def test_sb3_step_semantics_without_sb3():
    """Same-step reset, terminal_observation, TimeLimit.truncated, as SB3's VecEnv wants."""
    steps = SB3Steps(num_envs=3, track="circle:radius=0.8", max_steps=5)
    try:
        steps.seed(7)
        obs = steps.reset()
        assert obs.shape == (3, 60, 80, 1)
        for _ in range(4):
            obs, rew, dones, infos = steps.step(np.zeros((3, 1)))
            assert not dones.any() and rew.dtype == np.float32
        last_frame = obs.copy()
        obs, rew, dones, infos = steps.step(np.zeros((3, 1)))
        assert dones.all()
        for i in range(3):
            assert infos[i]["TimeLimit.truncated"] is True and infos[i]["episode"]["l"] == 5
            assert infos[i]["terminal_observation"].shape == (60, 80, 1)
            assert not np.array_equal(
                infos[i]["terminal_observation"], last_frame[i]
            )  # it moved on
        assert not any(
            "terminal_observation" in steps.step(np.zeros((3, 1)))[3][i] for i in range(3)
        )
    finally:
        steps.close()
    # a failure is not a time limit
    steps = SB3Steps(num_envs=2, track="circle:radius=0.8", max_lateral_m=0.03)
    try:
        steps.reset()
        for _ in range(200):
            _, _, dones, infos = steps.step(np.ones((2, 1)))
            if dones.any():
                break
        i = int(np.flatnonzero(dones)[0])
        assert infos[i]["TimeLimit.truncated"] is False and "terminal_observation" in infos[i]
    finally:
        steps.close()


def test_the_exact_perception_rows_see_through_distractors_where_the_image_law_does_not():
    suite = DEFAULT_SUITE.subset(
        tracks=["paper"], seeds=(0, 1), conditions=["clean", "distractors"], duration_s=20
    )
    res = run_benchmark(["section6", "paper-exact"], suite, progress=False, keep_traces=False)

    def errors(policy, condition):
        return [r["mean_abs_error_m"] for r in res.select(policy=policy, condition=condition)]

    # Exact perception reads the true line: the distractors change no figure at all.
    assert errors("paper-exact", "distractors") == errors("paper-exact", "clean")
    assert all(r["lost_at_s"] is None for r in res.select(policy="paper-exact"))
    # The frame-reading law is pulled off by them (the control: the distractors are in view).
    assert errors("section6", "distractors") != errors("section6", "clean")
    row = res.select(policy="paper-exact")[0]
    assert json.loads(row["env_config"])["reference_perception"] == "exact"
    image_row = res.select(policy="section6")[0]
    assert json.loads(image_row["env_config"])["reference_perception"] == "image"


def test_the_marks_breakdown_example_takes_a_saved_policy_file(tmp_path):
    """examples/marks_breakdown.py --policy FILE: it used the evaluation core's run, which knows
    only the laws' names, so a saved model (its documented use) was refused."""
    rng = np.random.default_rng(0)
    policy = LinearPixelPolicy(weights=rng.normal(0, 0.01, 4), bias=0.0, rows=2, cols=2)
    path = policy.save(tmp_path / "lin.npz")
    script = Path(__file__).resolve().parents[1] / "examples" / "marks_breakdown.py"
    out = subprocess.run(
        [sys.executable, str(script), "--policy", "section6", "--policy", str(path)]
        + ["--seeds", "1", "--tracks", "straight", "--duration", "4"],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
    )
    assert out.returncode == 0, out.stderr
    for kind in ("crossings", "parallel-lines", "patches"):
        assert f"| {kind} | lin | " in out.stdout and f"| {kind} | section6 | " in out.stdout


def test_conditions_run_in_processes_give_the_rows_of_one_process():
    suite = DEFAULT_SUITE.subset(
        tracks=["straight", "circle:radius=0.6"],
        seeds=(0, 1),
        conditions=["clean", "lighting", "distractors"],
        duration_s=3,
    )
    one = run_benchmark(["kz", "zero"], suite, progress=False, keep_traces=False).rows
    many = run_in_processes(["kz", "zero"], suite, jobs=2).rows

    def key(r):
        return (r["policy"], r["track"], r["condition"], r["seed"])

    assert len(many) == len(one) == 2 * 2 * 2 * 3
    assert sorted(many, key=key) == sorted(one, key=key)
    assert bench_cli.main(["--jobs", "0", "--policy", "kz"]) == 2


def test_the_command_line_runs_conditions_in_processes(tmp_path):
    """``python -m linefollow.benchmark --jobs 2``: the worker processes must find the function
    they run (a function of ``__main__`` is not found by a spawned process)."""
    out = subprocess.run(
        [sys.executable, "-m", "linefollow.benchmark", "--jobs", "2", "--policy", "kz"]
        + ["--tracks", "straight", "--seeds", "1", "--duration", "2", "--quiet"]
        + ["--conditions", "clean", "lighting", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
    )
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    assert sorted(r["condition"] for r in rows) == ["clean", "lighting"]


def test_killing_the_command_ends_its_worker_processes():
    """``--jobs``: a pool's workers outlived a killed parent, each still stepping its servers."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "linefollow.benchmark", "--jobs", "2", "--policy", "kz"]
        + ["--tracks", "straight", "--quiet", "--no-plots", "--out", "/dev/null/none"],
        env=dict(os.environ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def children():
        path = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        return [int(c) for c in path.read_text().split()] if path.exists() else []

    def workers_now():
        # the pool's workers only (the parent may also run a resource tracker or a server)
        found = []
        for c in children():
            try:
                if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text():
                    found.append(c)
            except FileNotFoundError:  # ended meanwhile
                pass
        return found

    deadline = time.monotonic() + 60
    while len(workers_now()) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    workers = workers_now()
    assert len(workers) == 2, "the pool's workers did not start"
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()]
    for w in alive:
        os.kill(w, 9)
    assert not alive, "worker processes outlived the killed command"


def _toward_the_bright_pixels(obs, info):
    """A deterministic policy on the frames: steer toward the bright pixels' mean column."""
    rows = obs[:, -40:, :, 0].astype(np.float64)
    w = rows.shape[-1]
    weight = np.maximum(rows - rows.mean(axis=(1, 2), keepdims=True), 0.0).sum(axis=1)
    col = (weight * np.arange(w)).sum(axis=1) / np.maximum(weight.sum(axis=1), 1e-9)
    return np.clip((w / 2 - col) / (w / 2), -1, 1)[:, None].astype(np.float32)


def test_one_server_per_condition_gives_each_episode_what_a_server_of_its_own_gives():
    """The suite runs every track × seed of a condition in one server (a track list, the longest
    episode's limit); each episode, on an open track with a shorter limit too, is the one a
    server of that track alone runs, bit for bit, and its row's env_config is its own."""
    from linefollow.evaluation import episodes
    from linefollow.evaluation.contenders import resolve

    suite = DEFAULT_SUITE.subset(
        tracks=["s-curve", "circle:radius=0.6"], seeds=(0, 3), conditions=["gaps"], duration_s=32
    )
    res = run_benchmark(["kz", _toward_the_bright_pixels], suite, progress=False)
    limits = {r["track"]: r["max_steps"] for r in res.rows}
    assert limits["s-curve"] < limits["circle:radius=0.6"], "the open track ends earlier"
    cond = suite.conditions[0]
    for policy in ("kz", _toward_the_bright_pixels):
        c = resolve(policy)
        for track, limit in limits.items():
            options = {**suite.env_options(track, limit, cond), **c.env_options}
            alone, _ = episodes.run_episodes(
                c.binder, options, list(suite.seeds), limit, suite.max_omega
            )
            for seed, tr in zip(suite.seeds, alone, strict=True):
                batched = res.traces[(c.name, track, cond.name, seed)]
                assert batched.final == tr.final, (c.name, track, seed)
                assert batched.terminated == tr.terminated
                assert np.array_equal(batched.lateral_error, tr.lateral_error)
                assert np.array_equal(batched.omega, tr.omega)
            row = res.select(policy=c.name, track=track)[0]
            own = json.loads(row["env_config"])
            assert own["max_steps"] == limit
            assert own["track"].split(":")[0] == track.split(":")[0]


def test_two_saved_files_of_the_same_name_run_side_by_side_named_by_their_folders(tmp_path):
    # before: both were "best", and run_suite refused the names (runs/teacher/best.pt beside
    # runs/driver/best.pt, as the race driver's guide runs them)
    files = []
    for folder, bias in (("teacher", 0.0), ("driver", 0.5)):
        policy = LinearPixelPolicy(weights=np.zeros(4), bias=bias, rows=2, cols=2)
        files.append(str(policy.save(tmp_path / folder / "best.npz")))
    suite = DEFAULT_SUITE.subset(tracks=["straight"], seeds=[0], conditions=["clean"])
    rows = run_benchmark(files, replace(suite, duration_s=1.0), progress=False).rows
    assert [r["policy"] for r in rows] == ["teacher/best", "driver/best"]
    assert rows[0]["mean_abs_error_m"] != rows[1]["mean_abs_error_m"]  # two policies, two runs
