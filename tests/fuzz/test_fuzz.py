"""Coverage-guided fuzzing of the C side (issue 20): libFuzzer targets built with clang's
-fsanitize=fuzzer,address,undefined from the current sources, each run for a bounded time from
a small seed corpus of real inputs, failing on any crash, sanitizer report, broken invariant or
hang (an input running past -timeout), and the inputs they found replayed as regressions
(tests/fuzz/regressions/<target>/, each named for what it found):

* fuzz_fmu_state.c: the native FMU's FMU-state deserializer, fmi2SetFMUstate and steps, seeded
  with real serialized states of every law (and a mode that makes the checksum of any bytes
  valid, to reach the values behind it);
* fuzz_fmu_calls.c: sequences of FMI calls in any state with any value, seeded with a
  master's ordinary session;
* fuzz_engine.c: the C engine's run request, seeded with El Centro runs of every law.

FUZZ_SECONDS (default 30 s a target) bounds a run; the seeds are written fresh (the state
layout follows the interface table)."""

import math
import os
import shutil
import struct
import subprocess
from pathlib import Path

import fmpy
import pytest

from helpers import LAW_EXAMPLES, TESTS, law_example
from isofmu.engine.runner import FmuRunner
from isofmu.fmu.structure_interface import VARIABLES
from isofmu.packaging.build import engine_sources, native_sources
from isofmu.packaging.fmus import NATIVE

FUZZ = TESTS / "fuzz"
TARGETS = ("fuzz_fmu_state", "fuzz_fmu_calls", "fuzz_engine")
KERNEL = ("linalg.c", "messages.c", "kernel.c", "laws.c", "bearings.c", "model.c")
#: what the FMU targets add (they #include fmi2Functions.c for its statics)
FMU_PLUMBING = ("fmi2_common.c",)
SECONDS = int(os.environ.get("FUZZ_SECONDS", "30"))
FLAGS = ["-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all", "-g", "-O1",
         "-std=c99", "-Wall", "-Wextra", "-Werror"]
VR = {v.name: vr for vr, v in enumerate(VARIABLES)}


@pytest.fixture(scope="module")
def fuzzers(tmp_path_factory):
    """The three targets, compiled from the current sources and generated headers."""
    clang = shutil.which("clang")
    assert clang, "the fuzz targets need clang (with libclang-rt's libFuzzer)"
    src = tmp_path_factory.mktemp("fuzz_src")
    for name, text in {**native_sources(NATIVE, "00000000-0000-0000-0000-000000000000"),
                       **engine_sources()}.items():
        (src / name).write_text(text)
    fmi = Path(fmpy.__file__).resolve().parent / "c-code"
    out = {}
    for target in TARGETS:
        extra = ["engine.c"] if target == "fuzz_engine" else list(FMU_PLUMBING)
        exe = src / target
        build = subprocess.run([clang, *FLAGS, f"-I{src}", f"-I{fmi}", f"-I{FUZZ}", "-o",
                                str(exe), str(FUZZ / f"{target}.c")]
                               + [str(src / n) for n in KERNEL + tuple(extra)] + ["-lm"],
                               capture_output=True, text=True, timeout=300)
        assert build.returncode == 0, build.stderr[-3000:]
        out[target] = exe
    return out


# -- seeds: real inputs, encoded as each target reads its bytes (fuzz_common.h) ---------------

SPECIAL = [0.0, -0.0, 1.0, -1.0, 0.02, 0.5, 2.0, 1e-300, -1e-300, 1e300, -1e300, 5e-324,
           1.7e308, 3000.0, 8.258e6, 3e5, 3.303e7, 1e5, 2.546e6, 1.6, 0.05, 2e5, 0.1, 1e-12,
           1e15, 1e16, 100.0, 1e-3, 10.0, 0.25]


def double(x):
    """take_double's bytes for x."""
    if x != x:
        return bytes([0])
    if math.isinf(x):
        return bytes([1 if x > 0 else 2])
    for k, s in enumerate(SPECIAL):
        if s == x and math.copysign(1.0, s) == math.copysign(1.0, x):
            return bytes([3 + k])
    return bytes([255]) + struct.pack("<d", x)


def integer(x):
    """take_int's bytes for a small x (0 .. 6 are its specials)."""
    assert 0 <= x <= 6
    return bytes([x])


def op(code, vr=0, args=b""):
    return bytes([code, vr]) + args


def state_seeds(native_fmu_path, elcentro_scaled):
    """Serialized states of the native FMU: every law, both integrators, after 30 steps of El
    Centro; and before initialisation, in it and terminated. Each once as it is (mode 0) and
    once through the checksum-fixing mode (1), logging on in half of them."""
    _, a = elcentro_scaled
    blobs = []
    for code in LAW_EXAMPLES:
        for integrator in (1, 2):
            with FmuRunner(native_fmu_path, "seed") as r:
                r.initialize(law_example(code, integrator))
                for n in range(30):
                    r.set({"ground_acceleration": float(a[50 + n])})
                    r.do_step_status(n * 0.02, 0.02)
                blobs.append(r.fmu.serializeFMUstate(r.fmu.getFMUstate()))
                r.fmu.terminate()
                blobs.append(r.fmu.serializeFMUstate(r.fmu.getFMUstate()))
                r._stepping = False
    with FmuRunner(native_fmu_path, "seed") as r:
        blobs.append(r.fmu.serializeFMUstate(r.fmu.getFMUstate()))
        r.fmu.setupExperiment(startTime=0.0)
        r.fmu.enterInitializationMode()
        blobs.append(r.fmu.serializeFMUstate(r.fmu.getFMUstate()))
        r.fmu.freeInstance()
        r._freed = True
    return [bytes([mode]) + blob for k, blob in enumerate(blobs) for mode in (k % 2 * 2, 1)]


def call_seeds():
    """A master's sessions: set up, parameters, initialise, steps, a state taken, restored and
    round-tripped through its bytes, terminate, reset, again with another law."""
    session = []
    for law in (1, 2, 3, 5):
        s = bytes([1])  # logging on
        s += op(0, 0, double(0.0)) + op(1)
        s += op(10, VR["bearing.model"], integer(law) + bytes([0]))
        s += op(10, VR["integrator"], integer(2 if law == 3 else 1) + bytes([0]))
        if law == 3:
            s += op(8, VR["bearing.stick_stiffness"], double(1e15))
        s += op(2)
        for k in range(6):
            s += op(9, 0, double([0.5, -1.0, 2.0, -0.1, 1.0, 0.02][k]) + bytes([0])) + op(3)
        s += op(12) + op(3) + op(13) + op(14, 0, bytes([7, 0])) + op(5, 0, double(0.1))
        s += op(15, 0, integer(1) + double(2.0)) + op(16, 0, bytes([1, 2]))
        s += op(11, VR["structure.acceleration"]) + op(6) + op(7)
        session.append(s)
    return session


def engine_seeds(elcentro_scaled):
    """Runs of 40 steps of El Centro: every law, held and with the slope, every array."""
    _, a = elcentro_scaled
    seeds = []
    for code, params in LAW_EXAMPLES.items():
        for flags in (0b11110, 0b11100):
            changes = [(VR[n], v) for n, v in params.items()]
            s = bytes([len(changes)])
            for vr, value in changes:
                kind = VARIABLES[vr].type
                s += bytes([vr]) + (double(float(value)) if kind == "Real"
                                    else integer(int(value)))
            s += bytes([flags, 40])
            for n in range(40):
                s += double(float(a[60 + n])) + double(float((a[61 + n] - a[60 + n]) / 0.02))
            s += bytes([3]) + bytes([0, 7, 20])
            seeds.append(s)
    return seeds


@pytest.fixture(scope="module")
def corpora(tmp_path_factory, native_fmu_path, elcentro_scaled):
    out = {}
    for target, seeds in (("fuzz_fmu_state", state_seeds(native_fmu_path, elcentro_scaled)),
                          ("fuzz_fmu_calls", call_seeds()),
                          ("fuzz_engine", engine_seeds(elcentro_scaled))):
        folder = tmp_path_factory.mktemp(f"corpus_{target}")
        for k, seed in enumerate(seeds):
            (folder / f"seed{k:03d}").write_bytes(seed)
        out[target] = folder
    return out


def fuzz(exe, args, tmp_path, timeout):
    run = subprocess.run([str(exe), *map(str, args), "-timeout=10", "-rss_limit_mb=2048",
                          f"-artifact_prefix={tmp_path}/"], capture_output=True, text=True,
                         timeout=timeout, env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1",
                                                   UBSAN_OPTIONS="print_stacktrace=1"))
    found = sorted(p.name for p in tmp_path.iterdir() if p.name.split("-")[0] in
                   ("crash", "timeout", "leak", "oom", "slow-unit"))
    report = run.stderr[-4000:]
    for bad in ("ERROR: libFuzzer", "runtime error", "AddressSanitizer", "invariant broken"):
        assert bad not in run.stderr, report
    assert run.returncode == 0 and not found, (found, report)
    return run.stderr


@pytest.mark.parametrize("target", TARGETS)
def test_the_fuzzer_finds_nothing(fuzzers, corpora, tmp_path, target):
    """A bounded run from the seeds (-seed=1, FUZZ_SECONDS): no crash, no sanitizer report,
    no broken invariant, no input past the 10 s timeout."""
    log = fuzz(fuzzers[target], [corpora[target], f"-max_total_time={SECONDS}", "-seed=1",
                                 "-print_final_stats=1"], tmp_path, SECONDS + 240)
    assert "Done" in log, log[-2000:]
    print(*(line for line in log.splitlines() if "DONE" in line or "stat::" in line), sep="\n")


#: what the fuzzers found: (target, input file)
FOUND = [(t, p) for t in TARGETS for p in sorted((FUZZ / "regressions" / t).glob("*"))]


@pytest.mark.parametrize("target,path", FOUND, ids=[f"{t}/{p.name}" for t, p in FOUND])
def test_what_the_fuzzers_found_stays_fixed(fuzzers, tmp_path, target, path):
    """Each input a fuzzer found, replayed: it runs through (no sanitizer report, no broken
    invariant) within the timeout. sliding_subnormal_step_hang: a sliding bearing at
    h = 2.6e-322 s, where the bisection of the event location looped on adjacent doubles
    (a hang; also tests/nonlinear/test_bearing_budget.py); exact_map_overflowed_expm:
    h = 1e307 on the exact map, where linalg_expm converted ceil(log2(inf)) to int (UBSan;
    also tests/kernel/test_native_kernel.py); bouc_wen_many_substeps_budget: a 2 kg structure
    on a Bouc-Wen bearing of F_y = 1.2e-226 N, 13 641 substeps a step, 14 million RK4 steps
    (7.2 s) before the discard (now BW_MAX_STEPS; also test_bearing_budget.py)."""
    log = fuzz(fuzzers[target], [path], tmp_path, 120)
    assert log.count("Executed ") == 1, log[-2000:]
