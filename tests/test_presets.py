"""--preset paper in every script: Section 5.1's settings and the paper's core and regularizer
(PyTorch's RNN init for W and U, the init's own diagonal, dt = 1, Eq. 18 read literally on every
step); explicit flags still override it. Parsed in-process, nothing is trained."""

import importlib.util
import os
import sys

import pytest

import crit_core

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LEARNING_RATE = {
    "ppo": "learning_rate",
    "vpg": "learning_rate",
    "ddpg": "learning_rate",
    "td3": "learning_rate",
    "sac": "policy_lr",
}


def parse(algo, argv, monkeypatch):
    path = os.path.join(ROOT, "algos", f"{algo}_crit.py")
    spec = importlib.util.spec_from_file_location(f"{algo}_crit_under_test", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    monkeypatch.setattr(sys, "argv", [path, *argv])
    return module.parse_args()[0]


@pytest.mark.parametrize("algo", sorted(LEARNING_RATE))
def test_paper_preset(algo, monkeypatch):
    args = parse(algo, ["--preset", "paper", "--crit", "--reg-every", "5"], monkeypatch)
    assert getattr(args, LEARNING_RATE[algo]) == 3e-5
    assert (args.init, args.self_weight, args.dt, args.input_init) == ("default", None, 1.0, "rnn")
    assert args.reg.crit and args.reg.crit_grad == "eq18"
    assert args.reg.reg_every == 5  # an explicit flag beats the preset
    assert args.max_episode_steps == 10_000
    if algo in ("ddpg", "td3", "sac"):
        assert (args.tau, args.gamma, args.batch_size) == (0.005, 0.99, 64)
    plain = parse(algo, ["--crit"], monkeypatch)
    assert (plain.self_weight, plain.input_init, plain.reg.crit_grad, plain.reg.reg_optimizer) == (
        -1.0,
        "fan_in",
        "values",
        "shared",
    )
    assert crit_core.PAPER_REG["reg_every"] == 1


@pytest.mark.parametrize("algo", sorted(LEARNING_RATE))
def test_sweep_variants_are_the_names_the_runs_give_themselves(algo, monkeypatch):
    """Each sweep variant's flags make a run whose crit_core.variant_name (written to
    config.json, read by the report) is that variant: one name from flags to figure."""
    from cleancrit.sweep import VARIANT_FLAGS

    for variant, flags in VARIANT_FLAGS.items():
        args = parse(algo, flags, monkeypatch)
        assert crit_core.variant_name(args.reg, args.init) == variant, (variant, flags)
    assert crit_core.variant_name(crit_core.CritConfig(crit=True), "esn") == "motif+criticality+esn"


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_cpu_preset(algo, monkeypatch):
    args = parse(algo, ["--preset", "cpu", "--batch-size", "16"], monkeypatch)
    assert (args.hidden_size, args.critic_hidden_size, args.q_hidden_size) == (64, 128, 256)
    assert (args.seq_len, args.burn_in, args.batch_size) == (8, 4, 16)  # the flag beats the preset
    assert args.train_every == (2 if algo == "ddpg" else 1)
    assert parse(algo, [], monkeypatch).hidden_size == 512  # the defaults stay the GPU sizes
