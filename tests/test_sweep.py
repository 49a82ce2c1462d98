"""cleancrit.sweep: parsing, skipping, retries, a tiny local sweep + report, and the Ray backend."""

import glob
import json
import os

import pytest

from cleancrit import report, sweep

# 2 seeds x 2 variants of a few hundred PPO steps with a tiny network (seconds each)
TINY = (
    "--env-ids InvertedPendulum-v5 --variants vanilla motif+criticality --seeds 1-2 "
    "--total-timesteps 512 --threads-per-run 1 --workers 2 -- --num-envs 2 --num-steps 64 "
    "--hidden-size 16 --critic-hidden-size 16 --update-epochs 1 --num-minibatches 2 --diag-every 2"
).split()


def finished_runs(runs_dir):
    return sorted(os.path.basename(os.path.dirname(p)) for p in glob.glob(f"{runs_dir}/*/done.json"))


def test_seed_ranges():
    assert sweep.parse_seeds("1-3") == [1, 2, 3]
    assert sweep.parse_seeds("1,3,5") == [1, 3, 5]
    assert sweep.parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    for bad in ("", "a", "3-1", "1-", "1..3"):
        with pytest.raises(sweep.SweepError):
            sweep.parse_seeds(bad)


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--algos", "a2c"], "unknown algorithm 'a2c'"),
        (["--variants", "chaos"], "unknown variant 'chaos'"),
        (["--seeds", "5-1"], "bad seed range"),
        (["--workers", "0"], "--workers must be >= 1"),
    ],
)
def test_bad_input_is_one_line(flags, message, capsys, tmp_path):
    assert sweep.main(flags + ["--runs-dir", str(tmp_path / "runs"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.strip().count("\n") == 0


def test_variant_flags_and_skipping(tmp_path, capsys):
    runs = tmp_path / "runs"
    args = [
        "--runs-dir",
        str(runs),
        "--variants",
        "vanilla",
        "motif",
        "criticality",
        "motif+criticality",
        "esn",
        "meanfield",
        "--seeds",
        "1",
        "--total-timesteps",
        "1000",
        "--threads-per-run",
        "1",
        "--dry-run",
        "--",
        "--num-envs",
        "2",
    ]
    assert sweep.main(args) == 0
    commands = [line for line in capsys.readouterr().out.splitlines() if line.startswith("python")]
    common = "--env-id InvertedPendulum-v5 --seed 1 --exp-name ppo_{} --threads 1 --total-timesteps 1000"
    expected = {
        "vanilla": "",
        "motif": " --crit --lambda-crit 0",
        "criticality": " --crit --lambda-motif 0",
        "motif+criticality": " --crit",
        "esn": " --init esn",
        "meanfield": " --init meanfield",
    }
    assert commands == [
        f"python algos/ppo_crit.py {common.format(v)}{flags} --num-envs 2" for v, flags in expected.items()
    ]
    # a finished run of the same length is skipped; one of another length is not
    for name, total in (
        ("InvertedPendulum-v5__ppo_vanilla__1__100", 1000),
        ("InvertedPendulum-v5__ppo_esn__1__100", 5),
    ):
        (runs / name).mkdir(parents=True)
        (runs / name / "config.json").write_text(
            json.dumps(
                {"env_id": "InvertedPendulum-v5", "exp_name": name.split("__")[1], "seed": 1, "total_timesteps": total}
            )
        )
        (runs / name / "done.json").write_text("{}")
    assert sweep.main(args) == 0
    out = capsys.readouterr().out
    assert "1 already complete" in out and "exp-name ppo_vanilla " not in out and "exp-name ppo_esn " in out


# A stand-in for algos/ppo_crit.py (no torch: milliseconds per run) with the same run-directory
# contract: --fail prints to stderr and exits 1; --stop leaves a checkpoint and exits 143 (as a
# SIGTERM'd run does); --resume DIR continues DIR.
FAKE_ALGO = """
import argparse, json, os, sys, time
p = argparse.ArgumentParser()
for flag in ("--env-id", "--seed", "--exp-name", "--threads", "--total-timesteps", "--resume"):
    p.add_argument(flag)
p.add_argument("--fail", action="store_true")
p.add_argument("--stop", action="store_true")
a = p.parse_args()
if a.resume:
    run_dir = a.resume
else:
    if a.fail:
        sys.exit("fake_algo: boom")
    run_dir = f"runs/{a.env_id}__{a.exp_name}__{a.seed}__{int(time.time())}"
    os.makedirs(run_dir)
    json.dump({"env_id": a.env_id, "exp_name": a.exp_name, "seed": int(a.seed)}, open(f"{run_dir}/config.json", "w"))
    if a.stop:
        open(f"{run_dir}/checkpoint.pt", "w").write("step 64")
        sys.exit(143)
json.dump({"global_step": 128, "resumed": bool(a.resume)}, open(f"{run_dir}/done.json", "w"))
"""


@pytest.fixture
def fake_project(tmp_path, monkeypatch):
    (tmp_path / "project" / "algos").mkdir(parents=True)
    (tmp_path / "project" / "algos" / "ppo_crit.py").write_text(FAKE_ALGO)
    monkeypatch.setattr(sweep, "PROJECT_ROOT", tmp_path / "project")
    sweep.supports_resume.cache_clear()
    yield tmp_path / "runs"
    sweep.supports_resume.cache_clear()


def fake_sweep(runs, *extra, retries=1):
    return sweep.main(
        [
            "--runs-dir",
            str(runs),
            "--env-ids",
            "Env-v0",
            "--variants",
            "vanilla",
            "--seeds",
            "3",
            "--retries",
            str(retries),
            "--workers",
            "1",
            "--threads-per-run",
            "1",
            "--",
            *extra,
        ]
    )


def test_failed_runs_are_retried_and_reported(fake_project, capsys):
    assert fake_sweep(fake_project, "--fail") == 1
    out = capsys.readouterr().out
    assert "failed Env-v0__ppo_vanilla__3 (exit 1) after 2 attempts" in out
    assert "fake_algo: boom" in out  # the stderr tail of the last attempt
    assert (fake_project / "sweep_logs" / "Env-v0__ppo_vanilla__3.stderr.log").read_text().count("=== attempt") == 2


def test_a_stopped_run_is_resumed(fake_project, capsys):
    # the first attempt stops with a checkpoint; the retry continues that run directory
    assert fake_sweep(fake_project, "--stop") == 0
    (run,) = [p for p in fake_project.iterdir() if p.name.startswith("Env-v0__")]
    assert json.loads((run / "done.json").read_text())["resumed"] is True
    assert (
        f"--resume {run} --threads 1" in (fake_project / "sweep_logs" / "Env-v0__ppo_vanilla__3.stdout.log").read_text()
    )
    # an unfinished run with a checkpoint found at the start is resumed too, not restarted
    (run / "done.json").unlink()
    capsys.readouterr()
    assert fake_sweep(fake_project, "--fail", retries=0) == 0  # a new run would fail
    assert "1 to resume" in capsys.readouterr().out and (run / "done.json").is_file()


def test_tiny_local_sweep_then_report(tmp_path, capsys):
    runs = tmp_path / "runs"
    assert sweep.main(["--runs-dir", str(runs)] + TINY) == 0
    done = finished_runs(runs)
    assert len(done) == 4 and {d.rsplit("__", 1)[0] for d in done} == {
        f"InvertedPendulum-v5__ppo_{v}__{s}" for v in ("vanilla", "motif+criticality") for s in (1, 2)
    }
    capsys.readouterr()
    assert sweep.main(["--runs-dir", str(runs)] + TINY) == 0  # all complete: nothing runs again
    assert "4 already complete" in capsys.readouterr().out and finished_runs(runs) == done

    out = tmp_path / "report"
    assert report.main(report.Args(runs_dir=str(runs), out=str(out), bootstrap_reps=100)) == 0
    numbers = json.loads((out / "report.json").read_text())
    assert [(g["variant"], len(g["seeds"]), g["finished"]) for g in numbers["groups"]] == [
        ("vanilla", 2, 2),
        ("motif+criticality", 2, 2),
    ]
    assert numbers["groups"][1]["final_change_pct"] is not None
    assert (out / "learning_curves_ppo.png").is_file() and "Table 1" in (out / "report.md").read_text()


@pytest.mark.parametrize("copy_back", [False, True], ids=["shared-runs-dir", "copy-back"])
def test_ray_backend_local_instance(tmp_path, copy_back):
    pytest.importorskip("ray")
    runs = tmp_path / "runs"
    seeds = ["--seeds", "1"] if copy_back else TINY[5:7]  # one run, or two that run at once
    flags = TINY[:2] + ["--variants", "vanilla"] + seeds + TINY[7:]
    assert (
        sweep.main(["--runs-dir", str(runs), "--backend", "ray"] + (["--ray-copy-back"] if copy_back else []) + flags)
        == 0
    )
    done = finished_runs(runs)
    assert len(done) == (1 if copy_back else 2)
    for d in done:
        assert {"config.json", "done.json"} <= set(os.listdir(runs / d))
        assert glob.glob(str(runs / d / "events.out.tfevents.*"))
    assert (runs / "sweep_logs" / f"{done[0].rsplit('__', 1)[0]}.stdout.log").read_text().count("step ") >= 1
