"""linefollow.learn.train end to end on a short run: what it writes, the agent in the benchmark,
time to skill on its checkpoints (needs torch and torchrl: scripts/test-rl.sh runs this)."""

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
    out = tmp_path_factory.mktemp("train")
    summary = train(out, PPOTorchRLRecipe(**SHORT))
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
