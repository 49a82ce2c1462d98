"""Plain feed-forward TD3 and SAC: the yardsticks for the recurrent off-policy agents (no code
shared with algos/), on any Box-action task.

    python benchmarks/learning/offpolicy_mlp_reference.py --algo td3 --env-id HalfCheetah-v5 --total-timesteps 300000
    python benchmarks/learning/offpolicy_mlp_reference.py --algo sac --env-id cleancrit/HalfCheetah-P-v5

CleanRL's td3_continuous_action.py / sac_continuous_action.py settings: two 256-unit ReLU layers
per network, batch 256, gamma 0.99, tau 0.005, 5,000 uniformly random warm-up steps, one update
per env step, one thread. TD3 (Fujimoto et al. 2018): Adam 3e-4, exploration noise 0.1, target
smoothing 0.2 clipped at 0.5, the actor and the targets every 2nd update. SAC (Haarnoja et al.
2018): a tanh-squashed Gaussian with log std in [-5, 2], Adam 3e-4 for the actor and 1e-3 for
the critics, the entropy temperature tuned to a target entropy of -dim(A), two actor updates
every 2nd step. No recurrence and no replay windows: what these cannot reach, the recurrent
agents are not to blame for. Prints the mean of the last 20 episodic returns every 1,000 steps and at the end.
Writes <runs-dir>/<env>__<algo>_mlp_reference__<seed>__<time>/ with TensorBoard's
charts/episodic_return, charts/episodic_length, charts/SPS and charts/train_time_s, config.json
and done.json, so cleancrit.report reads it beside the recurrent runs.
"""

import copy
import dataclasses
import json
import sys
import time
from collections import deque
from typing import Literal

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import tyro
from torch.utils.tensorboard import SummaryWriter

import cleancrit  # noqa: F401  (registers the cleancrit/ ids: the masked MuJoCo tasks)


@dataclasses.dataclass
class Args:
    algo: Literal["td3", "sac"] = "td3"
    """which agent"""
    env_id: str = "InvertedPendulum-v5"
    """a task with a Box action space"""
    seed: int = 1
    """seed of torch, numpy and the env"""
    total_timesteps: int = 30_000
    """env steps"""
    hidden: int = 256
    """units in each of the two hidden layers of every network"""
    learning_starts: int = 5000
    """uniformly random actions, and no updates, before this step"""
    runs_dir: str = "runs"
    """folder the run directory goes in"""


def mlp(n_in, n_out, hidden):
    return nn.Sequential(
        nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, n_out)
    )


class SquashedGaussian(nn.Module):
    """SAC's actor: a Gaussian in R^d, tanh-squashed into the action bounds."""

    def __init__(self, obs_dim, act_dim, hidden, scale):
        super().__init__()
        self.body, self.scale = mlp(obs_dim, 2 * act_dim, hidden), scale

    def forward(self, o):
        """(a sampled action, its log-probability, the deterministic action)."""
        mean, log_std = self.body(o).chunk(2, -1)
        log_std = -5 + 3.5 * (torch.tanh(log_std) + 1)  # into [-5, 2], as CleanRL's
        u = mean + log_std.exp() * torch.randn_like(mean)
        a = torch.tanh(u)
        # log N(u) minus the log-Jacobian of a = scale * tanh(u)
        logp = (-0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        logp = logp - torch.log(self.scale * (1 - a.pow(2)) + 1e-6).sum(-1)
        return a * self.scale, logp, torch.tanh(mean) * self.scale


def soft_update(pairs, tau=0.005):
    with torch.no_grad():
        for net, tgt in pairs:
            for p, tp in zip(net.parameters(), tgt.parameters()):
                tp.lerp_(p, tau)


def main(args: Args) -> int:
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    try:
        env = gym.make(args.env_id)
    except gym.error.Error as e:
        print(f"offpolicy_mlp_reference: unknown env id {args.env_id!r}: {e}", file=sys.stderr)
        return 2
    if not isinstance(env.action_space, gym.spaces.Box):
        print(f"offpolicy_mlp_reference: {args.env_id} has no Box action space", file=sys.stderr)
        return 2
    if args.total_timesteps < 1 or args.hidden < 1 or args.learning_starts < 1:
        print(
            "offpolicy_mlp_reference: --total-timesteps, --hidden and --learning-starts must be >= 1", file=sys.stderr
        )
        return 2
    env = gym.wrappers.RecordEpisodeStatistics(env)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    env.action_space.seed(args.seed)  # the warm-up actions
    scale = float(env.action_space.high[0])
    if not (np.allclose(env.action_space.high, scale) and np.allclose(env.action_space.low, -scale)):
        print(f"offpolicy_mlp_reference: {args.env_id}'s action bounds are not one symmetric [-c, c]", file=sys.stderr)
        return 2

    exp_name = f"{args.algo}_mlp_reference"
    run_dir = f"{args.runs_dir}/{args.env_id.replace('/', '-')}__{exp_name}__{args.seed}__{int(time.time())}"
    writer = SummaryWriter(run_dir)
    with open(f"{run_dir}/config.json", "w") as f:
        config = dataclasses.asdict(args) | {"algo": f"{args.algo}_mlp", "exp_name": exp_name, "variant": "vanilla"}
        json.dump(config, f, indent=1)  # algo td3_mlp / sac_mlp: cleancrit.report groups it apart from td3 / sac

    h = args.hidden
    if args.algo == "td3":  # the actor, then the critics: the order of torch's draws behind results/offpolicy.md
        actor = mlp(obs_dim, act_dim, h)
    else:
        actor = SquashedGaussian(obs_dim, act_dim, h, scale)
        log_alpha = torch.zeros(1, requires_grad=True)
        alpha_opt = torch.optim.Adam([log_alpha], 1e-3)
    q1, q2 = mlp(obs_dim + act_dim, 1, h), mlp(obs_dim + act_dim, 1, h)
    q1_t, q2_t = copy.deepcopy(q1), copy.deepcopy(q2)
    actor_t = copy.deepcopy(actor) if args.algo == "td3" else None  # SAC's targets are the critics' alone
    actor_opt = torch.optim.Adam(actor.parameters(), 3e-4)
    q_opt = torch.optim.Adam(list(q1.parameters()) + list(q2.parameters()), 3e-4 if args.algo == "td3" else 1e-3)

    def act(o):  # the behaviour action after warm-up
        with torch.no_grad():
            o = torch.as_tensor(o, dtype=torch.float32)
            if args.algo == "sac":
                return actor(o)[0].numpy()
            a = torch.tanh(actor(o)).numpy() * scale
        return np.clip(a + np.random.normal(0, 0.1 * scale, act_dim), -scale, scale).astype(np.float32)

    replay = np.zeros((args.total_timesteps, 2 * obs_dim + act_dim + 2), np.float32)  # obs, a, r, term, next obs
    n = 0
    obs, _ = env.reset(seed=args.seed)
    returns = deque(maxlen=20)
    t0 = time.time()
    for step in range(1, args.total_timesteps + 1):
        a = env.action_space.sample() if step < args.learning_starts else act(obs)
        next_obs, r, term, trunc, info = env.step(a)
        replay[n] = np.concatenate([obs, a, [r, float(term)], next_obs])  # the true next obs, also on a done
        n += 1
        obs = next_obs
        if term or trunc:
            returns.append(float(info["episode"]["r"]))
            writer.add_scalar("charts/episodic_return", returns[-1], step)
            writer.add_scalar("charts/episodic_length", float(info["episode"]["l"]), step)
            obs, _ = env.reset()
        if step >= args.learning_starts:
            b = torch.as_tensor(replay[np.random.randint(0, n, 256)])
            o, a_b = b[:, :obs_dim], b[:, obs_dim : obs_dim + act_dim]
            rew, done, o2 = b[:, obs_dim + act_dim], b[:, obs_dim + act_dim + 1], b[:, obs_dim + act_dim + 2 :]
            with torch.no_grad():
                if args.algo == "td3":
                    noise = (torch.randn_like(a_b) * 0.2).clamp(-0.5, 0.5) * scale
                    a2 = (torch.tanh(actor_t(o2)) * scale + noise).clamp(-scale, scale)
                    bonus = 0.0
                else:
                    a2, logp2, _ = actor(o2)
                    bonus = -log_alpha.exp() * logp2
                x2 = torch.cat([o2, a2], 1)
                target = rew + 0.99 * (1 - done) * (torch.min(q1_t(x2), q2_t(x2)).squeeze(-1) + bonus)
            x = torch.cat([o, a_b], 1)
            q_loss = ((q1(x).squeeze(-1) - target) ** 2).mean() + ((q2(x).squeeze(-1) - target) ** 2).mean()
            q_opt.zero_grad()
            q_loss.backward()
            q_opt.step()
            if step % 2 == 0:
                if args.algo == "td3":
                    actor_loss = -q1(torch.cat([o, torch.tanh(actor(o)) * scale], 1)).mean()
                    actor_opt.zero_grad()
                    actor_loss.backward()
                    actor_opt.step()
                    soft_update(((actor, actor_t), (q1, q1_t), (q2, q2_t)))
                else:
                    for _ in range(2):  # CleanRL's: the delayed updates made up for
                        a_pi, logp, _ = actor(o)
                        x_pi = torch.cat([o, a_pi], 1)
                        actor_loss = (
                            log_alpha.exp().detach() * logp - torch.min(q1(x_pi), q2(x_pi)).squeeze(-1)
                        ).mean()
                        actor_opt.zero_grad()
                        actor_loss.backward()
                        actor_opt.step()
                        alpha_loss = -(log_alpha.exp() * (logp.detach() - act_dim)).mean()
                        alpha_opt.zero_grad()
                        alpha_loss.backward()
                        alpha_opt.step()
            if args.algo == "sac":
                soft_update(((q1, q1_t), (q2, q2_t)))
        if step % 1000 == 0 or step == args.total_timesteps:
            elapsed = time.time() - t0
            writer.add_scalar("charts/SPS", int(step / elapsed), step)
            writer.add_scalar("charts/train_time_s", elapsed, step)
            mean = f"{np.mean(returns):.1f}" if returns else "n/a"
            print(f"step {step} | SPS {int(step / elapsed)} | return(last 20) {mean}", flush=True)
    writer.close()
    with open(f"{run_dir}/done.json", "w") as f:
        json.dump({"global_step": args.total_timesteps, "wall_time_s": time.time() - t0}, f)
    print(f"wrote {run_dir}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
