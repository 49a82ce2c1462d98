"""Are two runs the same? Compares every tensor of their model.pt (read in today's layout, so a
run of an older tree compares) and every TensorBoard scalar
(losses, returns, crit/ diagnostics; the wall-clock charts/SPS* and charts/train_time_s excepted) bit for bit.

    python benchmarks/checks/compare_runs.py runs/A runs/B     # exit 0 when identical, 1 otherwise
    python benchmarks/checks/compare_runs.py runs/A runs/B 1e-4   # equal up to rounding: each tensor and
        # each scalar series within 1e-4 of its largest magnitude (the largest gap is printed)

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


def gap(x: torch.Tensor, y: torch.Tensor) -> float:
    """The largest difference of two same-shaped tensors, relative to their largest magnitude."""
    scale = max(x.abs().max().item(), y.abs().max().item(), 1e-12) if x.numel() else 1.0
    return (x - y).abs().max().item() / scale if x.numel() else 0.0


def compare(a: str, b: str, rtol: float = 0.0) -> tuple[list[str], float]:
    """The differences beyond ``rtol`` (0: any bit), and the largest relative gap seen."""
    diffs, largest = [], 0.0

    def check(name, x, y):
        nonlocal largest
        if x.shape != y.shape:
            diffs.append(f"{name}: shapes {tuple(x.shape)} and {tuple(y.shape)}")
            return
        g = 0.0 if torch.equal(x, y) else gap(x.double(), y.double())
        largest = max(largest, g)
        if g > rtol or (rtol == 0.0 and not torch.equal(x, y)):
            diffs.append(f"{name} differs" + (f" (relative gap {g:.2e})" if rtol else ""))

    ta, tb = (tensors(load_model(f"{d}/model.pt")) for d in (a, b))  # either layout
    if set(ta) != set(tb):
        diffs.append(f"model.pt entries differ: {sorted(set(ta) ^ set(tb))}")
    for k in sorted(set(ta) & set(tb)):
        check(f"model.pt {k}", ta[k], tb[k])
    sa, sb = scalars(a), scalars(b)
    if set(sa) != set(sb):
        diffs.append(f"scalar tags differ: {sorted(set(sa) ^ set(sb))}")
    for k in sorted(set(sa) & set(sb)):
        if [s for s, _ in sa[k]] != [s for s, _ in sb[k]]:
            diffs.append(f"scalar {k}: logged at other steps")
            continue
        check(f"scalar {k}", torch.tensor([v for _, v in sa[k]]), torch.tensor([v for _, v in sb[k]]))
    if not sa:
        diffs.append("no scalars logged")
    return diffs, largest


if __name__ == "__main__":
    a, b = (glob.glob(p)[0] if glob.glob(p) else sys.exit(f"no run at {p}") for p in sys.argv[1:3])
    rtol = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
    found, largest = compare(a, b, rtol)
    if found:
        print("\n".join(found))
    elif rtol:
        print(f"equal within {rtol:g} (largest relative gap {largest:.2e}): {a} and {b}")
    else:
        print(f"identical: {a} and {b}")
    sys.exit(1 if found else 0)
