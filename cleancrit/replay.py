"""Sequence replay for recurrent off-policy learning (DDPG, TD3, SAC): storage and sampling.
The unrolls over a sampled window live in cleancrit/recurrent.py.

Each vector env writes its own stream of steps into a ring of ``capacity // num_envs`` slots,
so a stream holds whole episodes back to back, in time order. A training sample is a window of
``burn_in + seq_len`` consecutive steps of one stream.

Hidden states at a window's first step: the critics' cores *recompute* theirs from zero (a
tanh core with its init's diagonal settles, tests/test_script_cores.py). The first
``burn_in`` steps only warm the state up and are masked out of the losses (R2D2's burn-in).
With ``state_size > 0`` the buffer also keeps the actor core's state entering every step
(zero at an episode start), and the actor starts its windows from it (R2D2's stored state,
stale by the weights' changes since, refreshed by the same masked burn-in; the target actor
starts from it too; 4 N bytes a step, 2 GB at N = 512 and 1M steps, in checkpoints too). The
scripts do this by default because the residual actor core's state can keep growing along an
episode (a saturated unit adds up to dt per step): a window recomputed from zero never showed
training the states a 1000-step episode reaches, and the policies collapsed.

Episode boundaries: ``starts[t]`` marks the first step of an episode and the cores zero their
state there, so nothing flows from one episode into the next; a step whose state was built from
its episode's true start is exact and is trained on even inside the burn-in. Every step stores
its own ``next_obs`` (the true final observation on a done, never the reset observation), so a
TD target is one extra core step from the step's own state.

Eviction: when the ring wraps, the oldest steps are overwritten; what is left of the oldest,
partly overwritten episode is dropped from sampling too, so the oldest sampleable step of a
stream is always an episode's first step.
"""

from __future__ import annotations

import numpy as np
import torch


class SequenceReplayBuffer:
    def __init__(
        self, capacity: int, num_envs: int, obs_shape: tuple, action_dim: int, seed: int = 0, state_size: int = 0
    ):
        if capacity < num_envs:
            raise ValueError(f"replay capacity {capacity} is smaller than the {num_envs} envs")
        self.slots, self.num_envs = capacity // num_envs, num_envs
        S, E = self.slots, num_envs
        self.obs = np.zeros((S, E, *obs_shape), dtype=np.float32)
        self.next_obs = np.zeros((S, E, *obs_shape), dtype=np.float32)
        self.prev_action = np.zeros((S, E, action_dim), dtype=np.float32)  # 0 at an episode's start
        self.action = np.zeros((S, E, action_dim), dtype=np.float32)
        self.reward = np.zeros((S, E), dtype=np.float32)
        self.terminated = np.zeros((S, E), dtype=np.float32)  # true end: no bootstrap
        self.start = np.zeros((S, E), dtype=bool)
        self.fields = self.FIELDS
        if state_size:  # the actor core's state entering each step (4 * state_size bytes a step)
            self.actor_state = np.zeros((S, E, state_size), dtype=np.float32)
            self.fields = self.FIELDS + ("actor_state",)
        self.pos = 0  # next slot to write (same for every stream)
        self.size = 0  # filled slots per stream
        self.skip = np.zeros(E, dtype=np.int64)  # oldest slots dropped: rest of an evicted episode
        self.rng = np.random.default_rng(seed)

    def add(self, obs, prev_action, action, reward, next_obs, terminated, start, actor_state=None):
        """One vector step: arrays with a leading num_envs axis (``actor_state`` [num_envs, N]:
        the state the actor's core started this step from, given iff the buffer keeps states)."""
        if (actor_state is not None) != ("actor_state" in self.fields):
            raise ValueError("actor_state must be given exactly when the buffer was built with state_size > 0")
        p = self.pos
        if self.size == self.slots:  # overwriting the oldest slot of every stream
            for e in range(self.num_envs):
                if self.skip[e] > 0:
                    self.skip[e] -= 1
                elif not self.start[(p + 1) % self.slots, e]:
                    # the evicted slot began an episode that goes on: drop the rest of it
                    self.skip[e] = self._steps_to_next_start(p, e)
        self.obs[p], self.next_obs[p] = obs, next_obs
        self.prev_action[p], self.action[p] = prev_action, action
        self.reward[p], self.terminated[p], self.start[p] = reward, terminated, start
        if actor_state is not None:
            self.actor_state[p] = actor_state
        self.pos = (p + 1) % self.slots
        self.size = min(self.size + 1, self.slots)

    def _steps_to_next_start(self, p, e):
        """Slots after p (exclusive, in time order) before the next episode start in stream e."""
        n = 0
        for k in range(1, self.slots):
            q = (p + k) % self.slots
            if q == p or self.start[q, e]:
                break
            n += 1
        return n

    FIELDS = ("obs", "next_obs", "prev_action", "action", "reward", "terminated", "start")

    def state_dict(self) -> dict:
        """The filled slots, the pointers and the sampling generator (for checkpoints)."""
        return {k: getattr(self, k)[: self.size].copy() for k in self.fields} | {
            "pos": self.pos,
            "size": self.size,
            "skip": self.skip.copy(),
            "slots": self.slots,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        if state["slots"] != self.slots or state["obs"].shape[1:] != self.obs.shape[1:]:
            raise ValueError(
                f"replay checkpoint holds {state['slots']} slots of {state['obs'].shape[1:]}, "
                f"this run has {self.slots} of {self.obs.shape[1:]}"
            )
        if ("actor_state" in state) != ("actor_state" in self.fields):
            raise ValueError("replay checkpoint and this run differ in keeping the actor's states")
        for k in self.fields:
            getattr(self, k)[: state["size"]] = state[k]
        self.pos, self.size, self.skip = state["pos"], state["size"], state["skip"].copy()
        self.rng.bit_generator.state = state["rng"]

    def sampleable(self, length: int) -> bool:
        return self.size - self.skip.max() >= length

    def sample(self, batch_size: int, length: int, device="cpu") -> dict[str, torch.Tensor]:
        """``batch_size`` windows of ``length`` steps as tensors [length, batch, ...]."""
        env = self.rng.integers(self.num_envs, size=batch_size)
        oldest = (self.pos - self.size) % self.slots  # slot of each stream's oldest step
        first = self.skip[env]  # window starts, in steps after the oldest
        span = self.size - first - length + 1
        if (span <= 0).any():
            raise ValueError(f"replay holds fewer than {length} sampleable steps")
        offset = first + (self.rng.random(batch_size) * span).astype(np.int64)
        t = (oldest + offset[None, :] + np.arange(length)[:, None]) % self.slots  # [length, batch]
        e = env[None, :]
        out = {k: getattr(self, k)[t, e] for k in self.fields}
        return {k: torch.as_tensor(v, dtype=torch.float32, device=device) for k, v in out.items()}
