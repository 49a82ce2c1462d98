"""Recurrent cores over sampled replay windows (DDPG, TD3, SAC): where the state is zeroed,
which steps the losses trust, the unrolls, and the next states a TD target reads.

A window [T, B] comes from cleancrit.replay.SequenceReplayBuffer. Its critics' cores start from
zero at its first step (``core_starts``); the actor's from its stored state when the buffer
keeps one (``actor_window``); the first ``burn_in`` steps only warm the state up (``trusted_steps``).
Every step stores its own next observation, so a TD target's next state is one more core step
from that step's state (``next_states``), for all the window's steps in one batched step.
"""

from __future__ import annotations

import torch


def core_starts(start: torch.Tensor) -> torch.Tensor:
    """Where the cores zero their state in a window [T, B]: at episode starts, and at the
    window's first step (states are recomputed from zero there)."""
    starts = start.clone()
    starts[0] = 1.0
    return starts


def trusted_steps(start: torch.Tensor, burn_in: int) -> torch.Tensor:
    """True where a step's recomputed state is trustworthy [T, B]: after the burn-in, or built
    from an episode's true start inside the window. The losses read these steps alone, each with
    the same weight. ``start``: the window's true episode starts [T, B]."""
    T = start.shape[0]
    after_burn_in = (torch.arange(T, device=start.device) >= burn_in)[:, None]
    return after_burn_in | (start.cumsum(0) > 0)


def unroll(
    core,
    x: torch.Tensor,
    starts: torch.Tensor,
    memory: bool = True,
    return_preact: bool = False,
    h0: torch.Tensor | None = None,
    return_trace: bool = False,
):
    """States [T, B, N] of a recurrent core over a window, from ``h0`` (default zero), zeroed at
    ``starts``; with ``memory=False`` the state is zeroed before every step (no recurrence).
    With ``return_preact`` also the pre-activations, with ``return_trace`` also the trace
    (``CoreOutput.trace``)."""
    h0 = x.new_zeros(x.shape[1], core.hidden_size) if h0 is None else h0
    out = core(
        x, h0, starts if memory else torch.ones_like(starts), return_preact=return_preact, return_trace=return_trace
    )
    if return_trace:
        return out.states, out.trace
    return (out.states, out.preact) if return_preact else out.states


def step_from(core, states: torch.Tensor, x_next: torch.Tensor, memory: bool = True) -> torch.Tensor:
    """The state after one more step from *every* given state at once: ``states[..., :]`` reads
    ``x_next[..., :]`` (the step's next observation, the final one on a done). States [T, B, N]
    of a window, or the rows [R, N] a loss reads: every TD target's next state in one batched step."""
    N = states.shape[-1]
    h = states.reshape(-1, N) if memory else states.new_zeros(states[..., 0].numel(), N)
    return core(x_next.reshape(1, h.shape[0], -1), h).states.reshape(states.shape)


def next_states(
    core,
    x: torch.Tensor,
    starts: torch.Tensor,
    x_next: torch.Tensor,
    memory: bool = True,
    h0: torch.Tensor | None = None,
    rows: torch.Tensor | None = None,
) -> torch.Tensor:
    """The states a TD target reads: unroll ``core`` over the window ``x`` (from ``h0``, zeroed
    at ``starts``), then one more step from every state on its step's next input ``x_next``;
    [T, B, N], or [R, N] at the steps the boolean ``rows`` [T, B] selects."""
    states = unroll(core, x, starts, memory, h0=h0)
    if rows is not None:
        states, x_next = states[rows], x_next[rows]
    return step_from(core, states, x_next, memory)


def actor_window(batch: dict, starts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
    """(starts, h0) for the actor cores' unrolls over a sampled window: from the actor's stored
    state at the window's first step (zero there when it is an episode's first step) when the
    batch carries states, else from zero with ``starts`` (core_starts) as every other core."""
    if "actor_state" in batch:
        return batch["start"], batch["actor_state"][0]
    return starts, None


def adam(modules, lr: float, recurrent_lr_scale: float = 1.0) -> torch.optim.Adam:
    """Adam over the trainable parameters of ``modules``; their cores' recurrent weights W
    (``weight_hh``) at ``lr * recurrent_lr_scale`` in a group of their own unless the scale is 1.
    Authors of recurrent off-policy agents train the recurrent weights far slower than the heads."""
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    if recurrent_lr_scale == 1.0:
        return torch.optim.Adam(params, lr=lr, foreach=True)
    recurrent = {id(p) for m in modules for n, p in m.named_parameters() if n.endswith("weight_hh")}
    groups = [
        {"params": [p for p in params if id(p) not in recurrent]},
        {"params": [p for p in params if id(p) in recurrent], "lr": lr * recurrent_lr_scale},
    ]
    return torch.optim.Adam([g for g in groups if g["params"]], lr=lr, foreach=True)
