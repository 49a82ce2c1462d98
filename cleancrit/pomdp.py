"""Partially observed variants of MuJoCo and classic-control tasks.

* ``MaskObservation``: keep positions only ("P") or velocities only ("V") of a MuJoCo v5 task.
  The layout is derived from the env itself (``observation_structure`` where the env has one,
  otherwise its qpos/qvel sizes for the three tasks whose observation is built by hand), so
  options such as ``exclude_current_positions_from_observation=False`` are followed. Hidden
  entries are dropped (default) or zeroed (``mode="zero"``, shape kept, as RL Zoo's "NoVel").
  Blocks that are neither positions nor velocities (contact forces, Humanoid's cinert, cvel and
  actuator forces, InvertedDoublePendulum's constraint force) are dropped unless
  ``keep_other=True``.
* ``SensorNoise``: flickering (whole observation zeroed with probability p), Gaussian noise and
  random per-sensor dropout, drawn from the env's own seeded generator so a seed reproduces an
  episode.

``import cleancrit`` registers ``cleancrit/<Task>-P-v5`` and ``cleancrit/<Task>-V-v5`` for every
task below and ``cleancrit/CartPoleNoVel-v1``, ``cleancrit/PendulumNoVel-v1``,
``cleancrit/MountainCarContinuousNoVel-v0``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

MUJOCO_TASKS = tuple(
    "HalfCheetah Hopper Walker2d Swimmer Ant Humanoid InvertedPendulum InvertedDoublePendulum Reacher Pusher".split()
)
# classic control: env id -> (position indices, velocity indices) of the observation
CLASSIC_LAYOUTS = {
    "CartPole-v1": ([0, 2], [1, 3]),
    "Pendulum-v1": ([0, 1], [2]),
    "MountainCarContinuous-v0": ([0], [1]),
    "MountainCar-v0": ([0], [1]),
}
NOVEL_IDS = {
    "CartPoleNoVel-v1": "CartPole-v1",
    "PendulumNoVel-v1": "Pendulum-v1",
    "MountainCarContinuousNoVel-v0": "MountainCarContinuous-v0",
}


def _blocks_from_structure(structure: dict) -> list[tuple[str, int]]:
    """(kind, size) blocks in observation order from a v5 env's observation_structure."""
    kinds = {"qpos": "pos", "qvel": "vel"}
    return [
        (kinds.get(name, "other"), int(size)) for name, size in structure.items() if name != "skipped_qpos" and size
    ]


def observation_layout(env: gym.Env) -> dict[str, np.ndarray]:
    """Indices of the position, velocity and other entries of ``env``'s observation."""
    u = env.unwrapped
    name = type(u).__name__
    dim = int(np.prod(env.observation_space.shape))
    spec_id = env.spec.id if env.spec else None
    if spec_id in CLASSIC_LAYOUTS:
        pos, vel = CLASSIC_LAYOUTS[spec_id]
        blocks_idx = {"pos": np.array(pos), "vel": np.array(vel), "other": np.array([], int)}
        return blocks_idx
    if getattr(u, "observation_structure", None):
        blocks = _blocks_from_structure(u.observation_structure)
    elif name == "InvertedDoublePendulumEnv":  # [x, sin(q), cos(q), qvel, constraint force]
        nq, nv = u.data.qpos.size, u.data.qvel.size
        blocks = [("pos", 1 + 2 * (nq - 1)), ("vel", nv), ("other", 1)]
    elif name == "ReacherEnv":  # [cos(q_arm), sin(q_arm), q_target, qvel_arm, fingertip - target]
        nq = u.data.qpos.size
        blocks = [("pos", 4 + (nq - 2)), ("vel", 2), ("pos", 2)]
    elif name == "PusherEnv":  # [q_arm, qvel_arm, tips_arm, object, goal]
        n_arm = u.data.qpos.size - 4  # qpos = 7 arm joints + object (2) + goal (2)
        blocks = [("pos", n_arm), ("vel", n_arm), ("pos", 9)]
    else:
        raise ValueError(
            f"cannot derive the observation layout of {spec_id or name}; supported: "
            f"{', '.join(t + '-v5' for t in MUJOCO_TASKS)}, {', '.join(CLASSIC_LAYOUTS)}"
        )
    if sum(size for _, size in blocks) != dim:
        raise ValueError(
            f"{spec_id or name}: derived layout {blocks} does not match the observation "
            f"size {dim} (an option or model this wrapper does not know)"
        )
    idx, start = {"pos": [], "vel": [], "other": []}, 0
    for kind, size in blocks:
        idx[kind].extend(range(start, start + size))
        start += size
    return {k: np.array(v, dtype=int) for k, v in idx.items()}


class MaskObservation(gym.ObservationWrapper):
    """Keep only positions (``keep="P"``) or velocities (``keep="V"``)."""

    def __init__(self, env: gym.Env, keep: str = "P", mode: str = "drop", keep_other: bool = False):
        super().__init__(env)
        if keep not in ("P", "V"):
            raise ValueError(f"keep must be 'P' (positions) or 'V' (velocities), got {keep!r}")
        if mode not in ("drop", "zero"):
            raise ValueError(f"mode must be 'drop' or 'zero', got {mode!r}")
        layout = observation_layout(env)
        kept = [layout["pos" if keep == "P" else "vel"]] + ([layout["other"]] if keep_other else [])
        self.kept = np.sort(np.concatenate(kept))
        self.mode = mode
        box = env.observation_space
        if mode == "drop":
            self.observation_space = gym.spaces.Box(box.low[self.kept], box.high[self.kept], dtype=box.dtype)
        else:
            self._mask = np.zeros(box.shape, dtype=box.dtype)
            self._mask[self.kept] = 1

    def observation(self, obs):
        return obs[self.kept] if self.mode == "drop" else obs * self._mask


class SensorNoise(gym.ObservationWrapper):
    """Flicker (whole observation zeroed with probability ``flicker_p``), Gaussian noise of std
    ``noise_std``, and per-entry dropout with probability ``dropout_p``; random numbers from the
    env's seeded generator (``env.np_random``), so ``reset(seed=s)`` reproduces an episode."""

    def __init__(self, env: gym.Env, flicker_p: float = 0.0, noise_std: float = 0.0, dropout_p: float = 0.0):
        super().__init__(env)
        for name, p in (("flicker_p", flicker_p), ("dropout_p", dropout_p)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} is a probability in [0, 1], got {p}")
        if noise_std < 0:
            raise ValueError(f"noise_std must be >= 0, got {noise_std}")
        self.flicker_p, self.noise_std, self.dropout_p = flicker_p, noise_std, dropout_p

    def observation(self, obs):
        rng = self.env.np_random
        obs = np.array(obs, copy=True)
        if self.noise_std:
            obs = obs + rng.normal(0.0, self.noise_std, size=obs.shape).astype(obs.dtype)
        if self.dropout_p:
            obs = obs * (rng.random(obs.shape) >= self.dropout_p)
        if self.flicker_p and rng.random() < self.flicker_p:
            obs = np.zeros_like(obs)
        return obs


def make_masked(env_id: str, keep: str, mode: str = "drop", keep_other: bool = False, **env_kwargs):
    """Entry point of the registered ids: the base task with MaskObservation on top."""
    return MaskObservation(gym.make(env_id, **env_kwargs), keep=keep, mode=mode, keep_other=keep_other)


def register_envs() -> None:
    for task in MUJOCO_TASKS:
        for keep in ("P", "V"):
            env_id = f"cleancrit/{task}-{keep}-v5"
            if env_id not in gym.registry:
                gym.register(env_id, entry_point=make_masked, kwargs={"env_id": f"{task}-v5", "keep": keep})
    for novel, base in NOVEL_IDS.items():
        env_id = f"cleancrit/{novel}"
        if env_id not in gym.registry:  # RL Zoo's NoVel zeroes the velocities (shape kept)
            gym.register(env_id, entry_point=make_masked, kwargs={"env_id": base, "keep": "P", "mode": "zero"})
