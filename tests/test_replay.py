"""The sequence replay buffer: windows, episode boundaries, burn-in masks, eviction."""

import numpy as np
import pytest
import torch

import crit_core
from cleancrit.recurrent import actor_window, core_starts, next_states, step_from, trusted_steps, unroll
from cleancrit.replay import SequenceReplayBuffer


def fill(rb, episode_lengths, num_envs=1, g=0, first_episode=0):
    """Write episodes back to back; obs = [episode id, time in episode, global step]."""
    for ep, length in enumerate(episode_lengths, start=first_episode):
        for t in range(length):
            obs = np.tile([ep, t, g], (num_envs, 1)).astype(np.float32)
            nxt = np.tile([ep, t + 1, g + 1], (num_envs, 1)).astype(np.float32)
            rb.add(
                obs,
                np.full((num_envs, 1), t),
                np.full((num_envs, 1), t + 1),
                np.full(num_envs, g),
                nxt,
                np.full(num_envs, t == length - 1),
                np.full(num_envs, t == 0),
            )
            g += 1
    return g


def test_windows_are_consecutive_and_flag_episode_starts():
    rb = SequenceReplayBuffer(1000, 1, (3,), 1, seed=0)
    fill(rb, [7, 3, 12, 5])
    b = rb.sample(256, 6)
    g, ep, t = b["obs"][..., 2], b["obs"][..., 0], b["obs"][..., 1]
    assert (g[1:] - g[:-1] == 1).all()  # consecutive steps of one stream
    assert torch.equal(b["start"].bool(), t == 0)  # starts exactly where episodes begin
    assert torch.equal(b["reward"], g)  # every field from the same step
    assert torch.equal(b["action"][..., 0], t + 1) and torch.equal(b["prev_action"][..., 0], t)
    same_episode = ep[1:] == ep[:-1]
    assert torch.equal(same_episode, b["start"][1:] == 0)  # an episode changes only at a start
    # next_obs is the step's own successor (the final observation on a done), never the next
    # episode's first observation
    assert torch.equal(b["next_obs"][..., 0], ep) and torch.equal(b["next_obs"][..., 1], t + 1)


def test_masks_cover_burn_in_and_exact_states():
    start = torch.zeros(6, 3)
    start[3, 1] = 1.0  # an episode begins inside window 1's burn-in
    start[0, 2] = 1.0  # window 2 begins at an episode's first step
    m = trusted_steps(start, burn_in=4)
    assert m[:, 0].tolist() == [0, 0, 0, 0, 1, 1]
    assert m[:, 1].tolist() == [0, 0, 0, 1, 1, 1]
    assert m[:, 2].tolist() == [1, 1, 1, 1, 1, 1]
    assert core_starts(start)[0].tolist() == [1, 1, 1] and core_starts(start)[3, 1] == 1


def test_no_state_crosses_an_episode_boundary():
    torch.manual_seed(0)
    core = crit_core.ResidualRNN(2, 8, self_weight=-1.0)
    x = torch.randn(10, 1, 2)
    start = torch.zeros(10, 1)
    start[4] = 1.0
    states = unroll(core, x, core_starts(start))
    alone = unroll(core, x[4:], core_starts(torch.zeros(6, 1)))
    assert torch.allclose(states[4:], alone, atol=1e-6)  # the second episode never sees the first
    cut = unroll(core, x, core_starts(start), memory=False)
    one_step = torch.cat([unroll(core, x[t : t + 1], torch.ones(1, 1)) for t in range(10)])
    assert torch.allclose(cut, one_step, atol=1e-6)


def test_step_from_gives_the_next_state_at_every_position():
    torch.manual_seed(1)
    core = crit_core.ResidualRNN(2, 8, self_weight=-1.0)
    x = torch.randn(7, 3, 2)
    starts = core_starts(torch.zeros(7, 3))
    states = unroll(core, x, starts)
    nxt = step_from(core, states[:-1], x[1:])
    assert torch.allclose(nxt, states[1:], atol=1e-6)


def test_next_states_are_one_step_on_from_each_window_state():
    """The TD target's next state at step t: the cell applied by hand to the window's state at t
    (from h0, zeroed at the starts) and the step's own next input."""
    torch.manual_seed(2)
    core = crit_core.ResidualRNN(2, 8, self_weight=-1.0)
    x, x_next, h0 = torch.randn(5, 3, 2), torch.randn(5, 3, 2), torch.randn(3, 8)
    starts = torch.zeros(5, 3)
    starts[2, 1] = 1.0

    def cell(h, inp):
        return h + torch.tanh(h @ core.weight_hh.T + inp @ core.weight_ih.T + core.bias)

    h, expected = h0, []
    for t in range(5):
        h = cell(h * (1 - starts[t])[:, None], x[t])
        expected.append(cell(h, x_next[t]))
    with torch.no_grad():
        assert torch.allclose(next_states(core, x, starts, x_next, h0=h0), torch.stack(expected), atol=1e-6)
        no_memory = next_states(core, x, starts, x_next, memory=False)
        assert torch.allclose(no_memory, cell(torch.zeros(5, 3, 8), x_next), atol=1e-6)


def test_next_states_at_the_trusted_rows_are_the_window_rows():
    """With ``rows`` the next states come only for the steps a loss reads, in the order boolean
    indexing gives them: the same values as the whole window's, taken at those steps."""
    torch.manual_seed(3)
    core = crit_core.ResidualRNN(2, 8, self_weight=-1.0)
    x, x_next = torch.randn(6, 4, 2), torch.randn(6, 4, 2)
    start = torch.zeros(6, 4)
    start[1, 2] = 1.0
    rows = trusted_steps(start, burn_in=3)
    starts = core_starts(start)
    with torch.no_grad():
        for memory in (True, False):
            got = next_states(core, x, starts, x_next, memory, rows=rows)
            assert got.shape == (int(rows.sum()), 8)
            assert torch.allclose(got, next_states(core, x, starts, x_next, memory)[rows], atol=1e-6)


def test_eviction_drops_the_rest_of_the_oldest_episode():
    rb = SequenceReplayBuffer(20, 1, (3,), 1, seed=0)
    g = fill(rb, [6, 6, 6, 6])  # 24 steps into 20 slots: 4 steps of episode 0 overwritten
    assert rb.size == 20 and rb.skip[0] == 2  # the 2 surviving steps of episode 0 are dropped
    b = rb.sample(500, 3)
    assert b["obs"][..., 0].min() >= 1  # never sampled
    assert set(b["obs"][0, :, 2].long().tolist()) == set(range(6, 22))  # every other start is
    fill(rb, [9], g=g, first_episode=4)  # 33 steps: slots hold steps 13..32; episode 2 (steps 12..17) lost its start
    assert rb.skip[0] == 5
    b = rb.sample(500, 2)
    assert b["obs"][..., 0].min() >= 3
    assert b["obs"][..., 2].min() == 18  # the oldest sampleable step is episode 3's first


def test_several_envs_keep_separate_streams():
    rb = SequenceReplayBuffer(100, 2, (3,), 1, seed=0)
    for g in range(30):
        obs = np.array([[0, g, g], [1, g, g]], dtype=np.float32)
        rb.add(obs, np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), obs, np.zeros(2), np.array([g == 0, g == 0]))
    b = rb.sample(64, 5)
    assert (b["obs"][..., 0] == b["obs"][0:1, :, 0]).all()  # one env per window
    assert (b["obs"][1:, :, 1] - b["obs"][:-1, :, 1] == 1).all()


def test_state_dict_round_trip_continues_identically():
    rb = SequenceReplayBuffer(20, 1, (3,), 1, seed=3)
    g = fill(rb, [6, 6, 6, 6])
    copy = SequenceReplayBuffer(20, 1, (3,), 1, seed=99)
    copy.load_state_dict(rb.state_dict())
    fill(rb, [5], g=g, first_episode=4)
    fill(copy, [5], g=g, first_episode=4)
    a, b = rb.sample(32, 3), copy.sample(32, 3)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_stored_actor_states_line_up_and_replay_the_acting_states():
    """With state_size > 0 each step keeps the state the actor's core started it from; a window
    unrolled from its first step's stored state (actor_window) reproduces, with unchanged
    weights, exactly the states the actor had while acting, across episode starts."""
    torch.manual_seed(0)
    core = crit_core.ResidualRNN(2, 8, self_weight=-1.0).requires_grad_(False)
    rb = SequenceReplayBuffer(1000, 2, (2,), 1, seed=0, state_size=8)
    h, acting = torch.zeros(2, 8), []
    start = np.ones(2, dtype=bool)
    for g in range(120):
        obs = torch.randn(2, 2)
        reset = torch.as_tensor(start)
        entering = (h * ~reset[:, None]).numpy()
        core_out = core(obs[None], h, reset[None].float())
        s, h = core_out.states, core_out.last
        acting.append(s[0])
        tag = np.array([2 * g, 2 * g + 1])  # the reward field names the step and the stream
        rb.add(
            obs.numpy(), np.zeros((2, 1)), np.zeros((2, 1)), tag, obs.numpy(), np.zeros(2), start, actor_state=entering
        )
        start = np.array([g % 17 == 16, g % 23 == 22])  # episodes of 17 and 23 steps
    acting = torch.stack(acting)  # [120, 2, 8]
    b = rb.sample(64, 10)
    starts, h0 = actor_window(b, core_starts(b["start"]))
    replayed = unroll(core, b["obs"], starts, h0=h0)
    tag = b["reward"].long()
    expected = acting[tag // 2, tag % 2]
    assert torch.allclose(replayed, expected, atol=1e-5)
    # from zero instead (the default), the window's first steps differ unless an episode starts there
    assert not torch.allclose(unroll(core, b["obs"], core_starts(b["start"])), expected, atol=1e-3)
    # a buffer that keeps states refuses a step without one, and one that does not refuses one
    with pytest.raises(ValueError, match="actor_state"):
        rb.add(obs.numpy(), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), obs.numpy(), np.zeros(2), start)
    with pytest.raises(ValueError, match="actor_state"):
        SequenceReplayBuffer(10, 1, (2,), 1).add(
            np.zeros((1, 2)),
            np.zeros((1, 1)),
            np.zeros((1, 1)),
            np.zeros(1),
            np.zeros((1, 2)),
            np.zeros(1),
            np.ones(1),
            actor_state=np.zeros((1, 8)),
        )
