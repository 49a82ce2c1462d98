"""benchmarks/tables/competence.py's verdicts, against shares and spreads worked by hand."""

import importlib.util
import math
import pathlib

spec = importlib.util.spec_from_file_location(
    "competence", pathlib.Path(__file__).parents[1] / "benchmarks" / "tables" / "competence.py"
)
competence = importlib.util.module_from_spec(spec)
spec.loader.exec_module(competence)


def rows_of(ends: dict) -> dict:
    return {key: {"end": end, "mean20_at_100k": math.nan, "mean20_at_200k": math.nan} for key, end in ends.items()}


def test_share_of_the_yardstick_is_mean_over_mean_then_seed_by_seed():
    assert competence.share({1: 3000.0, 2: 5000.0}, {1: 5000.0, 2: 5000.0}) == (
        "0.80 (meets 0.8; per seed 0.60 / 1.00)"
    )
    assert competence.share({1: 3000.0}, {1: 4000.0, 2: 6000.0}).startswith("0.60 (short of 0.8; per seed 0.75)")
    assert competence.share({1: 100.0}, {1: -50.0}) == "n/a"  # no positive yardstick to share
    assert competence.share({}, {1: 5000.0}) == "-"


def test_full_state_tasks_get_the_share_and_masked_ones_the_memory_verdict():
    ends = {
        ("HalfCheetah-v5", "td3_vanilla_competence", 1): 4000.0,
        ("HalfCheetah-v5", "td3_mlp_reference", 1): 8000.0,  # 0.50
        ("cleancrit/HalfCheetah-P-v5", "td3_vanilla_competence", 1): 2000.0,
        ("cleancrit/HalfCheetah-P-v5", "td3_vanilla_competence", 2): 2400.0,  # 2200 +- 283: from 1917
        ("cleancrit/HalfCheetah-P-v5", "td3_vanilla_competence_nomem", 1): 1000.0,
        ("cleancrit/HalfCheetah-P-v5", "td3_vanilla_competence_nomem", 2): 1600.0,  # 1300 +- 424: to 1724
        ("cleancrit/HalfCheetah-P-v5", "sac_vanilla_competence", 1): 2000.0,  # one seed: no spread
        ("cleancrit/HalfCheetah-P-v5", "sac_vanilla_competence_nomem", 1): 100.0,
    }
    lines = competence.table(rows_of(ends))
    cells = {tuple(c.strip() for c in line.split("|")[1:3]): line.split("|")[-2].strip() for line in lines[2:]}
    assert cells == {
        ("HalfCheetah-v5", "td3"): "share of feed-forward: 0.50 (short of 0.8; per seed 0.50)",
        ("cleancrit/HalfCheetah-P-v5", "td3"): "above no memory outside the spread: yes",
        ("cleancrit/HalfCheetah-P-v5", "sac"): "above no memory outside the spread: -",
    }
    td3_masked = next(line for line in lines if line.startswith("| cleancrit/HalfCheetah-P-v5 | td3 "))
    assert td3_masked.split("|")[3:6] == [" 2200 +- 283 (n=2) ", " - ", " 1300 +- 424 (n=2) "]


def test_recorded_rows_stand_in_and_no_runs_at_all_is_an_error(tmp_path, capsys):
    csv_path = tmp_path / "recorded.csv"
    csv_path.write_text(
        ",".join(competence.FIELDS) + "\n"
        "HalfCheetah-v5,sac_vanilla_competence,1,100,200,900,300000,7000,cpu\n"
        "HalfCheetah-v5,sac_mlp_reference,1,500,800,1000,300000,2000,cpu\n"
        "HalfCheetah-v5,sac_vanilla_competence_probe_x,1,300,,300,100000,2000,cpu\n"
    )
    args = competence.Args(runs_dir=str(tmp_path / "none"), recorded=str(csv_path))
    assert competence.main(args) == 0
    out = capsys.readouterr().out
    assert "| HalfCheetah-v5 | sac | 900 (n=1) | 1000 (n=1) | - | 100 (n=1) / 200 (n=1) |" in out
    assert "0.90 (meets 0.8" in out
    assert "| HalfCheetah-v5 | sac_vanilla_competence_probe_x | 300 (n=1) / - / 300 (n=1) |" in out  # apart
    assert competence.main(competence.Args(runs_dir=str(tmp_path / "none"), recorded="")) == 1
