/*
 * The steppers of the nonlinear bearing laws, per family: see bearings.h, and
 * fmu_src/bearings.py for the physics. Every sum here runs in the Python twin's order (plain
 * double sums, left to right), so the two agree to round-off.
 */
#include "bearings.h"

#include <math.h>
#include <string.h>

#include "constants.h"
#include "linalg.h"

/* the steppers' constants come from the generated constants.h (fmu_src/constants.py) */
#define DEGREE TAYLOR_DEGREE  /* Taylor degree of a segment's trajectory */
#define NW BEARING_NW
#define XB 2
#define VB 5
/* the smooth family (BW_* of constants.h): RK4 substeps halved while they move z by more than
 * BW_SPLIT z_max or are too long for z's stiffness, to depth BW_DEPTH, while they cross v_b = 0
 * or z = 0 to depth BW_CROSS_DEPTH; BW_RHO_STEPS RK4 substeps per 1 / rho */

static const int XP = VR_BEARING_PLASTIC_DISPLACEMENT - VR_FIRST_OUTPUT;
static const int MODE = VR_BEARING_SLIP_STATE - VR_FIRST_OUTPUT;
static const int ENERGY = VR_BEARING_DISSIPATED_ENERGY - VR_FIRST_OUTPUT;
/* the outputs bearing_step writes after the state, by name (bearings.py's _WRITTEN) */
static const int WRITTEN[] = {
    VR_EQUIPMENT_ACCELERATION, VR_STRUCTURE_ACCELERATION, VR_BASE_ACCELERATION,
    VR_STRUCTURE_BASE_SHEAR, VR_BEARING_FORCE, VR_STRUCTURE_DRIFT, VR_EQUIPMENT_DEFORMATION,
    VR_EQUIPMENT_PEAK_ACCELERATION, VR_STRUCTURE_PEAK_ACCELERATION, VR_BASE_PEAK_ACCELERATION,
    VR_BASE_PEAK_DISPLACEMENT, VR_STRUCTURE_PEAK_DRIFT, VR_EQUIPMENT_PEAK_DEFORMATION,
    VR_BEARING_PLASTIC_DISPLACEMENT, VR_BEARING_SLIP_STATE, VR_BEARING_DISSIPATED_ENERGY};
#define N_WRITTEN ((int)(sizeof WRITTEN / sizeof WRITTEN[0]))
#define FIRST_WRITTEN_PEAK 7

/* -- the material's modes ------------------------------------------------------------------- */

/* the augmented state matrix of a mode: stick (elastic or stuck) or slipping */
static void augmented(const Bearing *b, int stick, double a[NW][NW]) {
    double k[3][3];
    int p, q;
    memcpy(k, b->mx.k, sizeof k);
    if (stick && !b->rigid) k[2][2] += b->mat.k_p;
    memset(a, 0, NW * NW * sizeof(double));
    for (p = 0; p < 3; p++) {
        a[p][3 + p] = 1.0;
        if (stick && b->rigid && p == 2) continue;  /* stuck: v_b' = 0 */
        for (q = 0; q < 3; q++) {
            a[3 + p][q] = -k[p][q] / b->mx.m[p];
            a[3 + p][3 + q] = -b->mx.c[p][q] / b->mx.m[p];
        }
        a[3 + p][6] = -1.0;
    }
    if (!(stick && b->rigid)) a[5][8] = -1.0 / b->mx.m[2];  /* F0 acts on the base */
    a[6][7] = 1.0;  /* a_g' = r */
}

/* the event functions of each mode (bearings.py's events and offset) */
static void events(Bearing *b) {
    int mode, s, q;
    for (mode = -1; mode <= 1; mode++) {
        int e = mode + 1;
        memset(b->ev_rows[e], 0, sizeof b->ev_rows[e]);
        if (mode) {  /* slipping: mode * v_b >= 0 */
            b->ev_rows[e][0][VB] = (double)mode;
            b->ev_off[e][0] = 0.0;
            b->ev_n[e] = 1;
            continue;
        }
        {
            double f[NW] = {0};
            if (b->rigid) {  /* F_p -+ F_required >= 0 */
                f[1] = b->k_s; f[2] = -b->k_s - b->mat.k_lin; f[4] = b->c_s;
                f[5] = -b->c_s - b->c_b; f[6] = -b->m_b;
            } else {  /* F_p -+ (k_p x_b + F0) >= 0 */
                f[XB] = b->mat.k_p; f[8] = 1.0;
            }
            for (s = 0; s < 2; s++) {
                double sign = s == 0 ? 1.0 : -1.0;
                for (q = 0; q < NW; q++) b->ev_rows[e][s][q] = -sign * f[q];
                b->ev_off[e][s] = b->mat.f_p;
            }
            b->ev_n[e] = 2;
        }
    }
}

void bearing_init(Bearing *b, const double *r, const int *i, const Structure *st) {
    double a[N_STATE * N_STATE], unused[N_STATE];
    int stick, p, q;
    memset(b, 0, sizeof *b);
    law_material(&b->mat, r, i);
    b->smooth = b->mat.family == LAW_FAMILY_SMOOTH;
    b->rigid = !b->smooth && isinf(b->mat.k_p);
    b->free_ = !b->smooth && b->mat.f_p == 0.0;
    b->newmark = i[VR_INTEGRATOR] == INTEGRATOR_NEWMARK;
    b->newmark_start = i[VR_NEWMARK_START];
    b->substeps = i[VR_SUBSTEPS];
    b->gamma = r[VR_NEWMARK_GAMMA];
    b->beta = r[VR_NEWMARK_BETA];
    b->c_b = r[VR_BEARING_DAMPING];
    b->m_b = r[VR_BASE_MASS];
    b->k_s = r[VR_STRUCTURE_STIFFNESS];
    b->c_s = r[VR_STRUCTURE_DAMPING];
    kernel_matrices(&b->mx, r, b->mat.k_lin, 0);  /* eq. 22.11 with k_b = k_lin */
    /* the rows of the outputs that do not involve the bearing (bearings.py's _outputs_of) */
    memcpy(b->acc_e, st->rows[0], sizeof b->acc_e);
    memcpy(b->acc_s, st->rows[1], sizeof b->acc_s);
    memcpy(b->shear, st->rows[3], sizeof b->shear);
    if (b->smooth) {  /* substeps from the state matrix at the initial tangent k_lin + k_h A */
        Matrices tangent;
        kernel_matrices(&tangent, r, b->mat.k_lin + b->mat.k_h * b->mat.a, 0);
        kernel_state_space(&tangent, a, unused);
        b->rho = linalg_balanced_norm(N_STATE, a);
        for (p = 0; p < 3; p++) b->inv_m[p] = 1.0 / b->mx.m[p];
        b->inv_a = 1.0 / b->mat.a;
        return;
    }
    for (stick = 0; stick < 2; stick++) {  /* the stiffest mode's balanced norm */
        double rho;
        augmented(b, stick, b->aug[stick]);
        for (p = 0; p < N_STATE; p++)
            for (q = 0; q < N_STATE; q++) a[p * N_STATE + q] = b->aug[stick][p][q];
        rho = linalg_balanced_norm(N_STATE, a);
        if (rho > b->rho) b->rho = rho;
    }
    events(b);
}

int bearing_maps(const Bearing *b, double h, BearingMap *map) {
    double scaled[NW * NW], e[NW * NW], x, per;
    int stick, p, q;
    memset(map, 0, sizeof *map);
    if (b->newmark) {
        map->per = 1;
        map->n = b->substeps;
        map->hs = h / map->n;
        return 0;
    }
    /* event-detection substeps of at most 1/rho inside each of the user's substeps (Bouc-Wen:
     * RK4 substeps of 1/(4 rho)); bearings.py's _substeps */
    x = (b->smooth ? BW_RHO_STEPS : 1) * b->rho * h / b->substeps;
    if (!(x > 0.0)) {
        per = 1.0;  /* (NaN too: the map then is not finite) */
    } else if (x > MAX_SUBSTEPS || ceil(x) * b->substeps > MAX_SUBSTEPS) {
        map->need = x > MAX_SUBSTEPS ? x * b->substeps : ceil(x) * b->substeps;
        return 2;
    } else {
        per = ceil(x);
    }
    map->per = (int)per;
    map->n = b->substeps * map->per;
    map->hs = h / map->n;
    if (b->smooth) return 0;
    for (stick = 0; stick < 2; stick++) {
        for (p = 0; p < NW; p++)
            for (q = 0; q < NW; q++) scaled[p * NW + q] = b->aug[stick][p][q] * map->hs;
        linalg_expm(NW, scaled, e);
        for (p = 0; p < 6; p++)
            for (q = 0; q < NW; q++) {
                map->map[stick][p][q] = e[p * NW + q];
                if (!isfinite(e[p * NW + q])) return 1;
            }
    }
    return 0;
}

/* -- the EPP element's force and events -------------------------------------------------------- */

static double constant(const Bearing *b, int mode, double x_p) {
    if (mode) return mode * b->mat.f_p;
    return b->rigid ? 0.0 : -b->mat.k_p * x_p;
}

/* the EPP force equilibrium asks for while the base is held (rigid stick, v_b = 0) */
static double stick_force(const Bearing *b, const double *w) {
    return -b->m_b * w[6] + b->k_s * (w[1] - w[2]) + b->c_s * (w[4] - w[5]) - b->mat.k_lin * w[2]
           - b->c_b * w[5];
}

static double epp_force(const Bearing *b, int mode, const double *w, double x_p) {
    if (b->free_) return 0.0;
    if (mode) return mode * b->mat.f_p;
    if (b->rigid) return stick_force(b, w);
    return b->mat.k_p * (w[XB] - x_p);
}

static int valid(const Bearing *b, int mode, const double *w) {
    int e = mode + 1, s;
    for (s = 0; s < b->ev_n[e]; s++)
        if (!(linalg_dot(NW, b->ev_rows[e][s], w) + b->ev_off[e][s] >= 0.0)) return 0;
    return 1;
}

/* the mode after an event of mode at w, with w projected onto the event surface */
static int switch_mode(const Bearing *b, int mode, double *w, double *x_p) {
    double f;
    int s;
    if (mode) {  /* v_b has reached zero: stop, or reverse */
        if (b->rigid) {
            w[VB] = 0.0;
            f = stick_force(b, w);
            *x_p = w[XB];
            if (fabs(f) <= b->mat.f_p) return 0;
            return f > 0.0 ? 1 : -1;
        }
        *x_p = w[XB] - mode * b->mat.f_p / b->mat.k_p;  /* unload elastically from +-F_p */
        return 0;
    }
    f = b->rigid ? stick_force(b, w) : b->mat.k_p * (w[XB] - *x_p);
    s = f > 0.0 ? 1 : -1;
    *x_p = b->rigid ? w[XB] : w[XB] - s * b->mat.f_p / b->mat.k_p;
    return s;
}

/* -- exact (event-driven) stepper ------------------------------------------------------------ */

/* d[k] (k < return value) of w(tau) = sum d_k tau^k = expm(tau aug) w */
static int taylor(const double aug[NW][NW], const double *w, double tau_max,
                  double d[DEGREE + 1][NW]) {
    double floor_ = 0.0;
    int k, p, nd = 1;
    for (p = 0; p < NW; p++) {
        d[0][p] = w[p];
        if (fabs(w[p]) > floor_) floor_ = fabs(w[p]);
    }
    floor_ = 1e-20 * floor_;
    for (k = 1; k <= DEGREE; k++) {
        double biggest = 0.0;
        for (p = 0; p < NW; p++) {
            d[k][p] = linalg_dot(NW, aug[p], d[k - 1]) / k;
            if (fabs(d[k][p]) > biggest) biggest = fabs(d[k][p]);
        }
        nd = k + 1;
        if (biggest * pow(tau_max, k) <= floor_) break;  /* the rest is below round-off */
    }
    return nd;
}

/* the earliest located event in (0, tau_end] of the trajectory d: 1 and *tau, or 0 */
static int first_event(const Bearing *b, int mode, double d[DEGREE + 1][NW], int nd,
                       double tau_end, double tol, double *tau) {
    double coeffs[DEGREE + 1];
    int e = mode + 1, s, k, found = 0;
    for (s = 0; s < b->ev_n[e]; s++) {
        double lo = 0.0, hi;
        for (k = 0; k < nd; k++) coeffs[k] = linalg_dot(NW, b->ev_rows[e][s], d[k]);
        coeffs[0] += b->ev_off[e][s];
        if (linalg_horner(coeffs, nd, tau_end) >= 0.0) continue;
        hi = found ? *tau : tau_end;
        if (found && linalg_horner(coeffs, nd, hi) >= 0.0) continue;  /* after the one found */
        while (hi - lo > tol) {
            double mid = 0.5 * (lo + hi);
            if (!(lo < mid && mid < hi)) break;  /* adjacent doubles (tol below their spacing) */
            if (linalg_horner(coeffs, nd, mid) >= 0.0) lo = mid; else hi = mid;
        }
        *tau = hi;
        found = 1;
    }
    return found;
}

/* one substep of length tau from z in *mode: 0, or 1 on chatter (*segments, the Taylor
 * segments of the step so far, past MAX_EVENTS) */
static int advance(const Bearing *b, const BearingMap *mp, double *z, int *mode, double *x_p,
                   double a0, double r, double tau, double tol, double *energy, int *segments) {
    double w[NW], zn[6], wn[NW], d[DEGREE + 1][NW], wt[NW], remaining = tau;
    int p;
    for (p = 0; p < 6; p++) w[p] = z[p];
    w[6] = a0; w[7] = r;
    if (b->free_) {  /* no strength: the element carries nothing, no events, no dissipation */
        w[8] = 0.0;
        for (p = 0; p < 6; p++) zn[p] = linalg_dot(NW, mp->map[0][p], w);
        memcpy(z, zn, sizeof zn);
        *mode = 0;
        *x_p = zn[XB];
        return 0;
    }
    w[8] = constant(b, *mode, *x_p);
    for (p = 0; p < 6; p++) wn[p] = zn[p] = linalg_dot(NW, mp->map[*mode == 0][p], w);
    wn[6] = a0 + r * tau; wn[7] = r; wn[8] = w[8];
    if (valid(b, *mode, wn)) {
        if (*mode) {
            *energy += b->mat.f_p * *mode * (zn[XB] - z[XB]);
            *x_p = zn[XB] - (b->rigid ? 0.0 : *mode * b->mat.f_p / b->mat.k_p);
        }
        memcpy(z, zn, sizeof zn);
        return 0;
    }
    while (*segments < MAX_EVENTS) {
        double t = remaining;
        int nd, found;
        ++*segments;
        nd = taylor(b->aug[*mode == 0], w, remaining, d);
        found = first_event(b, *mode, d, nd, remaining, tol, &t);
        for (p = 0; p < NW; p++) {
            double coeffs[DEGREE + 1];
            int k;
            for (k = 0; k < nd; k++) coeffs[k] = d[k][p];
            wt[p] = linalg_horner(coeffs, nd, t);
        }
        if (*mode) *energy += b->mat.f_p * *mode * (wt[XB] - w[XB]);
        if (!found) {
            if (*mode) *x_p = wt[XB] - (b->rigid ? 0.0 : *mode * b->mat.f_p / b->mat.k_p);
            memcpy(z, wt, 6 * sizeof *z);
            return 0;
        }
        *mode = switch_mode(b, *mode, wt, x_p);
        wt[8] = constant(b, *mode, *x_p);
        memcpy(w, wt, sizeof w);
        remaining -= t;
        if (remaining <= 0.0) {
            memcpy(z, w, 6 * sizeof *z);
            return 0;
        }
    }
    return 1;
}

/* write the state and the other outputs (WRITTEN's order): 0, or 1 and nothing written if
 * one is not finite */
static int write_outputs(double *out, const double *z, const double *values) {
    double tmp[N_OUTPUTS];
    int j;
    memcpy(tmp, out, sizeof tmp);
    memcpy(tmp, z, 6 * sizeof *z);
    for (j = 0; j < N_WRITTEN; j++) tmp[WRITTEN[j] - VR_FIRST_OUTPUT] = values[j];
    for (j = 0; j < N_OUTPUTS; j++) if (!isfinite(tmp[j])) return 1;
    memcpy(out, tmp, sizeof tmp);
    return 0;
}

/* the accelerations (e, s, b) at state z with bearing force f_b into v[0 .. 2] and the running
 * peaks v[7 .. 12] updated with them (bearings.py's _track) */
static void track(const Bearing *b, const double *z, double f_b, double *v) {
    double *peak = v + FIRST_WRITTEN_PEAK, now[6];
    int j;
    v[0] = linalg_dot(6, b->acc_e, z);
    v[1] = linalg_dot(6, b->acc_s, z);
    v[2] = -(b->k_s * (z[XB] - z[1]) + b->c_s * (z[VB] - z[4]) + f_b) / b->m_b;
    now[0] = fabs(v[0]); now[1] = fabs(v[1]); now[2] = fabs(v[2]); now[3] = fabs(z[XB]);
    now[4] = fabs(z[1] - z[XB]); now[5] = fabs(z[0] - z[1]);
    for (j = 0; j < 6; j++) if (now[j] > peak[j]) peak[j] = now[j];
}

/* the step's other outputs and the write (bearings.py's _finish): 0, or 1 if not finite */
static int finish(const Bearing *b, double *out, const double *z, double *v, double f_b,
                  double x_p, double state, double energy) {
    v[3] = linalg_dot(6, b->shear, z); v[4] = f_b; v[5] = z[1] - z[XB]; v[6] = z[0] - z[1];
    v[13] = x_p; v[14] = state; v[15] = energy;
    return write_outputs(out, z, v);
}

static int exact_step(const Bearing *b, const BearingMap *mp, double h, double *out, double ag,
                      double r) {
    double z[6], v[N_WRITTEN], start = 0.0, x_p = out[XP], energy = out[ENERGY], m = out[MODE];
    double tol = EVENT_TOL * h, f_b = 0.0, *peak = v + FIRST_WRITTEN_PEAK;
    int mode = m > 0.5 ? 1 : (m < -0.5 ? -1 : 0), j, segments = 0;
    memcpy(z, out, sizeof z);
    for (j = 0; j < 6; j++) peak[j] = out[WRITTEN[FIRST_WRITTEN_PEAK + j] - VR_FIRST_OUTPUT];
    if (b->free_) mode = 0;
    else if (mode == 0 && b->rigid) z[VB] = 0.0;  /* stuck means v_b = 0 */
    for (j = 0; j < mp->n; j++) {
        double tau = j == mp->n - 1 ? h : h * (j + 1) / mp->n, a, w[NW];
        if (advance(b, mp, z, &mode, &x_p, ag + r * start, r, tau - start, tol, &energy,
                    &segments))
            return BEARING_CHATTER;
        start = tau;
        if ((j + 1) % mp->per) continue;  /* peaks at the user's substeps */
        a = ag + r * tau;
        memcpy(w, z, sizeof z);
        w[6] = a; w[7] = r; w[8] = constant(b, mode, x_p);
        f_b = b->mat.k_lin * z[XB] + b->c_b * z[VB] + epp_force(b, mode, w, x_p);
        track(b, z, f_b, v);
    }
    return finish(b, out, z, v, f_b, x_p, mode, energy);
}

/* -- the smooth family's exact integrator: RK4 (bearings.smooth_stepper) ---------------------- */

/* y = (x, v, z, dissipated energy); z' = v_b Phi(z) through the law (its rhs written out) */
static void smooth_rhs(const Bearing *b, const double *y, double ag, double *dy) {
    double f[3], dz;
    int p, q;
    for (p = 0; p < 3; p++) {
        double sum = 0.0;
        for (q = 0; q < 3; q++) sum += b->mx.k[p][q] * y[q] + b->mx.c[p][q] * y[3 + q];
        f[p] = sum;
    }
    f[2] += b->mat.k_h * y[6];
    dz = y[5] * b->mat.law->phi(&b->mat, y[6], y[5], NULL);
    dy[0] = y[3]; dy[1] = y[4]; dy[2] = y[5];
    for (p = 0; p < 3; p++) dy[3 + p] = -f[p] * b->inv_m[p] - ag;
    dy[6] = dz;
    dy[7] = b->mat.k_h * y[6] * (y[5] - dz * b->inv_a);
}

/* one RK4 step from y whose slope at the start, k1 = rhs(y, a0), is given (a halved step's
 * first half starts where the whole one did: its k1 is not computed again) */
static void smooth_rk4(const Bearing *b, const double *y, const double *k1, double a0, double r,
                       double hs, double *out) {
    double k2[8], k3[8], k4[8], t[8];
    int p;
    for (p = 0; p < 8; p++) t[p] = y[p] + 0.5 * hs * k1[p];
    smooth_rhs(b, t, a0 + r * (0.5 * hs), k2);
    for (p = 0; p < 8; p++) t[p] = y[p] + 0.5 * hs * k2[p];
    smooth_rhs(b, t, a0 + r * (0.5 * hs), k3);
    for (p = 0; p < 8; p++) t[p] = y[p] + hs * k3[p];
    smooth_rhs(b, t, a0 + r * hs, k4);
    for (p = 0; p < 8; p++) out[p] = y[p] + hs / 6.0 * (k1[p] + 2.0 * k2[p] + 2.0 * k3[p] + k4[p]);
}

/* an RK4 step, halved while it moves z by more than BW_SPLIT z_max or is too long for z's
 * stiffness near its bound (to depth BW_DEPTH), or crosses v_b = 0 or z = 0 (to BW_CROSS_DEPTH;
 * bearings.py's smooth_stepper); k1: the slope at y */
static void smooth_advance(const Bearing *b, const double *y, const double *k1, double a0,
                           double r, double hs, int depth, long *spent, long budget,
                           double *out) {
    double y1[8];
    if (++*spent > budget) return;  /* past the step's budget: the step is discarded */
    smooth_rk4(b, y, k1, a0, r, hs, y1);
    if ((depth < BW_DEPTH && (fabs(y1[6] - y[6]) > BW_SPLIT * b->mat.z_max
                              || hs * (fabs(y[5]) > fabs(y1[5]) ? fabs(y[5]) : fabs(y1[5]))
                                 > BW_RATE * b->mat.z_max / (b->mat.n * b->mat.a)))
        || (depth < BW_CROSS_DEPTH && (y1[5] * y[5] < 0.0 || y1[6] * y[6] < 0.0))) {
        double half = 0.5 * hs, mid[8], k_mid[8];
        smooth_advance(b, y, k1, a0, r, half, depth + 1, spent, budget, mid);
        if (*spent > budget) return;
        smooth_rhs(b, mid, a0 + r * half, k_mid);
        smooth_advance(b, mid, k_mid, a0 + r * half, r, half, depth + 1, spent, budget, y1);
    }
    memcpy(out, y1, sizeof y1);
}

long bearing_bw_budget(long n) {
    long budget = (long)BW_BUDGET * n;
    return budget < (long)BW_MAX_STEPS ? budget : (long)BW_MAX_STEPS;
}

static int smooth_exact_step(const Bearing *b, const BearingMap *mp, double h, double *out,
                         double ag, double r) {
    double y[8], v[N_WRITTEN], *peak = v + FIRST_WRITTEN_PEAK, start = 0.0, f_b = 0.0;
    long spent = 0, budget = bearing_bw_budget(mp->n);  /* the halvings' budget */
    int j;
    memcpy(y, out, 6 * sizeof *y);
    y[6] = out[XB] - out[XP];
    y[7] = out[ENERGY];
    for (j = 0; j < 6; j++) peak[j] = out[WRITTEN[FIRST_WRITTEN_PEAK + j] - VR_FIRST_OUTPUT];
    for (j = 0; j < mp->n; j++) {
        double tau = j == mp->n - 1 ? h : h * (j + 1) / mp->n;
        double k1[8];
        smooth_rhs(b, y, ag + r * start, k1);
        smooth_advance(b, y, k1, ag + r * start, r, tau - start, 0, &spent, budget, y);
        if (spent > budget) return BEARING_OVER_BUDGET;
        start = tau;
        if ((j + 1) % mp->per) continue;
        f_b = b->mat.k_lin * y[XB] + b->c_b * y[VB] + b->mat.k_h * y[6];
        track(b, y, f_b, v);
    }
    return finish(b, out, y, v, f_b, y[XB] - y[6], y[6] / b->mat.z_max, y[7]);
}

/* -- Newmark-beta with Newton iterations: every law through set_trial and commit --------------- */

/* at_rest: the step from the start time with newmark_start 2, its first substep from a_n = 0
 * (OpenSees'; bearings.py's step.first) */
static int newmark_step(const Bearing *b, const BearingMap *mp, double h, double *out,
                        double ag, double r, int at_rest) {
    const double (*m) = b->mx.m, (*k)[3] = b->mx.k, (*c)[3] = b->mx.c;
    const Law *law = b->mat.law;
    double g = b->gamma, be = b->beta, hs = mp->hs, c0, c1, keff[3][3];
    double x[3], v[3], z[6], vals[N_WRITTEN], *peak = vals + FIRST_WRITTEN_PEAK, start = 0.0;
    double f = 0.0, f_b = 0.0;
    double x_p = out[XP], energy = out[ENERGY], kt, xp1, de, mode = 0.0;
    int s, p, q, it;
    c0 = 1.0 / (be * hs * hs);
    c1 = g / (be * hs);
    for (p = 0; p < 3; p++)
        for (q = 0; q < 3; q++) keff[p][q] = (p == q ? m[p] : 0.0) * c0 + c[p][q] * c1 + k[p][q];
    memcpy(x, out, sizeof x);
    memcpy(v, out + 3, sizeof v);
    for (p = 0; p < 6; p++) peak[p] = out[WRITTEN[FIRST_WRITTEN_PEAK + p] - VR_FIRST_OUTPUT];
    for (s = 0; s < mp->n; s++) {
        double tau = s == mp->n - 1 ? h : h * (s + 1) / mp->n;
        double a_start = ag + r * start, a_end = ag + r * tau, f_n, acc[3], xt[3], vt[3];
        double x1[3], a1[3], v1[3], res[3], dx[3], jac[3][3];
        f_n = law->set_trial(&b->mat, x[2], x[2], x_p, &kt, &xp1);
        for (p = 0; p < 3; p++) {
            double sum = 0.0;
            for (q = 0; q < 3; q++) sum += c[p][q] * v[q] + k[p][q] * x[q];
            acc[p] = at_rest ? 0.0 : (-m[p] * a_start - sum - (p == 2 ? f_n : 0.0)) / m[p];
        }
        at_rest = 0;
        for (p = 0; p < 3; p++) {
            xt[p] = x[p] + hs * v[p] + (0.5 - be) * hs * hs * acc[p];
            vt[p] = v[p] + (1.0 - g) * hs * acc[p];
        }
        memcpy(x1, x, sizeof x1);
        for (it = 0; it < NEWTON_ITERATIONS; it++) {
            double big_dx = 0.0, big_x = 0.0;
            for (p = 0; p < 3; p++) {
                a1[p] = c0 * (x1[p] - xt[p]);
                v1[p] = vt[p] + g * hs * a1[p];
            }
            f = law->set_trial(&b->mat, x1[2], x[2], x_p, &kt, &xp1);
            for (p = 0; p < 3; p++) {
                double sum = 0.0;
                for (q = 0; q < 3; q++) sum += c[p][q] * v1[q] + k[p][q] * x1[q];
                res[p] = -(m[p] * (a1[p] + a_end) + sum + (p == 2 ? f : 0.0));
            }
            memcpy(jac, keff, sizeof jac);
            jac[2][2] += kt;
            linalg_solve3((const double (*)[3])jac, res, dx);
            for (p = 0; p < 3; p++) x1[p] = x1[p] + dx[p];
            for (p = 0; p < 3; p++) {
                if (fabs(dx[p]) > big_dx) big_dx = fabs(dx[p]);
                if (fabs(x1[p]) > big_x) big_x = fabs(x1[p]);
            }
            if (big_dx <= NEWTON_TOL * (1.0 + big_x)) break;
        }
        for (p = 0; p < 3; p++) {
            a1[p] = c0 * (x1[p] - xt[p]);
            v1[p] = vt[p] + g * hs * a1[p];
        }
        f = law->set_trial(&b->mat, x1[2], x[2], x_p, &kt, &xp1);
        law->commit(&b->mat, x1[2], x[2], x_p, xp1, f, &de, &mode);
        energy += de;
        memcpy(x, x1, sizeof x);
        memcpy(v, v1, sizeof v);
        x_p = xp1;
        start = tau;
        memcpy(z, x, sizeof x);
        memcpy(z + 3, v, sizeof v);
        f_b = b->mat.k_lin * x[2] + b->c_b * v[2] + f;
        track(b, z, f_b, vals);
    }
    return finish(b, out, z, vals, f_b, x_p, mode, energy);
}

int bearing_step(const Bearing *b, const BearingMap *map, double h, double *out, double ag,
                 double r) {
    if (b->newmark) return newmark_step(b, map, h, out, ag, r, 0);
    return b->smooth ? smooth_exact_step(b, map, h, out, ag, r)
                     : exact_step(b, map, h, out, ag, r);
}

int bearing_first_step(const Bearing *b, const BearingMap *map, double h, double *out,
                       double ag, double r) {
    if (b->newmark && b->newmark_start == NEWMARK_AT_REST)
        return newmark_step(b, map, h, out, ag, r, 1);
    return bearing_step(b, map, h, out, ag, r);
}
