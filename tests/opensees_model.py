"""The 3-DoF model of eq. 22.11 in OpenSees (run by reference.opensees_response in a separate
process: OpenSeesPy needs LD_LIBRARY_PATH set before it loads). JSON in on stdin, JSON out.

Nodes 0 (ground, fixed), 1 (base mat), 2 (superstructure), 3 (equipment) on one horizontal
DoF; each spring-dashpot pair a zeroLength element of an Elastic(k, c) uniaxial material
(stress = k strain + c strain rate); the ground motion a UniformExcitation with a Path time
series (OpenSees interpolates it linearly between samples); Newmark gamma = 1/2, beta = 1/4.
OpenSees reports accelerations relative to the ground: the absolute ones add a_g(t). A fixed
base (eq. 22.14) fixes node 1.
"""

import json
import sys

import openseespy.opensees as ops


def run(p, samples, dt, fixed_base, step, gamma, beta):
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    for node in range(4):
        ops.node(node, 0.0)
    ops.fix(0, 1)
    if fixed_base:
        ops.fix(1, 1)
    for node, mass in ((1, "base.mass"), (2, "structure.mass"), (3, "equipment.mass")):
        ops.mass(node, p[mass])
    for tag, (name, i, j) in enumerate((("bearing", 0, 1), ("structure", 1, 2),
                                        ("equipment", 2, 3)), start=1):
        ops.uniaxialMaterial("Elastic", tag, p[f"{name}.stiffness"], p[f"{name}.damping"])
        ops.element("zeroLength", tag, i, j, "-mat", tag, "-dir", 1)
    # one more sample past the end: OpenSees' Path is 0 beyond its last time, and the analysis
    # time reaches the record's end only to round-off (the extra sample is never used inside)
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *samples, samples[-1])
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("Newmark", gamma, beta)
    ops.analysis("Transient")
    n = int(round((len(samples) - 1) * dt / step))
    out = {"time": [0.0], "x": [[0.0, 0.0, 0.0]], "a": [[0.0, 0.0, 0.0]]}
    for k in range(1, n + 1):
        if ops.analyze(1, step) != 0:
            raise SystemExit(f"OpenSees analyze failed at step {k}")
        t = k * step
        i = min(int(t / dt + 1e-9), len(samples) - 2)
        ag = samples[i] + (samples[i + 1] - samples[i]) * (t - i * dt) / dt
        out["time"].append(t)
        out["x"].append([ops.nodeDisp(node, 1) for node in (3, 2, 1)])
        out["a"].append([ops.nodeAccel(node, 1) + ag for node in (3, 2, 1)])
    return out


if __name__ == "__main__":
    job = json.load(sys.stdin)
    json.dump(run(job["params"], job["samples"], job["dt"], job["fixed_base"], job["step"],
                  job.get("gamma", 0.5), job.get("beta", 0.25)), sys.stdout)
