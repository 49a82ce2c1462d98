"""Recurrent PPO with the criticality regularizer (the paper's Algorithm 1), CleanRL style.

    python algos/ppo_crit.py --crit                  # motif + criticality regularizer
    python algos/ppo_crit.py                         # vanilla: same net, same crit/ diagnostics
    python algos/ppo_crit.py --crit --lambda-crit 0  # motif-only ablation
    python algos/ppo_crit.py --preset paper --crit   # the paper's Section 5.1 settings
    python algos/ppo_crit.py --resume runs/<run_name> # continue a stopped run from its checkpoint

The actor owns the recurrent core (crit_core.ResidualRNN), the only one regularized. The critic
is by default a feed-forward net on the current observation (--critic-cell mlp); --critic-cell
tanh or residual gives it a recurrent core of its own. Training is truncated backprop through
time over chunks of ``seq_len`` steps, starting from the hidden states stored during the rollout
and zeroing the state wherever an episode starts inside a chunk.

Checkpoints (cleancrit/run.py): runs/<run_name>/checkpoint.pt every --checkpoint-every
updates and at the end, with the networks, optimisers, normalisation statistics, RNG states and
counters. SIGTERM/SIGINT stop at the next update boundary with a checkpoint (exit code 143/130);
--resume re-creates and resets the envs (in-flight episodes restart) and continues the same
TensorBoard series. ``load_policy`` is the contract of ``python -m cleancrit.evaluate``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import tyro
from torch.distributions import Categorical, Normal

import crit_core
from cleancrit import cli, diagnostics
from cleancrit.envs import training_envs
from cleancrit.plots import log_motif_scatter
from cleancrit.run import Run, check_finite


@dataclass
class Args:
    exp_name: str = ""
    """experiment name; default 'ppo_<variant>' (vanilla, motif, criticality, motif+criticality,
    with the init appended when it is not 'default')"""
    seed: int = 1
    """seed of the experiment"""
    torch_deterministic: bool = True
    """sets torch.backends.cudnn.deterministic"""
    cuda: bool = True
    """use CUDA when it is available"""
    threads: int = 1
    """torch CPU threads; 1 is fastest when several runs share a machine"""
    capture_video: bool = False
    """record videos of the first env to runs/<run_name>/videos"""
    save_model: bool = True
    """save model.pt (weights, config, observation statistics) under runs/<run_name>"""
    checkpoint_every: int = 10
    """write runs/<run_name>/checkpoint.pt every this many updates (0: only at the end and on
    SIGTERM/SIGINT); the one before is kept as checkpoint.prev.pt"""
    resume: str | None = None
    """continue runs/<run_name> from its checkpoint with its saved settings; of the other flags
    only --total-timesteps (a larger one extends the run; the lr annealing then follows the new
    total), --checkpoint-every, --diag-every, --threads, --cuda and --save-model may be given"""
    preset: str = "default"
    """'default' or 'paper': the paper's Section 5.1 settings (lr 3e-5, 2048-step rollout from
    one env, 1 epoch, minibatch 64, gamma 0.98, GAE lambda 0.98, episode limit 10,000) and its
    core and regularizer (PyTorch's RNN init for W and U, no self-weight override, dt = 1,
    Eq. 18 read literally, applied on every minibatch); flags given on the command line still
    override it"""

    # Algorithm
    env_id: str = "InvertedPendulum-v5"
    """the id of the environment"""
    total_timesteps: int = 300_000
    """total environment steps"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    recurrent_lr_scale: float = 0.1
    """the learning rate of the cores' recurrent weights W, as a multiple of --learning-rate
    (Adam moves each weight by about the rate per step, and W has N inputs per unit)"""
    head_lr_scale: float = 1.0
    """the learning rate of the actor's head (it reads the core's N units), as a multiple of
    --learning-rate"""
    num_envs: int = 8
    """parallel environments"""
    num_steps: int = 256
    """steps per environment per rollout"""
    seq_len: int = 16
    """truncated-BPTT chunk length (must divide num_steps)"""
    anneal_lr: bool = True
    """linearly anneal the learning rate to 0"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    num_minibatches: int = 16
    """minibatches per epoch (16: 8 sequences of 16 steps each); why 16: docs/GUIDE.md"""
    update_epochs: int = 10
    """epochs over each rollout"""
    norm_adv: bool = True
    """normalise advantages per minibatch"""
    clip_coef: float = 0.2
    """PPO surrogate clipping coefficient"""
    clip_vloss: bool = True
    """clip the value loss as in PPO's reference implementation"""
    ent_coef: float = 0.0
    """entropy bonus coefficient"""
    vf_coef: float = 0.5
    """value loss coefficient"""
    max_grad_norm: float = 0.5
    """gradient clipping norm"""
    target_kl: float | None = None
    """stop the update's epochs early above this approximate KL"""
    max_episode_steps: int | None = None
    """override the env's episode limit (the paper uses 10,000)"""
    flicker_p: float = 0.0
    """POMDP: probability that a whole observation is zeroed (flickering)"""
    obs_noise_std: float = 0.0
    """POMDP: std of Gaussian noise added to every observation entry"""
    sensor_dropout_p: float = 0.0
    """POMDP: probability that each observation entry is zeroed"""

    # Recurrent core
    hidden_size: int = 512
    """N, the number of recurrent units of the actor's (regularized) core"""
    critic_hidden_size: int | None = 128
    """units of each layer of the 'mlp' critic, or of a recurrent critic's core (None: same as
    hidden_size)"""
    critic_cell: Literal["residual", "tanh", "mlp"] = "mlp"
    """the critic: 'mlp', two tanh layers on the current observation (no memory), or a recurrent
    core of its own, 'tanh' or 'residual'; never regularized"""
    dt: float = 1.0
    """Euler step of the residual core"""
    init: Literal["default", "meanfield", "esn"] = "default"
    """core init: PyTorch default, mean-field N(0, 1/N), or a frozen echo state network"""
    cell: Literal["residual", "tanh"] = "residual"
    """'residual' (the paper's) or a plain tanh RNN for comparison"""
    self_weight: float | None = -1.0
    """W's diagonal w_ii of every residual core at the start (None: the init's); Theorem 2
    assumes w_ii < 0. Plain tanh cores keep the init's diagonal"""
    readout: Literal["state", "update", "tanh"] = "tanh"
    """what the heads read: tanh(h[t]), the state h[t] itself, or the bounded update
    tanh(W h + U x + b). A residual state settles linear in the observation (docs/METHOD.md §1),
    so a linear head on it is close to a linear policy; tanh(h) is a one-layer tanh network's view"""
    input_init: Literal["fan_in", "rnn"] = "fan_in"
    """the cores' input weights U: 'fan_in' U(-1/sqrt(obs dim), +) as nn.Linear's, or 'rnn',
    PyTorch's RNN init U(-1/sqrt(N), +) (the paper's)"""
    memory: bool = True
    """--no-memory resets the hidden state every step (recurrence cut off, for ablations)"""

    # Criticality regularizer (crit_core.CritConfig): --crit, --lambda-motif, ...
    reg: tyro.conf.OmitArgPrefixes[crit_core.CritConfig] = field(
        default_factory=lambda: crit_core.CritConfig(reg_every=40)
    )
    """criticality regularizer; reg_every counts minibatches"""
    diag_every: int = 10
    """full crit/ diagnostics (spectra, Lyapunov exponent) every this many updates"""


MAY_CHANGE_ON_RESUME = ("total_timesteps", "checkpoint_every", "diag_every", "threads", "cuda", "save_model")
PRESETS = {
    "paper": dict(
        learning_rate=3e-5,
        recurrent_lr_scale=1.0,
        num_envs=1,
        num_steps=2048,
        update_epochs=1,
        num_minibatches=32,
        gamma=0.98,
        gae_lambda=0.98,
        clip_coef=0.2,
        max_episode_steps=10_000,
        readout="state",
        **crit_core.PAPER_CORE,
        reg=crit_core.CritConfig(**crit_core.PAPER_REG),
    )
}


def parse_args() -> tuple[Args, dict | None]:
    """The flags, and the checkpoint to resume from (None for a new run). On --resume the saved
    settings are the defaults and explicit flags may only change MAY_CHANGE_ON_RESUME."""
    return cli.parse_cli(Args, "ppo", MAY_CHANGE_ON_RESUME, PRESETS)


def validate(args: Args) -> None:
    """One clear message for settings that cannot run, before anything is built."""
    positive = tuple(
        "total_timesteps learning_rate num_envs num_steps seq_len num_minibatches update_epochs "
        "hidden_size dt diag_every threads clip_coef max_grad_norm critic_hidden_size max_episode_steps "
        "target_kl recurrent_lr_scale head_lr_scale".split()
    )
    cli.check_run_args(args, positive, ("learning_rate",), unit_interval=("gamma", "gae_lambda"))
    if args.num_steps % args.seq_len:
        raise ValueError(f"--seq-len {args.seq_len} must divide --num-steps {args.num_steps}")
    num_seqs = args.num_envs * args.num_steps // args.seq_len
    if args.num_minibatches > num_seqs:
        raise ValueError(
            f"--num-minibatches {args.num_minibatches} exceeds the {num_seqs} sequences "
            f"of length {args.seq_len} in a rollout"
        )


def layer_init(layer, std=np.sqrt(2), bias_const=0.0):
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Encoder(nn.Module):
    """Flattens vector observations; CleanRL's Nature CNN for image observations (Atari),
    applied per time step in front of the recurrent cores."""

    def __init__(self, obs_shape):
        super().__init__()
        self.image = len(obs_shape) >= 2
        if not self.image:
            self.out_dim = int(np.prod(obs_shape))
            return
        channels = 1 if len(obs_shape) == 2 else obs_shape[-1]
        self.cnn = nn.Sequential(
            layer_init(nn.Conv2d(channels, 32, 8, stride=4)),
            nn.ReLU(),
            layer_init(nn.Conv2d(32, 64, 4, stride=2)),
            nn.ReLU(),
            layer_init(nn.Conv2d(64, 64, 3, stride=1)),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            self.out_dim = self.cnn(torch.zeros(1, channels, *obs_shape[:2])).shape[1]

    def forward(self, obs):  # [T, B, *obs_shape] -> [T, B, out_dim]
        if not self.image:
            return obs.flatten(2)
        T, B = obs.shape[:2]
        x = obs.reshape(T * B, *obs.shape[2:]) / 255.0
        x = x.unsqueeze(1) if x.dim() == 3 else x.permute(0, 3, 1, 2)
        return self.cnn(x).reshape(T, B, -1)


def core_settings(args: Args, cell: str) -> dict:
    """A core's init settings; the self-weight goes to residual cells only (see --self-weight)."""
    return dict(
        dt=args.dt,
        init=args.init,
        input_init=args.input_init,
        self_weight=args.self_weight if cell == "residual" else None,
    )


class FeedForwardCritic(nn.Module):
    """``--critic-cell mlp``: a critic without memory, two tanh layers on the current encoded
    observation (as CleanRL's MLP PPO). The state it carries is empty ([B, 0]), so the rollout
    and the BPTT chunks store it as they store a core's."""

    hidden_size = 0  # the size of the carried state

    def __init__(self, input_size: int, width: int):
        super().__init__()
        self.net = nn.Sequential(
            layer_init(nn.Linear(input_size, width)), nn.Tanh(), layer_init(nn.Linear(width, width)), nn.Tanh()
        )

    def forward(self, x):
        return self.net(x)


class Agent(nn.Module):
    def __init__(self, obs_shape, action_space: gym.Space, args: Args):
        super().__init__()
        self.encoder = Encoder(obs_shape)  # shared by actor and critic
        critic_size = args.critic_hidden_size or args.hidden_size
        self.actor_core = crit_core.ResidualRNN(
            self.encoder.out_dim, args.hidden_size, cell=args.cell, **core_settings(args, args.cell)
        )  # the regularized core
        if args.critic_cell == "mlp":
            self.critic_core = FeedForwardCritic(self.encoder.out_dim, critic_size)
        else:
            self.critic_core = crit_core.ResidualRNN(
                self.encoder.out_dim, critic_size, cell=args.critic_cell, **core_settings(args, args.critic_cell)
            )
        self.discrete = isinstance(action_space, gym.spaces.Discrete)
        n_out = action_space.n if self.discrete else int(np.prod(action_space.shape))
        self.actor_head = layer_init(nn.Linear(args.hidden_size, n_out), std=0.01)
        if not self.discrete:
            self.actor_logstd = nn.Parameter(torch.zeros(1, n_out))
        self.critic_head = layer_init(nn.Linear(critic_size, 1), std=1.0)
        self.readout = args.readout

    def features(self, core, x, h, starts=None, with_trace=False):
        """Run one core over a sequence of encoded observations: (what the head reads, last
        state), and its trace (pre-activations, states each step started from) if asked."""
        update = self.readout == "update"  # the pre-activations only when the head reads them
        # (pre-activations with their gradient: the plain loop, not the fused one)
        out = core(x, h, starts, return_preact=update, return_trace=with_trace)
        states = torch.tanh(out.preact) if update else out.states
        if self.readout == "tanh":
            states = torch.tanh(states)
        return (states, out.last, out.trace) if with_trace else (states, out.last)

    def critic_features(self, x, h_c, starts=None):
        """The critic's features over a sequence of encoded observations and its last state."""
        if isinstance(self.critic_core, FeedForwardCritic):
            return self.critic_core(x), h_c
        return self.features(self.critic_core, x, h_c, starts)

    def run_cores(self, obs, h_a, h_c, starts, with_trace=False):
        """Encoder and both cores over a sequence: (actor features, critic features, last h_a,
        h_c, the actor core's trace if asked, else None)."""
        x = self.encoder(obs)
        actor = self.features(self.actor_core, x, h_a, starts, with_trace=with_trace)
        s_c, h_c = self.critic_features(x, h_c, starts)
        return actor[0], s_c, actor[1], h_c, actor[2] if with_trace else None

    def dist(self, actor_states):
        out = self.actor_head(actor_states)  # no argument checks: they cost a few ops per call,
        # and a non-finite state or loss stops the run before it could reach the head
        if self.discrete:
            return Categorical(logits=out, validate_args=False)
        return Normal(out, self.actor_logstd.expand_as(out).exp(), validate_args=False)

    def log_prob(self, dist, action):
        return dist.log_prob(action) if self.discrete else dist.log_prob(action).sum(-1)

    def entropy(self, dist):
        return dist.entropy() if self.discrete else dist.entropy().sum(-1)

    def value(self, critic_states):
        return self.critic_head(critic_states).squeeze(-1)

    @torch.no_grad()
    def value_of(self, obs, h_c, starts=None):
        """The value of one step's observations [E, *obs_shape] from the critic's states h_c."""
        s_c, _ = self.critic_features(self.encoder(obs[None]), h_c, None if starts is None else starts[None])
        return self.value(s_c[0])


@torch.no_grad()
def compute_gae(rewards, values, ends, next_value, gamma: float, gae_lambda: float):
    """Generalised advantage estimates and returns [T, E]; ends[t] = 1 where step t ended an
    episode, next_value the value of the observation after the rollout."""
    advantages = torch.zeros_like(rewards)
    lastgaelam = 0
    for t in reversed(range(len(rewards))):
        nextvalues = next_value if t == len(rewards) - 1 else values[t + 1]
        nonterminal = 1.0 - ends[t]
        delta = rewards[t] + gamma * nextvalues * nonterminal - values[t]
        advantages[t] = lastgaelam = delta + gamma * gae_lambda * nonterminal * lastgaelam
    return advantages, advantages + values


@torch.no_grad()
def rollout_preact(agent, obs, h_prev, starts):
    """The actor core's pre-activations along the rollout [T, E, N] and the states each step
    started from (zeroed at episode starts), recomputed from the stored states."""
    core = agent.actor_core
    h_prev = h_prev * (1.0 - starts).unsqueeze(-1)
    return agent.encoder(obs) @ core.weight_ih.T + core.bias + h_prev @ core.W.T, h_prev


def log_diagnostics(writer, agent, args, step, rollout=None):
    """Every diagnostic (docs/METHOD.md §5) of the actor's core under crit/ (vanilla runs too)."""
    core = agent.actor_core
    preact, hidden = rollout_preact(agent, *rollout) if rollout is not None else (None, None)
    return diagnostics.log_diagnostics(
        writer, core.W, args.reg, step, dt=args.dt, cell=args.cell, preact=preact, hidden=hidden
    )


class Policy:
    """The actor for cleancrit.evaluate: deterministic, the mean action (Box) or the argmax
    (Discrete); else sampled from the policy's distribution, as in training. The state is the
    actor core's hidden state."""

    def __init__(self, agent: Agent, args: Args, deterministic: bool = True):
        self.agent, self.memory, self.deterministic = agent, args.memory, deterministic

    def initial_state(self, num_envs: int) -> torch.Tensor:
        return torch.zeros(num_envs, self.agent.actor_core.hidden_size)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, state: torch.Tensor, starts: torch.Tensor):
        starts = starts if self.memory else torch.ones_like(starts)
        s_a, state = self.agent.features(self.agent.actor_core, self.agent.encoder(obs[None]), state, starts[None])
        if not self.deterministic:
            return self.agent.dist(s_a[0]).sample().numpy(), state
        out = self.agent.actor_head(s_a[0])
        return (out.argmax(-1) if self.agent.discrete else out).numpy(), state


def load_policy(checkpoint: dict, envs, deterministic: bool = True) -> Policy:
    """cleancrit.evaluate's contract: the agent of a checkpoint (or model.pt), on the CPU."""
    args = cli.args_from_dict(Args, cli.saved_settings("ppo", checkpoint["args"]))
    agent = Agent(envs.single_observation_space.shape, envs.single_action_space, args)
    agent.load_state_dict(checkpoint["models"]["agent"])
    return Policy(agent.eval(), args, deterministic)


def make_optimizer(agent: Agent, args: Args) -> torch.optim.Adam:
    """Adam on the agent's trainable weights; the cores' W at --recurrent-lr-scale and the
    actor head's weight at --head-lr-scale times the rate, each in a group of its own unless
    its scale is 1."""
    params = [p for p in agent.parameters() if p.requires_grad]
    recurrent = [p for n, p in agent.named_parameters() if n.endswith("weight_hh")]
    groups = [
        {"params": [p for p in ps if p.requires_grad], "lr": args.learning_rate * scale, "lr_scale": scale}
        for ps, scale in ((recurrent, args.recurrent_lr_scale), ([agent.actor_head.weight], args.head_lr_scale))
        if scale != 1.0
    ]
    if groups:
        special = [p for g in groups for p in g["params"]]
        params = [{"params": [p for p in params if all(p is not q for q in special)]}, *groups]
    return torch.optim.Adam(params, lr=args.learning_rate, eps=1e-5, foreach=True)


def train(args: Args, resume: dict | None = None):
    """Train a new run, or continue ``resume`` (a checkpoint from load_checkpoint) in its run
    directory ``args.resume`` up to ``args.total_timesteps``."""
    run = Run(args, "ppo", resume)  # name, directory, counters; cleancrit/run.py
    batch_size = args.num_envs * args.num_steps
    num_updates = max(1, args.total_timesteps // batch_size)
    if run.nothing_left(num_updates):
        return run.dir
    device = run.seed()

    envs = training_envs(args, run.dir)
    obs_shape = envs.single_observation_space.shape
    agent = Agent(obs_shape, envs.single_action_space, args).to(device)
    optimizer = make_optimizer(agent, args)
    # Algorithm 1: L = L_PPO + lambda_motif L_motif + lambda_crit L_crit on the actor's core
    regularizer = crit_core.Regularizer(agent.actor_core.W, args.reg, lr=args.learning_rate, dt=args.dt, cell=args.cell)
    optimizers = {"agent": optimizer} | ({"reg": regularizer.optimizer} if regularizer.optimizer else {})
    run.keep(envs, models={"agent": agent}, optimizers=optimizers)  # (loaded here on resume)

    # TRY NOT TO MODIFY: counters (restored on resume); a resumed run reseeds its envs from the step it resumes at
    global_step = run.start_step
    last_update, minibatch_count, diag = run.counters(update=0, minibatch_count=0, diag=None)
    writer = run.open(f"{num_updates} updates of {batch_size} steps", f"update {last_update}")

    # ALGO LOGIC: rollout storage. starts[t] marks an episode beginning at step t: the state is zeroed
    # before it. h_actor[t], h_critic[t] are the states *before* step t (for BPTT chunks).
    E, T, N = args.num_envs, args.num_steps, args.hidden_size
    obs_buf = torch.zeros((T, E) + obs_shape, device=device)
    act_shape = () if agent.discrete else envs.single_action_space.shape
    actions = torch.zeros((T, E) + act_shape, device=device)
    logprobs, rewards, values, starts, ends = (torch.zeros((T, E), device=device) for _ in range(5))
    Nc = agent.critic_core.hidden_size
    h_actor_buf, h_critic_buf = torch.zeros((T, E, N), device=device), torch.zeros((T, E, Nc), device=device)

    next_obs = torch.tensor(envs.reset(seed=args.seed + global_step)[0], device=device, dtype=torch.float32)
    next_start = torch.ones(E, device=device)
    h_a, h_c = torch.zeros(E, N, device=device), torch.zeros(E, Nc, device=device)
    v_a = None  # --crit-mode lyapunov: the actor core's tangent vectors, carried like h_a
    if not resume:
        log_motif_scatter(writer, agent.actor_core.W, args.reg, 0, "before")
        diag = log_diagnostics(writer, agent, args, 0)
    run.restore_rng()  # last: building the agent and envs drew from the RNGs

    with run.guard(lambda: global_step, close=(envs.close,)):
        for update in range(last_update + 1, num_updates + 1):
            frac = 1.0 - (update - 1.0) / num_updates
            for opt in optimizers.values() if args.anneal_lr else ():
                for group in opt.param_groups:
                    group["lr"] = frac * opt.defaults["lr"] * group.get("lr_scale", 1)

            for step in range(T):
                global_step += E
                obs_buf[step], starts[step] = next_obs, next_start
                h_actor_buf[step], h_critic_buf[step] = h_a, h_c
                with torch.no_grad():
                    s_a, s_c, h_a, h_c, _ = agent.run_cores(next_obs[None], h_a, h_c, next_start[None])
                    check_finite(
                        global_step, {"the observation": next_obs, "the actor's state": h_a, "the critic's state": h_c}
                    )
                    dist = agent.dist(s_a[0])
                    action = dist.sample()
                    logprobs[step] = agent.log_prob(dist, action)
                    values[step] = agent.value(s_c[0])
                actions[step] = action
                obs_np, reward, term, trunc, infos = envs.step(action.cpu().numpy())
                reward = torch.as_tensor(reward, dtype=torch.float32, device=device)
                idx = np.flatnonzero(trunc & ~term)  # time-limit ends (not true terminations)
                if len(idx):  # bootstrap them from the true last observation
                    final = torch.tensor(
                        np.stack([infos["final_obs"][i] for i in idx]), dtype=torch.float32, device=device
                    )
                    h_final = h_c[idx] if args.memory else torch.zeros_like(h_c[idx])
                    reward[idx] += args.gamma * agent.value_of(final, h_final)
                rewards[step] = reward
                ends[step] = torch.tensor(np.logical_or(term, trunc), device=device, dtype=torch.float32)
                next_obs = torch.tensor(obs_np, device=device, dtype=torch.float32)
                # the next step starts an episode (state zeroed) after a done, or always
                # when the recurrence is cut off
                next_start = ends[step] if args.memory else torch.ones(E, device=device)
                run.log_episodes(infos, global_step)

            # ALGO LOGIC: GAE (truncations were already bootstrapped into the reward above)
            next_value = agent.value_of(next_obs, h_c, next_start)
            advantages, returns = compute_gae(rewards, values, ends, next_value, args.gamma, args.gae_lambda)

            if update == 1 or update % args.diag_every == 0 or update == num_updates:
                diag = log_diagnostics(writer, agent, args, global_step, (obs_buf, h_actor_buf, starts))

            # ALGO LOGIC: chunk the rollout into sequences [L, num_seqs] for truncated BPTT.
            L = args.seq_len

            def chunk(x):
                return x.reshape(T // L, L, E, *x.shape[2:]).transpose(0, 1).reshape(L, -1, *x.shape[2:])  # noqa: B023 (L is fixed)

            b_obs, b_starts, b_actions, b_logprobs, b_adv, b_returns, b_values = map(
                chunk, (obs_buf, starts, actions, logprobs, advantages, returns, values)
            )
            b_ha0, b_hc0 = h_actor_buf[::L].flatten(0, 1), h_critic_buf[::L].flatten(0, 1)
            b_va0 = None
            if regularizer.lyapunov:  # each chunk's tangent vectors as the rollout left them (aligned)
                preact = rollout_preact(agent, obs_buf, h_actor_buf, starts)[0]
                v0, v_a = crit_core.tangent_vectors(
                    agent.actor_core.W, preact, L, args.dt, args.cell, args.reg.lyap_vectors, start=v_a
                )
                b_va0 = v0.reshape(-1, *v0.shape[2:])
            num_seqs = b_obs.shape[1]
            mb_seqs = num_seqs // args.num_minibatches
            clipfracs = []
            for epoch in range(args.update_epochs):
                perm = torch.randperm(num_seqs, device=device)
                for start in range(0, mb_seqs * args.num_minibatches, mb_seqs):
                    mb = perm[start : start + mb_seqs]
                    s_a, s_c, _, _, trace_a = agent.run_cores(
                        b_obs[:, mb], b_ha0[mb], b_hc0[mb], b_starts[:, mb], with_trace=regularizer.lyapunov
                    )
                    dist = agent.dist(s_a)
                    newlogprob = agent.log_prob(dist, b_actions[:, mb])
                    entropy = agent.entropy(dist)
                    newvalue = agent.value(s_c)
                    logratio = newlogprob - b_logprobs[:, mb]
                    ratio = logratio.exp()
                    if epoch == 0 and start == 0:  # weights unchanged since the rollout:
                        # replaying chunks from stored states must give the rollout's log-probs
                        replay_error = logratio.abs().max().item()
                    with torch.no_grad():
                        old_approx_kl = (-logratio).mean()
                        approx_kl = ((ratio - 1) - logratio).mean()
                        clipfracs.append(((ratio - 1.0).abs() > args.clip_coef).float().mean().item())
                    mb_adv = b_adv[:, mb]
                    if args.norm_adv:
                        mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                    pg_loss = torch.max(
                        -mb_adv * ratio, -mb_adv * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)
                    ).mean()
                    v_err = (newvalue - b_returns[:, mb]) ** 2
                    if args.clip_vloss:
                        v_clipped = b_values[:, mb] + (newvalue - b_values[:, mb]).clamp(
                            -args.clip_coef, args.clip_coef
                        )
                        v_err = torch.max(v_err, (v_clipped - b_returns[:, mb]) ** 2)
                    v_loss = 0.5 * v_err.mean()
                    entropy_loss = entropy.mean()
                    loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef
                    lyap_loss = regularizer.lyapunov_loss(
                        trace_a, minibatch_count, b_va0[mb] if regularizer.lyapunov else None
                    )
                    if lyap_loss is not None:
                        loss = loss + lyap_loss

                    check_finite(global_step, {"PPO loss": loss})  # before the weights are touched
                    optimizer.zero_grad()
                    loss.backward()
                    grad_norm = nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                    check_finite(global_step, {"PPO gradient norm": grad_norm})
                    regularizer.before_step(minibatch_count)  # after clipping: see crit_core.Regularizer
                    optimizer.step()
                    regularizer.after_step(minibatch_count)
                    minibatch_count += 1
                if args.target_kl is not None and approx_kl > args.target_kl:
                    break

            y_pred, y_true = b_values.flatten().cpu().numpy(), b_returns.flatten().cpu().numpy()
            var_y = np.var(y_true)
            explained_var = np.nan if var_y == 0 else 1 - np.var(y_true - y_pred) / var_y
            writer.add_scalar("charts/learning_rate", optimizer.param_groups[0]["lr"], global_step)
            writer.add_scalar("losses/value_loss", v_loss.item(), global_step)
            writer.add_scalar("losses/policy_loss", pg_loss.item(), global_step)
            writer.add_scalar("losses/entropy", entropy_loss.item(), global_step)
            writer.add_scalar("losses/old_approx_kl", old_approx_kl.item(), global_step)
            writer.add_scalar("losses/approx_kl", approx_kl.item(), global_step)
            writer.add_scalar("losses/clipfrac", np.mean(clipfracs), global_step)
            writer.add_scalar("losses/explained_variance", explained_var, global_step)
            writer.add_scalar("losses/replay_logprob_error", replay_error, global_step)
            diagnostics.log_regularizer(writer, regularizer.stats, global_step)
            run.progress(global_step, diag)
            counters = dict(update=update, minibatch_count=minibatch_count, diag=diag)
            run.boundary(global_step, counters, update=update, last=update == num_updates)  # checkpoint; stop if asked
        log_motif_scatter(writer, agent.actor_core.W, args.reg, global_step, "after")
    return run.dir


def main():
    cli.main(parse_args, validate, train)


if __name__ == "__main__":
    main()
