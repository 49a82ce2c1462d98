"""benchmarks/tables/policy_step.py: the head's step against its closed form (the head is linear,
so a sign step moves the mean by rate * sum_i sign(g_ji) s_i exactly), and a group's KL growing
with the square of its rate."""

import importlib.util
import pathlib

import gymnasium as gym
import numpy as np
import torch

from cleancrit.evaluate import import_algo

spec = importlib.util.spec_from_file_location(
    "policy_step", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "policy_step.py"
)
policy_step = importlib.util.module_from_spec(spec)
spec.loader.exec_module(policy_step)


def small_agent(**settings):
    ppo = import_algo("ppo")
    args = ppo.Args(hidden_size=8, seq_len=4, **settings)
    box = gym.spaces.Box(-np.ones(2, np.float32), np.ones(2, np.float32))
    torch.manual_seed(0)
    agent = ppo.Agent((3,), box, args)
    with torch.no_grad():  # a trained-looking head and std, so every group matters
        agent.actor_head.weight.normal_(0.0, 0.5)
        agent.actor_logstd.fill_(-1.0)
    T = 12
    obs, starts = torch.randn(T, 3), torch.zeros(T)
    starts[[0, 7]] = 1.0
    states = torch.randn(T, 8) * 0.3
    return agent, args, obs, starts, states


def test_head_step_matches_its_closed_form():
    agent, args, obs, starts, states = small_agent(head_lr_scale=0.5)
    kl = policy_step.group_steps(agent, args, obs, starts, states, seed=3)["head weight and bias"]
    L = args.seq_len
    with torch.no_grad():
        s, _ = agent.features(
            agent.actor_core, obs.reshape(3, L, 3).transpose(0, 1), states[::L], starts.reshape(3, L).T
        )
    s = s.numpy().reshape(-1, 8)
    u = torch.randn((L, 3, 2), generator=torch.Generator().manual_seed(3)).numpy().reshape(-1, 2)
    rate = args.learning_rate
    g_weight, g_bias = u.T @ s, u.sum(0)  # d sum(u * (s W^T + b)) / dW, / db
    delta = 0.5 * rate * s @ np.sign(g_weight).T + rate * np.sign(g_bias)  # the weight at 0.5x, the bias at 1x
    sigma = np.exp(-1.0)
    expected = 0.5 * ((delta / sigma) ** 2).sum(-1).mean()
    assert np.isclose(kl, expected, rtol=1e-4), (kl, expected)


def test_a_groups_kl_grows_with_the_square_of_its_rate():
    agent, args, obs, starts, states = small_agent(recurrent_lr_scale=0.01)
    small = policy_step.group_steps(agent, args, obs, starts, states, seed=0)
    args.recurrent_lr_scale = 0.001
    smaller = policy_step.group_steps(agent, args, obs, starts, states, seed=0)
    assert np.isclose(smaller["recurrent W"], small["recurrent W"] / 100, rtol=0.05)
    assert smaller["input weights and bias"] == small["input weights and bias"]  # the step is undone each time


def test_without_memory_the_recurrent_weights_move_nothing():
    agent, args, obs, starts, states = small_agent(memory=False)
    assert policy_step.group_steps(agent, args, obs, starts, states, seed=0)["recurrent W"] == 0.0
