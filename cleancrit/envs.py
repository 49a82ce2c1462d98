"""Environment plumbing shared by every algorithm in algos/.

Vector envs use Gymnasium 1.x's SAME_STEP autoreset: the step that ends an episode already
returns the next episode's first observation, and the true last observation is in
``info["final_obs"]``. The algorithms therefore mark the *next* step as an episode start (the
recurrent state is zeroed before it) and bootstrap truncated episodes from ``final_obs``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.utils import RunningMeanStd


class NormalizeObservation(gym.vector.VectorWrapper):
    """Running mean/std observation normalisation, clipped to +-clip, for SAME_STEP vector
    envs. Gymnasium's own vector NormalizeObservation refuses SAME_STEP because it cannot
    see ``info["final_obs"]``; this one normalises it too (with the current statistics)."""

    def __init__(self, env, clip: float = 10.0, epsilon: float = 1e-8):
        super().__init__(env)
        self.obs_rms = RunningMeanStd(shape=self.single_observation_space.shape)
        self.clip, self.epsilon, self.update_stats = clip, epsilon, True

    def normalize(self, obs):
        return np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                       -self.clip, self.clip).astype(np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        if self.update_stats:
            self.obs_rms.update(obs)
        return self.normalize(obs), info

    def step(self, actions):
        obs, rewards, terminations, truncations, info = self.env.step(actions)
        if self.update_stats:
            self.obs_rms.update(obs)
        if "final_obs" in info:  # same statistics as this step's observations
            info["final_obs"] = np.array([self.normalize(o) if done else o for o, done in
                                          zip(info["final_obs"], info["_final_obs"])], dtype=object)
        return self.normalize(obs), rewards, terminations, truncations, info


def check_env_id(env_id: str) -> None:
    """Raise ValueError with a one-line message if Gymnasium does not know env_id."""
    try:
        gym.spec(env_id)
    except gym.error.Error as e:
        raise ValueError(f"unknown env id {env_id!r} ({type(e).__name__}: {e})") from None


def make_env(env_id: str, idx: int, run_dir: str | None = None, capture_video: bool = False,
             max_episode_steps: int | None = None):
    """Thunk building one sub-environment (CleanRL style)."""

    def thunk():
        kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
        if capture_video and idx == 0 and run_dir:
            env = gym.make(env_id, render_mode="rgb_array", **kwargs)
            env = gym.wrappers.RecordVideo(env, f"{run_dir}/videos")
        else:
            env = gym.make(env_id, **kwargs)
        if isinstance(env.observation_space, gym.spaces.Dict):
            env = gym.wrappers.FlattenObservation(env)
        return env

    return thunk


def make_vector_env(env_id: str, num_envs: int, seed: int, *, gamma: float = 0.99,
                    normalize: bool = True, run_dir: str | None = None,
                    capture_video: bool = False, max_episode_steps: int | None = None):
    """SyncVectorEnv (SAME_STEP autoreset) with episode statistics and, for Box
    observations/actions, CleanRL's continuous-control stack: action clipping, observation
    normalisation (clipped to +-10) and reward scaling (clipped to +-10)."""
    check_env_id(env_id)
    envs = gym.vector.SyncVectorEnv(
        [make_env(env_id, i, run_dir, capture_video, max_episode_steps) for i in range(num_envs)],
        autoreset_mode=AutoresetMode.SAME_STEP)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    if not isinstance(envs.single_action_space, (gym.spaces.Box, gym.spaces.Discrete)):
        raise ValueError(f"{env_id}: action space {envs.single_action_space} is not Box or Discrete")
    if isinstance(envs.single_action_space, gym.spaces.Box):
        envs = gym.wrappers.vector.ClipAction(envs)
    if normalize and isinstance(envs.single_observation_space, gym.spaces.Box):
        envs = NormalizeObservation(envs)
        envs = gym.wrappers.vector.NormalizeReward(envs, gamma=gamma)
        envs = gym.wrappers.vector.TransformReward(envs, lambda r: np.clip(r, -10, 10))
    envs.action_space.seed(seed)
    return envs


def obs_normalizer(envs) -> NormalizeObservation | None:
    """The NormalizeObservation wrapper inside ``envs``, or None."""
    e = envs
    while e is not None:
        if isinstance(e, NormalizeObservation):
            return e
        e = getattr(e, "env", None)
    return None


def obs_rms_state(envs) -> dict | None:
    """Observation-normalisation statistics, to save beside a model."""
    norm = obs_normalizer(envs)
    if norm is None:
        return None
    rms = norm.obs_rms
    return {"mean": rms.mean.copy(), "var": rms.var.copy(), "count": rms.count}
