"""linefollow.learn.pixel (the raw-pixel agent, DAgger from the exact-perception teacher) on a
short run: what it writes, the agent in the benchmark, the network's invariances, the curve in
TensorBoard and the videos of its bests (needs torch: scripts/test-rl.sh runs this)."""

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from linefollow.benchmark.loaders import resolve  # noqa: E402
from linefollow.evaluation import DEFAULT_SUITE, run_suite  # noqa: E402
from linefollow.learn import dagger, nets, recipes, runs  # noqa: E402

MODELS = Path(__file__).resolve().parents[1] / "models"

SHORT = dict(
    timesteps=4_096,
    num_envs=8,
    eval_every=2_048,
    eval_seeds=1,
    eval_duration_s=4.0,
    beta_steps=2_048,
    buffer=4_096,
    batch=32,
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The short run, watched: TensorBoard scalars and a video at each new best."""
    out = tmp_path_factory.mktemp("pixel")
    summary = dagger.train(
        out, dagger.DAggerRecipe(**SHORT), logger="tensorboard", capture_video=True
    )
    return out, summary


def test_a_short_run_writes_best_curve_summary_and_the_inference_cost(run):
    out, summary = run
    assert (out / "best.pt").is_file() and (out / "laws.json").is_file()
    curve = json.loads((out / "curve.json").read_text())
    # every 2,048 env-steps (2 servers × 8 envs a step), the last not repeated at the stop
    assert [c["env_steps"] for c in curve] == [2_048, 4_096]
    # β reaches 0 at beta_steps (the first validation logs the last step's, 16 env-steps before)
    assert curve[0]["beta"] < 0.01 and set(curve[0]) >= {"clean", "distractors", "loss"}
    assert summary["env_steps"] == 4_096
    assert summary["inference"]["batch_1_us_per_frame"] > 0
    assert summary["inference"]["batch_256_us_per_frame"] > 0
    laws = json.loads((out / "laws.json").read_text())
    # the teacher reads the true line: the distractors change nothing for it
    t = laws["section6-exact"]["by_condition"]
    assert t["clean"]["mean_abs_error_mm"] == t["distractors"]["mean_abs_error_mm"]


def test_the_pixel_agent_loads_in_the_benchmark_with_torch_alone_and_drives(run):
    out, _ = run
    c = resolve(str(out / "best.pt"))
    assert isinstance(c.binder(None).actor, nets.PixelNet)
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.6"], seeds=[0], conditions=["clean"], duration_s=2.0
    )
    rows = run_suite([c], suite, progress=False, keep_traces=False).rows  # 320×240, block-averaged
    assert len(rows) == 1 and np.isfinite(rows[0]["mean_abs_error_m"])
    assert rows[0]["effort"] <= 0.03 + 1e-9  # the rate limit is part of the controller


def test_the_network_ignores_the_command_plane_and_a_lighting_gain_and_offset():
    recipe = dagger.DAggerRecipe().as_dict()
    torch.manual_seed(0)
    net = nets.PixelNet.from_recipe(recipe)
    rng = np.random.default_rng(0)
    frames = rng.integers(40, 160, (4, 60, 80, 3)).astype(np.uint8)
    frames[..., 30:34, :2] = 230  # a line
    base, _ = net(torch.from_numpy(frames))
    other = frames.copy()
    other[..., 2] = 255 - other[..., 2]
    assert torch.equal(net(torch.from_numpy(other))[0], base)
    # gain 0.5 and offset +60 (kept in 0..255 and exact in uint8: even levels)
    lit = (frames & 0xFE) // 2 + 60
    half = (frames & 0xFE).astype(np.uint8)
    a, _ = net(torch.from_numpy(lit.astype(np.uint8)))
    b, _ = net(torch.from_numpy(half))
    assert torch.allclose(a, b, atol=0.05 * float(b.abs().max()) + 1e-4)


def test_the_buffer_keeps_the_last_entries_and_samples_only_filled_ones():
    buf = dagger.Buffer(5, (2, 2, 1))
    buf.add(np.full((3, 2, 2, 1), 1, np.uint8), np.array([0.1, 0.2, 0.3]))
    obs, target = buf.sample(np.random.default_rng(0), 100)
    assert buf.count == 3 and set(target[:, 0].tolist()) <= {
        np.float32(0.1),
        np.float32(0.2),
        np.float32(0.3),
    }
    buf.add(np.full((4, 2, 2, 1), 2, np.uint8), np.array([0.4, 0.5, 0.6, 0.7]))
    assert buf.count == 5 and buf.at == 2
    kept = sorted(buf.target[:, 0].tolist())
    assert np.allclose(kept, [0.3, 0.4, 0.5, 0.6, 0.7])
    assert sorted(buf.obs[:, 0, 0, 0].tolist()) == [1, 2, 2, 2, 2]


def test_the_teacher_target_is_the_served_omega_scaled_clipped_and_zero_where_none():
    info = {"reference_omega": np.array([1.0, -5.0, np.nan])}
    assert dagger.teacher_target(info, 2.0).tolist() == [0.5, -1.0, 0.0]


def test_bad_recipes_name_the_field():
    with pytest.raises(ValueError, match="DAggerRecipe.batch"):
        dagger.DAggerRecipe(batch=0)
    with pytest.raises(ValueError, match="DAggerRecipe.channels"):
        dagger.DAggerRecipe(channels=())
    with pytest.raises(ValueError, match="DAggerRecipe.gap_rate"):
        dagger.DAggerRecipe(gap_rate=-1.0)
    with pytest.raises(ValueError, match="DAggerRecipe.eval_conditions.*'fog'"):
        dagger.DAggerRecipe(eval_conditions=("clean", "fog"))


def test_a_gap_rate_adds_gaps_to_every_training_world_and_the_shipped_recipe_is_kept():
    recipe = dagger.DAggerRecipe(gap_rate=1.5, gap_length_m=0.08)
    for world in dagger.worlds(recipe):
        line = world["randomization"]["line"]
        assert line["gap_rate_per_m"] == 1.5 and line["gap_length_m"] == 0.08
    for world in dagger.worlds(dagger.DAggerRecipe()):
        assert "gap_rate_per_m" not in world["randomization"]["line"]
    # the defaults with SHIPPED_PIXEL_AGENT's settings are the shipped agent's recipe (its file
    # predates the gap fields and the worlds)
    shipped = nets.load(MODELS / "pixel_agent.pt").recipe
    defaults = dagger.DAggerRecipe(**recipes.SHIPPED_PIXEL_AGENT).as_dict()
    assert {k: defaults[k] for k in shipped if k in defaults} == {
        k: v for k, v in shipped.items() if k in defaults
    }
    assert (
        list(
            shipped["eval_conditions"] if "eval_conditions" in shipped else ["clean", "distractors"]
        )
        == defaults["eval_conditions"]
    )


def test_the_recipes_worlds_give_one_server_each_and_an_unknown_world_is_refused():
    assert dagger.DAggerRecipe().worlds == ("full", "mild")
    full, mild = dagger.worlds(dagger.DAggerRecipe())
    assert full["randomization"]["preset"] == "full" and "preset" not in mild["randomization"]
    both = dagger.DAggerRecipe(worlds=("full", "full"))
    assert dagger.worlds(both) == [full, full]
    assert dagger.robots(both) == 2 * both.num_envs
    assert dagger.robots(dagger.DAggerRecipe(worlds=("full",))) == both.num_envs
    for bad in ((), ("full", "fog")):
        with pytest.raises(ValueError, match=r"DAggerRecipe.worlds.*'full' and 'mild'"):
            dagger.DAggerRecipe(worlds=bad)


def test_the_controller_runs_its_network_on_one_thread_and_restores_the_callers():
    seen = []

    class Probe(torch.nn.Module):
        def forward(self, obs):
            seen.append(torch.get_num_threads())
            return torch.zeros(len(obs), 1), torch.zeros(len(obs), 1)

    recipe = dagger.DAggerRecipe().as_dict()
    controller = nets.TorchController(Probe(), recipe)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        frames = np.zeros((3, 60, 80, 1), np.uint8)
        controller(frames, {"step": np.zeros(3, int)})
        assert seen == [1] and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_the_tensorboard_scalars_are_the_curve_points_per_condition_too(run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out, _ = run
    curve = json.loads((out / "curve.json").read_text())
    events = EventAccumulator(str(out / "tensorboard"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    conditions = dagger.DAggerRecipe(**SHORT).eval_conditions  # the run's validation's
    assert set(conditions) == {"clean", "distractors", "full"}
    per_condition = {f"{c}/{k}" for c in conditions for k in curve[0]["clean"]}
    top = {"wall_s", "beta", "loss", "train_episodes", "train_lost", "lost"}
    assert tags == top | {"mean_abs_error_mm", "episodes"} | per_condition
    for tag in tags:
        *path, key = tag.split("/")
        points = [(c["env_steps"], c[path[0]] if path else c) for c in curve]
        printed = [(step, float(np.float32(p[key]))) for step, p in points if p[key] is not None]
        assert [(e.step, e.value) for e in events.Scalars(tag)] == printed, tag


def test_each_new_best_is_a_decodable_video_of_the_clean_validation_episode(run):
    import imageio.v2 as iio

    out, _ = run
    checkpoints = sorted(p.stem for p in (out / "checkpoints").glob("best-*.pt"))
    videos = sorted((out / "videos").glob("best-*.mp4"))
    assert [v.stem for v in videos] == checkpoints
    from linefollow import LineFollowEnv
    from linefollow.learn.tracks import validation_suite

    suite = validation_suite(1, ("clean",), 80, 60, SHORT["eval_duration_s"])
    suite = suite.subset(tracks=[suite.tracks[0].track])
    agent = nets.load(out / "checkpoints" / f"{videos[-1].stem}.pt")
    row = run_suite([agent], suite, progress=False, keep_traces=False).rows[0]
    steps = row["max_steps"] if row["lost_at_s"] is None else round(row["lost_at_s"] / suite.dt)
    with iio.get_reader(videos[-1]) as reader:
        meta = reader.get_meta_data()
        frames = [np.asarray(f) for f in reader]
    assert len(frames) == steps + 1 and meta["fps"] == pytest.approx(1 / suite.dt)
    # the size of the env's own picture of that episode (render_mode="rgb_array")
    env = LineFollowEnv(
        render_mode="rgb_array", **suite.env_options(suite.tracks[0].track, 1, suite.conditions[0])
    )
    try:
        env.reset(seed=0)
        h, w, c = env.render().shape
        assert frames[0].shape == (h + h % 2, w + w % 2, c)  # even sizes: the writer pads
    finally:
        env.close()


def test_the_buffer_keeps_the_last_frames_in_ring_order_across_its_wrap():
    rng = np.random.default_rng(0)
    buf = dagger.Buffer(5, (2, 1))
    seen = []
    for n in (3, 4, 1, 7):
        obs = rng.integers(0, 255, (n, 2, 1), dtype=np.uint8)
        target = rng.random(n)
        buf.add(obs, target)
        seen += list(zip(obs, target, strict=True))
        last = seen[-5:]
        assert buf.count == min(5, len(seen))
        # slot (at - k) % size holds the k-th newest frame and its target
        for k, (o, t) in enumerate(reversed(last), start=1):
            assert np.array_equal(buf.obs[(buf.at - k) % 5], o)
            assert buf.target[(buf.at - k) % 5, 0] == np.float32(t)


def test_the_kept_weights_are_the_students_moving_average_and_the_student_acts_on_its_own():
    recipe = dagger.DAggerRecipe(**SHORT, weight_average=0.9)
    trainer = dagger.Trainer(recipe, runs.Run(Path(tempfile.mkdtemp())))
    assert trainer.kept is not trainer.net
    obs = torch.randint(0, 255, (8, 60, 80, recipe.stack + 1), dtype=torch.uint8)
    target = torch.full((8, 1), 0.5)
    before = [p.clone() for p in trainer.kept.parameters()]
    for _ in range(30):
        prev = [p.clone() for p in trainer.kept.parameters()]
        trainer.update(obs, target)
        decay = min(0.9, (1 + trainer.updates) / (10 + trainer.updates))
        for k, p, n in zip(trainer.kept.parameters(), prev, trainer.net.parameters(), strict=True):
            assert torch.allclose(k, decay * p + (1 - decay) * n, atol=1e-6)
    assert any(not torch.equal(a, b) for a, b in zip(before, trainer.kept.parameters()))
    assert any(
        not torch.equal(a, b) for a, b in zip(trainer.kept.parameters(), trainer.net.parameters())
    )
    saved = trainer.controller().actor.state_dict()
    assert all(torch.equal(saved[k], v) for k, v in trainer.kept.state_dict().items())
    plain = dagger.Trainer(
        dagger.DAggerRecipe(**SHORT, weight_average=0.0), runs.Run(Path(tempfile.mkdtemp()))
    )
    assert plain.kept is plain.net
    with pytest.raises(ValueError, match=r"DAggerRecipe.weight_average must be in \[0, 1\)"):
        dagger.DAggerRecipe(weight_average=1.0)
