"""Evaluation of a saved agent, for every algorithm in algos/.

    python -m cleancrit.evaluate runs/<run_name> [--episodes 10] [--seed S] [--sampled] [--capture-video]

Reads ``config.json`` (its ``"algo"``, e.g. ``"ppo"``), imports ``algos/<algo>_crit.py`` by
path, loads the run's latest checkpoint (``checkpoint.pt``, else ``checkpoint.prev.pt``, else
the final ``model.pt``) and plays ``--episodes`` episodes in one env built with the run's env
settings (``env_id``, ``max_episode_steps``, ``flicker_p``, ``obs_noise_std``,
``sensor_dropout_p`` from config.json), without reward normalisation and with the saved
observation normalisation frozen, with the deterministic actor (``--sampled``: the actor as it
acts in training, its noise drawn from torch's RNG seeded with the env seed, so a rerun gives
the same numbers). Prints the mean +- std (population std) of the raw episodic returns and
writes them, with each episode's return and length and the return's make-up per step
(``play``'s tally: the env's ``reward_*`` terms, the action size, the terminations), to
``runs/<run_name>/eval.json``.
``--capture-video`` records to ``runs/<run_name>/eval/videos`` (gymnasium's RecordVideo, which
needs moviepy; it records episodes 0, 1, 8, 27, ...; without a display MuJoCo is told to render
through EGL, ``MUJOCO_GL=egl``, unless MUJOCO_GL is set).

The contract every ``algos/<algo>_crit.py`` provides::

    def load_policy(checkpoint: dict, envs, deterministic: bool = True) -> policy

``checkpoint`` is the dict the algorithm saved (it has ``"args"``, the run's
``dataclasses.asdict(args)``, and the networks); ``envs`` is the evaluation vector env (for
its ``single_observation_space`` / ``single_action_space``). Everything is on the CPU. The
policy has

    policy.initial_state(num_envs) -> state
        the recurrent state before any step (anything: a tensor, a tuple such as
        (h, previous action) -- only the policy reads it)
    policy.act(obs: torch.Tensor [num_envs, *obs_shape] float32, state,
               starts: torch.Tensor [num_envs] float32, 1.0 where an episode begins at this
               step) -> (actions: np.ndarray for envs.step, new state)
        the deterministic action (the mean for Box actions, the argmax for Discrete), or with
        ``deterministic=False`` the action drawn as in training (from torch's global RNG), with
        the state reset wherever ``starts`` is 1; no gradients needed.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import json
import os
import sys
import time

import gymnasium as gym
import numpy as np
import torch

from cleancrit.checkpoint import load_checkpoint, load_model, saved_obs_rms
from cleancrit.envs import NormalizeObservation, make_vector_env

ALGOS_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "algos")


def import_algo(algo: str):
    """``algos/<algo>_crit.py`` as a module (its ``main`` is not run)."""
    path = os.path.join(ALGOS_DIR, f"{algo}_crit.py")
    if not os.path.exists(path):
        raise ValueError(f"config.json names algo {algo!r} but there is no {path}")
    spec = importlib.util.spec_from_file_location(f"{algo}_crit", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    spec.loader.exec_module(module)
    if not hasattr(module, "load_policy"):
        raise ValueError(f"{path} has no load_policy(checkpoint, envs) (see cleancrit/evaluate.py)")
    return module


def load_agent_state(run_dir: str) -> dict:
    """The latest checkpoint, or model.pt for runs without one."""
    try:
        return load_checkpoint(run_dir)
    except ValueError as e:
        model = os.path.join(run_dir, "model.pt")
        if not os.path.exists(model):
            raise ValueError(f"{e}, and no model.pt") from None
        state = load_model(model)
        print(f"note: {e}; evaluating {model}", file=sys.stderr)
        return state


def make_eval_env(config: dict, obs_rms: dict | None, seed: int, run_dir: str, capture_video: bool):
    """One env with the run's settings, no reward normalisation, frozen observation statistics."""
    envs = make_vector_env(
        config["env_id"],
        1,
        seed,
        normalize=False,
        run_dir=f"{run_dir}/eval",
        capture_video=capture_video,
        max_episode_steps=config.get("max_episode_steps"),
        sensor_noise=dict(
            flicker_p=config.get("flicker_p", 0.0),
            noise_std=config.get("obs_noise_std", 0.0),
            dropout_p=config.get("sensor_dropout_p", 0.0),
        ),
    )
    if obs_rms is not None:
        envs = NormalizeObservation(envs)
        envs.obs_rms.mean, envs.obs_rms.var, envs.obs_rms.count = obs_rms["mean"], obs_rms["var"], obs_rms["count"]
        envs.update_stats = False
    return envs


def play(policy, envs, episodes: int, seed: int, tally: dict | None = None) -> tuple[list[float], list[int]]:
    """Returns and lengths of ``episodes`` episodes of ``policy`` (the contract above) in the
    one-env vector env ``envs``, reset with ``seed`` first: the same weights give the same
    numbers. The training scripts call this for their periodic evaluations too.

    ``tally`` (a dict, filled in place): how the return is made up, for telling a policy that
    ends its episodes on purpose from one that runs to the limit. ``"per_step"``: the mean per
    step of each ``reward_*`` entry the env's info reports (MuJoCo's forward, control, contact
    and survival terms) and of the action's mean absolute value (``"abs_action"``, after
    clipping to a Box space's bounds); ``"terminated"``: how many episodes ended by
    termination rather than the time limit."""
    returns, lengths = [], []
    sums, terminated = {}, 0
    space = envs.unwrapped.single_action_space  # the env's bounds (clip_actions unbounds the wrapper's)
    state = policy.initial_state(1)
    obs, _ = envs.reset(seed=seed)
    starts = torch.ones(1)
    while len(returns) < episodes:
        actions, state = policy.act(torch.as_tensor(obs, dtype=torch.float32), state, starts)
        obs, _, term, trunc, info = envs.step(actions)
        starts = torch.as_tensor(np.logical_or(term, trunc), dtype=torch.float32)
        if tally is not None:
            step_info = info["final_info"] if term[0] or trunc[0] else info  # SAME_STEP: the reset's info replaces it
            parts = {k: float(v[0]) for k, v in step_info.items() if k.startswith("reward_")}
            if isinstance(space, gym.spaces.Box):
                parts["abs_action"] = float(np.abs(np.clip(actions, space.low, space.high)).mean())
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            terminated += bool(term[0])
        if "_episode" in info and info["_episode"][0]:
            returns.append(float(info["episode"]["r"][0]))
            lengths.append(int(info["episode"]["l"][0]))
    if tally is not None:
        steps = sum(lengths)  # the loop stops at an episode's end, so these are all its steps
        tally.update(per_step={k: v / steps for k, v in sums.items()}, terminated=terminated)
    return returns, lengths


class TrainingEvaluator:
    """Periodic deterministic evaluation inside a training run (DDPG, TD3, SAC): every
    ``--eval-every`` env steps, ``--eval-episodes`` episodes without exploration noise in an env of its own,
    built with the run's env settings and reset with the same seed each time, so the number
    depends on the weights alone. Logs ``charts/eval_return`` and ``charts/eval_length``
    (means over the episodes). It draws from no global RNG: training runs as it would without it."""

    def __init__(self, args, resumed_at: int | None = None):
        """``args``: the script's Args (eval_every, eval_episodes, seed and the env settings);
        ``resumed_at``: a resumed run's step (its previous process evaluated there)."""
        self.every, self.episodes, self.seed = args.eval_every, args.eval_episodes, args.seed + 10_000
        self.envs = make_eval_env(dataclasses.asdict(args), None, self.seed, "", False) if self.every else None
        self.last_step = resumed_at

    def due(self, step: int) -> bool:
        """An evaluation is due at the first step boundary at or after each multiple of every."""
        return bool(self.every) and step >= self.every and step // self.every > (self.last_step or 0) // self.every

    def __call__(self, policy, writer, step: int) -> float:
        returns, lengths = play(policy, self.envs, self.episodes, self.seed)
        self.last_step = step
        mean = float(np.mean(returns))
        writer.add_scalar("charts/eval_return", mean, step)
        writer.add_scalar("charts/eval_length", float(np.mean(lengths)), step)
        print(
            f"eval at step {step}: return {mean:.1f} +- {np.std(returns):.1f} over {self.episodes} "
            f"deterministic episodes",
            flush=True,
        )
        return mean

    def close(self):
        if self.envs is not None:
            self.envs.close()


def eval_seed(config: dict, seed: int | None = None) -> int:
    """The evaluation env's reset seed: ``seed``, or the run's training seed + 10,000, so that
    evaluation episodes start from states the training envs were not seeded with."""
    return (config.get("seed", 0) + 10_000) if seed is None else seed


@contextlib.contextmanager
def opened_run(
    run_dir: str, seed: int | None = None, capture_video: bool = False, algo: str | None = None, sampled: bool = False
):
    """(config, checkpoint, evaluation env, policy) of a saved run, the env closed on exit: the
    env with the run's settings and its observation statistics frozen, reset with
    :func:`eval_seed`; the policy deterministic unless ``sampled``. ValueError if ``run_dir``
    is not a run directory, or not one of ``algo`` when given."""
    config_path = os.path.join(run_dir, "config.json")
    if not os.path.exists(config_path):
        raise ValueError(f"{run_dir}: no config.json (not a run directory?)")
    with open(config_path) as f:
        config = json.load(f)
    if "algo" not in config:
        raise ValueError(f"{config_path} has no 'algo' key")
    if algo is not None and config["algo"] != algo:
        raise ValueError(f"{run_dir}: not a {algo.upper()} run (config.json's algo is {config['algo']!r})")
    module = import_algo(config["algo"])
    ckpt = load_agent_state(run_dir)
    envs = make_eval_env(config, saved_obs_rms(ckpt), eval_seed(config, seed), run_dir, capture_video)
    try:
        yield config, ckpt, envs, module.load_policy(ckpt, envs, deterministic=not sampled)
    finally:
        envs.close()


def evaluate(
    run_dir: str, episodes: int = 10, seed: int | None = None, capture_video: bool = False, sampled: bool = False
) -> dict:
    """Play ``episodes`` episodes, deterministic unless ``sampled``; write and return the eval.json record."""
    run_dir = os.path.normpath(run_dir)
    if episodes <= 0:
        raise ValueError(f"--episodes must be > 0, got {episodes}")
    with opened_run(run_dir, seed, capture_video, sampled=sampled) as (config, ckpt, envs, policy):
        seed = eval_seed(config, seed)
        torch.manual_seed(seed)  # the sampled actor's noise
        start, tally = time.time(), {}
        returns, lengths = play(policy, envs, episodes, seed, tally)
    record = {
        "algo": config["algo"],
        "checkpoint": os.path.basename(ckpt["path"]),
        "global_step": ckpt.get("global_step"),
        "episodes": episodes,
        "seed": seed,
        "deterministic": not sampled,
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "returns": returns,
        "lengths": lengths,
        **tally,
        "wall_time_s": time.time() - start,
    }
    tmp = os.path.join(run_dir, "eval.json.tmp")
    with open(tmp, "w") as f:
        json.dump(record, f, indent=2)
    os.replace(tmp, os.path.join(run_dir, "eval.json"))
    return record


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m cleancrit.evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="runs/<run_name>")
    p.add_argument("--episodes", type=int, default=10, help="episodes to play (default 10)")
    p.add_argument("--seed", type=int, default=None, help="env seed (default: the run's seed + 10000)")
    p.add_argument("--sampled", action="store_true", help="act as in training (noise drawn), not deterministically")
    p.add_argument("--capture-video", action="store_true", help="record to <run_dir>/eval/videos")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    try:
        r = evaluate(a.run_dir, a.episodes, a.seed, a.capture_video, a.sampled)
    except (ValueError, FloatingPointError, gym.error.DependencyNotInstalled) as e:
        sys.exit(f"evaluate: error: {e}")
    print(
        f"{a.run_dir} ({r['algo']}, {r['checkpoint']}, step {r['global_step']}): return "
        f"{r['mean_return']:.2f} +- {r['std_return']:.2f} over {r['episodes']} "
        f"{'deterministic' if r['deterministic'] else 'sampled'} episodes "
        f"(seed {r['seed']}); wrote {os.path.join(os.path.normpath(a.run_dir), 'eval.json')}"
    )
    parts = ", ".join(f"{k.removeprefix('reward_')} {v:.3f}" for k, v in r["per_step"].items())
    ended = f"{r['terminated']} of {r['episodes']} episodes terminated before the time limit"
    print(f"per step: {parts}; {ended}" if parts else ended)


if __name__ == "__main__":
    main()
