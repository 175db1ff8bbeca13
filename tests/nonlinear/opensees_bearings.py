"""The nonlinear bearing as OpenSees' own uniaxial materials, chosen from the law's textbook
definition, not from our kernel (isofmu.opensees puts each in a zeroLength element between the
ground and the base mat, in parallel):

* bilinear (lead-rubber): Steel01(F_y, k_1, alpha) (bilinear, kinematic hardening) and an
  Elastic(0, c_b) dashpot;
* flat sliding: ElasticPP(k_stick, mu W / k_stick) and Elastic(0, c_b);
* friction pendulum: ElasticPP(k_stick, mu W / k_stick) and Elastic(W / R, c_b);
* Bouc-Wen: BoucWen(alpha, k_1, n, gamma / D_y^n, beta / D_y^n, A, 0, 0, 0) (OpenSees' z is a
  displacement, ours is scaled by D_y = F_y / k_1; no degradation; its local Newton to 1e-14 m)
  and Elastic(0, c_b).
"""

from bearing_reference import G


def bearing_materials(p, law):
    """[(OpenSees uniaxialMaterial type, its arguments after the tag)] of the bearing."""
    W = (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * G
    c_b = p["bearing.damping"]
    if law == "bouc-wen":
        n, d_y = p["bearing.bouc_wen_n"], p["bearing.yield_force"] / p["bearing.stiffness"]
        return [("BoucWen", p["bearing.post_yield_ratio"], p["bearing.stiffness"], n,
                 p["bearing.bouc_wen_gamma"] / d_y ** n, p["bearing.bouc_wen_beta"] / d_y ** n,
                 p["bearing.bouc_wen_a"], 0.0, 0.0, 0.0, 1e-14, 100), ("Elastic", 0.0, c_b)]
    if law == "bilinear":
        return [("Steel01", p["bearing.yield_force"], p["bearing.stiffness"],
                 p["bearing.post_yield_ratio"]), ("Elastic", 0.0, c_b)]
    k = p["bearing.stick_stiffness"]
    fric = ("ElasticPP", k, p["bearing.friction_coefficient"] * W / k)
    restoring = W / p["bearing.radius"] if law == "pendulum" else 0.0
    return [fric, ("Elastic", restoring, c_b)]
