"""A training run's life, shared by the five algorithm scripts: its name and directory, the
seeds and device, the TensorBoard writer, config.json and done.json, the stop flag, the
checkpoints, the episode and progress lines, and the handling of crashes and signals that keeps
what was trained on disk. A script's ``train()`` reads::

    run = Run(args, "ppo", resume)                 # name, directory (restored on resume)
    device = run.seed()                            # seeds, threads, device
    ...  # envs, networks, optimisers
    run.keep(envs, models={...}, optimizers={...}) # what the checkpoint holds (loaded on resume)
    update, = run.counters(update=0)               # the loop's counters (restored on resume)
    writer = run.open(f"{num_updates} updates of {batch} steps")
    run.restore_rng()                              # last: building everything drew from the RNGs
    with run.guard(lambda: global_step, close=(envs.close,)):
        for update in ...:                         # rollout, update, log
            run.log_episodes(infos, global_step)
            run.boundary(global_step, dict(update=update), update=update)  # checkpoint, stop

One checkpoint layout and one model.pt layout serve all five algorithms (cleancrit/checkpoint.py).
``guard`` installs the SIGTERM/SIGINT handlers (the first signal sets ``run.stop.requested``
for the loop to act on at its next update boundary; a second raises KeyboardInterrupt at
once). However the block ends it saves model.pt, and it writes done.json (the marker sweeps
skip on) only when the block completed. A FloatingPointError gains what is kept on disk.
On resume the writer purges every point a killed process logged after its last checkpoint,
so each TensorBoard series is unbroken and has no duplicate steps.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import random
import signal
import sys
import time
from collections import deque
from typing import Callable, Iterable

import numpy as np
import torch

import crit_core
from cleancrit.checkpoint import LAYOUT, MODEL, env_state, rng_state, save_checkpoint, set_env_state, set_rng_state
from cleancrit.envs import obs_rms_state


class Run:
    """One run of ``algo`` with ``args`` (a script's Args), new or resumed from ``resume``
    (a checkpoint dict from ``load_checkpoint``, whose directory is ``args.resume``).
    ``stop_unit`` is what the stop message calls the loop's boundary ("update" or "step")."""

    def __init__(self, args, algo: str, resume: dict | None = None, stop_unit: str = "update"):
        self.args, self.algo, self.resume = args, algo, resume
        self.variant = crit_core.variant_name(args.reg, args.init)
        exp_name = args.exp_name or f"{algo}_{self.variant}"
        if resume:
            self.name, self.dir = resume["run_name"], os.path.normpath(args.resume)
        else:
            env = args.env_id.replace("/", "-").replace(":", "-")
            self.name = f"{env}__{exp_name}__{args.seed}__{int(time.time())}"
            self.dir = f"runs/{self.name}"
        self.recent_returns = deque(resume["recent_returns"] if resume else [], maxlen=20)
        self.last_checkpoint = resume["global_step"] if resume else None  # step of the latest on disk
        self._wall_before = resume["wall_time_s"] if resume else 0.0  # earlier sessions' training time
        self.start_step = resume["global_step"] if resume else 0  # where this session begins
        self._start_time = time.time()
        self.stop = StopFlag(stop_unit)
        self.writer, self.device = None, torch.device("cpu")
        self.kept = None  # what the checkpoint holds: see keep()
        # charts/SPS_learning (off-policy: the rate once learning has begun) counts from the
        # first update, or from this session's start when a resumed run had begun learning
        self._learning = None  # (time, step), set by learning()
        self._resumed_learning = bool(resume and resume["counters"].get("learn_start") is not None)
        every = args.checkpoint_every  # in steps for the off-policy loops: the next one due
        self._next_checkpoint = (self.start_step // every + 1) * every if every else None

    def nothing_left(self, end: int) -> bool:
        """True, and says so, when a resumed run already reached ``end`` (in its stop unit:
        updates for PPO and VPG, steps for the off-policy scripts)."""
        if not self.resume:
            return False
        step = self.resume["global_step"]
        at = self.resume["counters"]["update"] if self.stop.unit == "update" else step
        if at < end:
            return False
        where = f"step {step}" + (f" (update {at} of {end})" if self.stop.unit == "update" else f" of {end}")
        print(f"{self.dir} is already at {where}; nothing to do", flush=True)
        return True

    def seed(self) -> torch.device:
        """Seed Python, NumPy and torch with --seed, set the torch threads; the device to use."""
        args = self.args
        random.seed(args.seed)
        np.random.seed(args.seed)
        torch.manual_seed(args.seed)
        torch.backends.cudnn.deterministic = args.torch_deterministic
        torch.set_num_threads(args.threads)
        self.device = torch.device("cuda" if torch.cuda.is_available() and args.cuda else "cpu")
        return self.device

    def keep(self, envs, models: dict, optimizers: dict, replay=None, tensors=None, generators=None) -> None:
        """What the checkpoint holds, each by name: networks, optimisers, the envs'
        normalisation statistics, a replay buffer, tensors (SAC's log alpha) and NumPy
        generators. On resume they are loaded from the checkpoint here: call it before the
        envs' first reset, which normalises with the restored statistics."""
        tensors, generators = tensors or {}, generators or {}
        self.kept = dict(
            envs=envs, models=models, optimizers=optimizers, replay=replay, tensors=tensors, generators=generators
        )
        if not self.resume:
            return
        saved = self.resume
        set_env_state(envs, saved["env_state"])  # also checks that normalisation is on where it was
        for name, net in models.items():
            net.load_state_dict(saved["models"][name])
        for name, opt in optimizers.items():
            opt.load_state_dict(saved["optimizers"][name])
        if replay is not None:
            replay.load_state_dict(saved["replay"])  # its filled part and its sampling generator
        with torch.no_grad():
            for name, tensor in tensors.items():
                tensor.copy_(saved["tensors"][name])
        for name, gen in generators.items():
            gen.bit_generator.state = saved["generators"][name]

    def counters(self, **initial) -> tuple:
        """The loop's counters, in the order given: the checkpoint's on resume, else ``initial``."""
        return tuple(self.resume["counters"][k] for k in initial) if self.resume else tuple(initial.values())

    def restore_rng(self) -> None:
        """On resume, the global RNGs as the checkpoint left them; call it last, just before
        the loop (building the networks and envs drew from them)."""
        if self.resume:
            set_rng_state(self.resume["rng"])

    def open(self, plan: str, resumed_at: str = ""):
        """Create the run directory, its TensorBoard writer and config.json, print what runs
        (``plan``: its length; ``resumed_at``: where a resumed run continues). The writer."""
        args, resume = self.args, self.resume
        os.makedirs(self.dir, exist_ok=True)
        self.writer = summary_writer(self.dir, resume_step=resume["global_step"] if resume else None)
        config = dataclasses.asdict(args) | {"algo": self.algo, "variant": self.variant, "run_name": self.name}
        if not resume:
            self.writer.add_text(
                "hyperparameters", "|param|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in config.items())
            )
        elif os.path.exists(f"{self.dir}/done.json"):  # an extended run is not done any more
            os.remove(f"{self.dir}/done.json")
        with open(f"{self.dir}/config.json", "w") as f:
            json.dump(config, f, indent=2)
        print(
            f"run {self.name}: {self.variant}, N={args.hidden_size}, {plan}, device {self.device}; "
            f"tensorboard --logdir runs",
            flush=True,
        )
        if resume:
            print(
                f"resuming from {resume['path']} at step {resume['global_step']} ({resumed_at}); "
                f"the envs restart their episodes",
                flush=True,
            )
        self._start_time = time.time()
        if self._resumed_learning:
            self._learning = (self._start_time, self.start_step)
        return self.writer

    def learning(self, global_step: int) -> None:
        """Off-policy loops: an update happens at ``global_step`` (the first starts charts/SPS_learning)."""
        if self._learning is None:
            self._learning = (time.time(), global_step)

    def wall_time(self) -> float:
        """Training time of this run over all its sessions, in seconds."""
        return self._wall_before + time.time() - self._start_time

    def sps(self, global_step: int) -> int:
        """Environment steps per second of this session."""
        return int((global_step - self.start_step) / (time.time() - self._start_time))

    def checkpoint(self, global_step: int, **counters) -> int:
        """Save what ``keep`` registered, the loop's ``counters`` and the run's own state (RNGs,
        recent returns, training time) at ``global_step`` to checkpoint.pt. The step."""
        kept = self.kept
        save_checkpoint(
            self.dir,
            {
                "layout": LAYOUT,
                "algo": self.algo,
                "args": dataclasses.asdict(self.args),
                "run_name": self.name,
                "global_step": global_step,
                "counters": counters | self._learning_counter(),
                "models": {name: net.state_dict() for name, net in kept["models"].items()},
                "optimizers": {name: opt.state_dict() for name, opt in kept["optimizers"].items()},
                "env_state": env_state(kept["envs"]),
                "replay": None if kept["replay"] is None else kept["replay"].state_dict(),
                "tensors": {name: t.detach().clone() for name, t in kept["tensors"].items()},
                "generators": {name: g.bit_generator.state for name, g in kept["generators"].items()},
                "rng": rng_state(),
                "recent_returns": list(self.recent_returns),
                "wall_time_s": self.wall_time(),
            },
            writer=self.writer,
        )
        self.last_checkpoint = global_step
        every = self.args.checkpoint_every
        if every and self.stop.unit == "step":
            self._next_checkpoint = (global_step // every + 1) * every
        return global_step

    def _learning_counter(self) -> dict:
        if self.stop.unit != "step":
            return {}
        return {"learn_start": None if self._learning is None else self._learning[1]}

    def boundary(self, global_step: int, counters, update: int | None = None, last: bool = False) -> None:
        """The loop's boundary at ``global_step`` (PPO, VPG: after ``update``): checkpoint when
        --checkpoint-every says so (counted in updates or in steps), on a stop request and at
        the ``last``, with the loop's ``counters`` (a dict, or a function that makes it, called
        only when a checkpoint is written); then, on a stop request, say how to resume and exit."""
        every = self.args.checkpoint_every
        due = bool(every) and (
            update % every == 0 if self.stop.unit == "update" else global_step >= self._next_checkpoint
        )
        if last or due or self.stop.requested:
            self.checkpoint(global_step, **(counters() if callable(counters) else counters))
        if self.stop.requested and not last:
            self.stop_now(global_step)

    def save_model(self, global_step: int) -> str:
        """model.pt: every network ``keep`` registered, the args, the observation statistics
        (what cleancrit.evaluate needs) and the step, written atomically. Its path."""
        path = os.path.join(self.dir, MODEL)
        state = {
            "layout": LAYOUT,
            "algo": self.algo,
            "args": dataclasses.asdict(self.args),
            "global_step": global_step,
            "models": {name: net.state_dict() for name, net in self.kept["models"].items()},
            "obs_rms": obs_rms_state(self.kept["envs"]),
        }
        torch.save(state, path + ".tmp")
        os.replace(path + ".tmp", path)  # a crash mid-write leaves the old file
        return path

    def log_episodes(self, infos: dict, global_step: int) -> None:
        """Log the episodes that ended in this vector step (RecordEpisodeStatistics' infos)."""
        if "_episode" in infos:
            for i in np.flatnonzero(infos["_episode"]):
                self.recent_returns.append(float(infos["episode"]["r"][i]))
                self.writer.add_scalar("charts/episodic_return", infos["episode"]["r"][i], global_step)
                self.writer.add_scalar("charts/episodic_length", infos["episode"]["l"][i], global_step)

    def progress(self, global_step: int, diag: dict) -> int:
        """Log charts/SPS and print one progress line: step, SPS, mean return of the last 20
        episodes, the motif proportions and the spectral radius of the latest diagnostics. The SPS."""
        sps = self.sps(global_step)
        self.writer.add_scalar("charts/SPS", sps, global_step)
        self.writer.add_scalar("charts/train_time_s", self.wall_time(), global_step)  # resumes add up
        if self._learning is not None and global_step > self._learning[1]:  # without the random warm-up
            rate = (global_step - self._learning[1]) / (time.time() - self._learning[0])
            self.writer.add_scalar("charts/SPS_learning", rate, global_step)
        ret = f"{np.mean(self.recent_returns):8.1f}" if self.recent_returns else "     n/a"
        props = " ".join(f"{diag[f'p{m}']:.3f}" for m in crit_core.MOTIF_IDS) if diag else "n/a"
        # the Jacobian at a fixed point: I + dt W for the residual cell, W for a plain tanh one
        name, key = ("rho(W)", "rho_W") if self.args.cell == "tanh" else ("rho(I+dtW)", "rho_I_plus_dtW")
        print(
            f"step {global_step:>9}/{self.args.total_timesteps} | SPS {sps:5d} | return(last 20) {ret} | "
            f"p4..p10 {props} | {name} {diag.get(key, float('nan')):.3f}",
            flush=True,
        )
        return sps

    def stop_now(self, global_step: int):
        """After a checkpoint on a stop request: say how to resume; exit 128 + the signal."""
        self.stop.exit(sys.argv[0], self.dir, global_step)

    @contextlib.contextmanager
    def guard(self, global_step: Callable[[], int], close: Iterable[Callable[[], None]] = ()):
        """The training loop's block: signals become ``self.stop.requested``; however it ends,
        model.pt is saved (--no-save-model skips it), then done.json if the block completed,
        then the writer and ``close`` are closed. ``global_step()`` reads the loop's step."""
        self.stop.install()
        completed = False
        try:
            yield self.stop
            completed = True
        except FloatingPointError as e:  # nothing non-finite was checkpointed
            raise FloatingPointError(f"{e}; stopped, {kept(self.dir, self.last_checkpoint)}") from None
        except KeyboardInterrupt:  # a second SIGINT/SIGTERM: stop at once
            self.stop.interrupted(sys.argv[0], self.dir, global_step(), self.last_checkpoint)
        finally:  # whatever happened, what was trained so far stays on disk
            self.stop.restore()
            if self.args.save_model:
                print(f"saved {self.save_model(global_step())}", flush=True)
            if completed:  # marks a run that finished (sweeps skip it); only after model.pt is written
                write_done(self.dir, global_step(), self.wall_time(), self.recent_returns)
            self.writer.close()
            for fn in close:
                fn()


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
        os.write(
            2, f"{self.requested} received: stopping after this {self.unit} (send it again to stop now)\n".encode()
        )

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
        print(
            f"{script}: {self.requested}: checkpoint saved at step {step} in {run_dir}; "
            f"resume with: python {script} --resume {run_dir}",
            file=sys.stderr,
            flush=True,
        )
        raise SystemExit(128 + self.signum)

    def interrupted(self, script: str, run_dir: str, step: int, last_checkpoint: int | None):
        """After a second signal (KeyboardInterrupt): say what is on disk; exit 128 + signal."""
        print(
            f"{script}: interrupted at step {step}; {kept(run_dir, last_checkpoint)}"
            + (f"; resume with: python {script} --resume {run_dir}" if last_checkpoint is not None else ""),
            file=sys.stderr,
            flush=True,
        )
        raise SystemExit(128 + (self.signum or signal.SIGINT))


def check_finite(step: int, values: dict) -> None:
    """Stop the run at the first of ``values`` (a description -> tensor, array or number)
    that holds a NaN or Inf, with a FloatingPointError that ``Run.guard`` completes with what
    is kept on disk: "<description> is nan at step S" for a number, "... went non-finite" else."""
    for name, value in values.items():
        is_tensor = isinstance(value, torch.Tensor)
        if bool(torch.isfinite(value).all() if is_tensor else np.isfinite(value).all()):
            continue
        if (value.dim() if is_tensor else np.ndim(value)) == 0:
            raise FloatingPointError(f"{name} is {float(value.detach() if is_tensor else value)} at step {step}")
        raise FloatingPointError(f"{name} went non-finite at step {step}")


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
        json.dump(
            {
                "global_step": global_step,
                "wall_time_s": wall_time_s,
                "recent_return": float(np.mean(recent)) if recent else None,
            },
            f,
        )
