"""`isofmu design`: the natural frequencies and the design guideline of eq. 22.26, for
Table 22.2, a changed parameter, or a scenario's model; bad input."""

import math

import pytest

from helpers import coarse_sweep as coarse
from isofmu import cli
from reference import TABLE_22_2


def test_design_reports_the_guideline(capsys):
    assert cli.main(["design"]) == 0
    out = capsys.readouterr().out
    assert "2.4597, 21.4129, 52.7398 rad/s" in out and "critical ratio (eq. 22.26) = 0.1694" \
        in out and "NOT SATISFIED: w_e/w_s = 5.0002" in out
    p = TABLE_22_2
    k_max = p["equipment.mass"] * (0.16938 * math.sqrt(p["structure.stiffness"] /
                                                       p["structure.mass"])) ** 2
    assert f"k_e <= {k_max:.4g} N/m" in out
    assert cli.main(["design", "--param", "equipment.frequency_ratio=0.12"]) == 0
    out = capsys.readouterr().out
    assert "SATISFIED: w_e/w_s = 0.1200 <= 0.1694, margin 41.2%" in out
    assert cli.main(["design", "--param", "equipment.frequency_ratio=0.23"]) == 0
    assert "WARNING" in capsys.readouterr().out  # near the tuning ratio 0.240


def test_design_from_a_scenario_and_bad_input(tmp_path, capsys):
    p = coarse(tmp_path)
    assert cli.main(["design", str(p), "--param", "fixed_base=true"]) == 0
    assert "(fixed base)" in capsys.readouterr().out
    assert cli.main(["design", "--param", "equipment.mas=3"]) == 2
    err = capsys.readouterr().err
    assert 'unknown key "equipment.mas" (did you mean "equipment.mass"?)' in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("param,words", [
    ("bearing.stiffness=0", "bearings without stiffness leave the base free"),
    ("structure.mass=1e-300", "out of range"),   # k_s/m_s overflows when squared (eq. 22.12)
    ("base.mass=1e-320", "out of range"),        # a subnormal mass: k_b/m_b is infinite
    ("bearing.stiffness=1e308", "out of range"),
])
def test_design_refuses_parameters_without_a_guideline_in_one_line(param, words, capsys):
    """Valid FMU parameters for which eq. 22.12/22.26 give no finite answer: one line, exit 2
    (a ZeroDivisionError or OverflowError traceback before)."""
    assert cli.main(["design", "--param", param]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
