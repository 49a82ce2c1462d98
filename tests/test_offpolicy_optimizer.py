"""cleancrit.recurrent.adam, the off-policy optimisers: the cores' W at --recurrent-lr-scale times
the rate, every other trainable weight at the rate. The oracle is Adam's first step, which moves
each weight with a gradient by its group's rate (|m / sqrt(v)| = 1 after one step)."""

import pytest
import torch
from torch import nn

import crit_core
from cleancrit.recurrent import adam


class Net(nn.Module):
    def __init__(self, frozen_core: bool = False):
        super().__init__()
        self.core = crit_core.ResidualRNN(3, 6)
        self.head = nn.Linear(6, 2)
        self.core.requires_grad_(not frozen_core)


@pytest.mark.parametrize("scale", [1.0, 0.1])
def test_first_step_moves_w_by_the_scaled_rate_and_the_rest_by_the_rate(scale):
    torch.manual_seed(0)
    nets, lr = [Net(), Net()], 1e-3
    optimizer = adam(nets, lr, scale)
    assert len(optimizer.param_groups) == (1 if scale == 1.0 else 2)
    before = [{n: p.detach().clone() for n, p in net.named_parameters()} for net in nets]
    x = torch.randn(5, 4, 3)
    loss = sum(net.head(torch.tanh(net.core(x, torch.zeros(4, 6)).states)).square().sum() for net in nets)
    loss.backward()
    optimizer.step()
    for net, old in zip(nets, before):
        for name, p in net.named_parameters():
            moved = (p.detach() - old[name]).abs()
            rate = lr * scale if name == "core.weight_hh" else lr
            torch.testing.assert_close(moved, torch.full_like(moved, rate), rtol=1e-3, atol=0), name


def test_frozen_cores_leave_no_empty_group():
    optimizer = adam([Net(frozen_core=True)], 1e-3, 0.1)  # --init esn freezes the actor's core
    assert [len(g["params"]) for g in optimizer.param_groups] == [2]
