"""benchmarks/tables/fig8.py: the change at 50% against vanilla, checked against scipy's Welch interval."""

import importlib.util
import pathlib
import sys

import pytest
import scipy.stats

TABLES = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "tables"
sys.path.insert(0, str(TABLES))
spec = importlib.util.spec_from_file_location("fig8", TABLES / "fig8.py")
fig8 = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fig8)


def rows(exp_name, halves, finals):
    return [
        {"env_id": "InvertedPendulum-v5", "exp_name": exp_name, "seed": s, "half": h, "final": f}
        for s, (h, f) in enumerate(zip(halves, finals), start=1)
    ]


def test_changes_are_against_the_same_algorithms_vanilla_with_welchs_interval():
    vanilla, crit = [100.0, 200.0, 180.0], [300.0, 400.0, 500.0, 360.0]
    lines = fig8.table(
        rows("td3_motif+criticality_fig8_d0.01", crit, crit)
        + rows("td3_vanilla_fig8", vanilla, [1000.0] * 3)
        + rows("sac_vanilla_fig8", [1.0, 2.0], [1.0, 2.0])
    ).splitlines()
    assert [line.split(" | ")[1:3] for line in lines[2:]] == [
        ["sac", "vanilla_fig8"],
        ["td3", "vanilla_fig8"],
        ["td3", "motif+criticality_fig8_d0.01"],
    ]
    cells = lines[-1].split(" | ")
    mean_v = sum(vanilla) / 3
    ci = scipy.stats.ttest_ind(crit, vanilla, equal_var=False).confidence_interval(0.95)
    pct = (sum(crit) / 4 - mean_v) / mean_v * 100
    assert cells[3] == "1,2,3,4"
    assert cells[5] == f"{pct:+.1f}% [{ci.low / mean_v * 100:+.1f}, {ci.high / mean_v * 100:+.1f}]"
    # the finals of vanilla have no spread: the interval is the variant's alone, and finite
    assert cells[7].startswith(f"{(sum(crit) / 4 - 1000) / 10:+.1f}% [")
    assert lines[3].split(" | ")[5] == ""  # vanilla has no change against itself


def test_no_finished_run_is_a_one_line_error(tmp_path, capsys):
    assert fig8.main(fig8.Args(str(tmp_path / "none*"), recorded=str(tmp_path / "absent.csv"))) == 1
    assert "no finished runs" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["td3_vanilla_fig8", "vpg_motif+criticality_fig8_d0.01"])
def test_exp_names_split_into_algorithm_and_variant(name):
    algo, variant = fig8.split_exp_name(name)
    assert f"{algo}_{variant}" == name and "_" not in algo
