"""The mutual-pair control's weight: the gradient each regularizer puts on W at a core's init.

    python benchmarks/checks/mutual_calibration.py [--seeds 1 2 3] [--hidden-size 512]

For PPO's actor core on InvertedPendulum-v5 (4 inputs, w_ii = -1), the Frobenius norm of the
gradient of each term on W's off-diagonal part (the diagonal is not in the mutual-pair penalty)
and on the whole of W. ``--lambda-mutual`` for benchmarks/learning/eq18_lead.sh is the ratio of the
default eq18 regularizer's off-diagonal norm to the penalty's at weight 1.
"""

import dataclasses

import torch
import tyro

import crit_core as cc


@dataclasses.dataclass
class Args:
    seeds: tuple[int, ...] = (1, 2, 3)
    """torch seeds of the cores"""
    hidden_size: int = 512
    """N"""


def grad_norms(W: torch.Tensor, cfg: cc.CritConfig) -> tuple[float, float]:
    W.grad = None
    cc.regularizer_loss(W, cfg)[0].backward()
    off = W.grad - torch.diag(torch.diagonal(W.grad))
    return off.norm().item(), W.grad.norm().item()


def main(args: Args) -> None:
    terms = {
        "eq18 at the defaults (30, 10)": cc.CritConfig(crit=True, crit_grad="eq18"),
        "criticality term alone, eq18": cc.CritConfig(crit=True, crit_grad="eq18", lambda_motif=0),
        "motif term alone (30)": cc.CritConfig(crit=True, lambda_crit=0),
        "values at the defaults (30, 10)": cc.CritConfig(crit=True),
        "mutual-pair penalty, weight 1": cc.CritConfig(crit=True, crit_mode="mutual", lambda_mutual=1.0),
    }
    print("| seed | term | off-diagonal gradient norm | whole gradient norm |\n|---|---|---|---|")
    for seed in args.seeds:
        torch.manual_seed(seed)
        W = cc.ResidualRNN(4, args.hidden_size, self_weight=-1.0).W
        norms = {name: grad_norms(W, cfg) for name, cfg in terms.items()}
        for name, (off, whole) in norms.items():
            print(f"| {seed} | {name} | {off:.4g} | {whole:.4g} |")
        ratio = norms["eq18 at the defaults (30, 10)"][0] / norms["mutual-pair penalty, weight 1"][0]
        print(f"| {seed} | lambda_mutual that matches eq18's off-diagonal norm | {ratio:.0f} | |")


if __name__ == "__main__":
    main(tyro.cli(Args))
