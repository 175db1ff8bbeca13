"""The Fig. 22.14 sweep as a plain OpenSeesPy script (the peer of ``isofmu sweep
scenarios/fig22_14_frequency_ratio.toml --engine batch`` in bench/bench_commands.py): 200
equipment frequency ratios w_e/w_s from 0.1 to 10 (log spacing), c_e at 5 % of critical, El
Centro NS scaled to PGA 3.4155 m/s2, Table 22.2's masses, stiffnesses and dampings; each run as
OpenSees users write it (the model, an EnvelopeNode recorder of the absolute accelerations,
``analyze(N, dt)`` in one call, Newmark 1/2, 1/4). Writes the peaks to ``OUT/sweep.csv``; no
figure. Run by hand: ``.venv/bin/python bench/opensees_sweep.py [--out DIR]`` (it sets
LD_LIBRARY_PATH for OpenSeesPy's libraries and re-executes itself when it is missing).

Written from the Handbook's data, not from isofmu's code: the benchmark checks its peaks
against the engine's (Newmark at the same step: the same discretisation)."""

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "records" / "elcentro_1940_ns.csv"
PGA = 3.4155  # m/s2, the Handbook's
# Table 22.2: masses [kg], stiffnesses [N/m], dampings [N s/m]
M_E, M_S, M_B = 3000.0, 300000.0, 100000.0
K_S, C_S = 33030000.0, 314790.0
K_B, C_B = 2546000.0, 50460.0


def with_opensees_libraries():
    """Re-execute with OpenSeesPy's libraries on LD_LIBRARY_PATH (read at process start)."""
    from importlib.util import find_spec
    lib = str(Path(find_spec("openseespylinux").origin).parent / "lib")
    if lib not in os.environ.get("LD_LIBRARY_PATH", "").split(":"):
        os.environ["LD_LIBRARY_PATH"] = f"{lib}:{os.environ.get('LD_LIBRARY_PATH', '')}"
        os.execv(sys.executable, [sys.executable, *sys.argv])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/opensees_sweep")
    args = parser.parse_args()
    with_opensees_libraries()
    import numpy as np
    import openseespy.opensees as ops

    data = np.loadtxt(RECORD, delimiter=",", skiprows=1)
    dt = float(data[1, 0] - data[0, 0])
    accel = data[:, 1] * PGA / np.max(np.abs(data[:, 1]))
    w_s = (K_S / M_S) ** 0.5
    ratios = np.geomspace(0.1, 10.0, 200)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        envelope = str(Path(tmp) / "envelope.out")
        for ratio in ratios:
            k_e = M_E * (ratio * w_s) ** 2
            c_e = 2.0 * 0.05 * (k_e * M_E) ** 0.5
            ops.wipe()
            ops.model("basic", "-ndm", 1, "-ndf", 1)
            for node in range(4):  # ground, base mat, superstructure, equipment
                ops.node(node, 0.0)
            ops.fix(0, 1)
            for node, mass in ((1, M_B), (2, M_S), (3, M_E)):
                ops.mass(node, mass)
            for tag, (k, c, i, j) in enumerate(((K_B, C_B, 0, 1), (K_S, C_S, 1, 2),
                                                (k_e, c_e, 2, 3)), start=1):
                ops.uniaxialMaterial("Elastic", tag, k, c)
                ops.element("zeroLength", tag, i, j, "-mat", tag, "-dir", 1)
            # one sample past the end: Path is 0 beyond its last value
            ops.timeSeries("Path", 1, "-dt", dt, "-values", *accel, accel[-1])
            ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
            ops.recorder("EnvelopeNode", "-file", envelope, "-precision", 17,
                         "-timeSeries", 1, "-node", 3, 2, 1, "-dof", 1, "accel")
            ops.constraints("Plain")
            ops.numberer("Plain")
            ops.system("FullGeneral")
            ops.algorithm("Linear")
            ops.integrator("Newmark", 0.5, 0.25)
            ops.analysis("Transient")
            ops.analyze(len(accel) - 1, dt)
            ops.wipe()  # closes the recorder
            peaks = [float(x) for x in Path(envelope).read_text().split()[-3:]]
            rows.append([ratio, *peaks])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "sweep.csv", np.array(rows), delimiter=",", comments="",
               header="equipment.frequency_ratio,peak equipment.acceleration [m/s2],"
                      "peak structure.acceleration [m/s2],peak base.acceleration [m/s2]")
    print(f"{len(rows)} runs; results in {out}/sweep.csv")


if __name__ == "__main__":
    main()
