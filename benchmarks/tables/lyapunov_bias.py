"""How far the Lyapunov mode's short-window estimate lies from the long-run exponent.

The mode (`--crit-mode lyapunov`) estimates lambda_max on the minibatch's own windows of
`--seq-len` steps, each from a fixed random tangent vector; the diagnostic `crit/lyapunov_max`
follows one vector along the whole rollout. For a saved PPO run this plays the trained actor
(deterministic actions, the run's frozen observation statistics) for `--trajectories` episodes
of `--steps` steps, records the actor core's pre-activations, and prints the exponent along the
whole trajectories beside the mean short-window estimate for each burn-in (steps that only turn
the vector, `crit_core.lyapunov_estimate(..., burn_in=b)`).

    python benchmarks/tables/lyapunov_bias.py runs/<run> [runs/<run> ...] [--window 16] [--burn-in 0 4 8]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
import crit_core  # noqa: E402
from cleancrit.checkpoint import saved_obs_rms  # noqa: E402
from cleancrit.evaluate import import_algo, load_agent_state, make_eval_env  # noqa: E402


@torch.no_grad()
def record_preact(run_dir: str, trajectories: int, steps: int) -> tuple[torch.Tensor, dict, object]:
    """Pre-activations [steps, trajectories, N] of the actor core along the trained policy
    (recomputed by the script's own ``rollout_preact`` from the states each step started from)."""
    config = json.load(open(os.path.join(run_dir, "config.json")))
    checkpoint = load_agent_state(run_dir)
    envs = make_eval_env(config, saved_obs_rms(checkpoint), config["seed"], run_dir, False)
    algo = import_algo(config.get("algo", "ppo"))
    policy = algo.load_policy(checkpoint, envs)
    preacts = []
    for b in range(trajectories):
        obs, _ = envs.reset(seed=10_000 + b)
        state, starts = policy.initial_state(1), torch.ones(1)
        obs_buf, h_buf, start_buf = [], [], []
        for _ in range(steps):
            x = torch.as_tensor(obs, dtype=torch.float32)
            obs_buf.append(x)
            h_buf.append(state)
            start_buf.append(starts)
            actions, state = policy.act(x, state, starts)
            obs, _, term, trunc, _ = envs.step(actions)
            starts = torch.as_tensor(np.logical_or(term, trunc), dtype=torch.float32)
        rollout = (torch.stack(obs_buf), torch.stack(h_buf), torch.stack(start_buf))
        preacts.append(algo.rollout_preact(policy.agent, *rollout)[0][:, 0])
    return torch.stack(preacts, dim=1), config, policy.agent.actor_core


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories (PPO, with config.json and a model)")
    parser.add_argument("--trajectories", type=int, default=8)
    parser.add_argument("--steps", type=int, default=512, help="steps per trajectory")
    parser.add_argument("--window", type=int, default=16, help="the training windows' length (--seq-len)")
    parser.add_argument("--burn-in", type=int, nargs="+", default=[0, 2, 4, 8])
    args = parser.parse_args(argv)
    if args.steps % args.window or any(not 0 <= b < args.window for b in args.burn_in):
        parser.error("--window must divide --steps and every --burn-in lie in [0, window)")
    torch.set_num_threads(1)
    print("| run | long-run | " + " | ".join(f"window {args.window}, burn-in {b}" for b in args.burn_in) + " |")
    print("|---|---|" + "---|" * len(args.burn_in))
    for run_dir in args.runs:
        try:
            preact, config, core = record_preact(run_dir, args.trajectories, args.steps)
        except (OSError, ValueError, KeyError) as e:
            print(f"error: {run_dir}: {e}", file=sys.stderr)
            return 1
        W, dt, cell = core.W.detach().double(), config["dt"], config["cell"]
        preact = preact.double()
        long_run = crit_core.lyapunov_estimate(W, preact, dt, cell).item()
        T, B, N = preact.shape
        L = args.window
        windows = preact.reshape(T // L, L, B, N).transpose(0, 1).reshape(L, -1, N)
        short = [crit_core.lyapunov_estimate(W, windows, dt, cell, burn_in=b).item() for b in args.burn_in]
        name = os.path.basename(run_dir.rstrip("/"))
        print(f"| `{name}` | {long_run:+.4f} | " + " | ".join(f"{v:+.4f}" for v in short) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
