"""Checkpoints, resume and clean stops for the algorithms in algos/ (torch + stdlib only).

A run directory holds ``checkpoint.pt`` (the latest) and ``checkpoint.prev.pt`` (the one
before). ``save_checkpoint`` writes ``checkpoint.pt.tmp``, fsyncs it, moves the old latest to
``checkpoint.prev.pt`` and renames the new file into place, so at every instant at least one
of the two is a complete file; ``load_checkpoint`` falls back to the previous one (with a line
on stderr) when the latest is missing or unreadable. Checkpoints are pickles (``torch.load``
with ``weights_only=False``): load only runs you made.

Integration recipe for an algorithm ``algos/<algo>_crit.py``:

1. Args get ``checkpoint_every: int = 10`` (updates; 0 = only at the end and on a stop) and
   ``resume: str | None = None``. In ``parse_args``, when ``--resume DIR`` is given::

       ckpt = load_checkpoint(DIR, algo="<algo>")
       args = tyro.cli(Args, default=args_from_dict(Args, ckpt["args"] | {"resume": DIR}))
       check_same_config(ckpt["args"], dataclasses.asdict(args), may_change=MAY_CHANGE)

   so the saved settings are the defaults, explicit flags in ``MAY_CHANGE`` (e.g.
   ``total_timesteps``, ``checkpoint_every``, ``threads``) override them, and any other
   changed flag is refused with one line naming it.
2. The state dict (anything ``torch.save`` can pickle)::

       {"algo": "<algo>", "args": dataclasses.asdict(args), "run_name": ..., "global_step": ...,
        "update": ..., "models": {name: net.state_dict()}, "optimizers": {name: opt.state_dict()},
        "env_state": env_state(envs), "rng": rng_state(), "recent_returns": list(...),
        ...  # plus whatever else the loop reads: replay buffer, noise process, counters}

   ``save_checkpoint`` refuses (FloatingPointError naming the entry) a state holding a
   non-finite float tensor or array, so a NaN never replaces the last good checkpoint; save
   only the filled part of a replay buffer (``np.empty`` slots may hold NaN bit patterns).
3. In the loop, at an update boundary, every ``checkpoint_every`` updates, at the end, and
   when ``stop.requested``: ``save_checkpoint(run_dir, state, writer=writer)`` (it flushes
   TensorBoard first, so every point up to the checkpoint step is on disk). After a stop,
   ``stop.exit(...)`` prints how to resume and exits with 128 + the signal number (143 for
   SIGTERM, 130 for SIGINT). Wrap the loop in ``with StopFlag() as stop:`` (or
   ``stop = StopFlag().install()`` and ``stop.restore()`` in the ``finally``). A second signal
   raises KeyboardInterrupt at once: let it end the process, the last checkpoint is intact.
   Write ``done.json`` only after the final checkpoint and model.pt, on success.
4. Resume: re-create the envs; ``set_env_state(envs, ckpt["env_state"])`` *before*
   ``envs.reset`` (the reset observation is normalised with the restored statistics); reset
   them (in-flight episodes restart, with a seed derived from the step); load the networks
   and optimisers; ``set_rng_state(ckpt["rng"])`` last, just before the loop; continue
   the counters; ``writer = summary_writer(run_dir, resume_step=ckpt["global_step"])``.
   The writer's purge step drops every point a killed process logged after its last
   checkpoint (TensorBoard's ``EventAccumulator`` and the UI apply it), so each series is
   unbroken and has no duplicate steps.

``parse_cli`` does step 1 (and ``--preset``) in one call; ``kept``, ``StopFlag.interrupted`` and
``write_done`` are the messages and the done marker of step 3. Off-policy scripts (DDPG, TD3,
SAC) count ``checkpoint_every`` in env steps and checkpoint at a step boundary (the top of the
loop: the previous env step and its learning step are complete); they also save the replay
buffer (``SequenceReplayBuffer.state_dict``: the filled part and its sampling generator), their
own ``np.random.Generator`` states (``rng.bit_generator.state``), target networks and counters.
On resume each env restarts its episode, so the recurrent state, the previous action and the
start flags are re-initialised (start = 1): the replay stream continues with an episode start.
"""

from __future__ import annotations

import dataclasses
import json
import os
import random
import signal
import sys
import time
from typing import Iterable

import numpy as np
import torch

CHECKPOINT, PREVIOUS = "checkpoint.pt", "checkpoint.prev.pt"


# --- saving and loading -------------------------------------------------------------------

def non_finite_entry(obj, path: str = "") -> str | None:
    """The path (``models/actor/W``) of the first float tensor or array with a NaN or Inf in
    a nested dict/list/tuple, or None."""
    if isinstance(obj, torch.Tensor):
        return path if obj.is_floating_point() and not torch.isfinite(obj).all() else None
    if isinstance(obj, np.ndarray):
        return path if obj.dtype.kind == "f" and not np.isfinite(obj).all() else None
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, (list, tuple)) else ()
    for key, value in items:
        found = non_finite_entry(value, f"{path}/{key}" if path else str(key))
        if found is not None:
            return found
    return None


def save_checkpoint(run_dir: str, state: dict, writer=None, check_finite: bool = True) -> str:
    """Write ``state`` atomically to ``run_dir/checkpoint.pt`` (the old one becomes
    ``checkpoint.prev.pt``); flush ``writer`` (a SummaryWriter) first. Returns the path."""
    if check_finite and (bad := non_finite_entry(state)) is not None:
        raise FloatingPointError(f"not checkpointing a non-finite state ({bad}); "
                                 f"the last good checkpoint stays in {run_dir}")
    if writer is not None:
        writer.flush()
    path, prev, tmp = (os.path.join(run_dir, n) for n in (CHECKPOINT, PREVIOUS, CHECKPOINT + ".tmp"))
    with open(tmp, "wb") as f:
        torch.save(state, f, pickle_protocol=4)  # 4: NumPy arrays as raw bytes (2 inflates them ~1.5x)
        f.flush()
        os.fsync(f.fileno())
    if os.path.exists(path):
        os.replace(path, prev)  # from here until the next line only prev exists; load copes
    os.replace(tmp, path)
    try:  # make the renames durable too
        fd = os.open(run_dir, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


def load_checkpoint(run_dir: str, algo: str | None = None, map_location="cpu") -> dict:
    """The latest readable checkpoint of ``run_dir``: ``checkpoint.pt``, else
    ``checkpoint.prev.pt`` with a line on stderr (an unreadable ``checkpoint.pt`` is then moved
    to ``checkpoint.pt.unreadable``, so that the next save keeps the good one). ValueError with
    one line when the directory or a readable checkpoint is missing, or when it was written by
    another ``algo``. The returned dict gets ``"path"``, the file it came from."""
    if not os.path.isdir(run_dir):
        raise ValueError(f"no such run directory: {run_dir}")
    problems = []
    for name in (CHECKPOINT, PREVIOUS):
        path = os.path.join(run_dir, name)
        if not os.path.exists(path):
            problems.append(f"{name} missing")
            continue
        try:
            state = torch.load(path, map_location=map_location, weights_only=False)
            if not isinstance(state, dict) or "global_step" not in state:
                raise ValueError("not a checkpoint dict")
        except Exception as e:  # truncated zip, bad pickle, wrong content: try the next one
            why = f"{type(e).__name__}: {(str(e).splitlines() or [''])[0][:100]}"
            if name == CHECKPOINT and os.path.exists(os.path.join(run_dir, PREVIOUS)):
                # set it aside, or the next save would rotate it over the good previous one
                os.replace(path, path + ".unreadable")
                why += f"; moved to {CHECKPOINT}.unreadable"
            problems.append(f"{name} unreadable ({why})")
            continue
        if problems:
            print(f"warning: {'; '.join(problems)}; using {path} (step {state['global_step']})",
                  file=sys.stderr, flush=True)
        if algo is not None and state.get("algo") != algo:
            raise ValueError(f"{path} is a {state.get('algo')!r} checkpoint, not {algo!r}")
        state["path"] = path
        return state
    raise ValueError(f"no usable checkpoint in {run_dir}: {'; '.join(problems)}")


# --- configuration on resume --------------------------------------------------------------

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
        raise ValueError(f"--resume: {flag} {current.get(key)} differs from the run's {saved.get(key)}; "
                         f"a resumed run keeps its settings (only {allowed} may change)")


def parse_cli(Args, algo: str, may_change: Iterable[str], presets: dict | None = None):
    """``tyro.cli(Args)`` with the recipe's ``--resume`` and, when ``presets`` is given,
    ``--preset NAME`` (its values become the defaults, explicit flags still override them).
    Returns ``(args, checkpoint)``, the checkpoint None for a new run; ValueError with one line
    for an unknown preset, a missing/corrupt/other-algo run directory or a changed setting."""
    import tyro  # only the scripts need it

    args = tyro.cli(Args)
    if args.resume:
        ckpt = load_checkpoint(args.resume, algo=algo)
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
            raise ValueError(f"--{name.replace('_', '-')} must be < 1 (Adam moves each weight by about "
                             f"the learning rate per step), got {value:g}")


def check_run_args(args, positive: Iterable[str], learning_rates: Iterable[str]) -> None:
    """The checks every algorithm script makes first, in this order, each a one-line ValueError:
    no NaN/inf float flag, Adam learning rates below 1, the ``positive`` flags > 0 (None means
    unset and passes), at least 3 recurrent units (three-node motifs), --checkpoint-every >= 0."""
    check_finite(args)  # NaN passes every comparison below
    check_learning_rates(args, *learning_rates)
    for name in positive:
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {value}")
    if args.hidden_size < 3:
        raise ValueError(f"--hidden-size must be >= 3 (three-node motifs), got {args.hidden_size}")
    if args.checkpoint_every < 0:
        raise ValueError(f"--checkpoint-every must be >= 0 (0: only at the end), got {args.checkpoint_every}")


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


# --- RNG and environment state ------------------------------------------------------------

def rng_state() -> dict:
    """Python ``random``, NumPy's global generator, torch CPU and (when present) CUDA."""
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state(),
            "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None}


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"].cpu())
    if state.get("cuda") is not None and torch.cuda.is_available():
        for i, s in enumerate(state["cuda"][:torch.cuda.device_count()]):
            torch.cuda.set_rng_state(s.cpu(), i)


def _wrappers(envs):
    e = envs
    while e is not None:
        yield e
        e = getattr(e, "env", None)


def _rms(attr, envs):
    """The first wrapper's own ``attr`` (a RunningMeanStd) down the stack, or None."""
    for w in _wrappers(envs):
        if vars(w).get(attr) is not None:
            return vars(w)[attr]
    return None


def env_state(envs) -> dict:
    """Normalisation statistics in a vector env's wrapper stack: observation
    (cleancrit.envs.NormalizeObservation's ``obs_rms``) and reward (gymnasium
    NormalizeReward's ``return_rms``); None where the wrapper is absent."""
    out = {}
    for key, attr in (("obs_rms", "obs_rms"), ("return_rms", "return_rms")):
        rms = _rms(attr, envs)
        out[key] = None if rms is None else {"mean": np.array(rms.mean, dtype=np.float64),
                                             "var": np.array(rms.var, dtype=np.float64),
                                             "count": float(rms.count)}
    return out


def set_env_state(envs, state: dict) -> None:
    """Restore ``env_state`` into freshly made envs (call before ``envs.reset``)."""
    for key in ("obs_rms", "return_rms"):
        saved, rms = state.get(key), _rms(key, envs)
        if (saved is None) != (rms is None):
            raise ValueError(f"checkpoint {'has' if saved is not None else 'lacks'} {key} "
                             f"but the rebuilt envs {'do not' if rms is None else 'do'}")
        if saved is not None:
            rms.mean, rms.var, rms.count = saved["mean"].copy(), saved["var"].copy(), saved["count"]


# --- TensorBoard continuation and clean stops ---------------------------------------------

def summary_writer(run_dir: str, resume_step: int | None = None):
    """A SummaryWriter on ``run_dir``. When resuming from a checkpoint taken at step S, events
    the previous process logged at steps > S (after its last checkpoint) are purged.

    TensorBoard reads a run's event files in name order and the purge applies to what it read
    before, and a name is ``events.out.tfevents.<unix second>.<host>.<pid>...``: a resume in
    the same second as the previous writer's start, from a process with a smaller pid, would
    sort first and purge nothing. So a resuming writer waits (a second at most, in practice
    only in tests) until its second is later than every existing event file's."""
    from torch.utils.tensorboard import SummaryWriter

    if resume_step is not None and os.path.isdir(run_dir):
        names = [n.split(".") for n in os.listdir(run_dir) if n.startswith("events.out.tfevents.")]
        latest = max((int(p[3]) for p in names if p[3].isdigit()), default=None)
        deadline = time.time() + 2.5  # a clock set back does not hang the resume
        while latest is not None and int(time.time()) <= latest and time.time() < deadline:
            time.sleep(0.05)
    return SummaryWriter(run_dir, purge_step=None if resume_step is None else resume_step + 1)


class StopFlag:
    """``with StopFlag() as stop:`` (or ``stop = StopFlag().install()`` ... ``stop.restore()``
    in a ``finally``) turns SIGTERM and SIGINT into ``stop.requested`` (the signal's name),
    for the loop to act on at its next update boundary (``unit``: what the message calls it,
    "step" for the off-policy scripts); a second signal raises KeyboardInterrupt at once. The
    previous handlers come back on exit."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self, unit: str = "update"):
        self.requested, self.signum, self._old, self.unit = None, None, {}, unit

    def _handle(self, signum, frame):
        if self.requested:  # second signal: stop now; the last checkpoint is intact
            raise KeyboardInterrupt
        self.requested, self.signum = signal.Signals(signum).name, signum
        # os.write, not print: a handler may interrupt a print to the same stream
        os.write(2, f"{self.requested} received: stopping after this {self.unit} (send it again to "
                    f"stop now)\n".encode())

    def install(self) -> "StopFlag":
        try:
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        except ValueError:  # not the main thread: no handlers
            pass
        return self

    def restore(self) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old = {}

    def __enter__(self):
        return self.install()

    def __exit__(self, *exc):
        self.restore()
        return False

    def exit(self, script: str, run_dir: str, step: int):
        """Say where the checkpoint is and how to resume; exit with 128 + the signal number."""
        print(f"{script}: {self.requested}: checkpoint saved at step {step} in {run_dir}; "
              f"resume with: python {script} --resume {run_dir}", file=sys.stderr, flush=True)
        raise SystemExit(128 + self.signum)

    def interrupted(self, script: str, run_dir: str, step: int, last_checkpoint: int | None):
        """After a second signal (KeyboardInterrupt): say what is on disk; exit 128 + signal."""
        print(f"{script}: interrupted at step {step}; {kept(run_dir, last_checkpoint)}"
              + (f"; resume with: python {script} --resume {run_dir}" if last_checkpoint is not None else ""),
              file=sys.stderr, flush=True)
        raise SystemExit(128 + (self.signum or signal.SIGINT))


def kept(run_dir: str, last_checkpoint: int | None) -> str:
    """'runs/x keeps the checkpoint of step S' (or '... has no checkpoint yet'), for messages."""
    if last_checkpoint is None:
        return f"{run_dir} has no checkpoint yet"
    return f"{run_dir} keeps the checkpoint of step {last_checkpoint}"


def write_done(run_dir: str, global_step: int, wall_time_s: float, recent_returns) -> None:
    """``done.json``: marks a run that completed (sweeps skip it). Write it only on success,
    after the final checkpoint and model.pt."""
    recent = list(recent_returns)
    with open(os.path.join(run_dir, "done.json"), "w") as f:
        json.dump({"global_step": global_step, "wall_time_s": wall_time_s,
                   "recent_return": float(np.mean(recent)) if recent else None}, f)
