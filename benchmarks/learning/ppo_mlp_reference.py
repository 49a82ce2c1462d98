"""A plain feed-forward PPO: the speed and learning yardstick for the recurrent PPO (no code
shared with algos/), on any Box-action task.

    python benchmarks/learning/ppo_mlp_reference.py --env-id HalfCheetah-v5 --seed 1 --total-timesteps 1000000

CleanRL's ppo_continuous_action.py settings: one env, 2048-step rollouts, two 64-unit tanh layers
for actor and critic, Adam 3e-4 annealed, 10 epochs of 32 minibatches, gamma 0.99, GAE lambda
0.95, clip 0.2, observation and reward normalisation, one thread. Episodes end on termination
or truncation (as CleanRL's). Prints steps, SPS and the mean of the last 20 episodic returns
after every update, and at the end the first step at which that mean reached --threshold.
Writes <runs-dir>/<env>__ppo_mlp_reference__<seed>__<time>/ with TensorBoard's charts/episodic_return,
charts/SPS and charts/train_time_s, config.json and done.json, so cleancrit.report and
benchmarks/tables/baselines.py read it beside the recurrent runs.
"""

import dataclasses
import json
import sys
import time
from collections import deque

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import tyro
from torch.distributions import Normal
from torch.utils.tensorboard import SummaryWriter

import cleancrit  # noqa: F401  (registers the cleancrit/ ids: the masked MuJoCo tasks)


@dataclasses.dataclass
class Args:
    env_id: str = "InvertedPendulum-v5"
    """a task with a Box action space"""
    seed: int = 1
    """seed of torch, numpy and the env"""
    total_timesteps: int = 100_000
    """env steps (whole 2048-step rollouts)"""
    threshold: float = 900.0
    """the score whose first step is printed at the end (mean of the last 20 episodes)"""
    exp_name: str = "ppo_mlp_reference"
    """the run's name between the env id and the seed"""
    runs_dir: str = "runs"
    """folder the run directory goes in"""


def layer(n_in, n_out, std=np.sqrt(2)):
    lin = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


def main(args: Args) -> int:
    torch.set_num_threads(1)
    steps, epochs, minibatches, gamma, lam, clip, lr = 2048, 10, 32, 0.99, 0.95, 0.2, 3e-4
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    try:
        env = gym.make(args.env_id)
    except gym.error.Error as e:
        print(f"ppo_mlp_reference: unknown env id {args.env_id!r}: {e}", file=sys.stderr)
        return 2
    if not isinstance(env.action_space, gym.spaces.Box):
        print(f"ppo_mlp_reference: {args.env_id} has no Box action space", file=sys.stderr)
        return 2
    env = gym.wrappers.RecordEpisodeStatistics(env)
    env = gym.wrappers.ClipAction(env)
    env = gym.wrappers.NormalizeObservation(env)
    env = gym.wrappers.TransformObservation(env, lambda o: np.clip(o, -10, 10), env.observation_space)
    env = gym.wrappers.NormalizeReward(env, gamma=gamma)
    env = gym.wrappers.TransformReward(env, lambda r: float(np.clip(r, -10, 10)))
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]

    run_dir = f"{args.runs_dir}/{args.env_id.replace('/', '-')}__{args.exp_name}__{args.seed}__{int(time.time())}"
    writer = SummaryWriter(run_dir)
    config = dataclasses.asdict(args) | {"algo": "ppo_mlp", "variant": "vanilla"}
    with open(f"{run_dir}/config.json", "w") as f:
        json.dump(config, f, indent=1)

    actor = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, act_dim, 0.01))
    critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0))
    logstd = nn.Parameter(torch.zeros(act_dim))
    params = list(actor.parameters()) + list(critic.parameters()) + [logstd]
    opt = torch.optim.Adam(params, lr=lr, eps=1e-5)

    buf_obs, buf_act = torch.zeros(steps, obs_dim), torch.zeros(steps, act_dim)
    buf_logp, buf_rew, buf_done, buf_val = (torch.zeros(steps) for _ in range(4))
    obs = torch.tensor(env.reset(seed=args.seed)[0], dtype=torch.float32)
    done, step, recent, reached, t0 = 0.0, 0, deque(maxlen=20), None, time.time()
    num_updates = args.total_timesteps // steps
    for update in range(num_updates):
        opt.param_groups[0]["lr"] = (1 - update / num_updates) * lr
        for t in range(steps):
            step += 1
            buf_obs[t], buf_done[t] = obs, done
            with torch.no_grad():
                dist = Normal(actor(obs), logstd.exp())
                action = dist.sample()
                buf_logp[t], buf_val[t] = dist.log_prob(action).sum(), critic(obs)[0]
            buf_act[t] = action
            o, r, term, trunc, info = env.step(action.numpy())
            buf_rew[t], done = r, float(term or trunc)
            if term or trunc:
                recent.append(float(info["episode"]["r"]))
                writer.add_scalar("charts/episodic_return", recent[-1], step)
                writer.add_scalar("charts/episodic_length", float(info["episode"]["l"]), step)
                if reached is None and len(recent) == 20 and np.mean(recent) >= args.threshold:
                    reached = step
                o, _ = env.reset()
            obs = torch.tensor(o, dtype=torch.float32)
        with torch.no_grad():  # GAE; buf_done[t] marks that step t began a new episode
            next_val, adv, last = critic(obs)[0], torch.zeros(steps), 0.0
            for t in reversed(range(steps)):
                nonterminal = 1.0 - (done if t == steps - 1 else buf_done[t + 1])
                value_next = next_val if t == steps - 1 else buf_val[t + 1]
                delta = buf_rew[t] + gamma * value_next * nonterminal - buf_val[t]
                adv[t] = last = delta + gamma * lam * nonterminal * last
            ret = adv + buf_val
        clipfracs = []
        for _ in range(epochs):
            for mb in torch.randperm(steps).split(steps // minibatches):
                dist = Normal(actor(buf_obs[mb]), logstd.exp())
                logratio = dist.log_prob(buf_act[mb]).sum(-1) - buf_logp[mb]
                ratio = logratio.exp()
                with torch.no_grad():  # as algos/ppo_crit.py logs them: the last minibatch's KL, all clip fractions
                    approx_kl = ((ratio - 1) - logratio).mean().item()
                    clipfracs.append(((ratio - 1.0).abs() > clip).float().mean().item())
                a = (adv[mb] - adv[mb].mean()) / (adv[mb].std() + 1e-8)
                pg = torch.max(-a * ratio, -a * ratio.clamp(1 - clip, 1 + clip)).mean()
                v = critic(buf_obs[mb]).squeeze(-1)
                v_clipped = buf_val[mb] + (v - buf_val[mb]).clamp(-clip, clip)
                v_loss = 0.5 * torch.max((v - ret[mb]) ** 2, (v_clipped - ret[mb]) ** 2).mean()
                opt.zero_grad()
                (pg + 0.5 * v_loss).backward()
                nn.utils.clip_grad_norm_(params, 0.5)
                opt.step()
        writer.add_scalar("losses/approx_kl", approx_kl, step)
        writer.add_scalar("losses/clipfrac", np.mean(clipfracs), step)
        # the policy's entropy (its std is state-independent), as the recurrent scripts' losses/entropy
        writer.add_scalar("losses/entropy", Normal(torch.zeros(act_dim), logstd.exp()).entropy().sum().item(), step)
        elapsed = time.time() - t0
        writer.add_scalar("charts/SPS", int(step / elapsed), step)
        writer.add_scalar("charts/train_time_s", elapsed, step)
        mean = f"{np.mean(recent):.1f}" if recent else "n/a"
        print(f"step {step} | SPS {int(step / elapsed)} | return(last 20) {mean}", flush=True)
    writer.close()
    with open(f"{run_dir}/done.json", "w") as f:
        json.dump({"global_step": step, "wall_time_s": time.time() - t0}, f)
    print(f"steps to a mean-20 return of {args.threshold:g}: {reached if reached is not None else 'not reached'}")
    print(f"wrote {run_dir}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
