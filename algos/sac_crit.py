"""Recurrent SAC with the criticality regularizer, CleanRL style.

    python algos/sac_crit.py --crit                  # motif + criticality regularizer on the actor
    python algos/sac_crit.py                         # vanilla: same nets, same crit/ diagnostics
    python algos/sac_crit.py --env-id cleancrit/HalfCheetah-P-v5 --no-memory   # recurrence cut off
    python algos/sac_crit.py --resume runs/<run_name>  # continue a stopped run from its checkpoint

The actor and each of the twin critics own a recurrent core (crit_core.ResidualRNN) reading the
observation and the previous action; only the actor's core is regularized. Training samples
windows of ``burn_in + seq_len`` steps from a sequence replay buffer (cleancrit/replay.py: states
recomputed from zero with a masked burn-in, resets at episode starts); a tanh-squashed Gaussian
policy, clipped double Q and automatic entropy tuning as in Haarnoja et al. (2018).

Checkpoints (cleancrit/run.py): runs/<run_name>/checkpoint.pt every --checkpoint-every
env steps (default 10,000) and at the end, taken at a step boundary (after the step's learning
update), with the networks (target networks included), the optimisers, the entropy coefficient,
the replay buffer (its filled part), the RNG states (the replay buffer's and the warm-up
generator's included) and the counters. SIGTERM/SIGINT stop at the next step boundary with a
checkpoint (exit code 143/130). --resume re-creates and resets the envs, so episodes in flight
restart: the actor's state, the previous action and the start flags are re-initialised (the
replay stream goes on with an episode start); the same TensorBoard series continues.
``load_policy`` is the contract of ``python -m cleancrit.evaluate`` (the actor's deterministic
action, or its draw with ``--sampled``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import torch
import torch.nn as nn
import tyro

import crit_core
from cleancrit import cli, diagnostics
from cleancrit.envs import reached_obs, training_envs
from cleancrit.evaluate import TrainingEvaluator
from cleancrit.plots import log_motif_scatter
from cleancrit.recurrent import actor_window, adam, core_starts, next_states, step_from, trusted_steps, unroll
from cleancrit.replay import SequenceReplayBuffer
from cleancrit.run import Run, check_finite


@dataclass
class Args:
    exp_name: str = ""
    """experiment name; default 'sac_<variant>' (vanilla, motif, criticality, motif+criticality,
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
    """save model.pt (weights and config) under runs/<run_name>"""
    checkpoint_every: int = 10_000
    """write runs/<run_name>/checkpoint.pt every this many env steps (0: only at the end and on
    SIGTERM/SIGINT), with the replay buffer; the one before is kept as checkpoint.prev.pt"""
    resume: str | None = None
    """continue runs/<run_name> from its checkpoint with its saved settings; of the other flags
    only --total-timesteps (a larger one extends the run), --checkpoint-every, --log-every,
    --diag-every, --threads, --cuda and --save-model may be given"""
    preset: str = "default"
    """'default', 'cpu' or 'paper'. 'cpu': sizes for one CPU thread (actor core N = 64,
    128-unit critic cores, 256-wide Q heads, windows of 4 + 8 steps, 32 per update);
    'paper': the paper's settings (Section 5.1: lr 3e-5, batch 64, episode limit
    10,000, Polyak 0.995, gamma 0.99 as for its DDPG; both learning rates 3e-5) and its core
    and regularizer (PyTorch's RNN init for W and U, no self-weight override, dt = 1, Eq. 18
    read literally, on every actor update); explicit flags still override it"""

    # Algorithm
    env_id: str = "InvertedPendulum-v5"
    """the id of the environment (continuous actions)"""
    total_timesteps: int = 100_000
    """total environment steps"""
    policy_lr: float = 3e-4
    """Adam learning rate of the actor"""
    q_lr: float = 1e-3
    """Adam learning rate of the critics and of the entropy coefficient"""
    recurrent_lr_scale: float = 1.0
    """the learning rate of the cores' recurrent weights W (actor's and critics', and the
    regularizer's on the actor's W), as a multiple of their optimiser's"""
    num_envs: int = 1
    """parallel environments"""
    buffer_size: int = 1_000_000
    """replay capacity in steps"""
    gamma: float = 0.99
    """discount factor"""
    tau: float = 0.005
    """Polyak coefficient of the target networks (target <- tau * online + (1 - tau) * target)"""
    batch_size: int = 64
    """sequences per gradient update"""
    seq_len: int = 32
    """trained steps per sequence"""
    burn_in: int = 16
    """steps before each sequence that only warm up the recomputed states (masked out)"""
    learning_starts: int = 5000
    """random-action steps before learning starts"""
    train_every: int = 1
    """env steps per gradient update (2 halves the update ratio and the cost)"""
    policy_frequency: int = 1
    """critic updates per actor update"""
    alpha: float = 0.2
    """entropy coefficient (the initial one with --autotune)"""
    autotune: bool = True
    """tune the entropy coefficient towards a target entropy of -action_dim"""
    max_episode_steps: int | None = None
    """override the env's episode limit"""
    flicker_p: float = 0.0
    """POMDP: probability that a whole observation is zeroed (flickering)"""
    obs_noise_std: float = 0.0
    """POMDP: std of Gaussian noise added to every observation entry"""
    sensor_dropout_p: float = 0.0
    """POMDP: probability that each observation entry is zeroed"""

    # Recurrent cores
    hidden_size: int = 512
    """N, the number of recurrent units of the actor's (regularized) core"""
    critic_hidden_size: int | None = None
    """units of each critic's core (None: same as hidden_size)"""
    q_hidden_size: int = 256
    """width of the two hidden layers of the Q head (reads the critic's state and the action)"""
    critic_cell: Literal["residual", "tanh"] = "tanh"
    """the critics' cell (not regularized or studied)"""
    dt: float = 1.0
    """Euler step of the residual core"""
    init: Literal["default", "meanfield", "esn"] = "default"
    """actor core init: PyTorch default, mean-field N(0, 1/N), or a frozen echo state network"""
    cell: Literal["residual", "tanh"] = "residual"
    """the actor core's cell: 'residual' (the paper's) or a plain tanh RNN"""
    self_weight: float | None = -1.0
    """W's diagonal w_ii of every residual core starts at this value (None: keep the init's);
    plain tanh cores (the critics' by default) keep the init's diagonal; see ppo_crit.py"""
    input_init: Literal["fan_in", "rnn"] = "fan_in"
    """the cores' input weights U: 'fan_in' U(-1/sqrt(input dim), +) as nn.Linear's, or 'rnn',
    PyTorch's RNN init U(-1/sqrt(N), +) (the paper's)"""
    memory: bool = True
    """--no-memory zeroes every core's state before each step and drops the previous action
    from the input (recurrence cut off)"""
    prev_action: bool = True
    """the cores also read the previous action (zero at an episode's start)"""
    actor_state: Literal["stored", "recompute"] = "stored"
    """the actor's state at a replay window's start: the one it had there when acting ('stored',
    4 N bytes per replay step), or zero ('recompute'); why: cleancrit/replay.py"""

    # Criticality regularizer (crit_core.CritConfig): --crit, --lambda-motif, ...
    reg: tyro.conf.OmitArgPrefixes[crit_core.CritConfig] = field(default_factory=crit_core.CritConfig)
    """criticality regularizer (reg_every counts actor updates)"""
    log_every: int = 1000
    """env steps between loss logs"""
    diag_every: int = 10_000
    """env steps between full crit/ diagnostics (spectra, Lyapunov exponent)"""
    eval_every: int = 5000
    """env steps between deterministic evaluations: --eval-episodes episodes without exploration
    noise in an env of its own, logged as charts/eval_return (0: none)"""
    eval_episodes: int = 10
    """episodes per evaluation"""


MAY_CHANGE_ON_RESUME = tuple(
    "total_timesteps checkpoint_every log_every diag_every threads cuda save_model eval_every eval_episodes".split()
)
PRESETS = {
    "cpu": dict(hidden_size=64, critic_hidden_size=128, q_hidden_size=256, seq_len=8, burn_in=4, batch_size=32),
    "paper": dict(
        policy_lr=3e-5,
        q_lr=3e-5,
        batch_size=64,
        tau=0.005,
        gamma=0.99,
        max_episode_steps=10_000,
        **crit_core.PAPER_CORE,
        reg=crit_core.CritConfig(**crit_core.PAPER_REG),
    ),
}


def parse_args() -> tuple[Args, dict | None]:
    """The flags, and the checkpoint to resume from (None for a new run). On --resume the saved
    settings are the defaults and explicit flags may only change MAY_CHANGE_ON_RESUME."""
    return cli.parse_cli(Args, "sac", MAY_CHANGE_ON_RESUME, PRESETS)


def validate(args: Args) -> None:
    """One clear message for settings that cannot run, before anything is built."""
    positive = tuple(
        "total_timesteps recurrent_lr_scale policy_lr q_lr alpha num_envs buffer_size batch_size seq_len train_every "
        "policy_frequency hidden_size q_hidden_size dt log_every diag_every threads critic_hidden_size "
        "max_episode_steps eval_episodes".split()
    )
    cli.check_run_args(args, positive, ("policy_lr", "q_lr"), unit_interval=("gamma",))
    for name in ("eval_every", "burn_in", "learning_starts"):
        if getattr(args, name) < 0:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    if not 0.0 < args.tau <= 1.0:
        raise ValueError(f"--tau must be in (0, 1], got {args.tau}")
    if args.buffer_size < args.num_envs * (args.burn_in + args.seq_len):
        raise ValueError(f"--buffer-size {args.buffer_size} cannot hold one window per env")


LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class Actor(nn.Module):
    """Tanh-squashed Gaussian recurrent policy; its core is the regularized one."""

    def __init__(self, in_dim, action_space, args: Args):
        super().__init__()
        self.core = crit_core.ResidualRNN(
            in_dim,
            args.hidden_size,
            dt=args.dt,
            init=args.init,
            cell=args.cell,
            input_init=args.input_init,
            self_weight=args.self_weight if args.cell == "residual" else None,
        )
        self.mean = nn.Linear(args.hidden_size, action_space.shape[0])
        self.log_std = nn.Linear(args.hidden_size, action_space.shape[0])
        self.register_buffer("scale", torch.tensor((action_space.high - action_space.low) / 2, dtype=torch.float32))
        self.register_buffer("center", torch.tensor((action_space.high + action_space.low) / 2, dtype=torch.float32))

    def forward(self, states):
        """(sampled action, its log-probability)."""
        mean = self.mean(states)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(self.log_std(states)) + 1)
        u = mean + log_std.exp() * torch.randn_like(mean)
        y = torch.tanh(u)
        # log N(u; mean, std) minus the log-Jacobian of the squashing a = center + scale * tanh(u)
        log_prob = (
            -0.5 * ((u - mean) / log_std.exp()) ** 2
            - log_std
            - 0.5 * math.log(2 * math.pi)
            - torch.log(self.scale * (1 - y.pow(2)) + 1e-6)
        ).sum(-1)
        return y * self.scale + self.center, log_prob

    def deterministic(self, states):
        """The squashed mean, drawing no noise (evaluations leave the training RNG alone)."""
        return torch.tanh(self.mean(states)) * self.scale + self.center


class Critic(nn.Module):
    """Q(history, action): a recurrent core summarises the history, an MLP reads it with the action."""

    def __init__(self, in_dim, action_dim, args: Args):
        super().__init__()
        n = args.critic_hidden_size or args.hidden_size
        self.core = crit_core.ResidualRNN(
            in_dim,
            n,
            dt=args.dt,
            cell=args.critic_cell,
            input_init=args.input_init,
            self_weight=args.self_weight if args.critic_cell == "residual" else None,
        )
        m = args.q_hidden_size
        self.q = nn.Sequential(nn.Linear(n + action_dim, m), nn.ReLU(), nn.Linear(m, m), nn.ReLU(), nn.Linear(m, 1))

    def forward(self, states, action):
        return self.q(torch.cat([states, action], -1)).squeeze(-1)


def reads_prev_action(args):
    return args.prev_action and args.memory  # without memory, no history at all


def core_input(obs, prev_action, args):
    return torch.cat([obs, prev_action], -1) if reads_prev_action(args) else obs


def log_diagnostics(writer, actor, args, step, x, starts):
    """Every diagnostic (docs/METHOD.md §5) of the actor's core under crit/, along a replayed window."""
    with torch.no_grad():
        states, preact = unroll(actor.core, x, starts, args.memory, return_preact=True)
    return diagnostics.log_diagnostics(
        writer, actor.core.W, args.reg, step, dt=args.dt, cell=args.cell, preact=preact, hidden=states
    )


class Policy:
    """The actor for cleancrit.evaluate: deterministic, or sampled as in training (the squashed Gaussian's draw).
    The state is (the actor core's hidden state, the previous action): the core reads [obs,
    previous action] with --prev-action (and memory); both are zeroed where an episode starts."""

    def __init__(self, actor: Actor, args: Args, deterministic: bool = True):
        self.actor, self.args, self.deterministic = actor, args, deterministic

    def initial_state(self, num_envs: int):
        device = self.actor.scale.device
        return (
            torch.zeros(num_envs, self.actor.core.hidden_size, device=device),
            torch.zeros(num_envs, self.actor.scale.shape[0], device=device),
        )

    @torch.no_grad()
    def act(self, obs: torch.Tensor, state, starts: torch.Tensor):
        obs, starts = obs.to(self.actor.scale.device), starts.to(self.actor.scale.device)  # (training on a GPU)
        h, prev_action = state
        prev_action = prev_action * (1.0 - starts)[:, None]
        reset = starts if self.args.memory else torch.ones_like(starts)
        core_out = self.actor.core(core_input(obs, prev_action, self.args)[None], h, reset[None])
        s, h = core_out.states, core_out.last
        action = self.actor.deterministic(s[0]) if self.deterministic else self.actor(s[0])[0]
        return action.cpu().numpy(), (h, action)


def load_policy(checkpoint: dict, envs, deterministic: bool = True) -> Policy:
    """cleancrit.evaluate's contract: the actor of a checkpoint (or model.pt), on the CPU."""
    args = cli.args_from_dict(Args, cli.saved_settings("sac", checkpoint["args"]))
    act_space = envs.unwrapped.single_action_space  # the env's bounds, as in training
    in_dim = envs.single_observation_space.shape[0] + (act_space.shape[0] if reads_prev_action(args) else 0)
    actor = Actor(in_dim, act_space, args)
    actor.load_state_dict(checkpoint["models"]["actor"])
    return Policy(actor.eval(), args, deterministic)


def train(args: Args, resume: dict | None = None):
    """Train a new run, or continue ``resume`` (a checkpoint from load_checkpoint) in its run
    directory ``args.resume`` up to ``args.total_timesteps``."""
    run = Run(args, "sac", resume, stop_unit="step")  # name, directory, counters: cleancrit/run.py
    if run.nothing_left(args.total_timesteps):
        return run.dir

    device = run.seed()

    envs = training_envs(args, run.dir, normalize=False, continuous="SAC")
    obs_shape = envs.single_observation_space.shape
    act_space = envs.unwrapped.single_action_space  # the env's bounds (ClipAction's space is unbounded)
    act_dim = act_space.shape[0]
    in_dim = obs_shape[0] + (act_dim if reads_prev_action(args) else 0)

    actor = Actor(in_dim, act_space, args).to(device)
    qf1, qf2 = Critic(in_dim, act_dim, args).to(device), Critic(in_dim, act_dim, args).to(device)
    qf1_target, qf2_target = (copy.deepcopy(m).requires_grad_(False) for m in (qf1, qf2))
    q_optimizer = adam([qf1, qf2], args.q_lr, args.recurrent_lr_scale)
    actor_optimizer = adam([actor], args.policy_lr, args.recurrent_lr_scale)
    target_entropy = -float(act_dim)
    log_alpha = torch.tensor(math.log(args.alpha), device=device, requires_grad=args.autotune)
    alpha_optimizer = torch.optim.Adam([log_alpha], lr=args.q_lr) if args.autotune else None
    E = args.num_envs
    state_size = args.hidden_size if args.actor_state == "stored" else 0  # the actor's state kept per step
    rb = SequenceReplayBuffer(args.buffer_size, E, obs_shape, act_dim, seed=args.seed, state_size=state_size)
    window = args.burn_in + args.seq_len
    nets = dict(actor=actor, qf1=qf1, qf2=qf2, qf1_target=qf1_target, qf2_target=qf2_target)
    optimizers = dict(q=q_optimizer, actor=actor_optimizer) | (dict(alpha=alpha_optimizer) if args.autotune else {})
    # Algorithm 1 on the actor's core: L_actor + lambda_motif L_motif + lambda_crit L_crit
    regularizer = crit_core.Regularizer(
        actor.core.W, args.reg, lr=args.policy_lr * args.recurrent_lr_scale, dt=args.dt, cell=args.cell
    )
    if regularizer.optimizer:
        optimizers["reg"] = regularizer.optimizer
    warmup_rng = np.random.default_rng(args.seed)  # the random actions before learning starts
    run.keep(  # (loaded here on resume)
        envs, nets, optimizers, replay=rb, generators={"warmup": warmup_rng}, tensors={"log_alpha": log_alpha}
    )

    # TRY NOT TO MODIFY: counters (restored on resume)
    global_step = run.start_step
    num_updates, next_log, next_diag, diag, regularizer.stats = run.counters(
        num_updates=0, next_log=args.log_every, next_diag=0, diag={}, reg_stats=None
    )
    writer = run.open(f"{args.total_timesteps} steps", f"{num_updates} updates")
    # A resumed run reseeds its envs from the step it resumes at and its episodes restart: the
    # actor's state, the previous action and the start flags are re-initialised.
    obs, _ = envs.reset(seed=args.seed + global_step)
    h = torch.zeros(E, args.hidden_size, device=device)
    prev_action = np.zeros((E, act_dim), dtype=np.float32)
    start = np.ones(E, dtype=bool)  # the next step begins an episode
    if not resume:
        log_motif_scatter(writer, actor.core.W, args.reg, 0, "before")
    run.restore_rng()  # last: building the nets and envs drew from the RNGs
    last_window, diag_step = None, None  # the latest learning window, for the final diagnostics

    def counters():
        """The loop's counters at a step boundary (run.keep registered the rest)."""
        return dict(
            num_updates=num_updates, next_log=next_log, next_diag=next_diag, diag=diag, reg_stats=regularizer.stats
        )

    evaluator = TrainingEvaluator(args, resumed_at=global_step if resume else None)
    with run.guard(lambda: global_step, close=(envs.close, evaluator.close)):
        while global_step < args.total_timesteps:
            # TRY NOT TO MODIFY: a step boundary; the previous env step and its learning update are complete.
            if evaluator.due(global_step) and not run.stop.requested:
                evaluator(Policy(actor, args), writer, global_step)
            run.boundary(global_step, counters)  # checkpoint when due; stop if asked
            # ALGO LOGIC: act; the actor's state runs along the episode even during the random warm-up.
            with torch.no_grad():
                obs_t = torch.as_tensor(obs, dtype=torch.float32, device=device)
                x = core_input(obs_t, torch.as_tensor(prev_action, device=device), args)
                reset = torch.as_tensor(start if args.memory else np.ones(E, dtype=bool), device=device)
                entering = (h * ~reset[:, None]).cpu().numpy() if state_size else None  # this step's start state
                core_out = actor.core(x[None], h, reset[None])
                s, h = core_out.states, core_out.last
                check_finite(global_step, {"the observation": obs, "the actor's recurrent state": h})
                action = actor(s[0])[0].cpu().numpy()
            if global_step < args.learning_starts:
                action = warmup_rng.uniform(act_space.low, act_space.high, (E, act_dim)).astype(np.float32)
            next_obs, reward, term, trunc, infos = envs.step(action)
            global_step += E
            ended = term | trunc
            real_next_obs = reached_obs(next_obs, infos, ended)
            check_finite(global_step, {"the reward": reward, "the observation": real_next_obs})  # not into the replay
            rb.add(obs, prev_action, action, reward, real_next_obs, term, start, actor_state=entering)
            run.log_episodes(infos, global_step)
            obs, start = next_obs, ended
            prev_action = np.where(ended[:, None], 0.0, action).astype(np.float32)

            if global_step < args.learning_starts or (global_step // E) % args.train_every or not rb.sampleable(window):
                continue
            # ALGO LOGIC: learn from a batch of windows [window, batch, ...].
            run.learning(global_step)  # (charts/SPS_learning counts from the first update)
            b = rb.sample(args.batch_size, window, device)
            starts, rows = core_starts(b["start"]), trusted_steps(b["start"], args.burn_in)
            a_starts, a_h0 = actor_window(b, starts)  # the actor's window: from zero or its stored state
            # the cores run over the whole window; the heads and losses at the trusted steps only
            action, reward, terminated = b["action"][rows], b["reward"][rows], b["terminated"][rows]
            x, x_next = core_input(b["obs"], b["prev_action"], args), core_input(b["next_obs"], b["action"], args)
            last_window = (x, starts)
            alpha = log_alpha.exp().item()
            actor_update = (num_updates + 1) % args.policy_frequency == 0
            # One actor unroll serves both the policy loss (with gradient) and, detached, the next
            # actions of the TD target (SAC has no target actor); its small head runs on every step
            # of the window, so the noise draws are the window's.
            if actor_update:  # (the trace for --crit-mode lyapunov only)
                out = unroll(actor.core, x, a_starts, args.memory, h0=a_h0, return_trace=regularizer.lyapunov)
                s_a, trace_a = out if regularizer.lyapunov else (out, None)
            with torch.no_grad():
                s_a_now = s_a.detach() if actor_update else unroll(actor.core, x, a_starts, args.memory, h0=a_h0)
                next_action, next_log_prob = (
                    t[rows] for t in actor(step_from(actor.core, s_a_now, x_next, args.memory))
                )
                s_next1 = next_states(qf1_target.core, x, starts, x_next, args.memory, rows=rows)
                s_next2 = next_states(qf2_target.core, x, starts, x_next, args.memory, rows=rows)
                q_next = torch.min(qf1_target(s_next1, next_action), qf2_target(s_next2, next_action))
                target = reward + args.gamma * (1.0 - terminated) * (q_next - alpha * next_log_prob)
            s_q1, s_q2 = (unroll(qf.core, x, starts, args.memory)[rows] for qf in (qf1, qf2))
            q1, q2 = qf1(s_q1, action), qf2(s_q2, action)
            qf1_loss = ((q1 - target) ** 2).mean()
            qf2_loss = ((q2 - target) ** 2).mean()
            qf_loss = qf1_loss + qf2_loss
            check_finite(global_step, {"critic loss": qf_loss})
            q_optimizer.zero_grad()
            qf_loss.backward()
            q_optimizer.step()
            num_updates += 1

            if actor_update:
                pi, log_prob = (t[rows] for t in actor(s_a))
                # the critics' states from this update (detached): the actor's gradient flows
                # through the action only, as in feed-forward SAC; the Qs' own weights need none
                qf1.requires_grad_(False), qf2.requires_grad_(False)
                min_q = torch.min(qf1(s_q1.detach(), pi), qf2(s_q2.detach(), pi))
                actor_loss = (alpha * log_prob - min_q).mean()
                check_finite(global_step, {"actor loss": actor_loss})
                actor_updates = num_updates // args.policy_frequency
                lyap_loss = regularizer.lyapunov_loss(trace_a, actor_updates, burn_in=args.burn_in)  # lyapunov mode
                if lyap_loss is not None:
                    actor_loss = actor_loss + lyap_loss
                actor_optimizer.zero_grad()
                actor_loss.backward()
                qf1.requires_grad_(True), qf2.requires_grad_(True)
                regularizer.before_step(actor_updates)  # Algorithm 1 (see crit_core.Regularizer)
                actor_optimizer.step()
                regularizer.after_step(actor_updates)
                if args.autotune:
                    alpha_loss = (-log_alpha.exp() * (log_prob.detach() + target_entropy)).mean()
                    alpha_optimizer.zero_grad()
                    alpha_loss.backward()
                    alpha_optimizer.step()
            with torch.no_grad():
                for net, tgt in ((qf1, qf1_target), (qf2, qf2_target)):
                    for p, tp in zip(net.parameters(), tgt.parameters()):
                        tp.lerp_(p, args.tau)

            if global_step >= next_diag:
                next_diag = (global_step // args.diag_every + 1) * args.diag_every
                diag, diag_step = log_diagnostics(writer, actor, args, global_step, x, starts), global_step
            if global_step >= next_log and num_updates >= args.policy_frequency:
                next_log = (global_step // args.log_every + 1) * args.log_every
                writer.add_scalar("losses/qf1_values", q1.mean().item(), global_step)
                writer.add_scalar("losses/qf1_loss", qf1_loss.item(), global_step)
                writer.add_scalar("losses/qf2_loss", qf2_loss.item(), global_step)
                writer.add_scalar("losses/qf_loss", qf_loss.item() / 2.0, global_step)
                writer.add_scalar("losses/actor_loss", actor_loss.item(), global_step)
                writer.add_scalar("losses/alpha", alpha, global_step)
                if args.autotune:
                    writer.add_scalar("losses/alpha_loss", alpha_loss.item(), global_step)
                diagnostics.log_regularizer(writer, regularizer.stats, global_step)
                run.progress(global_step, diag)
        if last_window is not None and diag_step != global_step:  # the final diagnostics
            diag = log_diagnostics(writer, actor, args, global_step, *last_window)
        log_motif_scatter(writer, actor.core.W, args.reg, global_step, "after")
        if args.eval_every and evaluator.last_step != global_step:
            evaluator(Policy(actor, args), writer, global_step)
        run.checkpoint(global_step, **counters())
    return run.dir


def main():
    cli.main(parse_args, validate, train)


if __name__ == "__main__":
    main()
