"""Deliberately broken copies of crit_core.py and cleancrit/diagnostics.py: each must make
tests/test_crit_core.py fail.

    python benchmarks/checks/crit_core_mutants.py            # one line per breakage: CAUGHT or MISSED
    python benchmarks/checks/crit_core_mutants.py Lyapunov   # only the breakages whose name has this

Each mutant replaces one exact piece of either file (it must occur once in the two), runs the
test file, and restores the original (also on Ctrl-C).
"""

import os
import subprocess
import sys

os.chdir(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
muts = [
    (
        "eq18 normalised by the motif count",
        "return cri.sum() / _num_triples(W.shape[0]), cri",
        "return cri.sum() / motif_weights.sum(), cri",
    ),
    (
        "eq18 motif weights detached",
        "cri = (Q * motif_weights).sum(dim=(1, 2))",
        "cri = (Q * motif_weights.detach()).sum(dim=(1, 2))",
    ),
    ("values form not detached", "per_pair = motif_weights.detach().sum(dim=0)", "per_pair = motif_weights.sum(dim=0)"),
    ("lazy scale dropped", "loss = scale * (cfg.lambda_motif", "loss = (cfg.lambda_motif"),
    ("dt ignored in rho(I + dt W)", '"rho_I_plus_dtW": (1.0 + dt * eig)', '"rho_I_plus_dtW": (1.0 + eig)'),
    ("dt ignored in the Lyapunov tangent step", "Jv = v + dt * Jv if", "Jv = v + Jv if"),
    ("dt ignored in rho(J_t)", "spectral_radius(eye + dt * J if", "spectral_radius(eye + J if"),
    ("max Re eig reads |eig|", '"max_re_eig_W": eig.real.max()', '"max_re_eig_W": eig.abs().max()'),
    ("scatter from one end of the pair only", "(paths + paths.T > 0.5)", "(paths > 0.5)"),
    ("scatter with w_ii w_ii", "return W[i, j] * W[j, i], d[i] * d[j]", "return W[i, j] * W[j, i], d[i] * d[i]"),
    ("motifs 9 and 10 swapped", "torch.stack((W0, W0, W2, W1))", "torch.stack((W0, W0, W1, W2))"),
    (
        "mean violation over the wrong sum",
        '"mean_violation": (cri.sum() / counts.sum()',
        '"mean_violation": (cri.sum() / counts[:2].sum()',
    ),
    (
        "sgd step without the lazy scale",
        "loss, self.stats = regularizer_loss(self.W, self.cfg, scale=self.cfg.reg_every)",
        "loss, self.stats = regularizer_loss(self.W, self.cfg, scale=1.0)",
    ),
    ("separate/sgd applied before the step too", "if self.optimizer is None and self._due(n):", "if self._due(n):"),
    ("Lyapunov loss through the whole window", "local = preact.detach() + Wh - Wh.detach()", "local = preact"),
    (
        "Lyapunov loss without the gates' gradient",
        "local = preact.detach() + Wh - Wh.detach()",
        "local = preact.detach()",
    ),
    ("Lyapunov target ignored", "(lam - self.cfg.lyap_target) ** 2", "lam ** 2"),
    ("QR growth read from the wrong entry", "return v, R[:, 0, 0].abs()", "return v, R[:, -1, -1].abs()"),
    (
        "tangent vectors recorded after their step",
        "            out.append(v)",
        "            out.append(_tangent_step(W, gate[t], v, dt, cell, vectors)[0])",
    ),
    ("tangent vectors: the last one not handed on", "return torch.stack(out), v", "return torch.stack(out), start"),
    ("mutual penalty without the absolute value", "(W * W.T * off_diag).abs().sum()", "(W * W.T * off_diag).sum()"),
    ("tangent burn-in steps counted", "return (log_growth / (T - burn_in)).mean()", "return (log_growth / T).mean()"),
]
FILES = ("crit_core.py", "cleancrit/diagnostics.py")
originals = {f: open(f).read() for f in FILES}
try:
    for name, old, new in muts:
        if len(sys.argv) > 1 and sys.argv[1] not in name:
            continue
        (target,) = [f for f in FILES if old in originals[f]]
        assert sum(originals[f].count(old) for f in FILES) == 1, name
        open(target, "w").write(originals[target].replace(old, new))
        r = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-x", "tests/test_crit_core.py", "-p", "no:cacheprovider"],
            capture_output=True,
            text=True,
        )
        open(target, "w").write(originals[target])
        failed = [l for l in r.stdout.splitlines() if l.startswith("FAILED")]
        print(f"{'CAUGHT' if r.returncode else 'MISSED'}: {name}: {failed[:1]}", flush=True)
finally:
    for f in FILES:
        open(f, "w").write(originals[f])
