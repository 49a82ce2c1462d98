"""Does a saved PPO agent's core carry what a masked task hides? A linear probe.

    python benchmarks/tables/memory_probe.py RUN_DIR... [--steps 4000] [--seed 0]

On a positions-only task (cleancrit/<Task>-P-v5) a policy that needs the joint velocities must
infer them from the history of positions; on a velocities-only one (-V), the positions from the
history of velocities. Per run: play ``--steps`` deterministic steps of the saved agent
(cleancrit.evaluate's env: the run's settings, its observation statistics frozen), keeping what
the policy saw, the episode starts, and the entries of the full-state observation that the mask
dropped (``cleancrit.pomdp.MaskObservation``'s input, so clipped as the full-state task clips
them). Then fit ridge regressions from four inputs to the hidden entries on the first 70% of the
steps and report the held-out R^2 on the rest (the mean over the hidden entries, each
standardised on the training part; the ridge weight picked on the last fifth of the training
part):

- ``obs``: the current observation alone, linearly (what it says by itself of the hidden ones);
- ``obs + previous``: the current and the previous observation (on a -P task a finite
  difference: what one step of memory gives);
- ``heads' input, no memory``: what the actor's heads read, with the core's state reset at every
  step (the same nonlinear features of the current observation, without the history);
- ``heads' input``: what the heads read as the policy plays it (with the history).

``heads' input`` well above ``no memory`` means the core's state carries what is hidden; level
with it means the policy acts on the current observation alone. For a ``--no-memory`` run the
two are the same by construction.
"""

import dataclasses
import os
import sys

import gymnasium as gym
import numpy as np
import torch
import tyro

from cleancrit import evaluate
from cleancrit.pomdp import MaskObservation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from policy_step import measure_each, record  # noqa: E402

RIDGE = (1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0)
"""Ridge weights tried (on standardised inputs)"""


@dataclasses.dataclass
class Args:
    run_dirs: tyro.conf.Positional[tuple[str, ...]]
    """PPO run directories on masked tasks (a checkpoint or model.pt in each)"""
    steps: int = 4000
    """deterministic steps to play"""
    seed: int = 0
    """the env's reset seed"""


def hidden_entries(env: gym.Env):
    """A function returning the full-state observation's entries that the env's mask last
    dropped; ValueError if the env has no MaskObservation."""
    while not isinstance(env, MaskObservation):
        if not isinstance(env, gym.Wrapper):
            raise ValueError("not a masked task (cleancrit/<Task>-P-v5 or -V-v5): nothing is hidden")
        env = env.env
    mask, dropped = env, np.setdiff1d(np.arange(env.env.observation_space.shape[0]), env.kept)
    keep_last = mask.observation

    def observation(full):  # the wrapper's own step and reset call it with the full observation
        mask.last_full = np.array(full)
        return keep_last(full)

    mask.observation = observation
    return lambda: mask.last_full[dropped]


def heads_input(agent, observations, starts) -> np.ndarray:
    """What the actor's heads read at each step [T, N], the core run over the whole record."""
    with torch.no_grad():
        x = agent.encoder(observations[:, None])
        s, _ = agent.features(agent.actor_core, x, torch.zeros(1, agent.actor_core.hidden_size), starts[:, None])
    return s[:, 0].numpy()


def ridge_r2(x: np.ndarray, y: np.ndarray, train: float = 0.7) -> float:
    """Held-out R^2 (mean over y's columns) of a ridge regression of y on x, fitted on the first
    ``train`` share of the rows, its weight picked on the last fifth of those."""
    n_train = int(len(x) * train)
    n_fit = int(n_train * 0.8)

    def fit_score(fit: slice, test: slice, alpha: float) -> float:
        mx, sx = x[fit].mean(0), x[fit].std(0) + 1e-8
        my, sy = y[fit].mean(0), y[fit].std(0) + 1e-8
        a, b = (x[fit] - mx) / sx, (y[fit] - my) / sy
        w = np.linalg.solve(a.T @ a + alpha * np.eye(a.shape[1]), a.T @ b)
        pred, truth = (x[test] - mx) / sx @ w, (y[test] - my) / sy
        return float(np.mean(1 - ((truth - pred) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0)))

    best = max(RIDGE, key=lambda alpha: fit_score(slice(0, n_fit), slice(n_fit, n_train), alpha))
    return fit_score(slice(0, n_train), slice(n_train, None), best)


def probe(observations, starts, hidden, with_memory, no_memory) -> dict[str, float]:
    """The four held-out R^2 (module docstring) from a record and its two feature sets."""
    obs = observations.numpy()
    previous = np.concatenate([obs[:1] * 0, obs[:-1]]) * (1 - starts.numpy()[:, None])  # zero at a start
    inputs = {
        "obs": obs,
        "obs + previous": np.concatenate([obs, previous], 1),
        "heads' input, no memory": no_memory,
        "heads' input": with_memory,
    }
    return {name: ridge_r2(x, hidden) for name, x in inputs.items()}


def measure(run_dir: str, args: Args) -> tuple[str, int, dict[str, float]]:
    """(run name, episodes begun in the record, probe) for one run directory; ValueError or
    OSError if it is not a PPO run on a masked task."""
    with evaluate.opened_run(run_dir, args.seed, algo="ppo") as (_, _, envs, policy):
        hidden_now = hidden_entries(envs.unwrapped.envs[0])
        observations, starts, _, hidden = record(policy, envs, args.steps, args.seed, read=hidden_now)
    agent = policy.agent
    played = starts if policy.memory else torch.ones_like(starts)
    features = heads_input(agent, observations, played), heads_input(agent, observations, torch.ones_like(starts))
    r2 = probe(observations, starts, hidden, *features)
    return os.path.basename(os.path.normpath(run_dir)), int(starts.sum()), r2


def main(args: Args) -> int:
    if args.steps < 100:
        print(
            f"error: --steps must be at least 100 (the probes hold out 30% of them), got {args.steps}", file=sys.stderr
        )
        return 2
    rows, failed = measure_each(measure, args)
    if not rows:
        return 1
    names = list(rows[0][2])
    print("| run | episodes | " + " | ".join(f"R^2 of the hidden entries from {n}" for n in names) + " |")
    print("|---|---|" + "---|" * len(names))
    for run, episodes, r2 in rows:
        print(f"| {run} | {episodes} | " + " | ".join(f"{r2[k]:.2f}" for k in names) + " |")
    return int(failed)


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
