"""The first-order hold: a master that sends ground_acceleration_slope gets the exact response to
the linearly interpolated record (exact integrator) and textbook Newmark-beta (integrator 2) --
against scipy's expm of the augmented system, a textbook Newmark loop and OpenSeesPy, on El
Centro (dt 0.02 s) and on a Kanai-Tajimi record of another dt. A master that sends no slope gets
the zero-order hold (tests/fmu/test_fmu_equivalence.py)."""

import numpy as np
import pytest

from isofmu.fmu.sampler import Record
from isofmu.inputs.motion import kanai_tajimi, step_inputs
from isofmu.engine.runner import FmuRunner
from reference import TABLE_22_2, foh_response, mck, newmark_response, opensees_response


# every test of this module runs on both FMUs, with the same tolerances (conftest.any_fmu)
from helpers import fmu_path_of_any as fmu_path, unzipped_of_any as unzipped  # noqa: E402,F401

ACCELS = ["equipment.acceleration", "structure.acceleration", "base.acceleration"]
DISPLACEMENTS = ["equipment.displacement", "structure.displacement", "base.displacement"]


@pytest.fixture(scope="module")
def kanai_tajimi_record():
    """A second record, of another dt: Kanai-Tajimi ground motion (firm soil, 15.6 rad/s,
    zeta 0.6) at dt = 0.005 s for 20 s, scaled to a PGA of 3 m/s2."""
    rec = kanai_tajimi(0.03, 15.6, 0.6, 20.0, 0.005, seed=7, envelope=(2.0, 8.0, 0.4))
    return rec.time, rec.accel * 3.0 / rec.pga


def run_foh(fmu_path, t, a, h, outputs=ACCELS + DISPLACEMENTS, **params):
    """The FMU driven by the lean runner with the first-order hold of the record (t, a) at
    communication step h: rows at t = 0, h, 2h, ..."""
    dt = float(t[1] - t[0])
    times = np.arange(int(round(t[-1] / h))) * h
    inputs = step_inputs(Record(dt, list(a)), times, "linear")
    with FmuRunner(fmu_path) as r:
        out = r.run(inputs, h, outputs, params=params)
    return {name: out[:, i] for i, name in enumerate(outputs)}


def assert_close(got, ref, rtol=1e-9):
    """Point by point to rtol of the peak, and the peaks themselves to rtol."""
    peak = np.max(np.abs(ref))
    assert len(got) == len(ref)
    assert np.max(np.abs(got - ref)) <= rtol * peak, (np.max(np.abs(got - ref)), peak)
    assert abs(np.max(np.abs(got)) - peak) <= rtol * peak


@pytest.mark.parametrize("fixed_base", [False, True], ids=["isolated", "fixed base"])
@pytest.mark.parametrize("record", ["elcentro", "kanai_tajimi"])
def test_newmark_equals_opensees(fmu_path, record, fixed_base, request):
    """Integrator 2 with the first-order hold is what OpenSees (and the Handbook) compute: the
    same numbers to 1e-9 of each peak, point by point, at the record's own step."""
    t, a = request.getfixturevalue("elcentro_scaled" if record == "elcentro"
                                   else "kanai_tajimi_record")
    dt = float(t[1] - t[0])
    got = run_foh(fmu_path, t, a, dt, integrator=2, fixed_base=fixed_base)
    _, x, acc = opensees_response(TABLE_22_2, a, dt, fixed_base)
    dofs = 2 if fixed_base else 3
    for j in range(dofs):
        assert_close(got[ACCELS[j]], acc[:, j])
        assert_close(got[DISPLACEMENTS[j]], x[:, j])
    if record == "elcentro":  # the numbers of shared/spec/model.md
        peaks = [round(float(np.max(np.abs(got[o]))), 4) for o in ACCELS[:dofs]]
        assert peaks == ([8.8289, 8.2899] if fixed_base else [1.9539, 1.9461, 1.7890])


@pytest.mark.parametrize("fixed_base", [False, True], ids=["isolated", "fixed base"])
def test_newmark_from_rest_equals_opensees_where_the_record_does_not_start_at_zero(
        fmu_path, elcentro_scaled, fixed_base):
    """OpenSees starts Newmark from a_0 = 0, the textbook (and newmark_start 1, the default)
    from equilibrium, a_0 = -a_g(t_0): on 10 s of El Centro from its 31st sample (a_g(t_0) =
    -0.203 m/s2) they differ by 2.7e-3 of the peaks. newmark_start 2 is OpenSees' start: its
    numbers to 1e-9 of each peak, point by point, the FMU and the engine alike (they were
    5.4e-12 apart when measured). Failed before: there was no such parameter."""
    from isofmu.engine import native
    _, a = elcentro_scaled
    a = a[30:531]
    assert abs(a[0]) > 0.2
    t = np.arange(len(a)) * 0.02
    _, x, acc = opensees_response(TABLE_22_2, a, 0.02, fixed_base)
    dofs = 2 if fixed_base else 3
    runs = {start: run_foh(fmu_path, t, a, 0.02, integrator=2, fixed_base=fixed_base,
                           newmark_start=start) for start in (1, 2)}
    for j in range(dofs):
        assert_close(runs[2][ACCELS[j]], acc[:, j])
        assert_close(runs[2][DISPLACEMENTS[j]], x[:, j])
        textbook = np.max(np.abs(runs[1][ACCELS[j]] - acc[:, j])) / np.max(np.abs(acc[:, j]))
        assert textbook > 1e-3  # the start is what differs
    engine = native.run({"integrator": 2, "fixed_base": fixed_base, "newmark_start": 2},
                        np.column_stack([a[:-1], np.diff(a) / 0.02]), 0.02, ACCELS).history
    for j, name in enumerate(ACCELS):
        assert np.max(np.abs(engine[:, j] - runs[2][name])) <= \
            1e-12 * np.max(np.abs(runs[2][name]) + 1e-300)


@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("law", [1, 2, 5])
def test_newmark_from_rest_only_changes_the_first_step(fmu_path, elcentro_scaled, law,
                                                       substeps):
    """newmark_start 2 changes the step from the start time (its first substep from a_n = 0)
    and nothing else: from a record that starts at 0 the two starts are the same run, bit for
    bit; a run started at rest from a_g(t_0) != 0 differs (every law, with substeps)."""
    _, a = elcentro_scaled
    params = {"integrator": 2, "substeps": substeps, "bearing.model": law}
    if law != 1:
        params.update({"bearing.stiffness": 2.546e7, "bearing.yield_force": 2.2e5})
    t = np.arange(201) * 0.02
    zero = [run_foh(fmu_path, t, a[:201], 0.02, newmark_start=s, **params) for s in (1, 2)]
    assert a[0] == 0.0 and all(np.array_equal(zero[0][o], zero[1][o]) for o in ACCELS)
    late = [run_foh(fmu_path, t, a[30:231], 0.02, newmark_start=s, **params) for s in (1, 2)]
    assert not np.array_equal(late[0][ACCELS[0]], late[1][ACCELS[0]])


@pytest.mark.parametrize("fixed_base", [False, True], ids=["isolated", "fixed base"])
@pytest.mark.parametrize("divisor", [1, 2, 5])
def test_exact_integrator_is_exact_for_the_interpolated_record(fmu_path, elcentro_scaled,
                                                               fixed_base, divisor):
    """The exact integrator with the first-order hold gives scipy's expm of the augmented
    system (the exact response to the piecewise-linear record) to 1e-9 of each peak, at the
    record's step and at any divisor of it (no discretisation error at all)."""
    t, a = elcentro_scaled
    keep = t <= 30.0 + 1e-9
    t, a = t[keep], a[keep]
    got = run_foh(fmu_path, t, a, 0.02 / divisor, fixed_base=fixed_base)
    M, K, C = mck(fixed_base=fixed_base)
    x, _, acc = foh_response(M, K, C, a, 0.02)
    for j in range(len(M)):
        assert_close(got[ACCELS[j]][::divisor], acc[:, j])
        assert_close(got[DISPLACEMENTS[j]][::divisor], x[:, j])


def test_outputs_are_aligned_in_time(fmu_path, elcentro_scaled):
    """The value written at t_{n+1} is the state at t_{n+1}: the fixed-base base acceleration is
    the ground acceleration there, so it peaks at the record's PGA time (2.14 s)."""
    t, a = elcentro_scaled
    got = run_foh(fmu_path, t, a, 0.02, outputs=["base.acceleration"], fixed_base=True)
    assert np.max(np.abs(got["base.acceleration"] - a)) <= 1e-12 * np.max(np.abs(a))
    assert t[int(np.argmax(np.abs(got["base.acceleration"])))] == pytest.approx(2.14)


@pytest.mark.parametrize("substeps", [1, 4])
def test_newmark_substeps_follow_the_line(fmu_path, elcentro_scaled, substeps):
    """With substeps the internal loads follow the record's line: textbook Newmark at h/4 on
    the linearly interpolated record, and the running peak over every substep."""
    t, a = elcentro_scaled
    keep = t <= 20.0 + 1e-9
    t, a = t[keep], a[keep]
    got = run_foh(fmu_path, t, a, 0.02, outputs=ACCELS + ["structure.peak_acceleration"],
                  integrator=2, substeps=substeps)
    M, K, C = mck()
    _, _, acc = newmark_response(M, K, C, a, 0.02, substeps=substeps)
    for j in range(3):
        assert_close(got[ACCELS[j]], acc[:, j])
    fine = np.interp(np.arange(len(a) * substeps - substeps + 1) * 0.02 / substeps, t, a)
    _, _, acc_fine = newmark_response(M, K, C, fine, 0.02 / substeps)
    assert got["structure.peak_acceleration"][-1] == pytest.approx(
        np.max(np.abs(acc_fine[:, 1])), rel=1e-9)


def test_fmpy_with_a_slope_column_gets_the_first_order_hold(fmu_path, elcentro_scaled):
    """Plain fmpy: an input signal with a ground_acceleration_slope column (each segment's slope
    at its start) drives the same first-order hold."""
    import fmpy
    t, a = elcentro_scaled
    keep = t <= 20.0 + 1e-9
    t, a = t[keep], a[keep]
    slope = np.append(np.diff(a) / 0.02, 0.0)
    sig = np.array(list(zip(t, a, slope)), dtype=[("time", float), ("ground_acceleration", float),
                                                 ("ground_acceleration_slope", float)])
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=t[-1], output_interval=0.02, input=sig,
                            output=ACCELS)
    M, K, C = mck()
    _, _, acc = foh_response(M, K, C, a, 0.02)
    for j in range(3):
        assert_close(res[ACCELS[j]], acc[:, j], rtol=1e-9)


def test_a_non_finite_slope_discards_the_step(fmu_path):
    with FmuRunner(fmu_path) as r:
        r.initialize()
        r.set({"ground_acceleration": 1.0, "ground_acceleration_slope": float("nan")})
        assert r.do_step_status(0.0, 0.02) == 2  # fmi2Discard
        assert any("ground_acceleration_slope = nan is not finite" in m
                   for _, _, m in r.messages), r.messages
