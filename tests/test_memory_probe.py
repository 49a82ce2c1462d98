"""benchmarks/tables/memory_probe.py: the ridge probe against cases whose R^2 is known (an exact
linear map, independent noise, a finite difference), the hidden entries against the full-state
task's observation, and the features against the policy played step by step."""

import importlib.util
import pathlib

import gymnasium as gym
import numpy as np
import pytest
import torch

from cleancrit.evaluate import import_algo

spec = importlib.util.spec_from_file_location(
    "memory_probe", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "memory_probe.py"
)
memory_probe = importlib.util.module_from_spec(spec)
spec.loader.exec_module(memory_probe)


def test_ridge_r2_is_one_for_a_linear_map_and_near_zero_for_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(1000, 4))
    assert memory_probe.ridge_r2(x, x @ rng.normal(size=(4, 3))) > 0.99
    assert memory_probe.ridge_r2(x, rng.normal(size=(1000, 3))) < 0.05


def test_the_previous_observation_recovers_a_finite_difference_that_the_current_one_cannot():
    rng = np.random.default_rng(1)
    T = 1200
    starts = np.zeros(T, np.float32)
    starts[[0, 400, 800]] = 1.0
    velocity = rng.normal(size=(T, 2))
    obs = np.cumsum(velocity, 0)
    for s in (400, 800):  # each episode's positions restart at its first velocity
        obs[s:] -= obs[s - 1]
    previous = np.concatenate([np.zeros((1, 2)), obs[:-1]]) * (1 - starts[:, None])
    assert np.allclose(obs - previous, velocity)
    noise = rng.normal(size=(T, 5))
    r2 = memory_probe.probe(torch.tensor(obs, dtype=torch.float32), torch.tensor(starts), velocity, noise, noise)
    assert r2["obs + previous"] > 0.99
    assert r2["obs"] < 0.2  # a random walk's position says little of its next step
    assert r2["heads' input"] < 0.05


def test_the_hidden_entries_are_the_full_state_observations_velocities():
    masked, full = gym.make("cleancrit/HalfCheetah-P-v5"), gym.make("HalfCheetah-v5")
    hidden = memory_probe.hidden_entries(masked)
    obs, _ = masked.reset(seed=3)
    full_obs, _ = full.reset(seed=3)  # HalfCheetah-v5: qpos[1:] (8 entries), then qvel (9)
    assert np.allclose(obs, full_obs[:8]) and np.allclose(hidden(), full_obs[8:])
    action = masked.action_space.sample()
    obs = masked.step(action)[0]
    full_obs = full.step(action)[0]
    assert np.allclose(obs, full_obs[:8]) and np.allclose(hidden(), full_obs[8:])


def test_a_task_without_a_mask_has_nothing_to_probe():
    with pytest.raises(ValueError, match="not a masked task"):
        memory_probe.hidden_entries(gym.make("HalfCheetah-v5"))


def test_heads_input_matches_the_policy_played_step_by_step():
    ppo = import_algo("ppo")
    args = ppo.Args(hidden_size=8)
    box = gym.spaces.Box(-np.ones(2, np.float32), np.ones(2, np.float32))
    torch.manual_seed(0)
    agent = ppo.Agent((3,), box, args)
    T = 10
    obs, starts = torch.randn(T, 3), torch.zeros(T)
    starts[[0, 6]] = 1.0
    h, stepwise, reset = torch.zeros(1, 8), [], []
    with torch.no_grad():
        for t in range(T):
            x = agent.encoder(obs[t : t + 1][None])
            s, h = agent.features(agent.actor_core, x, h, starts[t : t + 1][None])
            stepwise.append(s[0, 0])
            reset.append(agent.features(agent.actor_core, x, torch.zeros(1, 8), torch.ones(1, 1))[0][0, 0])
    assert torch.allclose(torch.tensor(memory_probe.heads_input(agent, obs, starts)), torch.stack(stepwise), atol=1e-6)
    no_memory = torch.tensor(memory_probe.heads_input(agent, obs, torch.ones(T)))
    assert torch.allclose(no_memory, torch.stack(reset), atol=1e-6)
    assert not torch.allclose(no_memory[1:6], torch.stack(stepwise)[1:6], atol=1e-3)  # the history matters
