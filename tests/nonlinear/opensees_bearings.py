"""The 3-DoF model of eq. 22.11 in OpenSees with a nonlinear bearing (run in a separate process
by bearing_reference.opensees_bearing_response: OpenSeesPy needs LD_LIBRARY_PATH before it
loads). JSON in on stdin, JSON out.

As tests/opensees_model.py (zeroLength elements, UniformExcitation with a Path series, Newmark
gamma = 1/2, beta = 1/4), but the bearing is one of OpenSees' own uniaxial materials, chosen
from the law's textbook definition, not from our kernel:

* bilinear (lead-rubber): Steel01(F_y, k_1, alpha) (bilinear, kinematic hardening) and an
  Elastic(0, c_b) dashpot;
* flat sliding: ElasticPP(k_stick, mu W / k_stick) and Elastic(0, c_b);
* friction pendulum: ElasticPP(k_stick, mu W / k_stick) and Elastic(W / R, c_b).

Newton iterations to a displacement increment of 1e-13 m. Reports the relative displacements,
absolute accelerations and the bearing's total force (the sum of its elements' forces) at every
recorded step.
"""

import json
import sys

import openseespy.opensees as ops

G = 9.80665


def bearing_materials(p, law):
    """[(material tag, OpenSees uniaxialMaterial arguments)] of the bearing."""
    W = (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * G
    c_b = p["bearing.damping"]
    if law == "bilinear":
        return [("Steel01", p["bearing.yield_force"], p["bearing.stiffness"],
                 p["bearing.post_yield_ratio"]), ("Elastic", 0.0, c_b)]
    k = p["bearing.stick_stiffness"]
    fric = ("ElasticPP", k, p["bearing.friction_coefficient"] * W / k)
    restoring = W / p["bearing.radius"] if law == "pendulum" else 0.0
    return [fric, ("Elastic", restoring, c_b)]


def run(p, law, samples, dt, step, record_every):
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    for node in range(4):
        ops.node(node, 0.0)
    ops.fix(0, 1)
    for node, mass in ((1, "base.mass"), (2, "structure.mass"), (3, "equipment.mass")):
        ops.mass(node, p[mass])
    tag = 1
    bearing_tags = []
    for material in bearing_materials(p, law):
        ops.uniaxialMaterial(material[0], tag, *material[1:])
        ops.element("zeroLength", tag, 0, 1, "-mat", tag, "-dir", 1)
        bearing_tags.append(tag)
        tag += 1
    for name, i, j in (("structure", 1, 2), ("equipment", 2, 3)):
        ops.uniaxialMaterial("Elastic", tag, p[f"{name}.stiffness"], p[f"{name}.damping"])
        ops.element("zeroLength", tag, i, j, "-mat", tag, "-dir", 1)
        tag += 1
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *samples, samples[-1])
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.test("NormDispIncr", 1e-13, 100)
    ops.algorithm("Newton")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    n = int(round((len(samples) - 1) * dt / step))
    out = {"time": [0.0], "x": [[0.0, 0.0, 0.0]], "a": [[0.0, 0.0, 0.0]], "force": [0.0]}
    for k in range(1, n + 1):
        if ops.analyze(1, step) != 0:
            raise SystemExit(f"OpenSees analyze failed at step {k}")
        if k % record_every:
            continue
        t = k * step
        i = min(int(t / dt + 1e-9), len(samples) - 2)
        ag = samples[i] + (samples[i + 1] - samples[i]) * (t - i * dt) / dt
        out["time"].append(t)
        out["x"].append([ops.nodeDisp(node, 1) for node in (3, 2, 1)])
        out["a"].append([ops.nodeAccel(node, 1) + ag for node in (3, 2, 1)])
        out["force"].append(sum(ops.eleForce(e)[1] for e in bearing_tags))
    return out


if __name__ == "__main__":
    job = json.load(sys.stdin)
    json.dump(run(job["params"], job["law"], job["samples"], job["dt"], job["step"],
                  job["record_every"]), sys.stdout)
