"""Independent references for the equivalence tests: numpy/scipy only, written from the
equations of motion (eq. 22.11) without the FMU's kernel code paths."""

import numpy as np
from scipy.linalg import expm

# Table 22.2 in SI, typed in from the Handbook (not taken from the kernel's defaults)
TABLE_22_2 = {
    "equipment.mass": 3000.0, "equipment.stiffness": 8.258e6, "equipment.damping": 1.574e4,
    "structure.mass": 3.0e5, "structure.stiffness": 3.3030e7, "structure.damping": 3.1479e5,
    "base.mass": 1.0e5, "bearing.stiffness": 2.546e6, "bearing.damping": 5.046e4,
}
#: the peak ground acceleration the Handbook scales the El Centro record to (m/s2)
HANDBOOK_PGA = 3.4155


def mck(p=TABLE_22_2, fixed_base=False):
    m_e, m_s, m_b = p["equipment.mass"], p["structure.mass"], p["base.mass"]
    k_e, k_s, k_b = p["equipment.stiffness"], p["structure.stiffness"], p["bearing.stiffness"]
    c_e, c_s, c_b = p["equipment.damping"], p["structure.damping"], p["bearing.damping"]
    M = np.diag([m_e, m_s, m_b])
    K = np.array([[k_e, -k_e, 0], [-k_e, k_s + k_e, -k_s], [0, -k_s, k_s + k_b]], float)
    C = np.array([[c_e, -c_e, 0], [-c_e, c_s + c_e, -c_s], [0, -c_s, c_s + c_b]], float)
    if fixed_base:
        M, K, C = M[:2, :2], K[:2, :2], C[:2, :2]
    return M, K, C


def state_space(M, K, C):
    n = len(M)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.concatenate([np.zeros(n), -np.ones(n)])
    return A, B


def damped_transmissibility(omega, p=TABLE_22_2, fixed_base=False):
    """|absolute acceleration / ground acceleration| of each mass in the damped harmonic steady
    state at omega: (K - w^2 M + i w C) X = -M r, a = -w^2 X + 1."""
    M, K, C = mck(p, fixed_base)
    x = np.linalg.solve(K - omega**2 * M + 1j * omega * C, -M @ np.ones(len(M)))
    return np.abs(-omega**2 * x + 1.0)


def zoh_response(M, K, C, accel, h):
    """Exact response to accel[n] held over [n h, (n+1) h]: scipy expm of the augmented
    matrix. Returns x (N+1, n), v (N+1, n) and absolute accelerations (N+1, n)."""
    n = len(M)
    A, B = state_space(M, K, C)
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[:2 * n, :2 * n], aug[:2 * n, 2 * n] = A * h, B * h
    E = expm(aug)
    Phi, Gam = E[:2 * n, :2 * n], E[:2 * n, 2 * n]
    z = np.zeros((len(accel) + 1, 2 * n))
    for i, u in enumerate(accel):
        z[i + 1] = Phi @ z[i] + Gam * u
    x, v = z[:, :n], z[:, n:]
    a_abs = -(np.linalg.solve(M, (C @ v.T + K @ x.T))).T
    return x, v, a_abs


def foh_response(M, K, C, accel, h):
    """Exact response to the linearly interpolated record (first-order hold), sampled at the
    record points: augmented state (z, u, du/dt)."""
    n = len(M)
    A, B = state_space(M, K, C)
    N = 2 * n
    aug = np.zeros((N + 2, N + 2))
    aug[:N, :N], aug[:N, N], aug[N, N + 1] = A * h, B * h, h
    E = expm(aug)
    Phi, Gu, Gd = E[:N, :N], E[:N, N], E[:N, N + 1]
    z = np.zeros((len(accel), N))
    for i in range(len(accel) - 1):
        slope = (accel[i + 1] - accel[i]) / h
        z[i + 1] = Phi @ z[i] + Gu * accel[i] + Gd * slope
    x, v = z[:, :n], z[:, n:]
    return x, v, -(np.linalg.solve(M, (C @ v.T + K @ x.T))).T


def _newmark_step(M, K, C, keff, x, v, a, p_end, h, gamma, beta):
    """One Newmark-beta step from (x, v, a) to the end load p_end: predictors, the effective
    stiffness solve for the end acceleration, correctors."""
    x_pred = x + h * v + (0.5 - beta) * h**2 * a
    v_pred = v + (1 - gamma) * h * a
    a = np.linalg.solve(keff, p_end - C @ v_pred - K @ x_pred)
    return x_pred + beta * h**2 * a, v_pred + gamma * h * a, a


def newmark_response(M, K, C, samples, h, gamma=0.5, beta=0.25, substeps=1):
    """Textbook Newmark-beta for linear systems (Chopra, Dynamics of Structures, Table 5.4.2):
    the ground acceleration ``samples[k]`` at t = k h, linear in between; the load
    p = -M r a_g(t) at every (sub)step point; a_0 from equilibrium at t = 0, then per (sub)step
    the effective-stiffness solve for the acceleration at its end, which the next step starts
    from. Returns x, v and the absolute accelerations at the sample times."""
    n = len(M)
    r = np.ones(n)
    hs = h / substeps
    x, v = np.zeros(n), np.zeros(n)
    a = np.linalg.solve(M, -M @ r * samples[0] - C @ v - K @ x)
    xs, vs = [x.copy()], [v.copy()]
    keff = M + gamma * hs * C + beta * hs**2 * K
    for k in range(len(samples) - 1):
        for j in range(1, substeps + 1):
            ag = samples[k] + (samples[k + 1] - samples[k]) * j / substeps
            x, v, a = _newmark_step(M, K, C, keff, x, v, a, -M @ r * ag, hs, gamma, beta)
        xs.append(x.copy())
        vs.append(v.copy())
    x, v = np.array(xs), np.array(vs)
    return x, v, -(np.linalg.solve(M, (C @ v.T + K @ x.T))).T


def newmark_held_response(M, K, C, accel, h, gamma=0.5, beta=0.25, substeps=1):
    """Newmark-beta for a staircase input (a zero-order hold: what the FMU integrates for a
    master that sends no slope): over communication step n the load -M r accel[n] at both ends
    of every substep, and the acceleration at the step's start recomputed from equilibrium with
    the newly held value (the input jumps there)."""
    n = len(M)
    r = np.ones(n)
    hs = h / substeps
    x = np.zeros(n)
    v = np.zeros(n)
    xs, vs = [x.copy()], [v.copy()]
    keff = M + gamma * hs * C + beta * hs**2 * K
    for u in accel:
        p = -M @ r * u
        a = np.linalg.solve(M, p - C @ v - K @ x)
        for _ in range(substeps):
            x, v, a = _newmark_step(M, K, C, keff, x, v, a, p, hs, gamma, beta)
        xs.append(x.copy())
        vs.append(v.copy())
    x, v = np.array(xs), np.array(vs)
    return x, v, -(np.linalg.solve(M, (C @ v.T + K @ x.T))).T


def opensees_response(p, samples, dt, fixed_base=False, step=None):
    """OpenSeesPy's Newmark-beta (1/2, 1/4) response of the same model to the record
    ``samples`` at dt (linear between samples), every ``step`` (default dt): (time, x (e, s, b),
    absolute a (e, s, b)). isofmu.interop.opensees builds it from the parameters alone (OpenSees'
    elements, not our matrices) and runs it in a separate process (LD_LIBRARY_PATH)."""
    from isofmu.interop import opensees
    out = opensees.response(p, samples, dt, fixed_base, step=step)
    return np.array(out["time"]), np.array(out["x"]), np.array(out["a"])


def decimal_foh_response(p, accel, h, digits=90):
    """foh_response in decimal arithmetic of ``digits`` digits (the standard library's decimal):
    the exact map of the augmented generator by scaling and squaring of a Taylor series, the
    state stepped and the outputs formed there, rounded to float at the end. Parameters and
    samples are taken exactly as the floats they are, so it is the problem's answer to far
    below double precision, however stiff: the reference of the conditioning tests. Returns the
    columns x (e, s, b), v (e, s, b), absolute a (e, s, b), drift x_s - x_b and deformation
    x_e - x_s, one row per sample."""
    from decimal import Decimal as D, localcontext
    with localcontext() as ctx:
        ctx.prec = digits
        m = [D(p[n]) for n in ("equipment.mass", "structure.mass", "base.mass")]
        ke, ks, kb = (D(p[n]) for n in ("equipment.stiffness", "structure.stiffness",
                                        "bearing.stiffness"))
        ce, cs, cb = (D(p[n]) for n in ("equipment.damping", "structure.damping",
                                        "bearing.damping"))
        K = [[ke, -ke, D(0)], [-ke, ks + ke, -ks], [D(0), -ks, ks + kb]]
        C = [[ce, -ce, D(0)], [-ce, cs + ce, -cs], [D(0), -cs, cs + cb]]
        N, hd = 8, D(h)
        A = [[D(0)] * N for _ in range(N)]
        for i in range(3):
            A[i][3 + i] = hd
            for j in range(3):
                A[3 + i][j] = -K[i][j] / m[i] * hd
                A[3 + i][3 + j] = -C[i][j] / m[i] * hd
            A[3 + i][6] = -hd
        A[6][7] = hd

        def mul(a, b):
            return [[sum(a[i][k] * b[k][j] for k in range(N)) for j in range(N)]
                    for i in range(N)]

        norm, s = max(sum(abs(x) for x in row) for row in A), 0
        while norm > D("0.5"):
            norm, s = norm / 2, s + 1
        B = [[x / D(2) ** s for x in row] for row in A]
        E = [[D(int(i == j)) for j in range(N)] for i in range(N)]
        term = [row[:] for row in E]
        tiny = D(10) ** -(digits - 5)
        for k in range(1, 200):
            term = [[x / k for x in row] for row in mul(term, B)]
            E = [[x + y for x, y in zip(r1, r2)] for r1, r2 in zip(E, term)]
            if max(abs(x) for row in term for x in row) < tiny:
                break
        for _ in range(s):
            E = mul(E, E)
        u = [D(float(x)) for x in accel]
        z, rows = [D(0)] * 6, []

        def out(z):
            x, v = z[:3], z[3:]
            a = [-sum(C[i][j] * v[j] + K[i][j] * x[j] for j in range(3)) / m[i]
                 for i in range(3)]
            return [float(t) for t in list(z) + a + [x[1] - x[2], x[0] - x[1]]]

        rows.append(out(z))
        for k in range(len(u) - 1):
            w = z + [u[k], (u[k + 1] - u[k]) / hd]
            z = [sum(E[i][j] * w[j] for j in range(N)) for i in range(6)]
            rows.append(out(z))
    return np.array(rows)
