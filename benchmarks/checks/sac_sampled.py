"""Does a SAC run's actor fail the task with its own noise? Its saved actor, deterministic and sampled.

    python benchmarks/checks/sac_sampled.py runs/InvertedPendulum-v5__sac_vanilla_fig8__5__*/ [--episodes 10]

SAC's training return is that of the sampled actor while it changes at every step; the periodic
evaluation is that of the deterministic actor at fixed weights. This plays the same saved weights
(the latest checkpoint, as cleancrit.evaluate loads them) both ways, from the same env seed, so a
gap between the training and the evaluation returns can be told apart: the noise itself, or the
weights moving during the training episodes.
"""

import argparse
import sys

import numpy as np
import torch

from cleancrit import evaluate


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=int, default=10)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    try:
        for mode in ("deterministic", "sampled"):
            with evaluate.opened_run(a.run_dir, algo="sac") as (config, ckpt, envs, policy):
                if mode == "sampled":  # the training actor: rsample of the squashed Gaussian
                    policy.actor.deterministic = lambda states: policy.actor(states)[0]
                torch.manual_seed(0)
                returns, _ = evaluate.play(policy, envs, a.episodes, evaluate.eval_seed(config))
            print(
                f"{mode}: {np.mean(returns):.1f} +- {np.std(returns):.1f} over {a.episodes} episodes "
                f"(step {ckpt.get('global_step')}), lowest {min(returns):.0f}"
            )
    except ValueError as e:
        sys.exit(f"sac_sampled: error: {e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
