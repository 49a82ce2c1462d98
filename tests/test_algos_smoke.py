"""Smoke runs of the VPG, DDPG, TD3 and SAC scripts: each trains for a few thousand steps,
vanilla and --crit, writes the expected TensorBoard tags, saves its model and refuses bad input
with one line."""

import glob
import json
import math
import os
import subprocess
import sys

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import crit_core

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OFF_POLICY_TINY = (
    "--total-timesteps 1200 --learning-starts 900 --hidden-size 16 --critic-hidden-size 8 "
    "--batch-size 4 --seq-len 4 --burn-in 2 --log-every 100 --diag-every 200 --train-every 2"
).split()
VPG_TINY = (
    "--total-timesteps 2048 --num-envs 2 --num-steps 128 --seq-len 16 --hidden-size 16 "
    "--num-minibatches 2 --vf-epochs 2 --diag-every 2"
).split()
TINY = {"vpg": VPG_TINY, "ddpg": OFF_POLICY_TINY, "td3": OFF_POLICY_TINY, "sac": OFF_POLICY_TINY}
LOSS_TAGS = {
    "vpg": {"losses/policy_loss", "losses/value_loss", "losses/replay_logprob_error"},
    "ddpg": {"losses/qf1_loss", "losses/actor_loss"},
    "td3": {"losses/qf1_loss", "losses/qf2_loss", "losses/actor_loss"},
    "sac": {"losses/qf1_loss", "losses/qf2_loss", "losses/actor_loss", "losses/alpha"},
}
CRIT_TAGS = {
    "crit/p4",
    "crit/p5",
    "crit/p9",
    "crit/p10",
    "crit/motif_loss",
    "crit/criticality_loss",
    "crit/mean_violation",
    "crit/rho_I_plus_dtW",
    "crit/rho_W",
    "crit/lyapunov_max",
    "crit/hidden_rms",
}


def run(algo, args, cwd):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(
        [sys.executable, os.path.join(ROOT, "algos", f"{algo}_crit.py"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )


@pytest.mark.parametrize("algo", ["vpg", "ddpg", "td3", "sac"])
@pytest.mark.parametrize("crit", [False, True])
def test_smoke_tags_and_model(tmp_path, algo, crit):
    res = run(algo, TINY[algo] + (["--crit"] if crit else []), tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    name = os.path.basename(run_dir)
    assert name.startswith(f"InvertedPendulum-v5__{algo}_{'motif+criticality' if crit else 'vanilla'}__1__")
    ea = EventAccumulator(run_dir, size_guidance={"images": 0})
    ea.Reload()
    expected = {"charts/episodic_return", "charts/SPS", "charts/train_time_s"} | LOSS_TAGS[algo] | CRIT_TAGS
    if algo != "vpg":  # the final deterministic evaluation
        expected |= {"charts/eval_return", "charts/eval_length"}
    assert expected <= set(ea.Tags()["scalars"]), expected - set(ea.Tags()["scalars"])
    assert {"crit/motif_scatter_before", "crit/motif_scatter_after"} <= set(ea.Tags()["images"])
    if algo == "vpg":  # BPTT chunks replayed from stored states reproduce the rollout
        assert max(e.value for e in ea.Scalars("losses/replay_logprob_error")) < 1e-4
    ckpt = torch.load(os.path.join(run_dir, "model.pt"), weights_only=False)
    total = 2048 if algo == "vpg" else 1200
    assert ckpt["global_step"] == total
    assert json.load(open(os.path.join(run_dir, "done.json")))["global_step"] == total
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["algo"] == algo and config["reg"]["crit"] is crit


@pytest.mark.parametrize("algo", ["ddpg", "sac"])  # TD3's actor update is wired as SAC's
def test_regularizer_moves_the_actor_core(tmp_path, algo):
    """--crit (motif term alone, strong) moves the actor core's W towards the motif target,
    relative to vanilla from the same seed."""
    W = {}
    for crit in (False, True):
        flags = ["--crit", "--lambda-crit", "0", "--lambda-motif", "1000"] if crit else []
        short = ["--total-timesteps", "1000"]  # 50 updates: enough for a strong motif term
        res = run(algo, OFF_POLICY_TINY + short + ["--exp-name", f"x{crit}", "--reg-every", "1"] + flags, tmp_path)
        assert res.returncode == 0, res.stderr[-3000:]
        (run_dir,) = glob.glob(str(tmp_path / "runs" / f"*x{crit}*"))
        W[crit] = torch.load(os.path.join(run_dir, "model.pt"), weights_only=False)["models"]["actor"]["core.weight_hh"]
    motif_loss = {crit: crit_core.motif_loss(w).item() for crit, w in W.items()}
    assert motif_loss[True] < 0.9 * motif_loss[False], motif_loss


@pytest.mark.parametrize("algo", ["vpg", "sac"])
def test_lyapunov_mode_logs_its_estimate(tmp_path, algo):
    """--crit-mode lyapunov trains with its term and logs its own estimate beside the
    diagnostic's."""
    res = run(algo, TINY[algo] + ["--crit", "--crit-mode", "lyapunov", "--reg-every", "1"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    assert os.path.basename(run_dir).startswith(f"InvertedPendulum-v5__{algo}_lyapunov__1__")
    ea = EventAccumulator(run_dir)
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"crit/lyap_estimate", "crit/lyap_loss", "crit/lyapunov_max"} <= tags
    assert all(math.isfinite(e.value) and e.value > 0 for e in ea.Scalars("crit/lyap_loss"))


@pytest.mark.parametrize("algo", ["ddpg", "sac"])  # one deterministic actor, one stochastic
def test_evaluations_leave_training_alone(tmp_path, algo):
    """Periodic deterministic evaluations log charts/eval_return at every multiple of
    --eval-every and at the end, and draw from no training RNG: the trained weights are the
    same bit for bit as without them. The last evaluation equals what cleancrit.evaluate
    reports for the saved model (same seed, same episodes)."""
    weights, evals = {}, None
    for every in (0, 500):
        res = run(
            algo,
            OFF_POLICY_TINY + ["--exp-name", f"e{every}", "--eval-every", str(every), "--eval-episodes", "3"],
            tmp_path,
        )
        assert res.returncode == 0, res.stderr[-3000:]
        (run_dir,) = glob.glob(str(tmp_path / "runs" / f"*__e{every}__*"))
        weights[every] = torch.load(os.path.join(run_dir, "model.pt"), weights_only=False)["models"]["actor"]
        ea = EventAccumulator(run_dir)
        ea.Reload()
        if every:
            evals = [(e.step, e.value) for e in ea.Scalars("charts/eval_return")]
        else:
            assert "charts/eval_return" not in ea.Tags()["scalars"]
    assert [s for s, _ in evals] == [500, 1000, 1200]
    for name, w in weights[0].items():
        assert torch.equal(w, weights[500][name]), name
    record = subprocess.run(
        [sys.executable, "-m", "cleancrit.evaluate", run_dir, "--episodes", "3"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert record.returncode == 0, record.stderr[-2000:]
    assert json.load(open(os.path.join(run_dir, "eval.json")))["mean_return"] == pytest.approx(evals[-1][1], abs=1e-4)


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_stored_actor_states(tmp_path, algo):
    """--actor-state stored keeps the actor's state entering every step in the replay buffer
    (zero where an episode starts, the state the actor had otherwise) and survives a resume."""
    res = run(algo, OFF_POLICY_TINY + ["--actor-state", "stored", "--eval-every", "0"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    replay = torch.load(os.path.join(run_dir, "checkpoint.pt"), weights_only=False)["replay"]
    states, start = torch.as_tensor(replay["actor_state"]), torch.as_tensor(replay["start"])
    assert states.shape == (1200, 1, 16)
    assert states[start].abs().max() == 0 and states[~start].abs().amax(-1).min() > 0
    if algo == "td3":
        res = run(algo, ["--resume", run_dir, "--total-timesteps", "1400"], tmp_path)
        assert res.returncode == 0, res.stderr[-3000:]
        replay = torch.load(os.path.join(run_dir, "checkpoint.pt"), weights_only=False)["replay"]
        assert replay["actor_state"].shape == (1400, 1, 16)


def test_masked_task_and_no_memory(tmp_path):
    res = run("td3", OFF_POLICY_TINY + ["--env-id", "cleancrit/HalfCheetah-P-v5", "--no-memory"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    model = torch.load(os.path.join(run_dir, "model.pt"), weights_only=False)
    # the cores read HalfCheetah's 8 joint positions and, without memory, no previous action
    nets = model["models"]
    assert nets["actor"]["core.weight_ih"].shape == (16, 8) and nets["qf1"]["core.weight_ih"].shape[1] == 8
    assert model["args"]["memory"] is False


@pytest.mark.parametrize(
    "algo,flags,message",
    [
        ("td3", ["--env-id", "CartPole-v1"], "continuous (Box) actions"),
        ("sac", ["--batch-size", "0"], "--batch-size must be > 0"),
        ("ddpg", ["--tau", "1.5"], "--tau must be in (0, 1]"),
        ("td3", ["--env-id", "NoSuchEnv-v0"], "NoSuchEnv-v0"),
        ("vpg", ["--num-minibatches", "1000"], "exceeds"),
        ("vpg", ["--learning-rate", "-1"], "--learning-rate must be > 0"),
    ],
)
def test_bad_input_is_one_line(tmp_path, algo, flags, message):
    res = run(algo, TINY[algo] + flags, tmp_path)
    assert res.returncode != 0
    assert message in res.stderr and "Traceback" not in res.stderr, res.stderr[-2000:]


def test_ddpg_paper_preset_and_override(tmp_path):
    res = run("ddpg", OFF_POLICY_TINY + ["--preset", "paper", "--batch-size", "4"], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    (run_dir,) = glob.glob(str(tmp_path / "runs" / "*"))
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["learning_rate"] == 3e-5 and config["tau"] == 0.005 and config["batch_size"] == 4
