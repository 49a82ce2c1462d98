"""How long is each algorithm's train(), and how much of it is the algorithm?

    python benchmarks/checks/train_lengths.py [ROOT]     # ROOT: a tree (default: this one)

Per algos/<algo>_crit.py: the file's lines, train()'s lines, and the share of train()'s code
lines (not blank, not a comment or docstring) that are the algorithm: every code line but the
run's plumbing, which is a line that names the run (``run.``, ``Run(``), the writer, the
checkpoint or resume state, the diagnostics, the evaluator, or a finite-value check, or is a
line of a block that only such lines make up (the counters' dict). A heuristic by names, the
same for every script and tree, so it compares trees and scripts; it is not a proof.
"""

import ast
import re
import sys
from pathlib import Path

PLUMBING = re.compile(
    r"\brun\.|\bRun\(|\bwriter\b|resume|checkpoint|counters|\bdiag\b|diag_step|next_diag|log_diagnostics|"
    r"log_motif_scatter|diagnostics\.|evaluator|Evaluator|check_finite|FloatingPointError|isfinite|"
    r"learn_start|set_env_state|set_rng_state|env_state|save\(|\bsave_model\b|last_window|"
    r"num_updates=|next_log=|minibatch_count=|reg_stats="
)


def code_lines(node: ast.FunctionDef, lines: list[str]) -> list[str]:
    """train()'s lines that are code: not blank, not a comment, not its docstring."""
    doc = node.body[0]
    skip = set(range(doc.lineno, doc.end_lineno + 1)) if isinstance(doc, ast.Expr) else set()
    out = []
    for i in range(node.lineno + 1, node.end_lineno + 1):
        text = lines[i - 1].strip()
        if text and not text.startswith("#") and i not in skip:
            out.append(text)
    return out


def main(root: str) -> int:
    print("| script | file lines | train() lines | train() code lines | plumbing | algorithm share |")
    print("|---|---|---|---|---|---|")
    for path in sorted(Path(root, "algos").glob("*_crit.py")):
        src = path.read_text()
        lines = src.splitlines()
        train = next(n for n in ast.parse(src).body if isinstance(n, ast.FunctionDef) and n.name == "train")
        code = code_lines(train, lines)
        plumbing = sum(bool(PLUMBING.search(line)) for line in code)
        print(
            f"| {path.name} | {len(lines)} | {train.end_lineno - train.lineno + 1} | {len(code)} | {plumbing} | "
            f"{1 - plumbing / len(code):.0%} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).resolve().parents[2])))
