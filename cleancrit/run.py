"""A training run's life, shared by the five algorithm scripts: its name and directory, the
seeds and device, the TensorBoard writer, config.json and done.json, the stop flag, the
checkpoints, the episode and progress lines, and the handling of crashes and signals that keeps
what was trained on disk. A script's ``train()`` reads::

    run = Run(args, "ppo", resume)                 # name, directory, counters (restored on resume)
    device = run.seed()                            # seeds, threads, device
    ...  # envs, networks, optimisers (loaded from ``resume``)
    writer = run.open(f"{num_updates} updates of {batch} steps", f"update {resume['update']}")
    with run.guard(lambda: global_step, save_model=lambda: save(...), close=(envs.close,)):
        for update in ...:                         # rollout, update, log
            run.log_episodes(infos, global_step)
            if run.stop.requested or due:
                run.checkpoint({...}, global_step) # the script's own state; Run adds the rest
            if run.stop.requested:
                run.stop_now(global_step)          # how to resume; exit 128 + the signal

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
from cleancrit.checkpoint import rng_state, save_checkpoint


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
        self._start_time, self._start_step = time.time(), resume["global_step"] if resume else 0
        self.stop = StopFlag(stop_unit)
        self.writer, self.device = None, torch.device("cpu")

    def nothing_left(self, end: int) -> bool:
        """True, and says so, when a resumed run already reached ``end`` (in its stop unit:
        updates for PPO and VPG, steps for the off-policy scripts)."""
        if not self.resume:
            return False
        step = self.resume["global_step"]
        at = self.resume["update"] if self.stop.unit == "update" else step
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
        return self.writer

    def wall_time(self) -> float:
        """Training time of this run over all its sessions, in seconds."""
        return self._wall_before + time.time() - self._start_time

    def sps(self, global_step: int) -> int:
        """Environment steps per second of this session."""
        return int((global_step - self._start_step) / (time.time() - self._start_time))

    def checkpoint(self, state: dict, global_step: int) -> int:
        """Save ``state`` (what the loop needs to continue from ``global_step``) with the run's
        own: algo, args, name, step, RNG states, recent returns, training time. The step."""
        save_checkpoint(
            self.dir,
            {
                "algo": self.algo,
                "args": dataclasses.asdict(self.args),
                "run_name": self.name,
                "global_step": global_step,
                **state,
                "rng": rng_state(),
                "recent_returns": list(self.recent_returns),
                "wall_time_s": self.wall_time(),
            },
            writer=self.writer,
        )
        self.last_checkpoint = global_step
        return global_step

    def log_episodes(self, infos: dict, global_step: int) -> None:
        """Log the episodes that ended in this vector step (RecordEpisodeStatistics' infos)."""
        if "_episode" in infos:
            for i in np.flatnonzero(infos["_episode"]):
                self.recent_returns.append(float(infos["episode"]["r"][i]))
                self.writer.add_scalar("charts/episodic_return", infos["episode"]["r"][i], global_step)
                self.writer.add_scalar("charts/episodic_length", infos["episode"]["l"][i], global_step)

    def progress(self, global_step: int, diag: dict) -> int:
        """Log charts/SPS and print one progress line: step, SPS, mean return of the last 20
        episodes, the motif proportions and rho(I + dt W) of the latest diagnostics. The SPS."""
        sps = self.sps(global_step)
        self.writer.add_scalar("charts/SPS", sps, global_step)
        self.writer.add_scalar("charts/train_time_s", self.wall_time(), global_step)  # resumes add up
        ret = f"{np.mean(self.recent_returns):8.1f}" if self.recent_returns else "     n/a"
        props = " ".join(f"{diag[f'p{m}']:.3f}" for m in crit_core.MOTIF_IDS) if diag else "n/a"
        print(
            f"step {global_step:>9}/{self.args.total_timesteps} | SPS {sps:5d} | return(last 20) {ret} | "
            f"p4..p10 {props} | rho(I+dtW) {diag.get('rho_I_plus_dtW', float('nan')):.3f}",
            flush=True,
        )
        return sps

    def stop_now(self, global_step: int):
        """After a checkpoint on a stop request: say how to resume; exit 128 + the signal."""
        self.stop.exit(sys.argv[0], self.dir, global_step)

    @contextlib.contextmanager
    def guard(
        self, global_step: Callable[[], int], save_model: Callable[[], str], close: Iterable[Callable[[], None]] = ()
    ):
        """The training loop's block: signals become ``self.stop.requested``; however it ends,
        model.pt is saved (``save_model()`` returns its path; --no-save-model skips it), then
        done.json if the block completed, then the writer and ``close`` are closed.
        ``global_step()`` reads the loop's current step."""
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
                print(f"saved {save_model()}", flush=True)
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
