"""How far one Adam step through each weight group can move a saved PPO agent's policy.

    python benchmarks/tables/policy_step.py RUN_DIR... [--steps 512] [--seed 0]

Adam moves each weight by about its rate per step whatever the gradient's size, so how far a
step moves the policy grows with how many weights feed each output: a group's reach is a
matter of its width as much as of its rate. Per run: play ``--steps`` deterministic steps of the
saved agent (cleancrit.evaluate's env: the run's settings, its observation statistics frozen),
keeping the observations, episode starts and the actor core's states. Then, for each group
(the core's input weights and bias, its recurrent W, the actor head), take the step
``rate * sign(gradient)`` of a random objective sum(u * mean action), u standard normal per sample
and action, each weight at the rate the run's optimiser gives it (algos/ppo_crit.py's
make_optimizer, not annealed), and report the mean over samples of the Gaussian KL between
the policy before and after (the std unchanged). The actions are recomputed as the training
replays them: chunks of --seq-len steps from the stored states.
"""

import dataclasses
import os
import sys

import numpy as np
import torch
import tyro

from cleancrit import evaluate

ppo = evaluate.import_algo("ppo")


@dataclasses.dataclass
class Args:
    run_dirs: tyro.conf.Positional[tuple[str, ...]]
    """PPO run directories (a checkpoint or model.pt in each)"""
    steps: int = 512
    """deterministic steps to play for the samples (rounded down to whole chunks)"""
    seed: int = 0
    """the env's reset seed and the random objective's"""


def record(policy, envs, steps: int, seed: int, read=None):
    """``steps`` deterministic steps: observations [T, obs], starts [T], states before each step
    [T, N], and, with ``read`` (a function of nothing), an array [T, ...] of what it returned
    when each observation was returned (SAME_STEP autoreset: the reset's); else None."""
    obs, _ = envs.reset(seed=seed)
    state, starts = policy.initial_state(1), torch.ones(1)
    observations, start_flags, states, reads = [], [], [], []
    for _ in range(steps):
        o = torch.as_tensor(obs, dtype=torch.float32)
        observations.append(o[0]), start_flags.append(starts[0]), states.append(state[0])
        if read is not None:
            reads.append(read())
        action, state = policy.act(o, state, starts)
        obs, _, term, trunc, _ = envs.step(action)
        starts = torch.as_tensor(np.logical_or(term, trunc), dtype=torch.float32)
    read_out = None if read is None else np.array(reads)
    return torch.stack(observations), torch.stack(start_flags), torch.stack(states), read_out


def group_steps(agent, args, observations, starts, states, seed: int) -> dict[str, float]:
    """Per weight group, the mean KL of one sign step at the group's rate (module docstring)."""
    L = args.seq_len
    T = len(observations) // L * L
    if T == 0:
        raise ValueError(f"need at least --seq-len ({L}) steps, got {len(observations)}")
    obs = observations[:T].reshape(T // L, L, *observations.shape[1:]).transpose(0, 1)  # [L, chunks, *obs]
    flags, h0 = starts[:T].reshape(T // L, L).T, states[:T:L]
    if not args.memory:  # every step starts from a zero state, as the policy plays it
        flags = torch.ones_like(flags)

    def mean_action():
        s, _ = agent.features(agent.actor_core, agent.encoder(obs), h0, flags)
        return agent.actor_head(s)

    core, head = agent.actor_core, agent.actor_head
    groups = {
        "input weights and bias": [core.weight_ih, core.bias],
        "recurrent W": [core.weight_hh],
        "head weight and bias": [head.weight, head.bias],
    }
    rate = {p: g["lr"] for g in ppo.make_optimizer(agent, args).param_groups for p in g["params"]}
    sigma = agent.actor_logstd.exp().detach()
    with torch.no_grad():
        before = mean_action()
    u = torch.randn(before.shape, generator=torch.Generator().manual_seed(seed))
    out = {}
    for name, params in groups.items():
        agent.zero_grad()
        (mean_action() * u).sum().backward()
        saved = [p.detach().clone() for p in params]
        with torch.no_grad():
            for p in params:
                p.add_(rate[p] * p.grad.sign())
            after = mean_action()
            for p, s in zip(params, saved):
                p.copy_(s)
        out[name] = 0.5 * (((after - before) / sigma) ** 2).sum(-1).mean().item()
    return out


def measure(run_dir: str, args: Args) -> tuple:
    """(run name, N, mean std, group_steps) for one run directory; ValueError or OSError if it
    is not a PPO run with a Gaussian policy."""
    with evaluate.opened_run(run_dir, args.seed, algo="ppo") as (_, ckpt, envs, policy):
        agent = policy.agent
        if agent.discrete:
            raise ValueError("a discrete-action run (this table reads Gaussian policies)")
        run_args = ppo.cli.args_from_dict(ppo.Args, ppo.cli.saved_settings("ppo", ckpt["args"]))
        observations, starts, states, _ = record(policy, envs, args.steps, args.seed)
        steps = group_steps(agent, run_args, observations, starts, states, args.seed)
    name = os.path.basename(os.path.normpath(run_dir))
    return name, run_args.hidden_size, agent.actor_logstd.exp().mean().item(), steps


def measure_each(measure, args) -> tuple[list, bool]:
    """``measure(run_dir, args)`` for each of ``args.run_dirs``, one thread: (the rows of those
    that worked, whether any failed); a failure prints one line and the rest go on."""
    torch.set_num_threads(1)
    rows, failed = [], False
    for run_dir in args.run_dirs:
        try:
            rows.append(measure(run_dir, args))
        except (OSError, ValueError) as e:
            print(f"error: {run_dir}: {e}", file=sys.stderr)
            failed = True
    return rows, failed


def main(args: Args) -> int:
    rows, failed = measure_each(measure, args)
    if not rows:
        return 1
    names = list(rows[0][3])
    print("| run | N | mean std | " + " | ".join(f"KL of one step: {n}" for n in names) + " |")
    print("|---|---|---|" + "---|" * len(names))
    for run, n, sigma, steps in rows:
        print(f"| {run} | {n} | {sigma:.3f} | " + " | ".join(f"{steps[k]:.1e}" for k in names) + " |")
    return int(failed)


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
