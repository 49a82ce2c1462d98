"""Where a PPO run's time goes: trains algos/ppo_crit.py as it is, with wall-clock timers
wrapped around its phases (no copy of its code), and prints seconds per update for each.

    python benchmarks/speed/ppo_phases.py                                # vanilla defaults, 10 updates
    python benchmarks/speed/ppo_phases.py --total-timesteps 40960 --critic-cell tanh

Any ppo_crit.py flag may be given. Phases: the vector env's step (with its wrappers), the
cores' forward in the rollout (no gradient) and in the minibatches, ``loss.backward()``,
gradient clipping, Adam's step, the crit/ diagnostics, and the rest (heads, losses, GAE,
logging). The first update is left out (warm-up). One thread, as the study's runs.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections import defaultdict

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path[:0] = [ROOT, os.path.join(ROOT, "algos")]
import ppo_crit  # noqa: E402

seconds: dict[str, float] = defaultdict(float)
calls: dict[str, int] = defaultdict(int)
marks: dict[str, float] = {}


def timed(name, fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            seconds[name] += time.perf_counter() - t
            calls[name] += 1

    return wrapper


def main():
    torch.set_num_threads(1)
    sys.argv = [sys.argv[0], "--total-timesteps", "22528", "--no-save-model", "--checkpoint-every", "0"] + sys.argv[1:]
    args, _ = ppo_crit.parse_args()
    ppo_crit.validate(args)
    batch = args.num_envs * args.num_steps

    make_vector_env = ppo_crit.make_vector_env

    def make_envs(*a, **k):
        envs = make_vector_env(*a, **k)
        envs.step = timed("env step", envs.step)
        return envs

    ppo_crit.make_vector_env = make_envs
    run_cores = ppo_crit.Agent.run_cores
    ppo_crit.Agent.run_cores = lambda self, *a, **k: timed(
        "cores forward, minibatches" if torch.is_grad_enabled() else "cores forward, rollout", run_cores
    )(self, *a, **k)
    torch.Tensor.backward = timed("backward", torch.Tensor.backward)
    torch.nn.utils.clip_grad_norm_ = timed("clip grad norm", torch.nn.utils.clip_grad_norm_)
    torch.optim.Adam.step = timed("Adam step", torch.optim.Adam.step)
    ppo_crit.log_diagnostics = timed("crit/ diagnostics", ppo_crit.log_diagnostics)
    progress = ppo_crit.Run.progress

    def progress_mark(self, global_step, diag):  # once per update: the warm-up ends at the first
        if "start" not in marks:
            marks["start"] = time.perf_counter()
            seconds.clear(), calls.clear()
        marks["end"], marks["steps"] = time.perf_counter(), global_step
        return progress(self, global_step, diag)

    ppo_crit.Run.progress = progress_mark
    with tempfile.TemporaryDirectory() as scratch:  # the run's directory goes with it
        os.chdir(scratch)
        ppo_crit.train(args)
    updates = (marks["steps"] - batch) // batch
    wall = marks["end"] - marks["start"]
    sps = updates * batch / wall
    print(f"{updates} updates of {batch} steps after the first: {wall / updates:.3f} s per update, {sps:.0f} SPS")
    for name, s in sorted(seconds.items(), key=lambda kv: -kv[1]):
        share, per_call = 100 * s / wall, 1e3 * s / calls[name]
        print(f"  {name:28s} {s / updates:7.3f} s per update ({share:4.1f}%), {per_call:8.2f} ms per call")
    rest = wall - sum(seconds.values())
    print(f"  {'rest':28s} {rest / updates:7.3f} s per update ({100 * rest / wall:4.1f}%)")


if __name__ == "__main__":
    main()
