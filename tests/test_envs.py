"""Env plumbing: SAME_STEP autoreset with normalisation that also covers final_obs."""

import numpy as np
import pytest

from cleancrit.envs import make_vector_env, obs_normalizer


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


def test_unknown_env_id():
    with pytest.raises(ValueError, match="unknown env id"):
        make_vector_env("NoSuchEnv-v9", 1, seed=0)
