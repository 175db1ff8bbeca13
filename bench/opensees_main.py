"""The main job of ``isofmu run`` (scenarios/elcentro_isolated_vs_fixed.toml) as a plain
OpenSeesPy script (its peer in bench/bench_commands.py): El Centro NS scaled to PGA 3.4155
m/s2, Table 22.2's model isolated and with a fixed base (eq. 22.14: the base mat fixed), each
run as OpenSees users write it (Node recorders of the absolute accelerations and the base
displacement, ``analyze(N, dt)`` in one call, Newmark 1/2, 1/4); writes one CSV per case
(time and the scenario's five outputs, isofmu's header, from t = 0) and one matplotlib figure
(the structure's absolute acceleration of both cases, Fig. 22.11), PNG at 160 dpi. Run by
hand: ``.venv/bin/python bench/opensees_main.py [--out DIR]`` (it sets LD_LIBRARY_PATH for
OpenSeesPy's libraries and re-executes itself when it is missing).

Written from the Handbook's data, not from isofmu's code: the benchmark checks its peaks
against the engine's (Newmark at the same step: the same discretisation)."""

import argparse
import tempfile
from pathlib import Path

from opensees_sweep import (C_B, C_S, K_B, K_S, M_B, M_E, M_S, PGA, RECORD,
                            with_opensees_libraries)

K_E, C_E = 8258000.0, 15740.0  # Table 22.2's equipment
HEADER = ("time [s],structure.acceleration [m/s2],equipment.acceleration [m/s2],"
          "base.displacement [m],base.acceleration [m/s2],structure.base_shear [N]")


def run_case(ops, np, accel, dt, fixed_base, tmp):
    """One case's CSV columns (rows from t = 0): the recorders' histories."""
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    for node in range(4):  # ground, base mat, superstructure, equipment
        ops.node(node, 0.0)
    ops.fix(0, 1)
    if fixed_base:
        ops.fix(1, 1)
    for node, mass in ((1, M_B), (2, M_S), (3, M_E)):
        ops.mass(node, mass)
    for tag, (k, c, i, j) in enumerate(((K_B, C_B, 0, 1), (K_S, C_S, 1, 2), (K_E, C_E, 2, 3)),
                                       start=1):
        ops.uniaxialMaterial("Elastic", tag, k, c)
        ops.element("zeroLength", tag, i, j, "-mat", tag, "-dir", 1)
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *accel, accel[-1])
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    acc, disp = str(Path(tmp) / "accel.out"), str(Path(tmp) / "disp.out")
    ops.recorder("Node", "-file", acc, "-precision", 17, "-time", "-timeSeries", 1,
                 "-node", 2, 3, 1, "-dof", 1, "accel")
    ops.recorder("Node", "-file", disp, "-precision", 17, "-node", 1, "-dof", 1, "disp")
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    ops.analyze(len(accel) - 1, dt)
    ops.wipe()  # closes the recorders
    a = np.loadtxt(acc, ndmin=2)        # time, a_s, a_e, a_b
    x_b = np.loadtxt(disp, ndmin=2)[:, :1]
    shear = -(M_S * a[:, 1:2] + M_E * a[:, 2:3])  # V = -(m_s a_s + m_e a_e)
    table = np.hstack([a[:, :3], x_b, a[:, 3:4], shear])
    return np.vstack([np.zeros(table.shape[1]), table])  # from rest at t = 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/opensees_main")
    args = parser.parse_args()
    with_opensees_libraries()
    import numpy as np
    import openseespy.opensees as ops

    data = np.loadtxt(RECORD, delimiter=",", skiprows=1)
    dt = float(data[1, 0] - data[0, 0])
    accel = data[:, 1] * PGA / np.max(np.abs(data[:, 1]))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tables = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, fixed in (("isolated", False), ("fixed_base", True)):
            tables[name] = run_case(ops, np, accel, dt, fixed, tmp)
            np.savetxt(out / f"{name}.csv", tables[name], delimiter=",", header=HEADER,
                       comments="", fmt="%.17g")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, sharex=True, sharey=True, figsize=(8, 5))
    for ax, (name, t) in zip(axes, tables.items()):
        ax.plot(t[:, 0], t[:, 1], lw=0.8)
        ax.set_title(name.replace("_", " "))
        ax.set_ylabel("a_s [m/s2]")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(out / "structure.acceleration.png", dpi=160)
    for name, t in tables.items():
        print(f"{name}: peak structure.acceleration {np.max(np.abs(t[:, 1])):.6f} m/s2")
    print(f"results in {out}/: isolated.csv, fixed_base.csv, structure.acceleration.png")


if __name__ == "__main__":
    main()
