"""Environment plumbing shared by every algorithm in algos/.

Vector envs use Gymnasium 1.x's SAME_STEP autoreset: the step that ends an episode already
returns the next episode's first observation, and the true last observation is in
``info["final_obs"]``. The algorithms therefore mark the *next* step as an episode start (the
recurrent state is zeroed before it) and bootstrap truncated episodes from ``final_obs``.
"""

from __future__ import annotations

import importlib
import os

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.utils import RunningMeanStd

from cleancrit.pomdp import SensorNoise


class NormalizeObservation(gym.vector.VectorWrapper):
    """Running mean/std observation normalisation, clipped to +-clip, for SAME_STEP vector
    envs. Gymnasium's own vector NormalizeObservation refuses SAME_STEP because it cannot
    see ``info["final_obs"]``; this one normalises it too (with the current statistics)."""

    def __init__(self, env, clip: float = 10.0, epsilon: float = 1e-8):
        super().__init__(env)
        self.obs_rms = RunningMeanStd(shape=self.single_observation_space.shape)
        self.clip, self.epsilon, self.update_stats = clip, epsilon, True

    def normalize(self, obs):
        return np.clip(
            (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip, self.clip
        ).astype(np.float32)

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
            final = np.empty(len(info["final_obs"]), dtype=object)  # 1-D, one entry per env
            for i, (o, done) in enumerate(zip(info["final_obs"], info["_final_obs"])):
                final[i] = self.normalize(o) if done else o
            info["final_obs"] = final
        return self.normalize(obs), rewards, terminations, truncations, info


def register_family(env_id: str) -> None:
    """Import the package that registers env_id's family (imports are slow, so only on demand)."""
    if env_id.startswith("ALE/"):
        import ale_py

        gym.register_envs(ale_py)
    elif env_id.startswith(("MiniGrid", "BabyAI")):
        import minigrid  # noqa: F401  (registers on import)
    elif env_id not in gym.registry:
        try:
            import gymnasium_robotics

            gym.register_envs(gymnasium_robotics)
        except ImportError:
            pass


def check_env_id(env_id: str) -> None:
    """Raise ValueError with a one-line message if Gymnasium does not know env_id.
    ``module:EnvId`` (Gymnasium's syntax for a user's own env) imports ``module`` first."""
    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise ValueError(f"cannot import {module!r} for env id {env_id!r}: {e}") from None
    register_family(name)
    try:
        gym.spec(name)
    except gym.error.Error as e:
        raise ValueError(f"unknown env id {env_id!r} ({type(e).__name__}: {e})") from None


def make_env(
    env_id: str,
    idx: int,
    run_dir: str | None = None,
    capture_video: bool = False,
    max_episode_steps: int | None = None,
    sensor_noise: dict | None = None,
):
    """Thunk building one sub-environment (CleanRL style), by family:
    * Atari (``ALE/...``): standard preprocessing (noop starts, frame skip 4, 84x84 grayscale,
      no life-loss terminals) and no frame stacking: the recurrent core is the memory.
    * MiniGrid / BabyAI: the agent's partial egocentric view as its compact symbolic encoding
      (object, colour, state per cell: 7x7x3 small integers, flattened), not pixels.
    * Dict observations (gymnasium-robotics, e.g. PointMaze): flattened.
    ``sensor_noise``: keyword arguments of cleancrit.pomdp.SensorNoise, applied when non-zero."""

    def thunk():
        kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
        render = {"render_mode": "rgb_array"} if capture_video and idx == 0 and run_dir else {}
        if env_id.startswith("ALE/"):
            env = gym.make(env_id, frameskip=1, **render, **kwargs)
            env = gym.wrappers.AtariPreprocessing(
                env, noop_max=30, frame_skip=4, screen_size=84, terminal_on_life_loss=False, grayscale_obs=True
            )
        else:
            env = gym.make(env_id, **render, **kwargs)
        if render:
            env = gym.wrappers.RecordVideo(env, f"{run_dir}/videos")
        if env_id.startswith(("MiniGrid", "BabyAI")):
            from minigrid.wrappers import ImgObsWrapper

            env = gym.wrappers.FlattenObservation(ImgObsWrapper(env))
        if isinstance(env.observation_space, gym.spaces.Dict):
            env = gym.wrappers.FlattenObservation(env)
        if sensor_noise and any(sensor_noise.values()):
            env = SensorNoise(env, **sensor_noise)
        return env

    return thunk


def make_vector_env(
    env_id: str,
    num_envs: int,
    seed: int,
    *,
    gamma: float = 0.99,
    normalize: bool = True,
    run_dir: str | None = None,
    capture_video: bool = False,
    max_episode_steps: int | None = None,
    sensor_noise: dict | None = None,
):
    """SyncVectorEnv (SAME_STEP autoreset) with episode statistics (raw returns), action
    clipping for Box actions, observation normalisation (clipped to +-10) for vector
    observations, and reward scaling (clipped to +-10), as CleanRL's continuous PPO."""
    check_env_id(env_id)
    if capture_video and not os.environ.get("DISPLAY"):  # headless: MuJoCo renders through EGL
        os.environ.setdefault("MUJOCO_GL", "egl")
    envs = gym.vector.SyncVectorEnv(
        [make_env(env_id, i, run_dir, capture_video, max_episode_steps, sensor_noise) for i in range(num_envs)],
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    if not isinstance(envs.single_action_space, (gym.spaces.Box, gym.spaces.Discrete)):
        raise ValueError(f"{env_id}: action space {envs.single_action_space} is not Box or Discrete")
    if not isinstance(envs.single_observation_space, gym.spaces.Box):
        raise ValueError(f"{env_id}: observation space {envs.single_observation_space} is not a Box")
    if isinstance(envs.single_action_space, gym.spaces.Box):
        envs = clip_actions(envs)
    if normalize:
        if len(envs.single_observation_space.shape) == 1:  # images are scaled by the encoder
            envs = NormalizeObservation(envs)
        envs = gym.wrappers.vector.NormalizeReward(envs, gamma=gamma)
        envs = gym.wrappers.vector.TransformReward(envs, lambda r: np.clip(r, -10, 10))
    envs.action_space.seed(seed)
    return envs


def training_envs(args, run_dir: str, normalize: bool = True, continuous: str | None = None):
    """``make_vector_env`` from a script's Args (env id, number of envs, seed, gamma, video,
    episode limit, sensor faults). ``continuous``: the algorithm's name when it needs Box
    actions and vector observations (a one-line ValueError otherwise)."""
    envs = make_vector_env(
        args.env_id,
        args.num_envs,
        args.seed,
        gamma=args.gamma,
        normalize=normalize,
        run_dir=run_dir,
        capture_video=args.capture_video,
        max_episode_steps=args.max_episode_steps,
        sensor_noise=dict(flicker_p=args.flicker_p, noise_std=args.obs_noise_std, dropout_p=args.sensor_dropout_p),
    )
    if continuous and not isinstance(envs.single_action_space, gym.spaces.Box):
        raise ValueError(f"{args.env_id}: {continuous} needs continuous (Box) actions, got {envs.single_action_space}")
    if continuous and len(envs.single_observation_space.shape) != 1:
        shape = envs.single_observation_space.shape
        raise ValueError(f"{args.env_id}: {continuous} here takes vector observations, got shape {shape}")
    return envs


def reached_obs(next_obs: np.ndarray, infos: dict, ended: np.ndarray) -> np.ndarray:
    """The observation each env's step reached: where the step ended an episode, the episode's
    own last one (with SAME_STEP autoreset, next_obs holds the next episode's first)."""
    reached = next_obs.copy()
    for i in np.flatnonzero(ended):
        reached[i] = infos["final_obs"][i]
    return reached


def clip_actions(envs):
    """Actions clipped to the env's bounds, its action spaces unbounded: Gymnasium's vector
    ClipAction, as one np.clip over the batch (its own clips each env's action in turn)."""
    space = envs.single_action_space

    def unbounded(shape):
        return gym.spaces.Box(-np.inf, np.inf, shape, space.dtype)

    return gym.wrappers.vector.TransformAction(
        envs,
        lambda actions: np.clip(actions, space.low, space.high),
        action_space=unbounded(envs.action_space.shape),
        single_action_space=unbounded(space.shape),
    )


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
