"""Does the actor's state along a real episode look like the states training sees?

    python benchmarks/tables/long_state.py runs/<run_name> [runs/<run_name> ...]

For each checkpoint of an off-policy run (checkpoint.prev.pt, checkpoint.pt) it plays one
deterministic episode (seed 123) and reports the largest and mean |h| of the actor's core along
it, and the gap between the action from the episode's own state and the action from a state
recomputed from zero over the last burn_in + seq_len steps, which is what a replay window that
starts from zero shows training (--actor-state recompute). A large gap means the actor acts on
states it was never trained on.
"""

import json
import os
import sys

import numpy as np
import torch

from cleancrit.checkpoint import upgrade_checkpoint, upgrade_model
from cleancrit.evaluate import import_algo, make_eval_env

torch.set_num_threads(1)


def probe(run_dir: str, checkpoint: str) -> str:
    config = json.load(open(f"{run_dir}/config.json"))
    module = import_algo(config["algo"])
    path = f"{run_dir}/{checkpoint}"
    saved = torch.load(path, weights_only=False, map_location="cpu")
    state_dict = upgrade_model(saved) if checkpoint == "model.pt" else upgrade_checkpoint(saved)
    envs = make_eval_env(config, None, 123, run_dir, False)
    policy = module.load_policy(state_dict, envs)
    actor, args = policy.actor, policy.args
    act = actor.deterministic if hasattr(actor, "deterministic") else actor  # SAC: the squashed mean
    window = args.burn_in + args.seq_len
    state = policy.initial_state(1)
    obs, _ = envs.reset(seed=123)
    starts = torch.ones(1)
    inputs, states = [], []
    for _ in range(100_000):
        o = torch.as_tensor(obs, dtype=torch.float32)
        inputs.append(module.core_input(o, state[1] * (1 - starts)[:, None], args))
        actions, state = policy.act(o, state, starts)
        states.append(state[0])
        obs, _, term, trunc, _ = envs.step(actions)
        starts = torch.as_tensor(term | trunc, dtype=torch.float32)
        if term[0] or trunc[0]:
            break
    envs.close()
    h, x = torch.cat(states), torch.stack(inputs)
    gaps = []
    with torch.no_grad():
        for t in range(window - 1, len(h)):
            s = actor.core(x[t - window + 1 : t + 1], torch.zeros(1, actor.core.hidden_size)).states
            gaps.append(float((act(s[-1]) - act(h[t : t + 1])).abs().max() / actor.scale.max()))
    gap = f"max {max(gaps):.3f} mean {np.mean(gaps):.3f}" if gaps else "n/a (episode shorter than a window)"
    return (
        f"{os.path.basename(run_dir)} {checkpoint} (step {state_dict['global_step']}): episode of {len(h)} "
        f"steps, |h| max {h.abs().max():.2f} mean {h.abs().mean():.2f}; action gap, own state against a "
        f"{window}-step recompute from zero, in units of the action scale: {gap}"
    )


if __name__ == "__main__":
    for run in sys.argv[1:]:
        for ck in ("checkpoint.prev.pt", "checkpoint.pt"):
            if os.path.exists(f"{run}/{ck}"):
                print(probe(os.path.normpath(run), ck), flush=True)
