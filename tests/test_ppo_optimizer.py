"""PPO's agent, built in-process, nothing trained: the Adam groups (W, every weight_hh, and the
actor head's weight at their own multiples of the rate, every other trainable parameter at the
rate, each parameter in exactly one group, the annealing keeping the ratios), and what the heads
read (--readout)."""

import importlib.util
import os
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def ppo(monkeypatch):
    path = os.path.join(ROOT, "algos", "ppo_crit.py")
    spec = importlib.util.spec_from_file_location("ppo_crit_under_test", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("recurrent, head", [(0.1, 1.0), (0.1, 0.25), (1.0, 0.5), (1.0, 1.0)])
def test_each_parameter_learns_at_its_rate(ppo, recurrent, head):
    args = ppo.Args(hidden_size=8, critic_cell="tanh", critic_hidden_size=4, recurrent_lr_scale=recurrent,
                    head_lr_scale=head)  # fmt: skip
    space = gym.spaces.Box(-1, 1, (2,), np.float32)
    agent = ppo.Agent((3,), space, args)
    optimizer = ppo.make_optimizer(agent, args)
    rate = {id(p): g["lr"] for g in optimizer.param_groups for p in g["params"]}
    trainable = [(n, p) for n, p in agent.named_parameters() if p.requires_grad]
    assert sum(len(g["params"]) for g in optimizer.param_groups) == len(trainable) == len(rate)
    for name, p in trainable:  # by name: the actor's and the critic's W, the head, the rest
        scale = recurrent if name.endswith("weight_hh") else head if name == "actor_head.weight" else 1.0
        assert rate[id(p)] == pytest.approx(args.learning_rate * scale), name
    assert len(optimizer.param_groups) == 1 + (recurrent != 1.0) + (head != 1.0)
    for group in optimizer.param_groups:  # train()'s annealing at half-way keeps each ratio
        assert 0.5 * optimizer.defaults["lr"] * group.get("lr_scale", 1) == pytest.approx(0.5 * group["lr"])


def test_heads_read_what_readout_names(ppo):
    space = gym.spaces.Box(-1, 1, (2,), np.float32)
    x, h0 = torch.randn(5, 2, 3), torch.randn(2, 8)
    read = {}
    for readout in ("state", "tanh", "update"):
        torch.manual_seed(0)  # the same weights for every readout
        agent = ppo.Agent((3,), space, ppo.Args(hidden_size=8, readout=readout))
        read[readout], last = agent.features(agent.actor_core, x, h0)
    out = agent.actor_core(x, h0, return_preact=True)  # oracle: the core's own states and steps
    torch.testing.assert_close(read["state"], out.states)
    torch.testing.assert_close(read["tanh"], torch.tanh(out.states))
    torch.testing.assert_close(read["update"], out.states - torch.cat([h0[None], out.states[:-1]]))
    assert ppo.Args().readout == "tanh" and ppo.PRESETS["paper"]["readout"] == "state"
