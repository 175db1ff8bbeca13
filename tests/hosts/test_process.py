"""The processes of our tools that load the FMU (issue 10): their exit skips pythonfmu 0.7.0's
faulty library destructor, Ctrl-C ends a run with "interrupted" and 130 and publishes nothing,
pool workers ignore SIGINT and die with their parent, a broken --fmu is refused before it is
loaded, and the CLI's other environment problems are one line."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import pytest

from helpers import GOOD_SCENARIO, ROOT, write_scenario

ISOFMU = [sys.executable, "-m", "isofmu"]


def cli(*args, env=None, **kw):
    return subprocess.run([*ISOFMU, *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=600, **kw)


# -- exit --------------------------------------------------------------------------------------

_LOAD_AND_EXIT = """
import sys
from isofmu.engine.runner import FmuRunner
with FmuRunner(sys.argv[1]) as r:
    r.run([0.1] * 100, 0.02, ["structure.acceleration"])
print("done", flush=False)
sys.exit(7)
"""


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_exit_after_loading_the_fmu_has_no_invalid_access_under_valgrind(fmu_path):
    """Before: finalizePythonInterpreter read (and assigned) a shared_ptr freed by the exit
    handlers, in every process. ld.so's word-wise strncmp at dlopen is valgrind's known false
    positive and the only invalid read left."""
    run = subprocess.run(["valgrind", sys.executable, "-c", _LOAD_AND_EXIT, str(fmu_path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert run.returncode == 7 and run.stdout == "done\n", run.stderr[-3000:]
    records = re.split(r"\n==\d+== \n", run.stderr)  # valgrind's records, blank-line separated
    invalid = [r for r in records if "Invalid" in r or "free'd" in r or "Mismatched" in r]
    assert "finalizePythonInterpreter" not in run.stderr
    assert all("is_dst (dl-load.c" in r and "strncmp" in r for r in invalid
               if "Invalid read" in r), [r for r in invalid if "is_dst" not in r][:1]
    assert not [r for r in invalid if "Invalid read" not in r and "is_dst" not in r]


def test_the_cli_exits_cleanly_every_time_with_its_status_and_output(tmp_path, fmu_path):
    """Before: glibc aborted (134) about one run in seven after the results were published.
    Twelve at once, each into its own folder (into one folder all but the first are refused
    since issue 20: every command takes the folder's lock; tests/studies/test_output.py)."""
    scenario = write_scenario(tmp_path, GOOD_SCENARIO)
    outs = [tmp_path / f"out{i}" for i in range(12)]
    procs = [subprocess.Popen([*ISOFMU, "run", str(scenario), "--quiet", "--out", str(out),
                               "--fmu", str(fmu_path)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for out in outs]
    results = [(p.wait(timeout=600), p.stdout.read(), p.stderr.read()) for p in procs]
    assert [code for code, _, _ in results] == [0] * 12, results
    assert all(f"results in {out}/" in so and se == ""
               for out, (_, so, se) in zip(outs, results)), results


def test_the_exit_status_is_kept(tmp_path, fmu_path):
    scenario = write_scenario(tmp_path, GOOD_SCENARIO + """
[[expect]]
output = "structure.acceleration"
stat = "peak"
max = 1e-9
why = "fails on purpose"
""")
    run = cli("run", scenario, "--quiet", "--check", "--out", tmp_path / "o", "--fmu", fmu_path)
    assert run.returncode == 1 and "expectation(s) failed" in run.stderr, run.stderr


# -- Ctrl-C ------------------------------------------------------------------------------------

LONG_SCENARIO = GOOD_SCENARIO.replace("stop_time = 1.0", "stop_time = 53.0\nstep = 0.0002")


def _wait_until_loaded(pid, timeout=120.0):
    """Until the process has mapped the FMU's shared library (its steps start right after):
    a readiness signal that holds on a loaded machine, where a fixed sleep did not."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with open(f"/proc/{pid}/maps") as f:
                if "IsolatedStructureEquipment.so" in f.read():
                    return
        except OSError:
            return  # ended already: the assertions below say how
        time.sleep(0.02)
    raise AssertionError(f"process {pid} did not load the FMU in {timeout} s")


def test_ctrl_c_during_a_run_is_interrupted_130_and_publishes_nothing(tmp_path, fmu_path):
    """Before (20 tries): segfaults, exit 3 blaming the FMU, exit 0 with wrong results."""
    scenario = write_scenario(tmp_path, LONG_SCENARIO)
    tries = 12
    outs = [tmp_path / f"out{i}" for i in range(tries)]
    for out in outs:  # an earlier run's results, which must stay as they are
        out.mkdir()
        (out / "summary.json").write_text('{"earlier": true}')
    procs = [subprocess.Popen([*ISOFMU, "run", str(scenario), "--quiet", "--out", str(out),
                               "--fmu", str(fmu_path)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for out in outs]
    for i, p in enumerate(procs):
        _wait_until_loaded(p.pid)  # imports done, FMU loaded: the interrupt comes during the steps
        time.sleep(0.05 * i)  # at a different point of the run each
        p.send_signal(signal.SIGINT)
    results = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    assert [code for code, _ in results] == [130] * tries, results
    assert all(err == "isofmu: interrupted\n" for _, err in results), results
    for out in outs:
        assert sorted(os.listdir(out)) == ["summary.json"]
        assert (out / "summary.json").read_text() == '{"earlier": true}'


# -- pool workers ------------------------------------------------------------------------------

_POOL = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from isofmu.engine.process import init_worker
with ProcessPoolExecutor(1, mp_context=get_context("spawn"), initializer=init_worker) as pool:
    print(pool.submit(os.getpid).result(), flush=True)
    pool.submit(time.sleep, 600)
    time.sleep(600)
"""


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except OSError:
        return False


def test_a_pool_worker_ignores_sigint_and_dies_with_its_parent():
    parent = subprocess.Popen([sys.executable, "-c", _POOL], cwd=ROOT, stdout=subprocess.PIPE,
                              text=True)
    worker = int(parent.stdout.readline())
    try:
        os.kill(worker, signal.SIGINT)
        time.sleep(1.0)
        assert _alive(worker)
        parent.kill()  # kill -9
        parent.wait()
        deadline = time.monotonic() + 10
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker)
    finally:
        if _alive(worker):
            os.kill(worker, signal.SIGKILL)


# -- a broken --fmu ----------------------------------------------------------------------------

def _variant(fmu_path, dest, drop=(), replace=None):
    """A copy of the FMU without the members starting with drop, members replaced by bytes."""
    replace = replace or {}
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(dest, "w") as z:
        for item in src.infolist():
            if any(item.filename.startswith(d) for d in drop):
                continue
            data = src.read(item.filename)
            for key, new in replace.items():
                if key(item.filename):
                    data = new
            z.writestr(item, data)
    return dest


BROKEN = {
    "no-resources": (dict(drop=("resources/",)), "has no resources/ folder"),
    "no-binaries": (dict(drop=("binaries/",)), "has no binary for this platform"),
    "corrupt-so": (dict(replace={lambda n: n.endswith(".so"): b"\x7fELF garbage" * 100}),
                   "is not a 64-bit ELF shared library"),
    "truncated-so": (dict(replace={lambda n: n.endswith(".so"): None}),
                     "instantiating it crashed the process that loaded it"),
    "broken-module": (dict(replace={lambda n: n.endswith("_entry.py"): b"import nonexistent\n"}),
                      "cannot be instantiated"),
    "syntax-error": (dict(replace={lambda n: n.endswith("/kernel.py"): b"def (:\n"}),
                     "cannot be instantiated"),
}


@pytest.mark.parametrize("kind", BROKEN)
def test_a_broken_fmu_is_refused_in_one_line(tmp_path, fmu_path, kind):
    options, message = BROKEN[kind]
    if kind == "truncated-so":
        with zipfile.ZipFile(fmu_path) as z:
            so = next(n for n in z.namelist() if n.endswith(".so"))
            options = dict(replace={lambda n: n == so: z.read(so)[:4096]})
    bad = _variant(fmu_path, tmp_path / "IsolatedStructureEquipment.fmu", **options)
    scenario = write_scenario(tmp_path, GOOD_SCENARIO)
    run = cli("run", scenario, "--quiet", "--out", tmp_path / "o", "--fmu", bad)
    assert run.returncode == 2, (run.returncode, run.stderr)
    assert run.stderr.count("\n") == 1 and message in run.stderr, run.stderr
    assert run.stderr.startswith(f"isofmu: error: --fmu {bad}: ")
    assert not (tmp_path / "o").exists()


# -- the environment ---------------------------------------------------------------------------

def test_system_run_libcosim_without_libcosimpy_is_one_line(tmp_path):
    code = ("import sys; sys.modules['libcosimpy'] = None; from isofmu.cli import main; "
            f"sys.exit(main(['system', '--run', 'libcosim', '--out', {str(tmp_path)!r}]))")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "--run libcosim needs libcosimpy" in run.stderr


def test_system_run_ecos_without_a_loadable_ecospy_is_one_line(tmp_path):
    """ecospy's import fails without it, and with an OSError where its library's libtbb.so.12
    is missing: one line, exit 2, nothing written."""
    for stub in ("sys.modules['ecospy'] = None",
                 "import builtins; real = builtins.__import__; builtins.__import__ = lambda n, "
                 "*a, **k: (_ for _ in ()).throw(OSError('libtbb.so.12: cannot open shared "
                 "object file')) if n == 'ecospy' else real(n, *a, **k)"):
        code = (f"import sys; {stub}; from isofmu.cli import main; "
                f"sys.exit(main(['system', '--run', 'ecos', '--out', {str(tmp_path / 'o')!r}]))")
        run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                             text=True, timeout=600)
        assert run.returncode == 2, run.stderr
        assert run.stderr.count("\n") == 1 and "--run ecos needs ecospy" in run.stderr, run.stderr
        assert not (tmp_path / "o").exists()


def test_an_unbuildable_dist_folder_is_one_line_exit_3(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    scenario = write_scenario(tmp_path, GOOD_SCENARIO)
    run = cli("run", scenario, "--quiet", "--out", tmp_path / "o",
              env={"ISOFMU_DIST": str(blocker / "dist")})
    assert run.returncode == 3, run.stderr
    assert run.stderr.count("\n") == 1, run.stderr
    assert f"cannot be built into {blocker / 'dist'}/" in run.stderr


def test_an_unwritable_home_does_not_leak_matplotlib_warnings(tmp_path, fmu_path):
    home = tmp_path / "home"
    home.write_text("a file: nothing can be created below it")
    scenario = write_scenario(tmp_path, GOOD_SCENARIO)
    env = {"HOME": str(home), "XDG_CONFIG_HOME": "", "XDG_CACHE_HOME": "", "MPLCONFIGDIR": ""}
    run = cli("run", scenario, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""


def test_a_pga_too_large_for_the_model_fails_the_run_in_one_line(tmp_path, fmu_path):
    """Before: exit 0 with nan/inf in the CSV and null peaks. A PGA of 1e308 is now refused
    with the scenario (exit 2); so is a model whose response would overflow inside the FMU (a
    storey stiffness of 1.7e308 N/m: until issue 20 the FMU failed the run, exit 3; now the
    conditioning bound, the fastest mode at most 1e8 times as stiff as omega_1, refuses it with
    the scenario, exit 2, naming the parameter)."""
    scenario = write_scenario(tmp_path, GOOD_SCENARIO.replace(
        "[simulation]", "scale_to_pga = 1e308\n[simulation]"))
    run = cli("run", scenario, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "at most 1e+06 m/s2" in run.stderr
    assert not (tmp_path / "o").exists()
    scenario = write_scenario(tmp_path, GOOD_SCENARIO.replace(
        "[simulation]", "[model]\nstructure.stiffness = 1.7e308\n"
        "[simulation]"))
    run = cli("run", scenario, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "structure.stiffness = 1.7e+308" in run.stderr
    assert "at most 1e+08 times as stiff as omega_1" in run.stderr
    assert not (tmp_path / "o").exists()
