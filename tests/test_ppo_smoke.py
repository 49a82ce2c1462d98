"""Smoke runs of algos/ppo_crit.py: it trains, writes the expected TensorBoard tags, saves the
model, and refuses bad input with one line."""

import glob
import json
import os
import subprocess
import sys

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "algos", "ppo_crit.py")
TINY = (
    "--total-timesteps 2048 --num-envs 2 --num-steps 256 --seq-len 16 --hidden-size 64 --critic-hidden-size 64 "
    "--num-minibatches 4 --update-epochs 2 --diag-every 2"
).split()


def run(args, cwd, unset=()):
    """The script with ``args`` in ``cwd``, one thread, without the environment variables ``unset``."""
    env = {k: v for k, v in os.environ.items() if k not in unset} | {"OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, SCRIPT, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env
    )


@pytest.mark.parametrize("env_id", ["InvertedPendulum-v5", "CartPole-v1"])
@pytest.mark.parametrize("crit", [False, True])
def test_smoke_tags_and_model(tmp_path, env_id, crit):
    res = run(["--env-id", env_id, *TINY] + (["--crit"] if crit else []), tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    name = os.path.basename(run_dir)
    assert name.startswith(f"{env_id}__ppo_{'motif+criticality' if crit else 'vanilla'}__1__")
    ea = EventAccumulator(run_dir, size_guidance={"images": 0})
    ea.Reload()
    scalars = set(ea.Tags()["scalars"])
    expected = {
        "charts/episodic_return",
        "charts/SPS",
        "charts/learning_rate",
        "losses/value_loss",
        "losses/policy_loss",
        "losses/entropy",
        "losses/approx_kl",
        "losses/clipfrac",
        "crit/p4",
        "crit/p5",
        "crit/p9",
        "crit/p10",
        "crit/num4",
        "crit/motif_loss",
        "crit/criticality_loss",
        "crit/mean_violation",
        "crit/rho_I_plus_dtW",
        "crit/max_re_eig_W",
        "crit/rho_W",
        "crit/lyapunov_max",
        "crit/rho_J_traj",
        "crit/hidden_rms",
    }
    assert expected <= scalars, expected - scalars
    assert {"crit/motif_scatter_before", "crit/motif_scatter_after"} <= set(ea.Tags()["images"])
    assert ea.Scalars("crit/p4")[-1].step == 2048
    # BPTT chunks replayed from stored hidden states (with resets) reproduce the rollout
    assert max(e.value for e in ea.Scalars("losses/replay_logprob_error")) < 1e-4
    ckpt = torch.load(os.path.join(run_dir, "model.pt"), weights_only=False)
    assert ckpt["global_step"] == 2048 and ckpt["obs_rms"]["mean"].shape[0] > 0
    assert "actor_core.weight_hh" in ckpt["models"]["agent"]
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["reg"]["crit"] is crit


def test_regularizer_moves_weights_only_when_on(tmp_path):
    """--crit changes the actor core's motif statistics relative to vanilla from the same seed."""
    props = {}
    for crit in (False, True):
        # --reg-every 1 (Algorithm 1): the default lazy k = 40 would apply it once in these 32 minibatches
        res = run(
            ["--env-id", "CartPole-v1", *TINY, "--exp-name", f"x{crit}", "--reg-every", "1"]
            + (["--crit"] if crit else []),
            tmp_path,
        )
        assert res.returncode == 0, res.stderr[-3000:]
        (run_dir,) = glob.glob(str(tmp_path / "runs" / f"*x{crit}*"))
        ea = EventAccumulator(run_dir)
        ea.Reload()
        props[crit] = ea.Scalars("crit/motif_loss")[-1].value
    assert props[True] < props[False]


@pytest.mark.parametrize(
    "bad,message",
    [
        (["--env-id", "NoSuchEnv-v0"], "unknown env id"),
        (["--learning-rate", "0"], "--learning-rate must be > 0"),
        (["--seq-len", "7"], "must divide --num-steps"),
        (["--num-minibatches", "1000"], "exceeds"),
        (["--crit", "--reg-every", "0"], "reg_every must be >= 1"),
    ],
)
def test_bad_input_one_line_error(tmp_path, bad, message):
    res = run([*TINY, *bad], tmp_path)
    assert res.returncode != 0
    assert message in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert not glob.glob(str(tmp_path / "runs" / "*")), "nothing may be created for bad input"


def test_paper_preset_with_override(tmp_path):
    res = run(
        [
            *TINY,
            "--preset",
            "paper",
            "--num-envs",
            "2",
            "--num-steps",
            "256",
            "--num-minibatches",
            "4",
            "--gamma",
            "0.9",
        ],
        tmp_path,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    (config,) = glob.glob(str(tmp_path / "runs" / "*" / "config.json"))
    cfg = json.load(open(config))
    assert cfg["learning_rate"] == 3e-5 and cfg["gae_lambda"] == 0.98 and cfg["clip_coef"] == 0.2
    assert cfg["max_episode_steps"] == 10_000
    assert cfg["gamma"] == 0.9 and cfg["update_epochs"] == 2  # explicit flags beat the preset


@pytest.mark.parametrize(
    "extra",
    [
        ["--init", "esn"],
        ["--init", "meanfield", "--crit"],
        ["--cell", "tanh", "--no-memory"],
        ["--crit", "--reg-optimizer", "sgd", "--crit-grad", "eq18"],
        ["--crit", "--crit-mode", "lyapunov", "--reg-every", "1"],
        ["--critic-cell", "residual", "--critic-hidden-size", "16"],
        ["--critic-cell", "tanh", "--max-episode-steps", "20"],  # truncations: bootstrapped by a recurrent critic
        ["--max-episode-steps", "20"],  # truncations: bootstrapped by the default (mlp) critic
    ],
)
def test_inits_and_cells_run(tmp_path, extra):
    res = run([*TINY, "--env-id", "CartPole-v1", *extra], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]


@pytest.mark.parametrize(
    "env_id",
    [
        "cleancrit/HalfCheetah-P-v5",
        "MiniGrid-MemoryS7-v0",
        "ALE/Pong-v5",
        "PointMaze_UMaze-v3",
        "cleancrit/CartPoleNoVel-v1",
    ],
)
@pytest.mark.parametrize("crit", [False, True])
def test_env_families_run(tmp_path, env_id, crit):
    args = [
        "--env-id",
        env_id,
        "--total-timesteps",
        "512",
        "--num-envs",
        "2",
        "--num-steps",
        "128",
        "--hidden-size",
        "32",
        "--num-minibatches",
        "2",
        "--update-epochs",
        "1",
    ]
    res = run(args + (["--crit"] if crit else []), tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    assert os.path.basename(run_dir).startswith(env_id.replace("/", "-") + "__")
    ea = EventAccumulator(run_dir)
    ea.Reload()
    assert {"crit/p4", "crit/lyapunov_max", "losses/policy_loss"} <= set(ea.Tags()["scalars"])


def test_capture_video_headless(tmp_path):
    """--capture-video on a machine without a display: MuJoCo renders through EGL, videos land
    in runs/<run_name>/videos (the DISPLAY is removed so that the test means the same anywhere)."""
    res = run([*TINY, "--capture-video"], tmp_path, unset=("DISPLAY", "MUJOCO_GL"))
    assert res.returncode == 0, res.stderr[-3000:]
    assert glob.glob(str(tmp_path / "runs" / "*" / "videos" / "*.mp4"))


def test_sensor_noise_flags(tmp_path):
    res = run([*TINY, "--flicker-p", "1.5"], tmp_path)
    assert res.returncode != 0 and "probability" in res.stderr and "Traceback" not in res.stderr


def run_with_tests_on_path(args, cwd):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)
    return subprocess.run(
        [sys.executable, SCRIPT, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env
    )


def test_nan_observation_stops_cleanly_and_keeps_model(tmp_path):
    res = run_with_tests_on_path([*TINY, "--env-id", "tests.faulty_envs:NanObs-v0"], tmp_path)
    assert res.returncode != 0
    assert "the observation went non-finite at step" in res.stderr and "Traceback" not in res.stderr
    (model,) = glob.glob(str(tmp_path / "runs" / "*" / "model.pt"))
    weights = torch.load(model, weights_only=False)["models"]["agent"]
    assert all(torch.isfinite(w).all() for w in weights.values())


@pytest.mark.parametrize("env_id", ["SyncTrunc-v0", "TermAndTrunc-v0"])
def test_all_envs_truncating_on_the_same_step(tmp_path, env_id):
    """Every env hits its time limit together (an object array of equal-shaped final_obs), also
    while terminating on that step (nothing to bootstrap)."""
    res = run_with_tests_on_path([*TINY, "--env-id", f"tests.faulty_envs:{env_id}"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    # every episode is the env's 50 steps of reward 1: none lost, merged or cut at the resets
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    ea = EventAccumulator(run_dir).Reload()
    lengths = [e.value for e in ea.Scalars("charts/episodic_length")]
    returns = [e.value for e in ea.Scalars("charts/episodic_return")]
    assert len(lengths) == 2 * (2048 // 2 // 50) and set(lengths) == {50.0} and set(returns) == {50.0}
    weights = torch.load(f"{run_dir}/model.pt", weights_only=False)["models"]["agent"]
    assert all(torch.isfinite(w).all() for w in weights.values())
