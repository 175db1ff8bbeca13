"""A stiff, light or heavily damped part (issue 20, item 3): accurate within the conditioning
bound of double precision, refused beyond it by every engine with the same line.

The reference is tests/reference.py's decimal_foh_response: the exact response to the linearly
interpolated record in 90-digit arithmetic, so it is the problem's own answer however stiff the
part. Two things limited the old kernel: the squaring of e^(h A / 2^s) rounded the slow modes'
part of a stiff generator away (I + 1e-15 X; now the squaring runs on e^B - I), and the
accelerations of a light or stiff part are differences of spring forces that nearly cancel (no
formulation in these coordinates keeps them: the bound, constants.CONDITION_BOUND)."""

import math

import numpy as np
import pytest

from helpers import run_kernel
from isofmu.engine import native
from isofmu.engine.runner import FmuError, FmuRunner
from isofmu.fmu import model as fmu_model
from isofmu.fmu.constants import CONDITION_BOUND, CONDITION_PERIOD
from isofmu.fmu.laws import ParameterError
from isofmu.fmu.structure_interface import DEFAULTS, OUTPUT_NAMES
from reference import decimal_foh_response, mck

#: decimal_foh_response's columns, by the FMU's names
NAMES = ["equipment.displacement", "structure.displacement", "base.displacement",
         "equipment.velocity", "structure.velocity", "base.velocity", "equipment.acceleration",
         "structure.acceleration", "base.acceleration", "structure.drift",
         "equipment.deformation"]
COLS = [OUTPUT_NAMES.index(n) for n in NAMES]

#: within the bound; the old kernel's worst output against the reference in brackets
WITHIN = {
    "equipment damped 1e11 N.s/m": {"equipment.damping": 1e11},            # (3.1e-2)
    "1 mg equipment, overdamped": {"equipment.mass": 1e-6, "equipment.stiffness": 1e-2,
                                   "equipment.damping": 15.74},            # (4.3e-4)
    "0.2 kg equipment, damped": {"equipment.mass": 0.2, "equipment.stiffness": 1e5,
                                 "equipment.damping": 1e5},                # (1.0e-5)
}
#: just inside the bound in each direction (its ratio kappa 4.6e7 to 9.0e7)
AT_THE_BOUND = {"light equipment": {"equipment.mass": 0.015},
                "stiff equipment": {"equipment.stiffness": 1.5e12},
                "stiff superstructure": {"structure.stiffness": 4e13},
                "light base mat": {"base.mass": 0.1}}
#: beyond it: the issue's sets (and item 15's m_s, item 7's pendulum), the parameter named
BEYOND = [({"equipment.mass": 1e-12}, "equipment.mass"),
          ({"equipment.mass": 1e-12, "integrator": 2}, "equipment.mass"),
          ({"equipment.stiffness": 1e15}, "equipment.stiffness"),
          ({"structure.stiffness": 1e16}, "structure.stiffness"),
          ({"structure.mass": 1e-300}, "structure.mass"),
          ({"base.mass": 1e-3, "fixed_base": False}, "base.mass"),
          ({"equipment.mass": 1e-9, "fixed_base": True}, "equipment.mass"),
          ({"equipment.damping": 1e13}, "equipment.damping"),
          ({"bearing.model": 4, "bearing.radius": 1e-12}, "bearing.radius"),
          ({"bearing.model": 2, "bearing.stiffness": 1e16, "bearing.yield_force": 2e5},
           "bearing.stiffness")]


@pytest.fixture(scope="module")
def record(elcentro_scaled):
    """The first 6 s of El Centro at the Handbook's PGA (its strong motion)."""
    return elcentro_scaled[1][:301]


def errors(p, got, record):
    """Each output's largest error against the 90-digit reference, over its peak."""
    ref = decimal_foh_response(dict(DEFAULTS, **p), record, 0.02)
    return np.max(np.abs(got - ref), axis=0) / np.max(np.abs(ref), axis=0)


@pytest.mark.parametrize("case", sorted(WITHIN))
def test_a_stiff_light_or_damped_part_within_the_bound_is_accurate(record, case):
    """Every output (state, accelerations, drift, deformation) to 1e-6 of its peak (measured:
    1.7e-8 at worst). Failed before: the squaring of e^(hA/2^s) lost the slow modes' part, the
    equipment's deformation was 3.1e-2 (4.3e-4, 1.0e-5) off."""
    err = errors(WITHIN[case], run_kernel(WITHIN[case], record, 0.02)[:, COLS], record)
    assert np.all(err <= 1e-6), dict(zip(NAMES, err))


@pytest.mark.parametrize("case", sorted(AT_THE_BOUND))
def test_just_inside_the_bound_the_outputs_keep_1e_6(record, case):
    """What the bound promises (constants.CONDITION_BOUND): at 4.6e7 to 9e7 every output to
    1e-6 of its peak (measured: 1.5e-7 at worst, the stiff superstructure's base
    acceleration)."""
    p = AT_THE_BOUND[case]
    fmu_model.validate(dict(DEFAULTS, **p))  # inside
    err = errors(p, run_kernel(p, record, 0.02)[:, COLS], record)
    assert np.all(err <= 1e-6), dict(zip(NAMES, err))


def kappa_numpy(p):
    """The bound's ratio from numpy (eigvalsh of M^-1/2 K M^-1/2, eq. 22.12), independently of
    the kernel: max((omega_n / omega_1)^2, c_ii / (m_i omega_1)), omega_1 at least
    2 pi / CONDITION_PERIOD."""
    M, K, C = mck(dict(DEFAULTS, **p), fixed_base=p.get("fixed_base", False))
    m = np.diag(M)
    sym = K * np.outer(1 / np.sqrt(m), 1 / np.sqrt(m))
    scale = np.max(np.abs(sym))  # (m_s = 1e-300: entries near the largest double)
    w = np.sqrt(np.clip(np.linalg.eigvalsh(sym / scale), 0.0, None) * scale)
    w1 = max(w[0], 2 * math.pi / CONDITION_PERIOD)
    return max((w[-1] / w1) ** 2, np.max(np.diag(C) / m) / w1)


#: the linear sets of BEYOND whose ratio numpy computes (m_s = 1e-300 is past its range)
LINEAR_BEYOND = [(p, n) for p, n in BEYOND if "bearing.model" not in p and n != "structure.mass"]


@pytest.mark.parametrize("p,name", LINEAR_BEYOND, ids=[n for _, n in LINEAR_BEYOND])
def test_the_bound_is_the_documented_ratio(p, name):
    """The ratio in the message is numpy's (3 digits), and beyond CONDITION_BOUND."""
    with pytest.raises(ParameterError) as err:
        fmu_model.validate(dict(DEFAULTS, **p))
    said = float(str(err.value).split("(here ")[1].split(" times")[0])
    want = kappa_numpy(p)
    assert want > CONDITION_BOUND
    assert said == pytest.approx(want, rel=5e-3)


def test_the_sets_within_the_bound_are_inside_it():
    for p in list(WITHIN.values()) + list(AT_THE_BOUND.values()):
        assert kappa_numpy(p) <= CONDITION_BOUND
        fmu_model.validate(dict(DEFAULTS, **p))


def fmu_message(path, p):
    with FmuRunner(path, "conditioning") as r:
        with pytest.raises(FmuError) as err:
            r.initialize(p)
        assert err.value.function == "fmi2ExitInitializationMode"
        return str(err.value).split(": ", 1)[1]


@pytest.mark.parametrize("p,name", BEYOND, ids=[n for _, n in BEYOND])
def test_beyond_the_bound_every_engine_refuses_with_the_same_line(pythonfmu_path,
                                                                  native_fmu_path, p, name):
    """The Python kernel (model.validate), the C engine and both FMUs, word for word, naming
    the parameter. Failed before: all took these sets and gave three answers (m_e = 1e-12 kg:
    a structure acceleration of 3.1 m/s2 against 1.95 at the limit m_e -> 0); m_s = 1e-300 was
    discarded at the first step as "an input too large"."""
    with pytest.raises(ParameterError) as err:
        fmu_model.Model(p)
    message = str(err.value)
    assert message.startswith(f"parameter {name} = {p[name]!r} is invalid: it must be such "
                              "that its fastest mode"), message
    with pytest.raises(native.EngineError) as engine:
        native.run(p, np.zeros(3), 0.02, ["structure.acceleration"])
    assert engine.value.status == 1 and str(engine.value) == message
    for path in (pythonfmu_path, native_fmu_path):
        assert fmu_message(path, p) == f"fmi2ExitInitializationMode: {message}"


@pytest.mark.parametrize("case", sorted(WITHIN))
def test_within_the_bound_the_three_engines_agree(record, pythonfmu_path, native_fmu_path,
                                                  case):
    """The pythonfmu FMU, the native FMU and the C engine on the same run (first-order hold):
    every output to 1e-12 of its peak (the twins' promise, now also for these sets)."""
    p = WITHIN[case]
    inputs = np.column_stack([record[:-1], np.diff(record) / 0.02])
    runs = [native.run(p, inputs, 0.02, list(OUTPUT_NAMES)).history]
    for path in (pythonfmu_path, native_fmu_path):
        with FmuRunner(path, "agree") as r:
            runs.append(r.run(inputs, 0.02, list(OUTPUT_NAMES), params=p))
    peak = np.max(np.abs(runs[1]), axis=0)
    for other in (runs[0], runs[2]):
        assert np.all(np.abs(other - runs[1]) <= 1e-12 * np.where(peak > 0, peak, 1.0))
