"""Are two runs the same? Compares every tensor of their model.pt (read in today's layout, so a
run of an older tree compares) and every TensorBoard scalar
(losses, returns, crit/ diagnostics; the wall-clock charts/SPS* and charts/train_time_s excepted) bit for bit.

    python benchmarks/checks/compare_runs.py runs/A runs/B     # exit 0 when identical, 1 otherwise

Used by benchmarks/checks/same_results.sh to check that a refactor leaves training unchanged.
"""

import glob
import sys

import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cleancrit.checkpoint import load_model


def tensors(d: dict, prefix: str = "") -> dict[str, torch.Tensor]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(tensors(v, f"{prefix}{k}."))
        elif torch.is_tensor(v):
            out[prefix + k] = v
    return out


def scalars(run_dir: str) -> dict[str, list[tuple[int, float]]]:
    acc = EventAccumulator(run_dir, size_guidance={"scalars": 0}).Reload()
    return {
        tag: [(e.step, e.value) for e in acc.Scalars(tag)]
        for tag in acc.Tags()["scalars"]
        if not tag.startswith(("charts/SPS", "charts/train_time"))
    }


def compare(a: str, b: str) -> list[str]:
    diffs = []
    ta, tb = (tensors(load_model(f"{d}/model.pt")) for d in (a, b))  # either layout
    if set(ta) != set(tb):
        diffs.append(f"model.pt entries differ: {sorted(set(ta) ^ set(tb))}")
    diffs += [f"model.pt {k} differs" for k in sorted(set(ta) & set(tb)) if not torch.equal(ta[k], tb[k])]
    sa, sb = scalars(a), scalars(b)
    if set(sa) != set(sb):
        diffs.append(f"scalar tags differ: {sorted(set(sa) ^ set(sb))}")
    diffs += [f"scalar {k} differs" for k in sorted(set(sa) & set(sb)) if sa[k] != sb[k]]
    if not sa:
        diffs.append("no scalars logged")
    return diffs


if __name__ == "__main__":
    a, b = (glob.glob(p)[0] if glob.glob(p) else sys.exit(f"no run at {p}") for p in sys.argv[1:3])
    found = compare(a, b)
    print("\n".join(found) if found else f"identical: {a} and {b}")
    sys.exit(1 if found else 0)
