"""cleancrit.figures on synthetic event files with known values."""

import os

from torch.utils.tensorboard import SummaryWriter

from cleancrit import figures


def write_run(root, name, returns, p_first, p_last):
    d = os.path.join(root, name)
    w = SummaryWriter(d)
    for k, m in enumerate((4, 5, 9, 10)):
        w.add_scalar(f"crit/p{m}", p_first[k], 0)
        w.add_scalar(f"crit/p{m}", p_last[k], 1000)
    for m in ("rho_I_plus_dtW", "lyapunov_max", "hidden_rms"):
        w.add_scalar(f"crit/{m}", 1.0, 0)
        w.add_scalar(f"crit/{m}", 2.0, 1000)
    for step, r in returns:
        w.add_scalar("charts/episodic_return", r, step)
    w.close()


def test_tables_from_known_values(tmp_path):
    runs = tmp_path / "runs"
    write_run(runs, "Env-v0__ppo_vanilla__1__0", [(100, 1.0), (200, 5.0), (300, 9.0)], [0.01] * 4, [0.02] * 4)
    write_run(runs, "Env-v0__ppo_vanilla__2__0", [(100, 1.0), (200, 1.0), (400, 9.0)], [0.01] * 4, [0.04] * 4)
    write_run(runs, "Env-v0__ppo_crit__1__0", [(100, 1.0), (200, 2.0)], [0.01] * 4, [0.1] * 4)
    out = tmp_path / "fig"
    figures.main(figures.Args(pattern=str(runs / "*"), out=str(out), threshold=5.0, window=2))
    md = (out / "figures.md").read_text()
    # vanilla: rolling-2 means reach 5 at step 300 (seed 1: (5+9)/2) and 400 (seed 2: (1+9)/2)
    assert "| Env-v0 ppo_vanilla | 350 +- 50 (n=2) |" in md
    assert "| Env-v0 ppo_crit | n/a | n/a | 0/1 |" in md
    assert "0.01 +- 0 (n=2) -> 0.03 +- 0.01 (n=2)" in md  # proportions: mean +- std across seeds
    assert (out / "learning_curves.png").stat().st_size > 1000
    assert (out / "criticality.png").stat().st_size > 1000
