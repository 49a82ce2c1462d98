"""A plain feed-forward TD3 on InvertedPendulum-v5: the yardstick for issue 4's criterion 1.

    python benchmarks/learning/td3_mlp_reference.py [seed] [total_steps] [hidden]

Fujimoto et al. (2018) as CleanRL sets it up: two 256-unit ReLU layers per network, Adam 3e-4,
batch 256, 5,000 random warm-up steps (as algos/td3_crit.py), exploration noise 0.1, target
smoothing 0.2 clipped at 0.5, actor and targets every 2nd update, tau 0.005, one thread. No
recurrence and no replay windows: what this cannot reach, the recurrent TD3 is not to blame for.
Prints the mean of the last 20 episodic returns every 1,000 steps.
"""

import copy
import sys
import time
from collections import deque

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

torch.set_num_threads(1)
seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
total = int(sys.argv[2]) if len(sys.argv) > 2 else 30000
hidden = int(sys.argv[3]) if len(sys.argv) > 3 else 256
torch.manual_seed(seed)
np.random.seed(seed)
env = gym.wrappers.RecordEpisodeStatistics(gym.make("InvertedPendulum-v5"))
obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
env.action_space.seed(seed)  # the warm-up actions
scale = float(env.action_space.high[0])


def mlp(n_in, n_out):
    return nn.Sequential(
        nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, n_out)
    )


def policy(net, o):
    return torch.tanh(net(o)) * scale


actor, q1, q2 = mlp(obs_dim, act_dim), mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
actor_t, q1_t, q2_t = copy.deepcopy(actor), copy.deepcopy(q1), copy.deepcopy(q2)
actor_opt = torch.optim.Adam(actor.parameters(), 3e-4)
q_opt = torch.optim.Adam(list(q1.parameters()) + list(q2.parameters()), 3e-4)
replay = np.zeros((total, 2 * obs_dim + act_dim + 2), np.float32)  # obs, action, reward, term, next obs
n = 0
obs, _ = env.reset(seed=seed)
returns = deque(maxlen=20)
t0 = time.time()
for step in range(1, total + 1):
    if step < 5000:
        a = env.action_space.sample()
    else:
        with torch.no_grad():
            a = policy(actor, torch.as_tensor(obs, dtype=torch.float32)).numpy()
        a = np.clip(a + np.random.normal(0, 0.1 * scale, act_dim), -scale, scale).astype(np.float32)
    next_obs, r, term, trunc, info = env.step(a)
    replay[n] = np.concatenate([obs, a, [r, float(term)], next_obs])  # true next obs, also on a done
    n += 1
    obs = next_obs
    if term or trunc:
        returns.append(info["episode"]["r"])
        obs, _ = env.reset()
    if step >= 5000:
        b = torch.as_tensor(replay[np.random.randint(0, n, 256)])
        o, act = b[:, :obs_dim], b[:, obs_dim : obs_dim + act_dim]
        rew, done, o2 = b[:, obs_dim + act_dim], b[:, obs_dim + act_dim + 1], b[:, obs_dim + act_dim + 2 :]
        with torch.no_grad():
            noise = (torch.randn_like(act) * 0.2).clamp(-0.5, 0.5) * scale
            x2 = torch.cat([o2, (policy(actor_t, o2) + noise).clamp(-scale, scale)], 1)
            target = rew + 0.99 * (1 - done) * torch.min(q1_t(x2), q2_t(x2)).squeeze(-1)
        x = torch.cat([o, act], 1)
        q_loss = ((q1(x).squeeze(-1) - target) ** 2).mean() + ((q2(x).squeeze(-1) - target) ** 2).mean()
        q_opt.zero_grad()
        q_loss.backward()
        q_opt.step()
        if step % 2 == 0:
            actor_loss = -q1(torch.cat([o, policy(actor, o)], 1)).mean()
            actor_opt.zero_grad()
            actor_loss.backward()
            actor_opt.step()
            with torch.no_grad():
                for net, tgt in ((actor, actor_t), (q1, q1_t), (q2, q2_t)):
                    for p, tp in zip(net.parameters(), tgt.parameters()):
                        tp.lerp_(p, 0.005)
    if step % 1000 == 0:
        mean = np.mean(returns) if returns else float("nan")
        print(f"step {step} return(last20) {mean:.1f} sps {step / (time.time() - t0):.0f}", flush=True)
