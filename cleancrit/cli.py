"""Command-line parsing and argument checks shared by the algorithm scripts.

``parse_cli`` is ``tyro.cli(Args)`` plus ``--preset NAME`` and ``--resume RUN_DIR`` (the saved
settings become the defaults; only the flags a script allows may change); ``check_run_args``
makes the checks every script makes first; ``main`` turns a script's bad input into one line
on stderr and a non-zero exit.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from typing import Callable, Iterable

import numpy as np

import crit_core
from cleancrit.checkpoint import load_checkpoint

ADDED_SETTINGS = {
    "ppo": {"recurrent_lr_scale": 1.0, "head_lr_scale": 1.0, "readout": "state"},
    "ddpg": {"recurrent_lr_scale": 1.0},
    "td3": {"recurrent_lr_scale": 1.0},
    "sac": {"recurrent_lr_scale": 1.0},
}
"""Per algorithm, the settings newer than some saved runs, with the value those runs trained
with: a resumed or loaded run without one gets it (``saved_settings``), and cleancrit.report
compares configs with it filled in."""


def saved_settings(algo: str, saved: dict) -> dict:
    """A run's saved settings with the ones it predates (``ADDED_SETTINGS``) filled in."""
    return ADDED_SETTINGS.get(algo, {}) | saved


def args_from_dict(cls, data: dict):
    """``cls()`` (a dataclass with defaults) updated from a saved ``dataclasses.asdict``;
    nested dataclass fields are rebuilt too, unknown keys are ignored."""
    base = cls() if isinstance(cls, type) else cls
    values = {}
    for f in dataclasses.fields(base):
        if f.name in data:
            current, value = getattr(base, f.name), data[f.name]
            if dataclasses.is_dataclass(current) and isinstance(value, dict):
                value = args_from_dict(current, value)
            values[f.name] = value
    return dataclasses.replace(base, **values)


def _leaves(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        out.update(_leaves(v) if isinstance(v, dict) else {k: v})
    return out


def check_same_config(saved: dict, current: dict, may_change: Iterable[str] = ()) -> None:
    """ValueError naming the first setting (as its flag) that differs between a saved run's
    args and the resumed ones, unless it is in ``may_change``. Nested dicts compare by leaf
    name (tyro's OmitArgPrefixes flags)."""
    saved, current, may_change = _leaves(saved), _leaves(current), set(may_change) | {"resume"}
    for key in sorted(set(saved) | set(current)):
        if key in may_change or saved.get(key) == current.get(key):
            continue
        flag = "--" + key.replace("_", "-")
        allowed = ", ".join("--" + k.replace("_", "-") for k in sorted(may_change - {"resume"}))
        raise ValueError(
            f"--resume: {flag} {current.get(key)} differs from the run's {saved.get(key)}; "
            f"a resumed run keeps its settings (only {allowed} may change)"
        )


def parse_cli(Args, algo: str, may_change: Iterable[str], presets: dict | None = None):
    """``tyro.cli(Args)`` with the recipe's ``--resume`` and, when ``presets`` is given,
    ``--preset NAME`` (its values become the defaults, explicit flags still override them).
    A run saved before a setting existed resumes with the value it trained with
    (``ADDED_SETTINGS``). Returns ``(args, checkpoint)``, the checkpoint None
    for a new run; ValueError with one line for an unknown preset, a missing/corrupt/other-algo
    run directory or a changed setting."""
    import tyro  # only the scripts need it

    args = tyro.cli(Args)
    if args.resume:
        ckpt = load_checkpoint(args.resume, algo=algo)
        ckpt["args"] = saved_settings(algo, ckpt["args"])
        args = tyro.cli(Args, default=args_from_dict(Args, ckpt["args"] | {"resume": args.resume}))
        check_same_config(ckpt["args"], dataclasses.asdict(args), may_change)
        return args, ckpt
    if presets is not None and args.preset != "default":
        if args.preset not in presets:
            raise ValueError(f"unknown --preset {args.preset!r} (choices: default, {', '.join(presets)})")
        args = tyro.cli(Args, default=dataclasses.replace(Args(preset=args.preset), **presets[args.preset]))
    return args, None


def check_learning_rates(args, *names: str) -> None:
    """ValueError unless each named Adam learning rate is below 1. Adam moves every weight by
    about the learning rate per step, so a rate of 1 or more is a typo; a huge one (1e38)
    would otherwise overflow inside Adam's update with a traceback."""
    for name in names:
        value = getattr(args, name)
        if value >= 1.0:
            raise ValueError(
                f"--{name.replace('_', '-')} must be < 1 (Adam moves each weight by about "
                f"the learning rate per step), got {value:g}"
            )


def check_run_args(
    args, positive: Iterable[str], learning_rates: Iterable[str], unit_interval: Iterable[str] = ()
) -> None:
    """The checks every algorithm script makes first, in this order, each a one-line ValueError:
    no NaN/inf float flag, Adam learning rates below 1, the ``positive`` flags > 0 (None means
    unset and passes), the ``unit_interval`` flags in [0, 1], the sensor-fault probabilities in
    [0, 1], at least 3 recurrent units (three-node motifs), --checkpoint-every >= 0, and the
    regularizer's settings (crit_core.validate_config)."""
    check_finite(args)  # NaN passes every comparison below
    check_learning_rates(args, *learning_rates)
    for name in positive:
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
    for name in unit_interval:
        if not 0.0 <= getattr(args, name) <= 1.0:
            raise ValueError(f"--{name.replace('_', '-')} must be in [0, 1], got {getattr(args, name)}")
    for name in ("flicker_p", "sensor_dropout_p"):
        if not 0.0 <= getattr(args, name) <= 1.0:
            raise ValueError(f"--{name.replace('_', '-')} is a probability in [0, 1], got {getattr(args, name)}")
    if args.hidden_size < 3:
        raise ValueError(f"--hidden-size must be >= 3 (three-node motifs), got {args.hidden_size}")
    if args.checkpoint_every < 0:
        raise ValueError(f"--checkpoint-every must be >= 0 (0: only at the end), got {args.checkpoint_every}")
    crit_core.validate_config(args.reg)


def check_finite(args) -> None:
    """ValueError naming the first float flag given as NaN or +-inf (nested dataclasses
    included): a NaN slips through comparisons such as ``0 <= x <= 1`` in the other checks,
    and an infinite rate or size cannot train."""
    for f in dataclasses.fields(args):
        value = getattr(args, f.name)
        if dataclasses.is_dataclass(value):
            check_finite(value)
        elif isinstance(value, float) and not np.isfinite(value):
            raise ValueError(f"--{f.name.replace('_', '-')} must be a finite number, got {value}")


def main(parse_args: Callable, validate: Callable, train: Callable) -> None:
    """A script's entry point: parse, check, train. Bad settings, a missing run to resume and a
    non-finite loss end with ``<script>: error: <one line>`` and exit code 1; a signal during
    training exits 128 + its number after saving (see cleancrit.run)."""
    script = os.path.basename(sys.argv[0])
    try:
        args, resume = parse_args()
        validate(args)
        train(args, resume)
    except (ValueError, FloatingPointError) as e:
        sys.exit(f"{script}: error: {e}")
    except KeyboardInterrupt:
        sys.exit(f"{script}: interrupted before training started")
