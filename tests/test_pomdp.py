"""POMDP wrappers: kept entries equal positions / velocities read from MuJoCo's data."""

import gymnasium as gym
import numpy as np
import pytest

import cleancrit  # noqa: F401  (registers the ids)
from cleancrit.pomdp import MUJOCO_TASKS, MaskObservation, SensorNoise

CLIPPED_QVEL = {"Hopper", "Walker2d", "InvertedDoublePendulum"}


def expected_parts(task, u):
    """(positions, velocities) as the task's observation shows them, from data.qpos/qvel."""
    qpos, qvel = u.data.qpos.copy(), u.data.qvel.copy()
    vel = np.clip(qvel, -10, 10) if task in CLIPPED_QVEL else qvel
    if task == "InvertedDoublePendulum":
        return np.concatenate([qpos[:1], np.sin(qpos[1:]), np.cos(qpos[1:])]), vel
    if task == "Reacher":
        tip = (u.get_body_com("fingertip") - u.get_body_com("target"))[:2]
        return np.concatenate([np.cos(qpos[:2]), np.sin(qpos[:2]), qpos[2:], tip]), qvel[:2]
    if task == "Pusher":
        coms = [u.get_body_com(b) for b in ("tips_arm", "object", "goal")]
        return np.concatenate([qpos[:7], *coms]), qvel[:7]
    skipped = u.observation_structure.get("skipped_qpos", 0)
    return qpos[skipped:], vel


SIZES = {  # the v5 layouts: (obs dim, positions, velocities)
    "HalfCheetah": (17, 8, 9),
    "Hopper": (11, 5, 6),
    "Walker2d": (17, 8, 9),
    "Swimmer": (8, 3, 5),
    "Ant": (105, 13, 14),
    "Humanoid": (348, 22, 23),
    "InvertedPendulum": (4, 2, 2),
    "InvertedDoublePendulum": (9, 5, 3),
    "Reacher": (10, 8, 2),
    "Pusher": (23, 16, 7),
}


@pytest.mark.parametrize("task", MUJOCO_TASKS)
@pytest.mark.parametrize("keep", ["P", "V"])
def test_masks_match_mujoco_data(task, keep):
    env = gym.make(f"cleancrit/{task}-{keep}-v5")
    full_dim, n_pos, n_vel = SIZES[task]
    assert env.observation_space.shape == (n_pos if keep == "P" else n_vel,)
    obs, _ = env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(4):
        obs, *_ = env.step(env.action_space.sample())
        pos, vel = expected_parts(task, env.unwrapped)
        np.testing.assert_allclose(obs, pos if keep == "P" else vel, rtol=1e-5, atol=1e-6)
    env.close()


def test_zero_mode_keeps_shape_and_options_shift_layout():
    env = gym.make("cleancrit/HalfCheetah-V-v5", mode="zero")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (17,) and np.all(obs[:8] == 0)
    env = gym.make("cleancrit/HalfCheetah-P-v5", exclude_current_positions_from_observation=False)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, env.unwrapped.data.qpos, atol=1e-6)  # x now included: 9
    env = gym.make("cleancrit/Ant-V-v5", keep_other=True)
    assert env.observation_space.shape == (14 + 78,)


def test_novel_classic_control():
    env = gym.make("cleancrit/CartPoleNoVel-v1")
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        state = env.unwrapped.state
        np.testing.assert_allclose(obs, [state[0], 0, state[2], 0], atol=1e-6)
    assert gym.make("cleancrit/PendulumNoVel-v1").observation_space.shape == (3,)
    assert gym.make("cleancrit/MountainCarContinuousNoVel-v0").observation_space.shape == (2,)


def test_unsupported_env_refused():
    with pytest.raises(ValueError, match="cannot derive the observation layout"):
        MaskObservation(gym.make("Acrobot-v1"))
    with pytest.raises(ValueError, match="keep must be"):
        MaskObservation(gym.make("Hopper-v5"), keep="X")


def noisy_episode(seed, **kw):
    env = SensorNoise(gym.make("InvertedPendulum-v5"), **kw)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(50):
        obs, _, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_sensor_noise_reproducible_and_flicker_rate():
    a = noisy_episode(1, flicker_p=0.3, noise_std=0.1, dropout_p=0.2)
    np.testing.assert_array_equal(a, noisy_episode(1, flicker_p=0.3, noise_std=0.1, dropout_p=0.2))
    assert not np.array_equal(a, noisy_episode(2, flicker_p=0.3, noise_std=0.1, dropout_p=0.2))
    env = SensorNoise(gym.make("CartPole-v1"), flicker_p=0.25)
    env.reset(seed=0)
    flickers, n = 0, 4000
    for _ in range(n):
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        flickers += not obs.any()
        if term or trunc:
            env.reset()
    assert abs(flickers / n - 0.25) < 0.03
    with pytest.raises(ValueError, match="probability"):
        SensorNoise(gym.make("CartPole-v1"), flicker_p=1.5)
