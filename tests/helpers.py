"""The one home of the helpers the tests share: where things are, driving an FMU instance step by
step, reading a model description, running the FMU's code under ``python -S``, running the CLI
(``isofmu run``/``sweep``, a sweep on every executor or interrupted), reading its results
(summary, CSV tables), the independent references shaped as the FMU's outputs, writing scenario
files, and hypothesis settings. Session fixtures live in conftest.py, module fixtures that a
test module imports (``elcentro_run``, ``fmu_path_of_any``) here; the independent references
(numpy/scipy, Table 22.2) in reference.py."""

import csv
import json
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from isofmu.fmu.structure_interface import OUTPUT_NAMES

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
ELCENTRO = ROOT / "records" / "elcentro_1940_ns.csv"
SCENARIOS = ROOT / "scenarios"
ELCENTRO_SCENARIO = SCENARIOS / "elcentro_isolated_vs_fixed.toml"

#: hypothesis: reproducible, no example database, no deadline (FMU and kernel runs vary in time)
FAST = settings(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])

#: Table 22.2's (stiffness, mass, damping) of each spring-mass pair, by the model's group name
GROUPS = {"equipment": ("equipment.stiffness", "equipment.mass", "equipment.damping"),
          "structure": ("structure.stiffness", "structure.mass", "structure.damping"),
          "bearing": ("bearing.stiffness", "base.mass", "bearing.damping")}

# inputs of the FMI abuse and state tests (seed 11: the short input, then the long one)
_RNG = np.random.default_rng(11)
SHORT_INPUT = (_RNG.normal(size=60) * 2.0).tolist()
LONG_INPUT = _RNG.normal(size=160) * 2.0 + 0.5


# -- driving an initialised FmuRunner instance -------------------------------------------------

def outputs(r, names=OUTPUT_NAMES):
    """The instance's current outputs (every output, in value-reference order, by default)."""
    return np.array(r.fmu.getReal([r.vr(o) for o in names]))


def step_run(r, accel, h=0.02, t0=0.0, names=OUTPUT_NAMES):
    """Step an initialised instance through accel (held over each step); every fmi2DoStep must
    return fmi2OK. Returns the outputs after each step, one row per step."""
    vin, vrs = [r.vr("ground_acceleration")], [r.vr(o) for o in names]
    rows = []
    for i, u in enumerate(accel):
        r.fmu.setReal(vin, [float(u)])
        assert r.do_step_status(t0 + i * h, h) == 0
        rows.append(r.fmu.getReal(vrs))
    return np.array(rows)


def steps(r, accel, t0=0.0, h=0.02):
    """step_run, returning only the outputs after the last step."""
    step_run(r, accel, h, t0)
    return outputs(r)


def run_kernel(params, samples, dt, m=1):
    """The kernel's stepper over the record (linear between samples) at step dt/m: every
    output at t = 0, h, 2h, ... (h = dt/m), one row each."""
    from isofmu.fmu import kernel
    from isofmu.fmu import model as fmu_model
    k = fmu_model.Model(params)
    h = dt / m
    assert k.select(h) is None
    buf = [0.0] * len(OUTPUT_NAMES)
    rows = [list(buf)]
    for i in range(len(samples) - 1):
        slope = (samples[i + 1] - samples[i]) / dt
        for j in range(m):
            assert k.step(buf, 0, samples[i] + slope * j * h, slope)
            rows.append(list(buf))
    return np.array(rows)


def logged(r, *words):
    """Whether one log message of the instance holds every one of words."""
    return any(all(w in m for w in words) for _, _, m in r.messages)


def fresh_instance_works(fmu_path, unzipped, reference, accel=SHORT_INPUT):
    """A new instance in this process runs accel exactly as the reference run did."""
    from isofmu.engine.runner import FmuRunner
    with FmuRunner(fmu_path, "after", unzipped) as r:
        assert np.array_equal(r.run(accel, 0.02, OUTPUT_NAMES), reference)


def simulate(fmu_path, t, a, h, stop=None, outputs=None, **params):
    """fmpy.simulate_fmu with the record (t, a) as the ground acceleration input."""
    import fmpy
    sig = np.array(list(zip(t, a)), dtype=[("time", float), ("ground_acceleration", float)])
    return fmpy.simulate_fmu(str(fmu_path), stop_time=t[-1] if stop is None else stop,
                             output_interval=h, input=sig, start_values=params,
                             output=outputs)


# -- reading an FMU ----------------------------------------------------------------------------

def model_description_xml(fmu_path):
    """The FMU's modelDescription.xml, parsed (ElementTree root)."""
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def scalar_variables(md):
    """{name: ScalarVariable element} of a parsed model description."""
    return {sv.get("name"): sv for sv in md.find("ModelVariables")}


def run_stdlib_only(resources, body, forbidden=("numpy", "scipy")):
    """Run body under python -S (no site-packages) after importing the FMU's entry module from
    resources as ``s``; then no module of forbidden and nothing from site-packages may be
    loaded. The snippet must print 'ok'."""
    code = (
        "import importlib, sys; sys.path.insert(0, sys.argv[1]);"
        "s = importlib.import_module(open(sys.argv[1] + '/slavemodule.txt').read().strip());"
        + body +
        f"bad = sorted(k for k in sys.modules if k.split('.')[0] in {tuple(forbidden)!r});"
        "assert not bad, bad;"
        "assert not any('site-packages' in (getattr(v, '__file__', '') or '') "
        "for v in list(sys.modules.values())); print('ok')")
    run = subprocess.run([sys.executable, "-S", "-c", code, str(resources)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr


# -- the command line and scenario files ------------------------------------------------------

def isofmu_run(*args):
    """``isofmu run ARGS`` through cli.main: the exit code."""
    from isofmu import cli
    return cli.main(["run", *map(str, args)])


def isofmu_sweep(*args):
    """``isofmu sweep ARGS`` through cli.main: the exit code."""
    from isofmu import cli
    return cli.main(["sweep", *map(str, args)])


def summary_of(out):
    """The summary.json of a results folder, parsed."""
    return json.loads((Path(out) / "summary.json").read_text())


@pytest.fixture(scope="module")
def elcentro_run(fmu_path, tmp_path_factory):
    """The default scenario (El Centro, isolated and fixed base) run once per test module:
    (results folder, summary)."""
    out = tmp_path_factory.mktemp("elcentro")
    assert isofmu_run(ELCENTRO_SCENARIO, "--quiet", "--out", out, "--fmu", fmu_path,
                      "--figures", "all") == 0  # SVG and PNG: the tests read both
    return out, summary_of(out)


def reference_outputs(a, fixed_base):
    """Table 22.2's scipy-expm response of eq. 22.11 (reference.foh_response) to ``a`` at 0.02 s,
    linear between samples (isofmu run's default), as the FMU's outputs: (t, {output: history}). The
    base shear and drift are those of the storey spring and dashpot; a fixed base moves with
    the ground."""
    from reference import TABLE_22_2, foh_response, mck
    x, v, acc = foh_response(*mck(fixed_base=fixed_base), a, 0.02)
    k_s, c_s = TABLE_22_2["structure.stiffness"], TABLE_22_2["structure.damping"]
    if fixed_base:
        drift, drift_rate = x[:, 1], v[:, 1]
        base_disp, base_acc = np.zeros(len(x)), a
    else:
        drift, drift_rate = x[:, 1] - x[:, 2], v[:, 1] - v[:, 2]
        base_disp, base_acc = x[:, 2], acc[:, 2]
    return np.arange(len(x)) * 0.02, {
        "structure.acceleration": acc[:, 1], "equipment.acceleration": acc[:, 0],
        "base.displacement": base_disp, "base.acceleration": base_acc,
        "structure.base_shear": k_s * drift + c_s * drift_rate, "structure.drift": drift}


def read_table(path):
    """(header, rows) of a CSV the tools write (sweep.csv, suite.csv, ...), as strings."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def interrupt_after(monkeypatch, k):
    """Make a sweep's k + 1st FMU run raise KeyboardInterrupt (as Ctrl-C would); the list of
    (point index, record index) of the runs done before it, filled as they run."""
    from isofmu.engine import executor
    real, calls = executor._worker_run, []

    def dying(index, params, motion=0):
        if len(calls) == k:
            raise KeyboardInterrupt
        calls.append((index, motion))
        return real(index, params, motion)
    monkeypatch.setattr(executor, "_worker_run", dying)
    return calls


def on_every_executor(path, tmp_path, fmu_path):
    """The results folders of the sweep (or suite) ``path`` run by 1 and by 2 local worker
    processes and by the workers of a Dask LocalCluster (two processes), in that order."""
    from distributed import LocalCluster
    outs = []
    for workers in (1, 2):
        out = tmp_path / f"local{workers}"
        assert isofmu_sweep(path, "--workers", workers, "--quiet", "--out", out, "--fmu",
                            fmu_path) == 0
        outs.append(out)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        assert isofmu_sweep(path, "--scheduler", cluster.scheduler_address, "--quiet", "--out",
                            out, "--fmu", fmu_path) == 0
        outs.append(out)
        assert summary_of(out)["executor"].startswith("dask tcp://")
    return outs


def write_scenario(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


#: a minimal valid scenario: one second of El Centro (path relative to the checkout)
GOOD_SCENARIO = """
[scenario]
name = "t"
[ground_motion]
record = "records/elcentro_1940_ns.csv"
[simulation]
stop_time = 1.0
"""

#: a sweep of the equipment frequency ratio on a coarse grid (Fig. 22.14)
COARSE_SWEEP = """
[scenario]
name = "coarse"
[model]
equipment.damping_ratio = 0.05
[ground_motion]
record = "{record}"
scale_to_pga = 3.4155
[simulation]
outputs = ["equipment.acceleration", "structure.acceleration", "base.acceleration"]
[[case]]
name = "isolated"
[sweep]
equipment.frequency_ratio = {{ spacing = "log", from = 0.1, to = 10.0, count = {count} }}
[[sweep.expect]]
output = "equipment.acceleration"
stat = "argmax"
min = 0.15
max = 0.35
why = "Fig. 22.14, on a coarse grid"
"""


def coarse_sweep(tmp_path, count=9, name="s.toml"):
    p = tmp_path / name
    p.write_text(COARSE_SWEEP.format(record=ELCENTRO, count=count))
    return p


# -- parameter sets for property-based tests ---------------------------------------------------

def physical_parameters(factor=100.0, damped=True):
    """A hypothesis strategy of valid parameter sets around Table 22.2: every mass and
    stiffness within factor of it (log-uniform), damping ratios 0-30 % (or none), isolated or
    fixed base (the strategy of tests/kernel/test_kernel_properties.py)."""
    import math

    from hypothesis import strategies as st

    from isofmu.fmu import structure_interface as interface

    @st.composite
    def draw_parameters(draw):
        p = dict(interface.DEFAULTS)
        for k, m, _ in GROUPS.values():
            for name in (k, m):
                p[name] = interface.DEFAULTS[name] * factor ** draw(st.floats(-1.0, 1.0))
        for k, m, c in GROUPS.values():
            zeta = draw(st.floats(0.0, 0.3)) if damped else 0.0
            p[c] = 2.0 * zeta * math.sqrt(p[k] * p[m])
        p["fixed_base"] = draw(st.booleans())
        return p

    return draw_parameters()


# -- the FMU of a module whose every test runs on both FMUs (import as fmu_path, unzipped) -----

@pytest.fixture(scope="module")
def fmu_path_of_any(any_fmu):
    return any_fmu.path


@pytest.fixture(scope="module")
def unzipped_of_any(any_fmu):
    return any_fmu.unzipped


# -- the bearing laws: one typical parameter set per registered law ---------------------------

#: test data for every law of the registry (isofmu.fmu.laws.LAWS), over Table 22.2: the generic
#: tests (energy balance, twin equality, state round trip, validation, OpenSees) run over every
#: registered law; a law added without an entry here fails test_every_law_has_test_parameters
LAW_EXAMPLES = {
    1: {"bearing.model": 1},
    2: {"bearing.model": 2, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
        "bearing.yield_force": 2.2e5, "bearing.damping": 0.0},
    3: {"bearing.model": 3, "bearing.friction_coefficient": 0.05, "bearing.damping": 0.0},
    4: {"bearing.model": 4, "bearing.friction_coefficient": 0.05, "bearing.radius": 1.55,
        "bearing.damping": 2.0e4},
    5: {"bearing.model": 5, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
        "bearing.yield_force": 2.2e5, "bearing.damping": 0.0, "bearing.bouc_wen_n": 2.0},
}
#: a finite stick stiffness for the laws whose Newmark-beta needs one (OpenSees' ElasticPP too)
NEWMARK_STICK = {"bearing.stick_stiffness": 5e8}


def registered_laws(nonlinear=True):
    """The registered law codes (the nonlinear ones by default), for parametrize."""
    from isofmu.fmu import laws
    return [c for c, law in laws.LAWS.items() if not nonlinear or law.family != laws.LINEAR]


def law_example(code, integrator=1):
    """LAW_EXAMPLES[code], with a finite stick where Newmark-beta needs one."""
    from isofmu.fmu import laws
    p = dict(LAW_EXAMPLES[code], integrator=integrator)
    if integrator == 2 and laws.LAWS[code].rigid_stick:
        p.update(NEWMARK_STICK)
    return p

