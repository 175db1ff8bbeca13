"""The C engine (fmu_src/native/engine.c through isofmu.engine.native) against the native FMU
it shares its kernel with, driven step by step by fmpy (isofmu.engine.runner.FmuRunner): every
output of every registered bearing law, both integrators, both input holds, substeps and a
fixed base, bit for bit on El Centro; the refusals and discards in the FMU's words; run_many
on threads; the library's id, its rebuild when stale and its absence without gcc."""

import shutil
import subprocess

import numpy as np
import pytest

from isofmu.engine import native
from isofmu.engine.runner import FmuError, FmuRunner
from isofmu.fmu.laws import LAWS, weight
from isofmu.fmu.structure_interface import DEFAULTS, OUTPUT_NAMES
from isofmu.packaging.build import compile_native, engine_id, engine_sources
from isofmu.packaging.fmus import ENGINE_LIBRARY, ENGINE_SOURCES

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

H = 0.02
WINDOW = slice(0, 300)  # the first 6 s of El Centro: its strongest shaking
#: the laws' parameters where they yield or slide under El Centro (scenarios/
#: elcentro_bearings.toml's); a law not named here runs on the table's defaults
LAW_PARAMS = {
    "bilinear": {"bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
                 "bearing.yield_force": 2.196e5},
    "sliding": {"bearing.friction_coefficient": 0.05},
    "pendulum": {"bearing.friction_coefficient": 0.05, "bearing.radius": 1.5523},
    "bouc-wen": {"bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
                 "bearing.yield_force": 2.196e5, "bearing.bouc_wen_n": 2.0},
}


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """The engine built from the current sources with -Werror -pedantic."""
    tmp = tmp_path_factory.mktemp("engine")
    for name, text in engine_sources().items():
        (tmp / name).write_text(text)
    path = tmp / ENGINE_LIBRARY
    compile_native(tmp, path, extra=("-Werror", "-pedantic"), sources=ENGINE_SOURCES)
    return native.load(path)


@pytest.fixture(scope="module")
def runner(native_fmu_path):
    with FmuRunner(native_fmu_path) as r:
        yield r


def law_params(law, integrator, variant):
    p = {"bearing.model": law.code, "integrator": integrator, **LAW_PARAMS.get(law.key, {})}
    if law.rigid_stick and integrator == 2:  # Newmark needs a finite stick: D_y = 1 mm
        p["bearing.stick_stiffness"] = weight(dict(DEFAULTS, **p)) / 1e-3
    if variant == "substeps 3":
        p["substeps"] = 3
    elif variant == "fixed base":
        p["fixed_base"] = True
    return p


def inputs(a, hold):
    """The window's inputs as FmuRunner takes them: a_g held, or rows (a_g, slope)."""
    a = np.asarray(a)
    if hold == "zero":
        return a[WINDOW]
    slope = np.diff(a) / H
    return np.column_stack([a[WINDOW], slope[WINDOW]])


def bits(x):
    return np.ascontiguousarray(x).view(np.int64)


@pytest.mark.parametrize("variant", ["substeps 1", "substeps 3", "fixed base"])
@pytest.mark.parametrize("hold", ["zero", "first"])
@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("code", sorted(LAWS))
def test_the_engine_equals_the_native_fmu_bit_for_bit(library, runner, elcentro_scaled, code,
                                                      integrator, hold, variant):
    _, a = elcentro_scaled
    p = law_params(LAWS[code], integrator, variant)
    u = inputs(a, hold)
    want = runner.run(u, H, OUTPUT_NAMES, p)
    got = native.run(p, u, H, OUTPUT_NAMES, library=library)
    assert np.array_equal(bits(got.history), bits(want))
    assert np.array_equal(bits(got.final), bits(want[-1]))
    assert np.array_equal(bits(got.peak), bits(np.max(np.abs(want), axis=0)))
    if LAWS[code].family != "linear" and variant != "fixed base":  # the law is exercised
        assert np.any(want[:, OUTPUT_NAMES.index("bearing.dissipated_energy")] > 0.0)


def test_history_is_optional_and_peaks_follow_the_outputs(library, elcentro_scaled):
    _, a = elcentro_scaled
    outputs = ["base.displacement", "structure.acceleration", "base.peak_displacement"]
    full = native.run({}, a[WINDOW], H, outputs, library=library)
    lean = native.run({}, a[WINDOW], H, outputs, history=False, library=library)
    assert lean.history is None
    assert np.array_equal(bits(lean.final), bits(full.final))
    assert np.array_equal(bits(lean.peak), bits(full.peak))
    assert full.history.shape == (WINDOW.stop + 1, 3) and not full.history[0].any()
    assert full.peak[0] == full.final[2]  # the running peak of every substep: here the same


def fmu_failure(runner, accel, step, params):
    """The FMU's last log line of a failed run, and its outputs after it (the state kept)."""
    with pytest.raises(FmuError) as err:
        runner.run(accel, step, OUTPUT_NAMES, params)
    return err.value.messages[-1][2], np.array([runner.get([n])[n] for n in OUTPUT_NAMES])


@pytest.mark.parametrize("params", [
    {"structure.mass": -1.0}, {"substeps": 0}, {"integrator": 3},
    {"bearing.model": 6}, {"bearing.model": 3, "integrator": 2},
    {"bearing.model": 5, "bearing.bouc_wen_beta": 0.2, "bearing.bouc_wen_gamma": -0.2},
    {"bearing.model": 5, "bearing.bouc_wen_beta": -10.0, "bearing.bouc_wen_gamma": 10.5},
])
def test_invalid_parameters_are_refused_in_the_fmus_words(library, runner, params):
    message, _ = fmu_failure(runner, np.zeros(3), H, params)
    with pytest.raises(native.EngineError) as err:
        native.run(params, np.zeros(3), H, ["base.displacement"], library=library)
    assert err.value.status == 1 and err.value.step is None
    assert message == f"fmi2ExitInitializationMode: {err.value}"


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e300])
@pytest.mark.parametrize("column", [0, 1])
def test_a_failed_step_is_reported_in_the_fmus_words(library, runner, elcentro_scaled, bad,
                                                     column):
    """A NaN or infinite input, or one too large for the model, at step 7: the FMU discards
    the step and keeps the state; the engine stops there with the FMU's message and state."""
    _, a = elcentro_scaled
    u = inputs(a, "first")[:20].copy()
    u[7, column] = bad
    params = {"bearing.model": 2, **LAW_PARAMS["bilinear"]}
    message, kept = fmu_failure(runner, u, H, params)
    with pytest.raises(native.EngineError) as err:
        native.run(params, u, H, OUTPUT_NAMES, library=library)
    assert err.value.status == 3 and err.value.step == 7
    assert message == f"fmi2DoStep at t = {7 * H!r}: " + str(err.value).split(": ", 1)[1]
    assert str(err.value).startswith(f"step 7 at t = {7 * H!r}: ")
    failed = native._job((params, u, H, OUTPUT_NAMES))
    run = native._Run()
    failed.fill(run)
    library.engine_run(run)
    assert np.array_equal(bits(failed.final), bits(kept))
    assert np.array_equal(bits(failed.history[:8]), bits(runner.run(u[:7], H, OUTPUT_NAMES,
                                                                     params)))


@pytest.mark.parametrize("params,h", [({}, 0.0), ({}, -0.02), ({}, np.inf),
                                      ({"integrator": 2}, 1e300), ({"bearing.model": 5}, 1e5),
                                      ({"bearing.model": 4}, 1e5)])
def test_an_unusable_step_size_is_refused_in_the_fmus_words(library, runner, params, h):
    message, _ = fmu_failure(runner, np.zeros(3), h, params)
    with pytest.raises(native.EngineError) as err:
        native.run(params, np.zeros(3), h, ["base.displacement"], library=library)
    assert err.value.status == 2
    assert message == f"fmi2DoStep at t = {0.0 + 0 * h!r}: {err.value}"  # FmuRunner's t


def test_requests_the_engine_cannot_run_are_refused_in_one_line(library):
    for bad, error in (({"no.such": 1.0}, KeyError), ({"base.displacement": 1.0}, KeyError),
                       ({"integrator": 1.5}, ValueError)):
        with pytest.raises(error):
            native.run(bad, np.zeros(3), H, ["base.displacement"], library=library)
    with pytest.raises(KeyError):
        native.run({}, np.zeros(3), H, ["equipment.mass"], library=library)
    with pytest.raises(ValueError):
        native.run({}, np.zeros((3, 3)), H, ["base.displacement"], library=library)
    run = native._Run()  # no arrays at all: status 4, not a crash
    assert library.engine_run(run) == 4 and run.msg


def test_run_many_on_two_threads_equals_run(library, elcentro_scaled):
    _, a = elcentro_scaled
    jobs = [dict(params=law_params(law, integrator, "substeps 1"), inputs=inputs(a, hold),
                 step=H, outputs=OUTPUT_NAMES)
            for law in LAWS.values() for integrator in (1, 2) for hold in ("zero", "first")]
    jobs.insert(3, dict(params={"substeps": 0}, inputs=np.zeros(3), step=H,
                        outputs=["base.displacement"]))
    many = native.run_many(jobs, threads=2, errors="return", library=library)
    assert isinstance(many[3], native.EngineError) and many[3].status == 1
    for job, got in zip(jobs, many):
        if job["params"] == {"substeps": 0}:
            continue
        want = native.run(**job, library=library)
        for x, y in zip(got, want):
            assert np.array_equal(bits(x), bits(y))
    with pytest.raises(native.EngineError):
        native.run_many(jobs, threads=2, library=library)


def test_the_library_exports_the_engine_only_and_reports_its_id(library):
    assert library.engine_id().decode() == engine_id()
    exported = subprocess.run(["nm", "-D", "--defined-only", library._name], capture_output=True,
                              text=True, check=True).stdout.split()
    assert sorted(n for n in exported if n.startswith(("engine", "model", "kernel", "law"))) \
        == ["engine_id", "engine_run", "engine_run_many"]


def test_a_stale_library_is_rebuilt_and_none_without_gcc(tmp_path, monkeypatch):
    monkeypatch.setenv("ISOFMU_DIST", str(tmp_path))
    stale = tmp_path / ENGINE_LIBRARY
    stale.write_bytes(b"\x7fELF... isofmu-engine-id:" + b"0" * 32)  # another build's id
    monkeypatch.setattr(native, "candidates", lambda: [stale])
    monkeypatch.setattr(native, "_default", [])  # not this process's answer so far
    assert native.file_id(stale) == "0" * 32
    lib = native.load()
    assert native.file_id(stale) == engine_id() == lib.engine_id().decode()
    assert native.load() is lib  # found once per process
    stale.unlink()
    monkeypatch.setattr(native, "_default", [])
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    assert native.load() is None
    with pytest.raises(native.EngineError, match="gcc"):
        native.run({}, np.zeros(3), H, ["base.displacement"])
