"""Checkpoints, resume, clean stops, bad input, determinism and evaluation (issue 6), on
algos/ppo_crit.py with tiny runs (8 updates of 128 steps) in a temporary directory."""

import dataclasses
import glob
import importlib.util
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit import checkpoint as ck
from cleancrit.evaluate import eval_seed, evaluate, make_eval_env, opened_run, play
from cleancrit.evaluate import main as evaluate_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "algos", "ppo_crit.py")
TINY = (
    "--total-timesteps 1024 --num-envs 2 --num-steps 64 --seq-len 16 --hidden-size 16 --critic-hidden-size 16 "
    "--update-epochs 1 --num-minibatches 2 --diag-every 100"
).split()
BATCH, TOTAL = 128, 1024
ALL_STEPS = list(range(BATCH, TOTAL + 1, BATCH))
ENV = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)  # PYTHONPATH: tests.faulty_envs


def run(args, cwd):
    return subprocess.run(
        [sys.executable, SCRIPT, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=ENV
    )


def start(args, cwd):
    out, err = open(cwd / "out.txt", "w"), open(cwd / "err.txt", "w")
    return subprocess.Popen([sys.executable, SCRIPT, *args], cwd=cwd, stdout=out, stderr=err, env=ENV)


def wait_until(cond, proc, what, timeout=120):
    deadline = time.time() + timeout
    while not cond():
        assert proc.poll() is None, f"the run ended (exit {proc.returncode}) before {what}"
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def the_run(cwd):
    (run_dir,) = glob.glob(str(cwd / "runs" / "*"))
    return run_dir


def read_json(run_dir, name):
    return json.loads(pathlib.Path(run_dir, name).read_text())


def scalars(run_dir, tag, purge=True):
    ea = EventAccumulator(run_dir, purge_orphaned_data=purge)
    ea.Reload()
    return [(e.step, e.value) for e in ea.Scalars(tag)]


def assert_finished_unbroken(run_dir):
    """Final checkpoint at the total, done.json, and one series per tag: every update's step
    exactly once, and the annealed learning rate where an uninterrupted run has it."""
    assert ck.load_checkpoint(run_dir)["global_step"] == TOTAL
    assert read_json(run_dir, "done.json")["global_step"] == TOTAL
    for tag in ("losses/value_loss", "losses/policy_loss", "charts/SPS"):
        assert [s for s, _ in scalars(run_dir, tag)] == ALL_STEPS, tag
    lr = [v for _, v in scalars(run_dir, "charts/learning_rate")]
    expected = [(1 - u / len(ALL_STEPS)) * 3e-4 for u in range(len(ALL_STEPS))]
    np.testing.assert_allclose(lr, expected, rtol=1e-5)
    train_time = [v for _, v in scalars(run_dir, "charts/train_time_s")]  # the sessions add up
    assert len(train_time) == len(ALL_STEPS) and np.all(np.diff(train_time) >= 0), train_time
    assert 0 < train_time[-1] <= read_json(run_dir, "done.json")["wall_time_s"]


def resume(run_dir, cwd, *extra):
    res = run(["--resume", os.path.relpath(run_dir, cwd), *extra], cwd)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A complete tiny run with a checkpoint every 2 updates (read-only: copy it to change it)."""
    cwd = tmp_path_factory.mktemp("finished")
    res = run([*TINY, "--checkpoint-every", "2"], cwd)
    assert res.returncode == 0, res.stderr[-3000:]
    return the_run(cwd)


# --- the checkpoint module on its own ----------------------------------------------------


def test_save_rotates_and_refuses_non_finite(tmp_path):
    ck.save_checkpoint(str(tmp_path), {"global_step": 1, "w": torch.ones(2)})
    ck.save_checkpoint(str(tmp_path), {"global_step": 2, "w": torch.ones(2)})
    assert torch.load(tmp_path / "checkpoint.prev.pt", weights_only=False)["global_step"] == 1
    with pytest.raises(FloatingPointError, match="models/actor/0"):
        ck.save_checkpoint(str(tmp_path), {"global_step": 3, "models": {"actor": [torch.tensor([np.nan])]}})
    assert ck.load_checkpoint(str(tmp_path))["global_step"] == 2  # the last good one stays


def test_crash_mid_write_keeps_the_latest(tmp_path, monkeypatch):
    ck.save_checkpoint(str(tmp_path), {"global_step": 1})

    def dies_halfway(obj, f, **kwargs):
        f.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt

    monkeypatch.setattr(ck.torch, "save", dies_halfway)
    with pytest.raises(KeyboardInterrupt):
        ck.save_checkpoint(str(tmp_path), {"global_step": 2})
    monkeypatch.undo()
    assert ck.load_checkpoint(str(tmp_path))["global_step"] == 1


def test_truncated_latest_is_set_aside(tmp_path, capsys):
    for step in (1, 2):
        ck.save_checkpoint(str(tmp_path), {"global_step": step, "w": torch.ones(1000)})
    with open(tmp_path / "checkpoint.pt", "r+b") as f:
        f.truncate(500)
    assert ck.load_checkpoint(str(tmp_path))["global_step"] == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("warning: checkpoint.pt unreadable (") and err.endswith("checkpoint.prev.pt (step 1)")
    assert "\n" not in err and (tmp_path / "checkpoint.pt.unreadable").exists()
    ck.save_checkpoint(str(tmp_path), {"global_step": 3})  # does not rotate the bad file over prev
    assert torch.load(tmp_path / "checkpoint.prev.pt", weights_only=False)["global_step"] == 1


def test_rng_round_trip():
    state = ck.rng_state()
    a = (np.random.rand(), torch.rand(1).item(), __import__("random").random())
    ck.set_rng_state(state)
    assert (np.random.rand(), torch.rand(1).item(), __import__("random").random()) == a


# --- kill, stop, resume --------------------------------------------------------------------


def test_sigkill_then_resume(tmp_path):
    proc = start([*TINY, "--checkpoint-every", "2"], tmp_path)
    wait_until(lambda: glob.glob(str(tmp_path / "runs" / "*" / "checkpoint.pt")), proc, "the first checkpoint")
    time.sleep(0.2)  # let it log past the checkpoint: those points must be purged on resume
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    run_dir = the_run(tmp_path)
    assert not os.path.exists(os.path.join(run_dir, "done.json")), "killed too late: the run had finished"
    killed_at = ck.load_checkpoint(run_dir)["global_step"]
    assert 0 < killed_at < TOTAL
    res = resume(run_dir, tmp_path)
    assert f"at step {killed_at}" in res.stdout
    assert_finished_unbroken(run_dir)


def test_sigterm_checkpoints_and_says_how_to_resume(tmp_path):
    proc = start([*TINY, "--checkpoint-every", "0"], tmp_path)  # checkpoints only on the stop
    wait_until(lambda: "\nstep" in "\n" + (tmp_path / "out.txt").read_text(), proc, "the first update")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    err = (tmp_path / "err.txt").read_text()
    assert "Traceback" not in err, err
    match = re.search(r"SIGTERM: checkpoint saved at step (\d+) in \S+; resume with: python \S+ --resume (\S+)", err)
    assert match, err
    run_dir = the_run(tmp_path)
    assert os.path.samefile(tmp_path / match.group(2), run_dir)
    stopped_at = int(match.group(1))
    assert 0 < stopped_at < TOTAL and ck.load_checkpoint(run_dir)["global_step"] == stopped_at
    assert not os.path.exists(os.path.join(run_dir, "done.json"))
    resume(run_dir, tmp_path)
    assert_finished_unbroken(run_dir)


def test_truncated_checkpoint_falls_back_to_previous(finished_run, tmp_path):
    run_dir = str(shutil.copytree(finished_run, tmp_path / "runs" / os.path.basename(finished_run)))
    path = os.path.join(run_dir, "checkpoint.pt")
    with open(path, "r+b") as f:
        f.truncate(os.path.getsize(path) // 2)
    res = resume(run_dir, tmp_path)  # from checkpoint.prev.pt: re-trains the last two updates
    assert "warning: checkpoint.pt unreadable" in res.stderr and f"step {TOTAL - 2 * BATCH})" in res.stderr
    raw = [s for s, _ in scalars(run_dir, "losses/value_loss", purge=False)]
    assert raw.count(TOTAL) == 2, "the first session's points after the checkpoint are in the files"
    assert_finished_unbroken(run_dir)  # ... and purged when read


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path):
    # NanReward-v0: rewards turn NaN after 300 steps per env, i.e. in update 5's rollout
    res = run([*TINY, "--env-id", "tests.faulty_envs:NanReward-v0", "--checkpoint-every", "1"], tmp_path)
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr[-3000:]
    assert "PPO loss is nan at step 640" in res.stderr and "keeps the checkpoint of step 512" in res.stderr
    run_dir = the_run(tmp_path)
    state = ck.load_checkpoint(run_dir)
    assert state["global_step"] == 512 and ck.non_finite_entry(state) is None
    assert not os.path.exists(os.path.join(run_dir, "done.json"))


# --- bad input -----------------------------------------------------------------------------


def _load_ppo():
    spec = importlib.util.spec_from_file_location("ppo_crit_under_test", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _fake_run(path, algo="ppo", **args):
    ppo = _load_ppo()
    os.makedirs(path, exist_ok=True)
    ck.save_checkpoint(
        str(path), {"algo": algo, "global_step": 0, "run_name": "x", "args": dataclasses.asdict(ppo.Args(**args))}
    )
    return str(path)


@pytest.mark.parametrize(
    "bad,message",
    [
        (["--learning-rate", "0"], "--learning-rate must be > 0, got 0.0"),
        (["--learning-rate", "-1e-3"], "--learning-rate must be > 0"),
        (["--learning-rate", "nan"], "--learning-rate must be a finite number, got nan"),
        (
            ["--learning-rate", "1e38"],
            "--learning-rate must be < 1 (Adam moves each weight by about the learning rate per step), got 1e+38",
        ),
        (["--ent-coef", "nan"], "--ent-coef must be a finite number, got nan"),
        (["--num-envs", "0"], "--num-envs must be > 0"),
        (["--num-steps", "-64"], "--num-steps must be > 0"),
        (["--hidden-size", "0"], "--hidden-size must be > 0"),
        (["--update-epochs", "0"], "--update-epochs must be > 0"),
        (["--num-minibatches", "1000"], "--num-minibatches 1000 exceeds the 8 sequences"),
        (["--preset", "fast"], "unknown --preset 'fast' (choices: default, paper)"),
        (["--checkpoint-every", "-1"], "--checkpoint-every must be >= 0"),
        (["--gamma", "1.5"], "--gamma must be in [0, 1]"),
        (["--env-id", "NoSuchEnv-v0"], "unknown env id 'NoSuchEnv-v0'"),
        (["--resume", "runs/nope"], "no such run directory: runs/nope"),
        (["--resume", "EMPTY"], "no usable checkpoint in EMPTY: checkpoint.pt missing; checkpoint.prev.pt missing"),
        (["--resume", "CORRUPT"], "no usable checkpoint in CORRUPT: checkpoint.pt unreadable"),
        (["--resume", "TD3"], "is a 'td3' checkpoint, not 'ppo'"),
        (["--resume", "OK", "--hidden-size", "32"], "--resume: --hidden-size 32 differs from the run's 16"),
        (
            ["--resume", "OK", "--env-id", "CartPole-v1"],
            "--env-id CartPole-v1 differs from the run's InvertedPendulum-v5",
        ),
    ],
)
def test_bad_input_one_line_before_training(tmp_path, monkeypatch, capsys, bad, message):
    """In-process (main() as the CLI runs it): a one-line error, exit code 1, nothing trained."""
    monkeypatch.chdir(tmp_path)
    os.makedirs("EMPTY")
    os.makedirs("CORRUPT")
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        pathlib.Path("CORRUPT", name).write_bytes(b"not a checkpoint")
    _fake_run("TD3", algo="td3")
    _fake_run("OK", hidden_size=16)
    ppo = _load_ppo()
    flags = bad if bad[0] == "--resume" else [*TINY, *bad]  # a resumed run takes its saved flags
    monkeypatch.setattr(sys, "argv", [SCRIPT, *flags])
    with pytest.raises(SystemExit) as exit_:
        ppo.main()
    text = str(exit_.value.code)  # sys.exit(message): exit status 1, message on stderr
    assert text.startswith("ppo_crit.py: error: ") and message in text and "\n" not in text, text
    assert not os.path.exists("runs"), "nothing may be created for bad input"


def test_bad_input_exit_code_from_the_shell(tmp_path):
    res = run([*TINY, "--learning-rate", "0"], tmp_path)
    assert res.returncode == 1
    assert res.stderr.strip() == "ppo_crit.py: error: --learning-rate must be > 0, got 0.0"


# --- determinism ----------------------------------------------------------------------------


def test_same_seed_same_numbers_other_seed_differs(finished_run, tmp_path):
    """The finished run (seed 1, checkpoint every 2) against seed 1 without checkpoints and
    seed 2: checkpointing does not perturb the run, and the seed matters."""
    series = {}
    for name, extra in (("same", ["--checkpoint-every", "0"]), ("other", ["--seed", "2"])):
        res = run([*TINY, "--exp-name", name, *extra], tmp_path)
        assert res.returncode == 0, res.stderr[-3000:]
        (series[name],) = glob.glob(str(tmp_path / "runs" / f"*{name}*"))
    for tag in ("losses/value_loss", "losses/policy_loss", "losses/approx_kl", "charts/episodic_return"):
        base = scalars(finished_run, tag)
        assert scalars(series["same"], tag) == base, tag
        assert scalars(series["other"], tag)[:4] != base[:4], tag


# --- evaluation -----------------------------------------------------------------------------


def test_evaluate_writes_eval_json(finished_run, tmp_path):
    run_dir = str(shutil.copytree(finished_run, tmp_path / "run"))
    res = subprocess.run(
        [sys.executable, "-m", "cleancrit.evaluate", str(run_dir), "--episodes", "3"],
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    record = read_json(run_dir, "eval.json")
    assert record["algo"] == "ppo" and record["global_step"] == TOTAL and record["episodes"] == 3
    assert record["seed"] == read_json(run_dir, "config.json")["seed"] + 10_000
    assert len(record["returns"]) == 3 and record["mean_return"] == pytest.approx(np.mean(record["returns"]))
    assert f"+- {record['std_return']:.2f} over 3 deterministic episodes" in res.stdout
    assert "episodes terminated before the time limit" in res.stdout and record["terminated"] <= 3
    again = evaluate(str(run_dir), episodes=3)  # deterministic: same seed, same returns
    assert again["returns"] == record["returns"]
    os.remove(os.path.join(run_dir, "config.json"))
    with pytest.raises(SystemExit, match=r"^evaluate: error: .* no config.json \(not a run directory\?\)$"):
        evaluate_main([str(run_dir)])


def assert_sampled_mode(run_dir):
    """The sampled actor draws: 20 actions from one observation and state are not all the same,
    while the deterministic actor's are; evaluate(sampled=True) seeds its draws from the env
    seed, so it repeats its returns."""
    for sampled in (False, True):
        with opened_run(run_dir, sampled=sampled) as (_, _, envs, policy):
            obs = torch.as_tensor(envs.reset(seed=0)[0], dtype=torch.float32)
            state = policy.initial_state(1)
            actions = [policy.act(obs, state, torch.ones(1))[0] for _ in range(20)]
        assert any((a != actions[0]).any() for a in actions) == sampled, sampled
    record = evaluate(run_dir, episodes=2, sampled=True)
    assert not record["deterministic"]
    assert evaluate(run_dir, episodes=2, sampled=True)["returns"] == record["returns"]


def test_evaluate_sampled(finished_run, tmp_path):
    assert_sampled_mode(str(shutil.copytree(finished_run, tmp_path / "run")))


def test_opened_run_refuses_another_algo(finished_run, tmp_path):
    """A PPO-only tool (the policy-step and memory-probe tables) asked to open a TD3 run says so."""
    run_dir = shutil.copytree(finished_run, tmp_path / "run")
    config = json.loads((run_dir / "config.json").read_text())
    (run_dir / "config.json").write_text(json.dumps(config | {"algo": "td3"}))
    with pytest.raises(ValueError, match=r"not a PPO run \(config.json's algo is 'td3'\)"):
        with opened_run(str(run_dir), algo="ppo"):
            pass
    (run_dir / "config.json").write_text(json.dumps(config))
    with opened_run(str(run_dir), algo="ppo") as (opened, _, _, policy):
        assert opened == config and hasattr(policy, "act")
    assert eval_seed(config) == config["seed"] + 10_000 and eval_seed(config, 7) == 7


def test_play_tallies_the_return_by_its_terms():
    """Hopper-v5's reward is the sum of its info's reward_* terms, so the per-step means times
    the steps give back the episodes' returns; a constant action past the bounds counts as
    clipped to them; a falling hopper's episodes end by termination."""

    class Constant:
        def initial_state(self, num_envs):
            return None

        def act(self, obs, state, starts):
            return np.array([[2.0, -0.5, 0.3]]), state  # Hopper's bounds are +-1: |a| is 1, 0.5, 0.3

    envs = make_eval_env({"env_id": "Hopper-v5"}, None, 3, "", False)
    tally = {}
    returns, lengths = play(Constant(), envs, 3, 3, tally)
    envs.close()
    parts = tally["per_step"]
    assert set(parts) == {"reward_forward", "reward_ctrl", "reward_survive", "abs_action"}
    terms = sum(v for k, v in parts.items() if k.startswith("reward_"))
    assert terms * sum(lengths) == pytest.approx(sum(returns), rel=1e-5)
    assert parts["abs_action"] == pytest.approx(0.6)
    assert max(lengths) < 1000 and tally["terminated"] == 3


@pytest.mark.parametrize("unit, end, left", [("update", 5, False), ("update", 4, True), ("step", 800, True)])
def test_resume_at_the_end_has_nothing_left(unit, end, left, capsys):
    """A resumed run that already reached its end (updates for PPO/VPG, steps off-policy)
    says so in one line; one that has not goes on; a new run always goes on."""
    from types import SimpleNamespace

    import crit_core
    from cleancrit.run import Run

    args = SimpleNamespace(
        reg=crit_core.CritConfig(), init="default", exp_name="", resume="runs/x", env_id="E", seed=1, checkpoint_every=0
    )
    resume = {"run_name": "x", "global_step": 800, "counters": {"update": 4}, "recent_returns": [], "wall_time_s": 0.0}
    assert Run(args, "ppo", resume, stop_unit=unit).nothing_left(end) is left
    out = capsys.readouterr().out
    assert ("nothing to do" in out) is left
    if left and unit == "update":
        assert "runs/x is already at step 800 (update 4 of 4); nothing to do" in out
    assert Run(args, "ppo", None, stop_unit=unit).nothing_left(0) is False
