"""linefollow.learn.train end to end on a short run: what it writes, the agent in the benchmark,
time to skill on its checkpoints, the curve in TensorBoard and CSV and the videos of its bests
(needs torch and torchrl: scripts/test-rl.sh runs this)."""

import json
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from linefollow.benchmark.loaders import resolve  # noqa: E402
from linefollow.evaluation import DEFAULT_SUITE, run_suite  # noqa: E402
from linefollow.learn import nets, skill  # noqa: E402
from linefollow.learn.ppo_torchrl import PPOTorchRLRecipe, train  # noqa: E402

SHORT = dict(
    timesteps=16_384,
    num_envs=64,
    rollout=16,
    eval_every=8_192,
    eval_seeds=1,
    eval_duration_s=4.0,
    torch_threads=1,
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The short run, watched: TensorBoard scalars, a video at each new best, the printed lines
    kept in ``printed.log``."""
    out = tmp_path_factory.mktemp("train")
    with open(out / "printed.log", "w") as log:
        summary = train(
            out, PPOTorchRLRecipe(**SHORT), log=log, logger="tensorboard", capture_video=True
        )
    return out, summary


def test_a_short_run_writes_best_curve_and_summary_with_its_costs(run):
    out, summary = run
    assert (out / "best.pt").is_file()
    curve = json.loads((out / "curve.json").read_text())
    assert [c["env_steps"] for c in curve] == [8_192, 16_384]
    assert summary["env_steps"] == 16_384
    assert summary["network"]["forward_us"] > 0 and summary["network"]["update_us"] > 0
    assert 0 < summary["env_share"] < 1
    assert len(list((out / "checkpoints").glob("best-*.pt"))) >= 1


def test_the_best_agent_loads_in_the_benchmark_and_drives(run):
    out, _ = run
    c = resolve(str(out / "best.pt"))
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.6"], seeds=[0], conditions=["clean"], duration_s=2.0
    )
    rows = run_suite([c], suite, progress=False, keep_traces=False).rows
    assert len(rows) == 1 and np.isfinite(rows[0]["mean_abs_error_m"])
    assert c.description["file"].endswith("best.pt")


def test_the_agent_file_holds_no_pickled_code_and_other_files_are_refused(run, tmp_path):
    out, _ = run
    data = torch.load(out / "best.pt", weights_only=True)  # raises on anything but tensors/str
    assert data["format"] == nets.FORMAT
    bad = tmp_path / "bad.pt"
    torch.save({"format": "something-else"}, bad)
    with pytest.raises(ValueError, match="is not a linefollow-torch-agent"):
        nets.load(bad)


def test_the_same_seed_gives_the_same_first_update(tmp_path):
    recipe = PPOTorchRLRecipe(**{**SHORT, "timesteps": 1024, "eval_every": 10**9})
    weights = []
    for k in range(2):
        train(tmp_path / str(k), recipe)
        weights.append(torch.load(tmp_path / str(k) / "best.pt", weights_only=True)["actor"])
    assert all(torch.equal(weights[0][name], weights[1][name]) for name in weights[0])


def test_time_to_skill_is_the_wall_time_of_the_first_checkpoint_that_passes(run):
    out, _ = run
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.6"], seeds=[0], conditions=["clean"], duration_s=2.0
    )
    easy = skill.time_to_skill(out, {"mean_abs_error_mm": 1e9}, sys.stdout, suite)
    first = sorted((out / "checkpoints").glob("best-*.pt"))[0]
    wall = nets.load(first).meta["training"]["validation"]["wall_s"]
    assert easy["time_to_skill_s"] == wall and easy["at"]["checkpoint"] == first.name
    never = skill.time_to_skill(out, {"mean_abs_error_mm": 0.0}, sys.stdout, suite)
    assert never["time_to_skill_s"] is None and len(never["tried"]) >= 1


def test_the_command_line_refuses_cuda_without_a_device_and_a_negative_seed(tmp_path):
    cmd = [sys.executable, "-m", "linefollow.learn.train", "--out", str(tmp_path)]
    bad_seed = subprocess.run([*cmd, "--seed", "-1"], capture_output=True, text=True)
    assert bad_seed.returncode == 2 and "--seed must be >= 0" in bad_seed.stderr
    if not torch.cuda.is_available():
        r = subprocess.run(
            [*cmd, "--device", "cuda", "--timesteps", "1"], capture_output=True, text=True
        )
        assert r.returncode != 0 and "no CUDA device" in r.stderr


def test_state_values_give_the_advantages_of_gae_calling_the_critic_on_every_observation():
    from linefollow.learn.ppo_torchrl import make_modules, state_values
    from tensordict import TensorDict
    from torchrl.objectives.value import GAE

    recipe = PPOTorchRLRecipe(**SHORT)
    _, critic, _ = make_modules(recipe, torch.device("cpu"))
    torch.manual_seed(0)
    n, t, d = 6, 9, nets.input_size(recipe.as_dict())
    obs = torch.randn(n, t + 1, d)
    done = torch.rand(n, t, 1) < 0.2
    terminated = done & (torch.rand(n, t, 1) < 0.5)
    # a step's next observation is the following one's observation, but where an episode ended
    nxt = obs[:, 1:].clone()
    nxt[done[..., 0]] = torch.randn(int(done.sum()), d)
    data = TensorDict(
        {
            "observation": obs[:, :t],
            "next": {
                "observation": nxt,
                "reward": torch.randn(n, t, 1),
                "done": done,
                "terminated": terminated,
            },
        },
        batch_size=[n, t],
    )
    kw = dict(gamma=0.98, lmbda=0.95, average_gae=False)
    with torch.no_grad():
        expected = GAE(value_network=critic, **kw)(data.clone())
        got = data.clone()
        state_values(critic.module, got)
        GAE(value_network=None, **kw)(got)
    for key in ("advantage", "value_target"):
        torch.testing.assert_close(got[key], expected[key], rtol=1e-5, atol=1e-6)
    assert done.any() and (~done).any()


def test_the_rollout_log_probability_is_the_one_the_loss_computes(tmp_path):
    from linefollow.learn import runs
    from linefollow.learn.ppo_torchrl import Rollouts, Trainer, make_env
    from torchrl.modules import IndependentNormal

    recipe = PPOTorchRLRecipe(**{**SHORT, "rollout": 4})
    trainer = Trainer(recipe, runs.Run(tmp_path))
    env = make_env(recipe)
    try:
        data = Rollouts(recipe, env, trainer.device).collect(trainer.net)
    finally:
        env.close()
    with torch.no_grad():
        loc, scale = trainer.net(data["observation"])
    expected = IndependentNormal(loc, scale).log_prob(data["action"])
    torch.testing.assert_close(data["action_log_prob"], expected, rtol=1e-5, atol=1e-5)
    assert data["action"].std() > 0  # sampled, not the mean


def printed_points(out):
    """The curve points the run printed (its JSON lines)."""
    lines = (out / "printed.log").read_text().splitlines()
    return [json.loads(line)["eval"] for line in lines if line.startswith('{"eval"')]


def test_the_tensorboard_scalars_are_the_printed_curve_points(run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out, _ = run
    points = printed_points(out)
    assert [p["env_steps"] for p in points] == [8_192, 16_384]
    events = EventAccumulator(str(out / "tensorboard"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert tags == {"mean_abs_error_mm", "lost", "episodes", "effort", "wall_s", "train_return"}
    for tag in tags:
        logged = [(e.step, e.value) for e in events.Scalars(tag)]
        # TensorBoard keeps float32
        printed = [
            (p["env_steps"], float(np.float32(p[tag]))) for p in points if p[tag] is not None
        ]
        assert logged == printed, tag


def decode(path):
    import imageio.v2 as iio

    with iio.get_reader(path) as reader:
        fps = reader.get_meta_data()["fps"]
        frames = [np.asarray(f) for f in reader]
    return frames, fps


def test_each_new_best_is_a_video_of_its_first_validation_episode_at_the_control_rate(run):
    from linefollow.learn import watch
    from linefollow.learn.tracks import validation_suite

    out, _ = run
    checkpoints = sorted(p.stem for p in (out / "checkpoints").glob("best-*.pt"))
    videos = sorted((out / "videos").glob("best-*.mp4"))
    assert [v.stem for v in videos] == checkpoints
    e = PPOTorchRLRecipe().env
    suite = validation_suite(1, ("clean",), e["width"], e["height"], SHORT["eval_duration_s"])
    last = videos[-1]
    agent = nets.load(out / "checkpoints" / f"{last.stem}.pt")
    # the episode's length from the benchmark's own run of it: one picture per step and the reset's
    row = run_suite(
        [agent], suite.subset(tracks=[suite.tracks[0].track]), progress=False, keep_traces=False
    ).rows[0]
    steps = row["max_steps"] if row["lost_at_s"] is None else round(row["lost_at_s"] / suite.dt)
    frames, fps = decode(last)
    assert len(frames) == steps + 1 and fps == pytest.approx(1 / suite.dt)
    rendered, _ = watch.record_episode(nets.load(out / "checkpoints" / f"{last.stem}.pt"), suite)
    h, w, c = rendered[0].shape
    assert frames[0].shape == (h + h % 2, w + w % 2, c) and c == 3  # even sizes: the writer pads
    # the same pictures, up to the codec's loss
    diff = [np.abs(a[:h, :w].astype(int) - b.astype(int)).mean() for a, b in zip(frames, rendered)]
    assert len(rendered) == len(frames) and max(diff) < 6.0


def test_the_csv_logger_writes_each_number_of_a_point_nested_ones_by_their_path(tmp_path):
    from linefollow.learn import watch

    logger = watch.CurveLogger("csv", tmp_path)
    logger.point({"env_steps": 10, "lost": 2, "loss": None, "clean": {"mean_abs_error_mm": 1.5}})
    logger.point({"env_steps": 20, "lost": 1, "loss": 0.25, "clean": {"mean_abs_error_mm": 0.5}})
    scalars = tmp_path / "csv" / "scalars"
    assert (scalars / "lost.csv").read_text().splitlines() == ["10,2.0", "20,1.0"]
    assert (scalars / "loss.csv").read_text().splitlines() == ["20,0.25"]
    assert (scalars / "clean" / "mean_abs_error_mm.csv").read_text().splitlines() == [
        "10,1.5",
        "20,0.5",
    ]
    assert not (scalars / "env_steps.csv").exists()


def test_logger_none_writes_nothing_but_the_printed_lines_and_curve(tmp_path):
    from linefollow.learn import runs

    run = runs.Run(tmp_path, log=open(tmp_path / "log", "w"))
    run.point({"env_steps": 1, "lost": 0, "mean_abs_error_mm": 1.0})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.json", "log"]


def test_an_unknown_logger_is_refused_naming_the_flag_and_the_choices(tmp_path, capsys):
    from linefollow.learn import commands, runs

    with pytest.raises(SystemExit):
        commands.ppo_torchrl(["--out", str(tmp_path), "--logger", "wandb"])
    err = capsys.readouterr().err
    assert "--logger" in err and "'wandb'" in err
    assert all(c in err for c in ("tensorboard", "csv", "none"))
    with pytest.raises(ValueError, match="logger must be one of tensorboard, csv, none; got 'x'"):
        runs.Run(tmp_path, logger="x")


def test_capture_video_without_the_viz_extra_names_it_before_any_training(
    tmp_path, capsys, monkeypatch
):
    from linefollow.errors import MissingDependencyError
    from linefollow.learn import commands, runs

    monkeypatch.setitem(sys.modules, "imageio", None)  # import imageio now fails
    with pytest.raises(MissingDependencyError, match=r"pip install 'linefollow\[viz\]'"):
        runs.Run(tmp_path / "api", capture_video=True)
    rc = commands.ppo_torchrl(["--out", str(tmp_path / "cli"), "--capture-video"])
    err = capsys.readouterr().err
    assert rc == 2 and "--capture-video needs imageio" in err and "linefollow[viz]" in err
    assert not (tmp_path / "cli" / "laws.json").exists()


def test_logger_tensorboard_without_tensorboard_names_the_train_extra_and_csv(
    tmp_path, monkeypatch
):
    from linefollow.errors import MissingDependencyError
    from linefollow.learn import runs

    monkeypatch.setitem(sys.modules, "tensorboard", None)
    with pytest.raises(MissingDependencyError, match=r"linefollow\[train\]") as exc:
        runs.Run(tmp_path, logger="tensorboard")
    assert "--logger csv" in str(exc.value) and exc.value.package == "tensorboard"


def test_the_video_writer_keeps_every_frame_and_the_fps_and_pads_odd_sizes_to_even(tmp_path):
    from linefollow.learn import watch

    rng = np.random.default_rng(0)
    frames = [np.full((7, 9, 3), 40 * k, np.uint8) for k in range(5)]
    frames[2] = rng.integers(0, 255, (7, 9, 3), dtype=np.uint8)
    path = watch.write_video(tmp_path / "sub" / "v.mp4", frames, fps=12.5)
    decoded, fps = decode(path)
    assert len(decoded) == 5 and fps == pytest.approx(12.5)
    assert decoded[0].shape == (8, 10, 3)
    # flat frames come back flat, to the codec's loss, the padding row and column the edge's
    assert abs(decoded[4].astype(int).mean() - 160) < 4
