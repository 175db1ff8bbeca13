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
        in out
    # the Handbook's own equipment (w_e/w_s = 5) is rigid: it follows the structure, at most
    # 1/(1 - (1/5)^2) - 1 = 4.2 % above it at w_s (Fig. 22.14), not "not satisfied"
    assert "RIGID: w_e/w_s = 5.0002 >= 3" in out and "at most 4.2% above" in out
    p = TABLE_22_2
    k_max = p["equipment.mass"] * (0.16938 * math.sqrt(p["structure.stiffness"] /
                                                       p["structure.mass"])) ** 2
    assert f"k_e <= {k_max:.4g} N/m" in out
    assert cli.main(["design", "--param", "equipment.frequency_ratio=0.12"]) == 0
    out = capsys.readouterr().out
    assert "ISOLATED: w_e/w_s = 0.1200 <= 0.1694 (eq. 22.26), margin 41.2%" in out
    assert cli.main(["design", "--param", "equipment.frequency_ratio=0.23"]) == 0
    assert "TUNED: w_e/w_s = 0.2300" in capsys.readouterr().out  # near w_1/w_s = 0.240
    assert cli.main(["design", "--param", "equipment.frequency_ratio=1.0"]) == 0
    assert "AMPLIFIED: w_e/w_s = 1.0000" in capsys.readouterr().out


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
    # k_s/m_s overflows when squared (eq. 22.12), a subnormal mass (k_b/m_b infinite), a
    # bearing 1e308 N/m: since issue 20 (item 3) the conditioning bound refuses them first
    ("structure.mass=1e-300", "structure.mass = 1e-300: must be such that its fastest mode"),
    ("base.mass=1e-320", "base.mass = 1e-320: must be such that its fastest mode"),
    ("bearing.stiffness=1e308", "bearing.stiffness = 1e+308: must be such that its fastest"),
])
def test_design_refuses_parameters_without_a_guideline_in_one_line(param, words, capsys):
    """Valid FMU parameters for which eq. 22.12/22.26 give no finite answer: one line, exit 2
    (a ZeroDivisionError or OverflowError traceback before)."""
    assert cli.main(["design", "--param", param]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err


def _modal_rows(out):
    """The mode rows of ``isofmu modal``: (omega, f, T, shape, participation, mass)."""
    import re
    rows = []
    for line in out.splitlines():
        m = re.match(r"\s+(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+\(([^)]*)\)\s+(\S+)\s+(\S+)", line)
        if m:
            rows.append(tuple(float(x) for x in m.group(2, 3, 4)) +
                        (tuple(float(x) for x in m.group(5).split(",")),
                         float(m.group(6)), float(m.group(7))))
    return rows


@pytest.mark.parametrize("fixed_base", [False, True])
def test_modal_gives_frequencies_shapes_participation_and_effective_masses(fixed_base, capsys):
    """Against numpy's generalized eigenproblem of the Handbook's matrices: frequencies,
    periods, participation factors, effective masses summing to the moving masses; a fixed
    base prints two modes and none of the isolation quantities."""
    import numpy as np
    from scipy.linalg import eigh
    from reference import mck
    args = ["modal"] + (["--fixed-base"] if fixed_base else [])
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    rows = _modal_rows(out)
    M, K, _ = mck(fixed_base=fixed_base)
    lam, phi = eigh(K, M)
    assert len(rows) == len(M)
    r = np.ones(len(M))
    for (w, f, T, shape, gamma, mass), lam_n, phi_n in zip(rows, lam, phi.T):
        assert w == pytest.approx(math.sqrt(lam_n), abs=5e-5)  # printed to 4 decimals
        assert f == pytest.approx(w / (2 * math.pi), rel=1e-3)
        assert T == pytest.approx(2 * math.pi / w, rel=1e-3)
        phi_n = phi_n / phi_n[np.argmax(np.abs(phi_n))]
        assert np.allclose(shape, phi_n, atol=6e-4)
        m_n = phi_n @ M @ phi_n
        assert gamma == pytest.approx(phi_n @ M @ r / m_n, rel=1e-3)
        assert mass == pytest.approx((phi_n @ M @ r) ** 2 / m_n, rel=1e-5, abs=1e-6)
    assert sum(row[5] for row in rows) == pytest.approx(np.trace(M), rel=1e-5)
    assert ("isolation frequency" in out) is (not fixed_base)
    assert "natural_frequency[3]" not in out and "0.0000 " not in out


def test_design_and_modal_take_a_case_of_a_scenario(tmp_path, capsys):
    from helpers import ELCENTRO_SCENARIO
    assert cli.main(["modal", str(ELCENTRO_SCENARIO), "--case", "fixed base"]) == 0
    assert "fixed base (eq. 22.14): 2 modes" in capsys.readouterr().out
    assert cli.main(["design", str(ELCENTRO_SCENARIO), "--case", "isolated"]) == 0
    assert "RIGID" in capsys.readouterr().out
    assert cli.main(["design", str(ELCENTRO_SCENARIO), "--case", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'isolated', 'fixed base'" in err
    assert cli.main(["modal", "--case", "isolated"]) == 2
    assert "give the scenario file" in capsys.readouterr().err


@pytest.mark.parametrize("param,value", [("structure.mass", 1e-320), ("base.mass", 1e-320),
                                         ("equipment.mass", 1e-320)])
def test_assess_itself_refuses_an_overflowing_set(param, value):
    """The command line meets the conditioning bound first (issue 20); analysis.design.assess,
    called directly with a subnormal mass (k/m infinite: eq. 22.12 overflows), still answers
    with DesignError, not an overflow."""
    from isofmu.analysis.design import DesignError, assess
    from isofmu.fmu.structure_interface import DEFAULTS
    p = dict(DEFAULTS, **{param: value})
    with pytest.raises(DesignError, match="masses or stiffnesses out of range"):
        assess(p)
