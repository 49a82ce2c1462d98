#!/usr/bin/env bash
# Memory matters on cleancrit/CartPoleNoVel-v1 (velocities zeroed):
# recurrent PPO against the same script with the recurrence cut off (--no-memory), seeds 1-3,
# 200k steps, two runs at a time with one thread each, with a tanh RNN critic (the one these runs
# were first measured with). With a second argument `critic`: that recurrent critic against
# `--critic-cell mlp` (the critic without memory, now PPO's default) instead.
#   bash benchmarks/learning/memory_cartpole.sh 200000 [critic]
# Both use 4 epochs per rollout and an entropy bonus of 0.01 (CleanRL's CartPole settings):
# with 10 epochs and no bonus the recurrent agent oscillated between 250 and 480 and seed 2
# never held 475 (see benchmarks/results/ppo_learning.md). 4 minibatches per epoch: the default when the
# table was measured (it is 16 now).
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-200000}
export OMP_NUM_THREADS=1
flags="--update-epochs 4 --ent-coef 0.01 --num-minibatches 4 --threads 1"
recurrent="--critic-cell tanh"
mkdir -p benchmarks/logs
second="--exp-name ppo_no_memory --no-memory $recurrent"
[ "${2:-}" = critic ] && second="--exp-name ppo_memory_mlpcritic --critic-cell mlp"
for seed in 1 2 3; do
  echo "--seed $seed --exp-name ppo_memory $recurrent"
  echo "--seed $seed $second"
done | xargs -P 2 -I ARGS bash -c "python algos/ppo_crit.py --env-id cleancrit/CartPoleNoVel-v1 --total-timesteps $steps $flags ARGS > benchmarks/logs/cartpolenovel_\$(echo ARGS | tr ' ' '_').log 2>&1"
python benchmarks/tables/summarize.py --pattern "runs/cleancrit-CartPoleNoVel-v1__*" --threshold 475
