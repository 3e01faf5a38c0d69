"""TorchRL: the native env (linefollow.adapters.torchrl) and TorchRL's own gymnasium wrappers, as a
new user would take them (needs torchrl: scripts/test-rl.sh runs this, CI does not)."""

import gymnasium as gym
import linefollow
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from linefollow.adapters.torchrl import LineFollowEnv  # noqa: E402
from tensordict.nn import NormalParamExtractor, TensorDictModule  # noqa: E402
from torch import nn  # noqa: E402
from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs import GymEnv, GymWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator  # noqa: E402
from torchrl.objectives import ClipPPOLoss  # noqa: E402
from torchrl.objectives.value import GAE  # noqa: E402

SMALL = dict(track="circle:radius=0.8", width=80, height=60)


class Pixels(nn.Module):
    """(…, H, W, 1) uint8 frames → a small MLP."""

    def __init__(self, out: int, h: int = 60, w: int = 80) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(h * w, 64), nn.Tanh(), nn.Linear(64, out))

    def forward(self, pixels):
        return self.net(pixels.float().flatten(-3) / 255.0)


def ppo_modules(env):
    dim = env.action_spec.shape[-1]
    actor = ProbabilisticActor(
        TensorDictModule(
            nn.Sequential(Pixels(2 * dim), NormalParamExtractor()),
            in_keys=["pixels"],
            out_keys=["loc", "scale"],
        ),
        spec=env.action_spec,
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
    )
    value = ValueOperator(Pixels(1), in_keys=["pixels"])
    return actor, value


def assert_episode_ends_keep_their_last_frame(data, key="pixels"):
    """Where a step ended an episode, its ("next", key) is the last frame and the following
    step starts from another frame (the reset's); elsewhere the next step starts where this
    one left off."""
    done = data["next", "done"].squeeze(-1)
    nxt, cur = data["next", key], data[key]
    same = (nxt[:, :-1] == cur[:, 1:]).flatten(2).all(-1)
    ended = done[:, :-1]
    assert ended.any(), "the run should cross episode ends"
    assert same[~ended].all(), "a step's next frame is the following step's frame"
    assert not same[ended].any(), "an ended episode's last frame is not the reset's first"


def test_native_env_passes_check_env_specs_and_its_rollout_keeps_each_steps_frames():
    env = LineFollowEnv(num_envs=4, max_steps=10, info_keys=("step",), **SMALL)
    try:
        check_env_specs(env, seed=0)
        env.set_seed(1)
        sent = env._batch.venv._conn._sequence
        data = env.rollout(25, break_when_any_done=False)
        assert env._batch.venv._conn._sequence - sent == 26, "a reset, then one request a step"
        assert data.batch_size == torch.Size([4, 25])
        assert data["pixels"].dtype == torch.uint8
        assert_episode_ends_keep_their_last_frame(data)
        steps = data["next", "step"].squeeze(-1)
        done = data["next", "truncated"].squeeze(-1)
        assert (steps[done] == 10).all() and (
            data["step"][:, 1:].squeeze(-1)[done[:, :-1]] == 0
        ).all()
    finally:
        env.close()


def test_native_env_seeds_as_the_vector_env_and_a_partial_reset_leaves_the_others():
    env = LineFollowEnv(num_envs=3, info_keys=("step",), **SMALL)
    venv = linefollow.LineFollowVectorEnv(num_envs=3, **SMALL)
    try:
        env.set_seed(7)
        td = env.reset()
        obs, _ = venv.reset(seed=7)
        assert np.array_equal(td["pixels"].numpy(), obs)
        for _ in range(3):
            td = env.rand_step(td)
            td = td["next"].clone()
        td.set("_reset", torch.tensor([[False], [True], [False]]))
        before = td["pixels"].clone()
        td = env.reset(td)
        assert td["step"].squeeze(-1).tolist() == [3, 0, 3]
        assert torch.equal(td["pixels"][0], before[0]) and torch.equal(td["pixels"][2], before[2])
        assert not torch.equal(td["pixels"][1], before[1])
    finally:
        env.close()
        venv.close()


def test_native_env_collector_and_ppo_from_clip_ppo_loss_and_gae():
    torch.manual_seed(0)
    env = LineFollowEnv(num_envs=8, max_steps=40, **SMALL)
    actor, value = ppo_modules(env)
    collector = Collector(env, actor, frames_per_batch=512, total_frames=2048)
    advantage = GAE(gamma=0.99, lmbda=0.95, value_network=value)
    loss = ClipPPOLoss(actor, value, clip_epsilon=0.2, entropy_coeff=1e-3)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    frames, updates = 0, 0
    try:
        for data in collector:
            assert data.batch_size == torch.Size([8, 64])
            assert_episode_ends_keep_their_last_frame(data)
            frames += data.numel()
            with torch.no_grad():
                advantage(data)
            flat = data.reshape(-1)
            for _ in range(2):
                for batch in flat.split(128):
                    out = loss(batch)
                    total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                    optim.zero_grad()
                    total.backward()
                    optim.step()
                    updates += 1
                    assert torch.isfinite(total)
    finally:
        collector.shutdown()
        env.close()
    assert frames == 2048 and updates == 32


def test_gymenv_by_id_checks_rolls_out_and_collects_across_episode_ends():
    env = GymEnv("LineFollow-v1", max_steps=15, **SMALL)
    try:
        check_env_specs(env, seed=0)
        data = env.rollout(40, break_when_any_done=False)
        assert data["next", "truncated"].any()
        collector = Collector(env, None, frames_per_batch=500, total_frames=2000)
        frames = sum(d.numel() for d in collector)
        collector.shutdown()
        assert frames == 2000
    finally:
        env.close()


def test_gymwrapper_of_make_vec_same_step_rolls_out_and_collects_across_episode_ends():
    venv = gym.make_vec(
        "LineFollow-v1", num_envs=4, autoreset_mode="same_step", max_steps=15, **SMALL
    )
    env = GymWrapper(venv)
    try:
        check_env_specs(env, seed=0)
        data = env.rollout(40, break_when_any_done=False)
        assert data["next", "truncated"].any()
        collector = Collector(env, None, frames_per_batch=500, total_frames=2000)
        for d in collector:
            assert d["next", "done"].any()
        collector.shutdown()
    finally:
        env.close()


class _Generic(LineFollowEnv):
    """The native env with its fast path turned off: EnvBase's own step, step_mdp and reset."""

    def _plain(self, tensordict):
        return False


def _assert_same_tensordict(a, b, where):
    keys = set(a.keys(True, True))
    assert keys == set(b.keys(True, True)), f"{where}: keys differ"
    for k in keys:
        x, y = a.get(k), b.get(k)
        assert x.dtype == y.dtype and x.shape == y.shape, f"{where}: {k} {x.dtype}{tuple(x.shape)}"
        assert torch.equal(x, y), f"{where}: {k} differs"


@pytest.mark.parametrize("n, steps", [(4, 40), (256, 12)])  # 256 frames: the two-thread copy
def test_the_fast_step_matches_envbase_step(n, steps):
    """step_and_maybe_reset and step on the plain path give what EnvBase's generic path gives
    (the same keys, dtypes, shapes and values), across episode ends, with info keys and a policy's
    extra root key, and never share a tensor between a step's next and the following root."""
    info = ("step", "lateral_error", "line_visible")
    kw = dict(num_envs=n, max_steps=7, info_keys=info, **SMALL)
    fast, generic = LineFollowEnv(**kw), _Generic(**kw)
    rng = np.random.default_rng(3)
    actions = torch.from_numpy(rng.uniform(-1, 1, (steps, n, 1)).astype("f4"))
    try:
        for env in (fast, generic):
            env.set_seed(9)
        tds = [fast.reset(), generic.reset()]
        ends = 0
        for i in range(steps):
            for td in tds:
                td.set("action", actions[i])
                td.set("sample_log_prob", torch.full((n,), float(i)))
            (s1, n1), (s2, n2) = (
                fast.step_and_maybe_reset(tds[0]),
                generic.step_and_maybe_reset(tds[1]),
            )
            _assert_same_tensordict(s1, s2, f"step {i}")
            _assert_same_tensordict(n1, n2, f"following root {i}")
            ended = s1["next", "done"].any()
            ends += int(ended)
            if ended:
                assert n1["pixels"].data_ptr() != s1["next", "pixels"].data_ptr()
                assert not n1["done"].any()
            tds = [n1, n2]
        assert ends >= 1, "the run should cross episode ends"
        # step alone (rollout with break_when_any_done uses it)
        for td in tds:
            td.set("action", actions[0])
        _assert_same_tensordict(fast.step(tds[0]), generic.step(tds[1]), "step")
    finally:
        fast.close()
        generic.close()


def test_a_failure_while_the_server_steps_refuses_the_next_step_until_a_reset(monkeypatch):
    """The fast path makes its tensors after sending the actions: a failure there leaves no
    half-made "next" behind, and the env, whose reply was never read, steps again only after a
    reset (as after an interrupted step)."""
    import linefollow.adapters.torchrl as adapter
    from linefollow.errors import StepInterruptedError

    env = LineFollowEnv(num_envs=2, **SMALL)
    try:
        td = env.reset()
        td.set("action", torch.zeros(2, 1))

        def failing(*args, **kwargs):
            raise MemoryError("no memory for the reset's tensors")

        with monkeypatch.context() as m:
            m.setattr(adapter.torch, "zeros", failing)
            with pytest.raises(MemoryError):
                env.step_and_maybe_reset(td)
        assert "next" not in td.keys()
        with pytest.raises(StepInterruptedError):
            env.step_and_maybe_reset(td)
        td = env.reset()
        td.set("action", torch.zeros(2, 1))
        stepped, following = env.step_and_maybe_reset(td)
        assert stepped["next", "pixels"].shape == (2, 60, 80, 1)
    finally:
        env.close()
