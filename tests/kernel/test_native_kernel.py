"""The native kernel (fmu_src/native/: kernel.c, laws.c, bearings.c, model.c; C99, libc/libm)
against the Python kernel it twins: maps, stepper, calculated parameters and parameter
validation, over random parameter sets, both integrators, fixed and isolated, zero- and
first-order hold, several step sizes. Compiled here with gcc against the interface header
generated from the interface table."""

import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest

from helpers import GROUPS
from isofmu.packaging.build import native_sources
from isofmu.fmu import kernel
from isofmu.fmu import model as fmu_model
from isofmu.fmu import structure_interface as interface
from isofmu.packaging.fmus import KERNEL_ROOMS, NATIVE
from isofmu.paths import FMU_SRC

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
VARS = interface.VARIABLES
VR = {v.name: i for i, v in enumerate(VARS)}
N_OUT = len(interface.OUTPUT_NAMES)
FIRST_OUT = VR[interface.OUTPUT_NAMES[0]]
FIRST_CALC = VR[interface.CALCULATED[0].name]


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("native")
    for name, text in native_sources(NATIVE, "test").items():  # interface.h, as the build
        (tmp / name).write_text(text)
    lib = tmp / "model.so"
    subprocess.run(["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-fPIC", "-shared", f"-I{tmp}", f"-I{FMU_SRC / 'native'}", "-o", str(lib)]
                   + [str(FMU_SRC / "native" / f"{room}.c") for room in KERNEL_ROOMS] + ["-lm"],
                   check=True)
    so = ctypes.CDLL(str(lib))
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    so.model_validate.argtypes = [dp, ip, ctypes.c_char_p, ctypes.c_size_t]
    so.kernel_calculated.argtypes = [dp, ip, dp]
    so.model_init.argtypes = [ctypes.c_void_p, dp, ip]
    so.model_select.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p,
                                ctypes.c_size_t]
    so.model_select.restype = ctypes.c_char_p
    so.model_step.argtypes = [ctypes.c_void_p, dp, ctypes.c_double, ctypes.c_double]
    # a Model * is its Structure * (its first member)
    so.kernel_exact_map.argtypes = so.kernel_newmark_map.argtypes = [ctypes.c_void_p,
                                                                     ctypes.c_double, dp]
    so.model_sizeof.restype = ctypes.c_size_t
    return so


def arrays(p):
    """The value arrays of the FMU for the parameter set p: Reals and Integers/Booleans."""
    r = (ctypes.c_double * len(VARS))(*[float(p.get(v.name, 0.0)) if v.type == "Real" else 0.0
                                        for v in VARS])
    i = (ctypes.c_int * len(VARS))(*[int(p.get(v.name, 0)) if v.type != "Real" else 0
                                     for v in VARS])
    return r, i


def random_parameters(rng, fixed_base, integrator, substeps):
    """Around Table 22.2: every mass and stiffness within a factor 10, damping 0-20 %."""
    p = dict(interface.DEFAULTS, fixed_base=fixed_base, integrator=integrator,
             substeps=substeps)
    for k, m, c in GROUPS.values():
        p[k] *= 10 ** rng.uniform(-1, 1)
        p[m] *= 10 ** rng.uniform(-1, 1)
        p[c] = 2 * rng.uniform(0, 0.2) * math.sqrt(p[k] * p[m])
    return p


def model(native, p):
    buf = ctypes.create_string_buffer(native.model_sizeof())
    r, i = arrays(p)
    native.model_init(buf, r, i)
    return buf


@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("fixed_base", [False, True])
def test_maps_equal_the_python_kernel(native, integrator, fixed_base):
    rng = np.random.default_rng(3 + integrator + 2 * fixed_base)
    for _ in range(10):
        p = random_parameters(rng, fixed_base, integrator, 1)
        h = 10 ** rng.uniform(-3, -0.5)
        m = (ctypes.c_double * 48)()
        fn = native.kernel_exact_map if integrator == 1 else native.kernel_newmark_map
        assert fn(model(native, p), h, m) == 0
        ref = (kernel.exact_map if integrator == 1 else kernel.newmark_map)(p, h)
        got = np.array(m[:])
        want = np.concatenate([np.ravel(ref[0]), ref[1], ref[2]])
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), (p, h)


@pytest.mark.parametrize("integrator,substeps", [(1, 1), (2, 1), (1, 3), (2, 4)])
@pytest.mark.parametrize("fixed_base", [False, True])
def test_steps_equal_the_python_kernel_over_el_centro(native, elcentro_scaled, integrator,
                                                     substeps, fixed_base):
    """Every output, zero- and first-order hold, the step size changing mid-run: equal to
    1e-12 of its peak."""
    _, a = elcentro_scaled
    rng = np.random.default_rng(17 + substeps)
    for trial in range(3):
        p = random_parameters(rng, fixed_base, integrator, substeps)
        assert_twins_agree(native, p, a, 600, slopes=trial > 0)


def twin_runs(native, p, a, steps, slopes):
    """Both kernels over a[:steps] at h = 0.02 s, then 0.01 s from half way (a change of step
    size mid-run), zero-order hold or the record's slopes: (native rows, Python rows)."""
    md = model(native, p)
    k = fmu_model.Model(p)
    out = (ctypes.c_double * N_OUT)()
    ref = [0.0] * N_OUT
    got_rows, ref_rows = [], []
    for n in range(steps):
        h = 0.02 if n < steps // 2 else 0.01
        slope = (a[n + 1] - a[n]) / 0.02 if slopes else 0.0
        assert native.model_select(md, h, ctypes.create_string_buffer(300), 300) is None
        assert k.select(h) is None
        assert native.model_step(md, out, a[n], slope) == 0
        assert k.step(ref, 0, a[n], slope)
        got_rows.append(out[:])
        ref_rows.append(list(ref))
    return np.array(got_rows), np.array(ref_rows)


def assert_twins_agree(native, p, a, steps, slopes):
    """Every output of the two kernels equal to 1e-12 of its peak; the Python rows."""
    got, want = twin_runs(native, p, a, steps, slopes)
    peak = np.max(np.abs(want), axis=0)
    err = np.max(np.abs(got - want), axis=0)
    bad = [(interface.OUTPUT_NAMES[j], err[j] / peak[j]) for j in range(N_OUT)
           if not err[j] <= 1e-12 * (peak[j] if peak[j] > 0 else 1.0)]
    assert not bad, (bad, p)
    return want


def test_calculated_parameters_equal_the_python_kernel(native):
    rng = np.random.default_rng(5)
    for fixed_base in (False, True):
        for _ in range(10):
            p = random_parameters(rng, fixed_base, 1, 1)
            r, i = arrays(p)
            out = (ctypes.c_double * len(interface.CALCULATED))()
            native.kernel_calculated(r, i, out)
            want = kernel.calculated_parameters(p)
            assert np.allclose(out[:], want, rtol=1e-13, atol=0), (out[:], want)
    r, i = arrays(dict(interface.DEFAULTS, **{"base.mass": -1.0}))
    out = (ctypes.c_double * len(interface.CALCULATED))()
    native.kernel_calculated(r, i, out)
    assert all(math.isnan(x) for x in out)  # as the FMU reports invalid parameters


def refused_alike(native, p):
    """The native kernel refuses p with the Python kernel's message, word for word."""
    r, i = arrays(p)
    msg = ctypes.create_string_buffer(300)
    assert native.model_validate(r, i, msg, 300) == 1
    with pytest.raises(kernel.ParameterError) as err:
        fmu_model.validate(p)
    assert msg.value.decode() == str(err.value)


@pytest.mark.parametrize("name,value", [
    ("equipment.mass", 0.0), ("structure.mass", -3.5), ("base.mass", math.nan),
    ("bearing.stiffness", -1e-300), ("equipment.damping", math.inf), ("integrator", 3),
    ("substeps", 0), ("newmark_gamma", math.nan), ("newmark_beta", -math.inf),
    ("structure.stiffness", -123456789.0), ("bearing.damping", -1e16),
    ("equipment.stiffness", -0.0001), ("newmark_start", 3), ("newmark_start", 0),
])
def test_validation_messages_equal_the_python_kernel(native, name, value):
    refused_alike(native, dict(interface.DEFAULTS, **{name: value}))


def test_newmark_stability_messages_equal_the_python_kernel(native):
    for gamma, beta in ((0.4, 0.25), (0.5, 0.2), (0.8, 0.3)):
        refused_alike(native, dict(interface.DEFAULTS, integrator=2, newmark_gamma=gamma,
                                   newmark_beta=beta))
    r, i = arrays(dict(interface.DEFAULTS))
    assert native.model_validate(r, i, ctypes.create_string_buffer(300), 300) == 0


def test_unusable_step_sizes_are_refused(native):
    md = model(native, dict(interface.DEFAULTS))
    why = ctypes.create_string_buffer(300)
    for h in (0.0, -0.02, math.nan, math.inf):
        assert native.model_select(md, h, why, 300) is not None
        assert "must be positive and finite" in why.value.decode()
    for integrator, h in ((1, 1e300), (2, 1e200), (2, 1e300), (1, 50.0), (2, 50.0)):
        p = dict(interface.DEFAULTS, integrator=integrator)
        refused = native.model_select(model(native, p), h, why, 300) is not None
        assert refused == (fmu_model.Model(p).select(h) is not None), (integrator, h)
        assert not refused or "is unusable" in why.value.decode()



def test_an_exponential_that_overflows_is_nan_in_both_kernels(native):
    """Found by fuzz_engine (UBSan: ceil(log2(inf)) converted to int in linalg_expm): a matrix
    with an infinite or NaN entry, or a row whose norm overflows (1e308 + 1e308), has no
    exponential; both kernels give NaNs (before: C's squaring count was undefined behaviour,
    the Python kernel raised OverflowError), so h = 1e307 on the exact map (h A overflows) is
    refused by both in the same words (before: the Python kernel's "cannot be computed
    (OverflowError: cannot convert float infinity to integer)")."""
    from isofmu.fmu import linalg
    native.linalg_expm.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                                   ctypes.POINTER(ctypes.c_double)]
    for a in ([[math.inf, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.0, math.nan]],
              [[1e308, 1e308], [0.0, 1.0]], [[1.0, 2.0, 0.0], [0.0, -math.inf, 0.0],
                                              [0.0, 0.0, 3.0]]):
        n = len(a)
        out = (ctypes.c_double * (n * n))()
        native.linalg_expm(n, (ctypes.c_double * (n * n))(*np.ravel(a)), out)
        assert all(math.isnan(x) for x in out[:]), a
        assert all(math.isnan(x) for row in linalg.expm(a) for x in row), a
    why = ctypes.create_string_buffer(300)
    for h in (1e307, 1.7e308):
        p = dict(interface.DEFAULTS)
        want = fmu_model.Model(p).select(h)
        assert want == (f"communication step size {h!r} is unusable: its discrete map is not "
                        "finite; the step is discarded")
        assert native.model_select(model(native, p), h, why, 300) is not None
        assert why.value.decode() == want

# -- the nonlinear bearing laws (fmu_src/native/laws.c, bearings.c against laws.py, bearings.py)

def random_bearing(rng, law, integrator, substeps):
    """Around Table 22.2 (masses and stiffnesses within a factor 3), with the law's parameters
    drawn where it yields or slides under El Centro: F_y 2-20 % of W, alpha 0-0.3, mu 0-0.12,
    R 0.5-4 m, a rigid or finite stick (finite for Newmark)."""
    p = dict(interface.DEFAULTS, integrator=integrator, substeps=substeps)
    for k, m, _ in GROUPS.values():
        p[k] *= 3 ** rng.uniform(-1, 1)
        p[m] *= 3 ** rng.uniform(-1, 1)
    w = (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * 9.80665
    p.update({"bearing.model": law, "bearing.damping": p["bearing.damping"] * rng.uniform(0, 1),
              "bearing.yield_force": w * rng.uniform(0.02, 0.2),
              "bearing.post_yield_ratio": rng.uniform(0.0, 0.3),
              "bearing.friction_coefficient": rng.uniform(0.0, 0.12),
              "bearing.radius": rng.uniform(0.5, 4.0),
              "bearing.bouc_wen_a": rng.uniform(0.7, 1.3),
              "bearing.bouc_wen_n": rng.uniform(1.0, 4.0),
              "bearing.bouc_wen_beta": rng.uniform(0.2, 0.8),
              "bearing.bouc_wen_gamma": rng.uniform(-0.1, 0.6)})
    # admissible (issue 20: beta >= |gamma|), the draws as before
    p["bearing.bouc_wen_gamma"] = min(p["bearing.bouc_wen_gamma"], p["bearing.bouc_wen_beta"])
    if law in (2, 5):
        p["bearing.stiffness"] *= 10.0  # the initial stiffness of a lead-rubber bearing
    elif integrator == 2 or rng.uniform() < 0.5:
        p["bearing.stick_stiffness"] = w / 1e-3 * 10 ** rng.uniform(0, 1)  # D_y 0.1-1 mm
    return p


@pytest.mark.parametrize("integrator,substeps", [(1, 1), (2, 1), (1, 3), (2, 2)])
@pytest.mark.parametrize("law", [2, 3, 4, 5])
def test_bearing_steps_equal_the_python_kernel_over_el_centro(native, elcentro_scaled, law,
                                                             integrator, substeps):
    """Every output of every law, zero- and first-order hold, the step size changing mid-run
    and the FMU state (the outputs) carried: equal to 1e-12 of its peak (the C twin runs the
    same operations in the same order: it is bit-identical on this machine)."""
    _, a = elcentro_scaled
    rng = np.random.default_rng(100 * law + 10 * integrator + substeps)
    for trial in range(3):
        p = random_bearing(rng, law, integrator, substeps)
        want = assert_twins_agree(native, p, a, 500, slopes=trial > 0)
        assert np.any(want[:, interface.OUTPUT_NAMES.index("bearing.slip_state")] != 0.0) \
            or p["bearing.friction_coefficient"] < 0.03 or law in (2, 5)


@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("n", [1.0, 2.0])
def test_bouc_wen_with_n_1_or_2_is_bit_identical_to_the_python_kernel(native, elcentro_scaled,
                                                                     n, integrator):
    """Phi's power |z/D_y|^n is u and u * u for n = 1 and 2 in both twins (not pow, which was
    most of the RK4's time; random_bearing draws n from a continuum, so never these): every
    output of the lead-rubber bearing over El Centro equal bit for bit, both integrators."""
    _, a = elcentro_scaled
    p = random_bearing(np.random.default_rng(int(10 * n) + integrator), 5, integrator, 1)
    p["bearing.bouc_wen_n"] = n
    got, want = twin_runs(native, p, a, 500, slopes=True)
    assert np.array_equal(got, want)
    assert np.max(np.abs(want[:, interface.OUTPUT_NAMES.index("bearing.slip_state")])) > 0.5


@pytest.mark.parametrize("params", [
    {"bearing.model": 7}, {"bearing.model": 0}, {"bearing.model": 2, "bearing.yield_force": 0.0},
    {"bearing.model": 2, "bearing.yield_force": math.nan},
    {"bearing.model": 2, "bearing.post_yield_ratio": 1.5},
    {"bearing.model": 2, "bearing.post_yield_ratio": -math.inf},
    {"bearing.model": 3, "bearing.friction_coefficient": -0.1},
    {"bearing.model": 4, "bearing.friction_coefficient": math.inf},
    {"bearing.model": 4, "bearing.radius": 0.0}, {"bearing.model": 4, "bearing.radius": -2.5},
    {"bearing.model": 3, "bearing.stick_stiffness": -1.0},
    {"bearing.model": 3, "integrator": 2}, {"bearing.model": 4, "integrator": 2},
    {"bearing.model": 2, "bearing.stiffness": 0.0}, {"bearing.model": 6},
    {"bearing.model": 5, "bearing.stiffness": -1.0},
    {"bearing.model": 5, "bearing.yield_force": 0.0},
    {"bearing.model": 5, "bearing.post_yield_ratio": 2.0},
    {"bearing.model": 5, "bearing.bouc_wen_a": 0.0},
    {"bearing.model": 5, "bearing.bouc_wen_a": math.nan},
    {"bearing.model": 5, "bearing.bouc_wen_n": 0.5},
    {"bearing.model": 5, "bearing.bouc_wen_n": 25.0},
    {"bearing.model": 5, "bearing.bouc_wen_beta": math.inf},
    {"bearing.model": 5, "bearing.bouc_wen_gamma": -math.nan},
    {"bearing.model": 5, "bearing.bouc_wen_beta": 0.2, "bearing.bouc_wen_gamma": -0.2},
    {"bearing.model": 5, "bearing.bouc_wen_beta": -0.7, "bearing.bouc_wen_gamma": 0.3},
    {"bearing.model": 5, "bearing.bouc_wen_beta": -10.0, "bearing.bouc_wen_gamma": 10.5},
    {"bearing.model": 5, "bearing.bouc_wen_beta": 0.3, "bearing.bouc_wen_gamma": 0.6},
])
def test_bearing_validation_messages_equal_the_python_kernel(native, params):
    refused_alike(native, dict(interface.DEFAULTS, **params))


def test_bearing_step_sizes_refused_as_the_python_kernel(native):
    """A step needing more than bearings.MAX_SUBSTEPS event-detection substeps is refused with
    the Python kernel's message; a usable one is not."""
    why = ctypes.create_string_buffer(300)
    for law, h in ((2, 0.02), (3, 0.5), (2, 1e3), (4, 1e5), (3, math.inf), (5, 0.05), (5, 1e5)):
        p = dict(interface.DEFAULTS, **{"bearing.model": law})
        got = native.model_select(model(native, p), h, why, 300)
        want = fmu_model.Model(p).select(h)
        assert (got is None) == (want is None), (law, h, want)
        if want is not None:
            assert why.value.decode() == want, (law, h)
