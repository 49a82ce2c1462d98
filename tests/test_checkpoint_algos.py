"""Issue 6 for VPG, DDPG, TD3 and SAC (tests/test_checkpoint.py covers PPO and the checkpoint
module itself): SIGTERM / SIGKILL then --resume, NaN stops, bad input, determinism and
cleancrit.evaluate, with tiny runs in a temporary directory.

Only the runs that get a signal are subprocesses; the others call the script's main() in this
process (``run_here``): starting an interpreter with torch, MuJoCo and matplotlib costs more
than a tiny run itself."""

import dataclasses
import glob
import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit import checkpoint as ck
from cleancrit.evaluate import evaluate
from tests.test_checkpoint import assert_sampled_mode, the_run, wait_until

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)  # PYTHONPATH: tests.faulty_envs
OFF_POLICY = ["ddpg", "td3", "sac"]
ALGOS = ["vpg", *OFF_POLICY]
# off-policy: 900 random steps, then an update every 2 steps; a checkpoint every 100 env steps
OFF_TINY = (
    "--total-timesteps 1200 --learning-starts 900 --hidden-size 16 --critic-hidden-size 8 "
    "--q-hidden-size 16 --batch-size 4 --seq-len 4 --burn-in 2 --log-every 100 --diag-every "
    "200 --train-every 2 --checkpoint-every 100"
).split()
# VPG: 8 updates of 128 steps, a checkpoint every 2 updates
VPG_TINY = (
    "--total-timesteps 1024 --num-envs 2 --num-steps 64 --hidden-size 16 --num-minibatches 2 "
    "--vf-epochs 1 --diag-every 100 --checkpoint-every 2"
).split()
TINY = {"vpg": VPG_TINY} | {a: OFF_TINY for a in OFF_POLICY}
TOTAL = {"vpg": 1024} | {a: 1200 for a in OFF_POLICY}
LOSSES = {
    "vpg": ("losses/policy_loss", "losses/value_loss"),
    "ddpg": ("losses/qf1_loss", "losses/actor_loss"),
    "td3": ("losses/qf1_loss", "losses/qf2_loss", "losses/actor_loss"),
    "sac": ("losses/qf1_loss", "losses/actor_loss", "losses/alpha"),
}


def script(algo):
    return os.path.join(ROOT, "algos", f"{algo}_crit.py")


def load(algo):
    """A fresh copy of algos/<algo>_crit.py as a module."""
    spec = importlib.util.spec_from_file_location(f"{algo}_crit_under_test", script(algo))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def run_here(monkeypatch, capsys):
    """run_here(algo, args, cwd) -> (exit code, stdout, stderr): the script's main() as the CLI
    runs it, in this process; a sys.exit(message) counts as exit code 1 with the message on
    stderr, as from the shell."""

    def call(algo, args, cwd, patch=None):
        monkeypatch.chdir(cwd)
        monkeypatch.setattr(sys, "argv", [script(algo), *args])
        capsys.readouterr()
        code = 0
        module = load(algo)
        if patch is not None:  # fault injection into the freshly loaded script
            patch(module)
        try:
            module.main()
        except SystemExit as e:
            code = e.code
        out, err = capsys.readouterr()
        if isinstance(code, str):
            code, err = 1, err + code + "\n"
        return code, out, err

    return call


def start(algo, args, cwd):
    out, err = open(cwd / "out.txt", "w"), open(cwd / "err.txt", "w")
    return subprocess.Popen([sys.executable, script(algo), *args], cwd=cwd, stdout=out, stderr=err, env=ENV)


def all_scalars(run_dir):
    """{tag: [(step, value), ...]} as TensorBoard shows them (purged after a resume)."""
    ea = EventAccumulator(run_dir, size_guidance={"images": 0, "scalars": 0})
    ea.Reload()
    return {tag: [(e.step, e.value) for e in ea.Scalars(tag)] for tag in ea.Tags()["scalars"]}


def resume(run_here, algo, run_dir, cwd, *extra):
    """--resume RUN_DIR (relative to cwd, as a user types it); its stdout."""
    code, out, err = run_here(algo, ["--resume", os.path.relpath(run_dir, cwd), *extra], cwd)
    assert code == 0, err[-3000:]
    return out


def assert_finished_unbroken(algo, run_dir, reference):
    """Final checkpoint at the total, done.json, every series in step order with no duplicate
    steps (episodes of several envs may end at the same step), and the losses logged at the
    steps an uninterrupted run logs them."""
    assert ck.load_checkpoint(run_dir)["global_step"] == TOTAL[algo]
    assert json.load(open(os.path.join(run_dir, "done.json")))["global_step"] == TOTAL[algo]
    series, ref = all_scalars(run_dir), all_scalars(reference)
    for tag, points in series.items():
        steps = [s for s, _ in points]
        once = sorted(steps) if tag.startswith("charts/episodic_") else sorted(set(steps))
        assert steps == once, f"{tag}: {steps}"
    for tag in LOSSES[algo]:
        assert [s for s, _ in series[tag]] == [s for s, _ in ref[tag]], tag


_finished = {}


@pytest.fixture
def finished(tmp_path_factory, run_here):
    """finished(algo): a complete tiny run of algo (made once; copy it to change it)."""

    def get(algo):
        if algo not in _finished:
            cwd = tmp_path_factory.mktemp(f"finished_{algo}")
            code, _, err = run_here(algo, TINY[algo], cwd)
            assert code == 0, err[-3000:]
            _finished[algo] = the_run(cwd)
        return _finished[algo]

    return get


# --- stop, kill, resume ---------------------------------------------------------------------


@pytest.mark.parametrize("algo", ALGOS)
def test_sigterm_then_resume(tmp_path, finished, run_here, algo):
    """SIGTERM once the first losses are logged (off-policy: while learning): a checkpoint at
    the next boundary, exit 143 with the resume command; --resume completes the same series.
    Up to the stop the run logged exactly what the finished run (same seed) logged."""
    reference = finished(algo)
    proc = start(algo, TINY[algo], tmp_path)
    wait_until(lambda: "\nstep" in "\n" + open(tmp_path / "out.txt").read(), proc, "the first log line")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    err = open(tmp_path / "err.txt").read()
    assert "Traceback" not in err, err
    unit = "update" if algo == "vpg" else "step"
    assert f"SIGTERM received: stopping after this {unit}" in err, err
    match = re.search(r"SIGTERM: checkpoint saved at step (\d+) in \S+; resume with: python \S+ --resume (\S+)", err)
    assert match, err
    run_dir = the_run(tmp_path)
    assert os.path.samefile(tmp_path / match.group(2), run_dir)
    stopped_at = int(match.group(1))
    assert 0 < stopped_at < TOTAL[algo] and ck.load_checkpoint(run_dir)["global_step"] == stopped_at
    assert not os.path.exists(os.path.join(run_dir, "done.json"))
    before, ref = all_scalars(run_dir), all_scalars(reference)
    for tag in (*LOSSES[algo], "charts/episodic_return"):  # same seed, same numbers
        assert before[tag] and before[tag] == [p for p in ref[tag] if p[0] <= stopped_at], tag
    out = resume(run_here, algo, run_dir, tmp_path)
    assert f"at step {stopped_at}" in out and "the envs restart their episodes" in out
    assert_finished_unbroken(algo, run_dir, reference)
    state = ck.load_checkpoint(run_dir)
    if algo != "vpg":  # the replay buffer came back and went on filling
        assert state["replay"]["size"] == TOTAL[algo]
        assert set(state["models"]) >= {"actor", "qf1", "qf1_target"}


def test_sigkill_then_resume_sac(tmp_path, finished, run_here):
    """SIGKILL some time after a checkpoint: the points logged after it are purged on resume."""
    reference = finished("sac")
    proc = start("sac", TINY["sac"], tmp_path)
    wait_until(lambda: glob.glob(str(tmp_path / "runs" / "*" / "checkpoint.pt")), proc, "the first checkpoint")
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    run_dir = the_run(tmp_path)
    assert not os.path.exists(os.path.join(run_dir, "done.json")), "killed too late: the run had finished"
    killed_at = ck.load_checkpoint(run_dir)["global_step"]
    assert 0 < killed_at < TOTAL["sac"]
    resume(run_here, "sac", run_dir, tmp_path)
    assert_finished_unbroken("sac", run_dir, reference)


def test_resume_extends_and_refuses_changes(tmp_path, finished, run_here):
    """A changed setting is refused in one line; a resume of a finished run has nothing to do;
    a larger --total-timesteps extends it (and done.json follows)."""
    run_dir = str(shutil.copytree(finished("ddpg"), tmp_path / "runs" / "r"))
    for flags, message in (
        (["--hidden-size", "32"], "--resume: --hidden-size 32 differs from the run's 16"),
        (["--buffer-size", "5000"], "--buffer-size 5000 differs from the run's 1000000"),
    ):
        code, _, err = run_here("ddpg", ["--resume", run_dir, *flags], tmp_path)
        assert code == 1 and err.startswith("ddpg_crit.py: error: ") and message in err, err
        assert err.count("\n") == 1, err
    assert "is already at step 1200 of 1200; nothing to do" in resume(run_here, "ddpg", run_dir, tmp_path)
    assert "at step 1200" in resume(run_here, "ddpg", run_dir, tmp_path, "--total-timesteps", "1300")
    assert json.load(open(os.path.join(run_dir, "done.json")))["global_step"] == 1300
    steps = [s for s, _ in all_scalars(run_dir)["losses/qf1_loss"]]
    assert steps == [900, 1000, 1100, 1200, 1300]


# --- numerical faults -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "algo,env,extra,message,kept",
    [
        # NaN rewards after 300 steps per env: VPG's loss (update 5); off-policy: refused before
        # they reach the replay buffer (which every later checkpoint would hold)
        ("vpg", "NanReward-v0", ["--checkpoint-every", "1"], "policy loss is nan at step 640", 512),
        ("ddpg", "NanReward-v0", [], "the reward went non-finite at step 301", 300),
        ("td3", "NanObs-v0", [], "the observation went non-finite at step 301", 300),
        ("sac", "NanReward-v0", [], "the reward went non-finite at step 301", 300),
    ],
)
def test_nan_stops_and_keeps_last_good_checkpoint(tmp_path, run_here, algo, env, extra, message, kept):
    code, _, err = run_here(algo, [*TINY[algo], "--env-id", f"tests.faulty_envs:{env}", *extra], tmp_path)
    assert code == 1 and f"{algo}_crit.py: error: {message}; stopped, " in err, err[-3000:]
    assert f"keeps the checkpoint of step {kept}" in err, err
    run_dir = the_run(tmp_path)
    state = ck.load_checkpoint(run_dir)
    assert state["global_step"] == kept and ck.non_finite_entry(state) is None
    assert not os.path.exists(os.path.join(run_dir, "done.json"))


def test_diverging_ddpg_loss_stops_at_last_good_checkpoint(tmp_path, run_here):
    """An actor whose output turns NaN wherever gradients flow (the actor loss; acting and the
    TD targets run without gradients) diverges at the first update (step 900): the loss check
    stops the run before the checkpoint of that step, the one of step 800 stays. (A learning
    rate of 1e30 used to do this; rates >= 1 are now refused before training.)"""

    def nan_when_training(module):
        forward = module.Actor.forward
        module.Actor.forward = lambda self, s: forward(self, s) * (float("nan") if torch.is_grad_enabled() else 1.0)

    code, _, err = run_here("ddpg", OFF_TINY, tmp_path, patch=nan_when_training)
    assert code == 1 and "actor loss is nan at step 900; stopped," in err, err[-3000:]
    assert "keeps the checkpoint of step 800" in err, err
    state = ck.load_checkpoint(the_run(tmp_path))
    assert state["global_step"] == 800 and ck.non_finite_entry(state) is None


# --- bad input --------------------------------------------------------------------------------

BAD = [
    ("vpg", ["--learning-rate", "0"], "--learning-rate must be > 0, got 0.0"),
    ("vpg", ["--vf-learning-rate", "nan"], "--vf-learning-rate must be a finite number, got nan"),
    ("vpg", ["--num-steps", "-64"], "--num-steps must be > 0"),
    ("vpg", ["--vf-learning-rate", "1e38"], "--vf-learning-rate must be < 1"),
    ("ddpg", ["--learning-rate", "2"], "--learning-rate must be < 1"),
    ("td3", ["--learning-rate", "1e38"], "--learning-rate must be < 1"),
    ("sac", ["--policy-lr", "1e38"], "--policy-lr must be < 1"),
    ("vpg", ["--num-minibatches", "1000"], "--num-minibatches 1000 exceeds the 8 sequences"),
    ("vpg", ["--preset", "fast"], "unknown --preset 'fast' (choices: default, paper)"),
    ("vpg", ["--gae-lambda", "2"], "--gae-lambda must be in [0, 1]"),
    ("ddpg", ["--learning-rate", "-1e-3"], "--learning-rate must be > 0"),
    ("ddpg", ["--preset", "fast"], "unknown --preset 'fast' (choices: default, cpu, paper)"),
    ("ddpg", ["--exploration-noise", "nan"], "--exploration-noise must be a finite number, got nan"),
    ("ddpg", ["--checkpoint-every", "-1"], "--checkpoint-every must be >= 0"),
    ("td3", ["--batch-size", "0"], "--batch-size must be > 0"),
    ("td3", ["--hidden-size", "-16"], "--hidden-size must be > 0"),
    ("td3", ["--tau", "nan"], "--tau must be a finite number, got nan"),
    ("td3", ["--gamma", "1.5"], "--gamma must be in [0, 1]"),
    ("sac", ["--q-lr", "0"], "--q-lr must be > 0"),
    ("sac", ["--policy-lr", "inf"], "--policy-lr must be a finite number, got inf"),
    ("sac", ["--lambda-crit", "nan"], "--lambda-crit must be a finite number, got nan"),
    ("sac", ["--seq-len", "0"], "--seq-len must be > 0"),
]
RESUME_BAD = [
    (["--resume", "runs/nope"], "no such run directory: runs/nope"),
    (["--resume", "EMPTY"], "no usable checkpoint in EMPTY: checkpoint.pt missing; checkpoint.prev.pt missing"),
    (["--resume", "CORRUPT"], "no usable checkpoint in CORRUPT: checkpoint.pt unreadable"),
    (["--resume", "PPO"], "is a 'ppo' checkpoint, not '{algo}'"),
    (["--resume", "OK", "--seed", "7"], "--resume: --seed 7 differs from the run's 1"),
]


@pytest.mark.parametrize("algo,bad,message", BAD + [(a, b, m) for a in ALGOS for b, m in RESUME_BAD])
def test_bad_input_one_line_before_training(tmp_path, monkeypatch, algo, bad, message):
    """In-process (main() as the CLI runs it): a one-line error, exit code 1, nothing trained."""
    monkeypatch.chdir(tmp_path)
    os.makedirs("EMPTY")
    os.makedirs("CORRUPT")
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        open(f"CORRUPT/{name}", "wb").write(b"not a checkpoint")
    module = load(algo)
    for name, owner in (("PPO", "ppo"), ("OK", algo)):
        os.makedirs(name)
        ck.save_checkpoint(
            name, {"algo": owner, "global_step": 0, "run_name": "x", "args": dataclasses.asdict(module.Args())}
        )
    flags = bad if bad[0] == "--resume" else [*TINY[algo], *bad]  # a resumed run takes its saved flags
    monkeypatch.setattr(sys, "argv", [script(algo), *flags])
    with pytest.raises(SystemExit) as exit_:
        module.main()
    text = str(exit_.value.code)  # sys.exit(message): exit status 1, message on stderr
    assert text.startswith(f"{algo}_crit.py: error: ") and message.format(algo=algo) in text, text
    assert "\n" not in text, text
    assert not os.path.exists("runs"), "nothing may be created for bad input"


# --- determinism ------------------------------------------------------------------------------


@pytest.mark.parametrize("algo", ALGOS)
def test_same_seed_same_numbers_other_seed_differs(tmp_path, finished, run_here, algo):
    """Against the finished run (checkpoints on): the same seed without checkpoints logs the
    same losses and returns (off-policy: over a shorter run, 1000 steps), another seed differs.
    (test_sigterm_then_resume also compares a subprocess's numbers with the finished run's.)"""
    reference = all_scalars(finished(algo))
    short = [] if algo == "vpg" else ["--total-timesteps", "1000"]
    series = {}
    for name, extra in (("same", ["--checkpoint-every", "0"]), ("other", ["--seed", "2"])):
        code, _, err = run_here(algo, [*TINY[algo], *short, "--exp-name", name, *extra], tmp_path)
        assert code == 0, err[-3000:]
        (run_dir,) = glob.glob(str(tmp_path / "runs" / f"*{name}*"))
        series[name] = all_scalars(run_dir)
    for tag in (*LOSSES[algo], "charts/episodic_return"):
        same = series["same"][tag]
        assert len(same) >= 2 and same == reference[tag][: len(same)], tag
        assert series["other"][tag][:2] != same[:2], tag


# --- evaluation -------------------------------------------------------------------------------


@pytest.mark.parametrize("algo", ALGOS)
def test_evaluate_writes_eval_json(tmp_path, finished, algo):
    run_dir = str(shutil.copytree(finished(algo), tmp_path / "run"))
    record = evaluate(run_dir, episodes=2)
    assert json.load(open(os.path.join(run_dir, "eval.json"))) == record
    assert record["algo"] == algo and record["global_step"] == TOTAL[algo] and record["checkpoint"] == "checkpoint.pt"
    assert len(record["returns"]) == 2 and record["deterministic"]
    assert evaluate(run_dir, episodes=2)["returns"] == record["returns"]  # deterministic
    if algo != "vpg":  # a run with only model.pt (no obs_rms: off-policy envs are not normalised)
        for name in ("checkpoint.pt", "checkpoint.prev.pt"):
            os.remove(os.path.join(run_dir, name))
        again = evaluate(run_dir, episodes=2)
        assert again["checkpoint"] == "model.pt" and again["returns"] == record["returns"]


@pytest.mark.parametrize("algo", ALGOS)
def test_evaluate_sampled(tmp_path, finished, algo):
    assert_sampled_mode(str(shutil.copytree(finished(algo), tmp_path / "run")))


@pytest.mark.parametrize("algo", ["ppo", *ALGOS])
def test_first_layout_resumes_and_evaluates(tmp_path, run_here, algo):
    """Runs saved in the first checkpoint and model.pt layouts (tests/data/layout1: tiny --crit
    runs written by commit d9ba61c, before cleancrit/run.py owned persistence) resume, and
    their model.pt evaluates to what the old checkpoint of the same step evaluates to."""
    src = os.path.join(ROOT, "tests", "data", "layout1", algo)
    old = torch.load(os.path.join(src, "checkpoint.pt"), weights_only=False)
    assert "layout" not in old and "counters" not in old  # the first layout indeed
    model_only = str(shutil.copytree(src, tmp_path / "runs" / "model_only"))
    os.remove(os.path.join(model_only, "checkpoint.pt"))
    from_model = evaluate(model_only, episodes=1)  # reads model.pt
    assert (
        from_model["returns"] == evaluate(str(shutil.copytree(src, tmp_path / "runs" / "ckpt")), episodes=1)["returns"]
    )
    run_dir = str(shutil.copytree(src, tmp_path / "runs" / "resumed"))
    step = old["global_step"]
    code, out, err = run_here(algo, ["--resume", run_dir, "--total-timesteps", str(step * 3 // 2)], tmp_path)
    assert code == 0, err
    assert f"resuming from {run_dir}/checkpoint.pt at step {step}" in out
    new = torch.load(os.path.join(run_dir, "checkpoint.pt"), weights_only=False)
    assert new["layout"] == ck.LAYOUT and new["global_step"] == step * 3 // 2
    assert set(new["models"]) == set(ck.upgrade_checkpoint(old)["models"])
    assert set(new["counters"]) == set(ck.upgrade_checkpoint(old)["counters"])
