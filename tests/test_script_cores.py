"""The cores the five scripts build: a plain tanh core (every recurrent critic's, by default;
PPO's default critic is feed-forward) keeps its init's diagonal. With w_ii = -1 a tanh unit is
h' = tanh(-h + ...), which flips sign every step: the state never settles, even under a constant
input, and the critic has to read a period-2 oscillation. The residual actor cores do get the
self-weight (w_ii = -1 makes I + dt W's diagonal zero)."""

import gymnasium as gym
import numpy as np
import pytest
import torch

from cleancrit.evaluate import import_algo


def settle_gap(core, steps=60):
    """|h[T] - h[T-1]| at the end of a constant input: ~0 for a state that settles."""
    torch.manual_seed(0)
    x = torch.randn(1, 1, core.input_size).expand(steps, 1, core.input_size)
    with torch.no_grad():
        s = core(x, torch.zeros(1, core.hidden_size)).states
    return float((s[-1] - s[-2]).abs().max())


def built_cores(algo):
    """(the actor's core, the critic's core) as the script builds them, at a small size."""
    module = import_algo(algo)
    tanh_critic = {"critic_cell": "tanh"} if algo == "ppo" else {}  # PPO's default critic has no core
    args = module.Args(hidden_size=32, critic_hidden_size=32, **tanh_critic)
    box = gym.spaces.Box(-np.ones(1, np.float32), np.ones(1, np.float32))
    torch.manual_seed(0)
    if algo in ("ppo", "vpg"):
        agent = module.Agent((4,), box, args)
        return agent.actor_core, agent.critic_core
    return module.Actor(5, box, args).core, module.Critic(5, 1, args).core


@pytest.mark.parametrize("algo", ["ppo", "vpg", "ddpg", "td3", "sac"])
def test_tanh_critic_core_settles(algo):
    actor_core, critic_core = built_cores(algo)
    assert critic_core.cell == "tanh"  # the default recurrent critic cell
    assert settle_gap(critic_core) < 1e-3
    assert actor_core.cell == "residual"
    assert torch.allclose(actor_core.W.diagonal(), torch.full((32,), -1.0))


def test_a_self_inhibited_tanh_core_rings():
    """The oracle for the test above: the same tanh core with w_ii = -1 never settles."""
    from crit_core import ResidualRNN

    torch.manual_seed(0)
    assert settle_gap(ResidualRNN(5, 32, cell="tanh", self_weight=-1.0)) > 0.1


def test_ppo_mlp_critic_reads_only_the_current_observation():
    """--critic-cell mlp (the default): the value at a step is the same whatever came before it
    (no memory), while a tanh RNN critic's depends on the history."""
    module = import_algo("ppo")
    box = gym.spaces.Box(-np.ones(1, np.float32), np.ones(1, np.float32))
    torch.manual_seed(0)
    x = torch.randn(5, 2, 4)
    other_past = torch.cat([torch.randn(4, 2, 4), x[-1:]])  # another history, the same last obs
    for cell, memoryless in (("mlp", True), ("tanh", False)):
        agent = module.Agent((4,), box, module.Args(hidden_size=32, critic_hidden_size=16, critic_cell=cell))
        h0 = torch.zeros(2, agent.critic_core.hidden_size)
        with torch.no_grad():
            v = agent.value(agent.critic_features(x, h0)[0])[-1]
            v_other = agent.value(agent.critic_features(other_past, h0)[0])[-1]
        assert torch.equal(v, v_other) == memoryless
