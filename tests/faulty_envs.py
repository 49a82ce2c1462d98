"""Envs that misbehave on purpose, for tests (``--env-id tests.faulty_envs:NanObs-v0``)."""

import gymnasium as gym
import numpy as np


class NanObsEnv(gym.Env):
    """A 3-d observation (or, with ``what="reward"``, the reward) that turns NaN after
    ``nan_after`` steps."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, nan_after: int = 300, what: str = "obs", terminate_at_limit: bool = False):
        self.nan_after, self.what, self.t = nan_after, what, 0
        self.terminate_at_limit = terminate_at_limit  # terminated and truncated on the same step

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.np_random.normal(size=3).astype(np.float32), {}

    def step(self, action):
        self.t += 1
        obs = self.np_random.normal(size=3).astype(np.float32)
        reward = 1.0
        if self.t > self.nan_after:
            if self.what == "reward":
                reward = float("nan")
            else:
                obs[:] = np.nan
        limit = self.t % 50 == 0
        return obs, reward, limit and self.terminate_at_limit, limit, {}


gym.register("NanObs-v0", entry_point=NanObsEnv)
gym.register("NanReward-v0", entry_point=NanObsEnv, kwargs={"what": "reward"})
gym.register("SyncTrunc-v0", entry_point=NanObsEnv, kwargs={"nan_after": 10**9})
gym.register("TermAndTrunc-v0", entry_point=NanObsEnv, kwargs={"nan_after": 10**9, "terminate_at_limit": True})
