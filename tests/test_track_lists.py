"""Many tracks in one batch, through Python: ``track=[...]`` (env i runs ``track[i % len]``) and
``track="random"`` (a new random track at every reset), with ``track_index`` and ``track_seed``
in the infos; bad entries are named by their index."""

import gymnasium as gym
import numpy as np
import pytest
from linefollow import LineFollowVectorEnv
from linefollow.config import build_config

SMALL = dict(width=80, height=60)
CIRCLES = ["circle:radius=0.5", "circle:radius=0.9", "circle:radius=1.3"]


def test_make_vec_runs_entry_i_mod_len_and_reports_it_in_the_infos():
    envs = gym.make_vec("LineFollow-v1", num_envs=5, track=CIRCLES, **SMALL)
    try:
        assert isinstance(envs, LineFollowVectorEnv)
        _, infos = envs.reset(seed=0)
        assert infos["track_index"].tolist() == [0, 1, 2, 0, 1]
        assert infos["track_index"].dtype == np.int64
        assert infos["track_seed"].tolist() == [-1] * 5
        # A circle starts at (R, 0).
        np.testing.assert_allclose(infos["x"], [0.5, 0.9, 1.3, 0.5, 0.9], atol=1e-12)
        assert [t["track"].split(",")[0] for t in envs.tracks] == CIRCLES
        assert [round(t["length_m"], 6) for t in envs.tracks] == [
            round(2 * np.pi * r, 6) for r in (0.5, 0.9, 1.3)
        ]
        assert envs.config["track"][1].startswith("circle:radius=0.9")
    finally:
        envs.close()


def test_random_without_a_seed_draws_a_track_per_episode_reproducibly():
    def episode_seeds(env_seed):
        envs = LineFollowVectorEnv(
            num_envs=2, track=["random", "paper"], max_steps=5, max_lateral_m=1.0, **SMALL
        )
        try:
            _, infos = envs.reset(seed=env_seed)
            seeds = [infos["track_seed"].tolist()]
            assert envs.tracks[0]["per_episode"] and envs.tracks[0]["length_m"] is None
            assert np.isnan(envs.track_length_m)
            for _ in range(3):
                for _ in range(6):  # 5 steps end the episode, the next one resets (next-step mode)
                    _, _, _, _, infos = envs.step(np.zeros((2, 1)))
                seeds.append(infos["track_seed"].tolist())
            return seeds
        finally:
            envs.close()

    a = episode_seeds(7)
    assert a == episode_seeds(7), "the same seed drew other tracks"
    random_env = [s[0] for s in a]
    assert all(0 <= s <= 2**32 - 1 for s in random_env)
    assert len(set(random_env)) == len(random_env), f"a reset kept its track: {random_env}"
    assert [s[1] for s in a] == [-1] * len(a), "the paper track has no seed"
    assert episode_seeds(8)[0][0] != a[0][0]


def test_single_env_has_the_track_fields_and_refuses_a_list_of_several():
    env = gym.make("LineFollow-v1", track=["random:length=12"], **SMALL)
    try:
        _, info = env.reset(seed=3)
        assert info["track_index"] == 0 and info["track_seed"] >= 0
        seed = info["track_seed"]
        _, info = env.reset(seed=3)
        assert info["track_seed"] == seed
    finally:
        env.close()
    with pytest.raises(ValueError, match=r"track.*list of 2.*make_vec"):
        gym.make("LineFollow-v1", track=["paper", "circle:radius=0.8"], **SMALL)


def test_bad_entries_are_named_by_their_index():
    with pytest.raises(TypeError, match=r"track`\[1\]: must be a string"):
        build_config(dict(track=["paper", 3]))
    with pytest.raises(ValueError, match=r"empty"):
        build_config(dict(track=[]))
    assert build_config(dict(track=("paper", "straight"))) == {"track": ["paper", "straight"]}
    with pytest.raises(ValueError, match=r"track\[2\]\.radius.*outside the allowed range"):
        LineFollowVectorEnv(
            num_envs=3, track=["paper", "circle:radius=1", "circle:radius=-1"], **SMALL
        )


def test_a_snapshot_replays_across_a_reset_that_draws_a_new_track():
    envs = LineFollowVectorEnv(
        num_envs=2, track=["random", "paper"], max_steps=6, max_lateral_m=1.0, **SMALL
    )
    try:
        envs.reset(seed=11)
        for _ in range(3):
            envs.step(np.zeros((2, 1)))
        blobs = envs.get_state()

        def run():
            out = []
            for _ in range(8):  # past the episode's end at 6 steps and the reset after it
                obs, _, _, _, infos = envs.step(np.full((2, 1), 0.3))
                out.append((obs.copy(), infos["track_seed"].copy(), infos["x"].copy()))
            return out

        first = run()
        assert first[-1][1][0] != first[0][1][0], "no new track was drawn"
        envs.set_state(blobs)
        again = run()
        for (o1, s1, x1), (o2, s2, x2) in zip(first, again, strict=True):
            assert (o1 == o2).all() and (s1 == s2).all() and (x1 == x2).all()
    finally:
        envs.close()
