"""Env plumbing: SAME_STEP autoreset with normalisation that also covers final_obs."""

import gymnasium as gym
import numpy as np
import pytest

from cleancrit.envs import make_vector_env, obs_normalizer, reached_obs


def test_final_obs_normalised_like_obs_and_next_obs_is_reset():
    envs = make_vector_env("CartPole-v1", 2, seed=0)
    norm = obs_normalizer(envs)
    raw_envs = make_vector_env("CartPole-v1", 2, seed=0, normalize=False)
    obs, _ = envs.reset(seed=0)
    raw, _ = raw_envs.reset(seed=0)
    rng = np.random.default_rng(0)
    seen_done = False
    for _ in range(200):
        a = rng.integers(0, 2, size=2)
        obs, _, term, trunc, info = envs.step(a)
        raw, _, rterm, rtrunc, rinfo = raw_envs.step(a)
        np.testing.assert_array_equal(term, rterm)
        np.testing.assert_allclose(obs, norm.normalize(raw), atol=1e-5)
        for i in np.flatnonzero(term | trunc):
            seen_done = True
            np.testing.assert_allclose(info["final_obs"][i], norm.normalize(rinfo["final_obs"][i]), atol=1e-5)
            # SAME_STEP: the returned observation already belongs to the next episode
            assert not np.allclose(rinfo["final_obs"][i], raw[i])
    assert seen_done


def test_reached_obs_is_where_each_step_went():
    """Against a single env stepped alone with env 0's actions (the oracle): reached_obs gives
    the observation its step led to, the episode's last one at a done."""
    envs = make_vector_env("CartPole-v1", 2, seed=0, normalize=False)
    single = gym.make("CartPole-v1")
    envs.reset(seed=0)
    single.reset(seed=0)  # env 0 of the vector is seeded with seed + 0
    rng = np.random.default_rng(1)
    dones = 0
    for _ in range(300):
        a = rng.integers(0, 2, size=2)
        next_obs, _, term, trunc, infos = envs.step(a)
        expected, _, s_term, s_trunc, _ = single.step(int(a[0]))
        reached = reached_obs(next_obs, infos, term | trunc)
        np.testing.assert_array_equal(reached[0], expected)
        np.testing.assert_array_equal(reached[1], infos["final_obs"][1] if term[1] or trunc[1] else next_obs[1])
        if s_term or s_trunc:
            dones += 1
            single.reset()
    assert dones >= 3


def test_unknown_env_id():
    with pytest.raises(ValueError, match="unknown env id"):
        make_vector_env("NoSuchEnv-v9", 1, seed=0)


def test_box_actions_are_clipped_to_the_env_bounds():
    """The env receives each action clipped to its own bounds (read back from MuJoCo's ctrl);
    the wrapped action space is unbounded, the innermost one keeps the bounds."""
    envs = make_vector_env("InvertedPendulum-v5", 3, seed=0)
    bounds = envs.unwrapped.single_action_space
    assert np.isinf(envs.single_action_space.high).all() and envs.action_space.shape == (3, 1)
    envs.reset(seed=0)
    actions = np.array([[5.0], [-7.0], [0.25]], dtype=np.float32)
    envs.step(actions)
    ctrl = np.array([e.unwrapped.data.ctrl.copy() for e in envs.unwrapped.envs])
    np.testing.assert_array_equal(ctrl, [[bounds.high[0]], [bounds.low[0]], [0.25]])
