/*
 * The bearing laws' C entries: see laws.h, and fmu_src/laws.py for the physics (each function
 * here is its method of the same name, operation for operation).
 */
#include "laws.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "constants.h"
#include "interface.h"
#include "messages.h"

double law_weight(const double *r) {
    return (r[VR_EQUIPMENT_MASS] + r[VR_STRUCTURE_MASS] + r[VR_BASE_MASS]) * GRAVITY;
}

/* -- the epp family (laws.Epp) ---------------------------------------------------------------- */

/* return mapping from the committed x_p: the consistent tangent k_p while elastic, 0 while
 * yielding or sliding */
static double epp_trial(const Material *m, double x_b, double x_b0, double x_p,
                        double *tangent, double *xp1) {
    double trial;
    (void)x_b0;
    *xp1 = x_p;
    *tangent = 0.0;
    if (m->f_p == 0.0 || m->k_p == 0.0) return 0.0;
    trial = m->k_p * (x_b - x_p);
    if (trial > m->f_p) { *xp1 = x_b - m->f_p / m->k_p; return m->f_p; }
    if (trial < -m->f_p) { *xp1 = x_b + m->f_p / m->k_p; return -m->f_p; }
    *tangent = m->k_p;
    return trial;
}

/* the dissipated energy F_p |dx_p|, the slip state +-1 or 0 */
static void epp_commit(const Material *m, double x_b, double x_b0, double x_p, double xp1,
                       double f, double *energy, double *state) {
    (void)m; (void)x_b; (void)x_b0;
    if (xp1 != x_p) {
        *energy = fabs(f) * fabs(xp1 - x_p);
        *state = xp1 > x_p ? 1 : -1;
    } else {
        *energy = 0.0;
        *state = 0;
    }
}

static void linear_element(const double *r, const int *i, double *k_lin, double *k_p,
                           double *f_p) {
    (void)i;
    *k_lin = r[VR_BEARING_STIFFNESS];
    *k_p = *f_p = 0.0;
}

/* k_lin = alpha k_1, k_p = (1 - alpha) k_1, F_p = (1 - alpha) F_y (kinematic hardening) */
static void bilinear_element(const double *r, const int *i, double *k_lin, double *k_p,
                             double *f_p) {
    double alpha = r[VR_BEARING_POST_YIELD_RATIO], k_1 = r[VR_BEARING_STIFFNESS];
    (void)i;
    *k_lin = alpha * k_1;
    *k_p = (1.0 - alpha) * k_1;
    *f_p = (1.0 - alpha) * r[VR_BEARING_YIELD_FORCE];
}

/* a slider on a surface of restoring stiffness k_lin: k_p the stick stiffness (0: rigid),
 * F_p = mu W (Table 22.1's mu) */
static void slider(const double *r, double restoring, double *k_lin, double *k_p, double *f_p) {
    *k_p = r[VR_BEARING_STICK_STIFFNESS] != 0.0 ? r[VR_BEARING_STICK_STIFFNESS] : INFINITY;
    *k_lin = restoring;
    *f_p = r[VR_BEARING_FRICTION_COEFFICIENT] * law_weight(r);
}

static void sliding_element(const double *r, const int *i, double *k_lin, double *k_p,
                            double *f_p) {
    (void)i;
    slider(r, 0.0, k_lin, k_p, f_p);  /* flat */
}

static void pendulum_element(const double *r, const int *i, double *k_lin, double *k_p,
                             double *f_p) {
    (void)i;
    slider(r, law_weight(r) / r[VR_BEARING_RADIUS], k_lin, k_p, f_p);  /* W / R */
}

/* -- the smooth family ------------------------------------------------------------------------ */

/* Newmark: z at x_b by backward Euler from z0 = x_b0 - x_p (as OpenSees' BoucWen), the root
 * of g(z) = z - z0 - dx Phi(z) between z0 and +-z_max by Newton steps kept inside the bracket
 * by bisection (laws.BoucWenMaterial.trial) */
static double smooth_trial(const Material *m, double x_b, double x_b0, double x_p,
                           double *tangent, double *xp1) {
    double z0 = x_b0 - x_p, dx = x_b - x_b0, z = z0, lo, hi, phi, dphi, slope;
    int it;
    if (dx > 0.0) { lo = z0; hi = z0 > m->z_max ? z0 : m->z_max; }
    else { lo = z0 < -m->z_max ? z0 : -m->z_max; hi = z0; }
    for (it = 0; it < BW_ITERATIONS; it++) {
        double g, nxt;
        int done;
        phi = m->law->phi(m, z, dx, &dphi);
        g = z - z0 - dx * phi;
        if (g > 0.0) hi = z;
        else if (g < 0.0) lo = z;
        else break;
        slope = 1.0 - dx * dphi;
        nxt = slope > 0.0 ? z - g / slope : 0.5 * (lo + hi);
        if (!(lo < nxt && nxt < hi)) nxt = 0.5 * (lo + hi);
        done = fabs(nxt - z) <= BW_TOL * m->z_max;
        z = nxt;
        if (done) break;
    }
    phi = m->law->phi(m, z, dx, &dphi);
    slope = 1.0 - dx * dphi;
    *tangent = slope > 0.0 ? m->k_h * phi / slope : 0.0;
    *xp1 = x_b - z;
    return m->k_h * z;
}

/* the dissipation rate k_h z (v_b - z'/A) at the step's end, as backward Euler takes z'; the
 * slip state z / z_max */
static void smooth_commit(const Material *m, double x_b, double x_b0, double x_p, double xp1,
                          double f, double *energy, double *state) {
    double z0 = x_b0 - x_p, z1 = x_b - xp1;
    (void)f;
    *energy = m->k_h * z1 * ((x_b - x_b0) - (z1 - z0) / m->a);
    *state = z1 / m->z_max;
}

/* Bouc-Wen (laws.BoucWenMaterial): F_h = (1 - alpha) k_1 z, z_max = D_y (A / (beta +
 * gamma))^(1/n), D_y = F_y / k_1 */
static void bouc_wen_constants(Material *m, const double *r, const int *i) {
    double k_1 = r[VR_BEARING_STIFFNESS], alpha = r[VR_BEARING_POST_YIELD_RATIO];
    (void)i;
    m->k_lin = alpha * k_1;
    m->k_h = (1.0 - alpha) * k_1;
    m->d_y = r[VR_BEARING_YIELD_FORCE] / k_1;
    m->a = r[VR_BEARING_BOUC_WEN_A];
    m->beta = r[VR_BEARING_BOUC_WEN_BETA];
    m->gamma = r[VR_BEARING_BOUC_WEN_GAMMA];
    m->n = r[VR_BEARING_BOUC_WEN_N];
    m->z_max = m->d_y * pow(m->a / (m->beta + m->gamma), 1.0 / m->n);
}

/* Wen's Phi = A - |z / D_y|^n (gamma + beta sgn(dx z)) (OpenSeesPy's signum: -1 at 0); n = 1
 * and 2 as u and u * u (exact and correctly rounded, as laws.py's phi; pow was most of the
 * RK4's time) */
static double bouc_wen_phi(const Material *m, double z, double dx, double *dphi) {
    double psi = m->gamma + m->beta * (dx * z > 0.0 ? 1.0 : -1.0);
    double u = fabs(z) / m->d_y;
    double phi = m->a - (m->n == 1.0 ? u : m->n == 2.0 ? u * u : pow(u, m->n)) * psi;
    if (dphi)
        *dphi = z == 0.0 ? 0.0
                         : -m->n * pow(u, m->n - 1.0) * psi / m->d_y * (z > 0.0 ? 1.0 : -1.0);
    return phi;
}

/* -- the registry: one entry per code (names, families and checks: law_table.h) ------------ */

static const Law LAWS[LAW_MAX + 1] = {
    [LAW_LINEAR] = {linear_element, NULL, NULL, epp_trial, epp_commit},
    [LAW_BILINEAR] = {bilinear_element, NULL, NULL, epp_trial, epp_commit},
    [LAW_SLIDING] = {sliding_element, NULL, NULL, epp_trial, epp_commit},
    [LAW_PENDULUM] = {pendulum_element, NULL, NULL, epp_trial, epp_commit},
    [LAW_BOUC_WEN] = {NULL, bouc_wen_constants, bouc_wen_phi, smooth_trial, smooth_commit},
};

const Law *law_of(const int *i) { return &LAWS[i[VR_BEARING_MODEL]]; }

int law_is_nonlinear(const double *r, const int *i) {
    (void)r;
    return LAWS_INFO[i[VR_BEARING_MODEL]].family != LAW_FAMILY_LINEAR && !i[VR_FIXED_BASE];
}

void law_material(Material *mat, const double *r, const int *i) {
    const Law *law = law_of(i);
    memset(mat, 0, sizeof *mat);
    mat->law = law;
    mat->family = LAWS_INFO[i[VR_BEARING_MODEL]].family;
    if (law->constants) law->constants(mat, r, i);
    else law->element(r, i, &mat->k_lin, &mat->k_p, &mat->f_p);
}

double law_initial_stiffness(const double *r, const int *i) {
    Material m;
    law_material(&m, r, i);
    if (m.family == LAW_FAMILY_SMOOTH) return m.k_lin + m.k_h * m.a;  /* BoucWen.element's */
    return m.k_lin + (isinf(m.k_p) ? 0.0 : m.k_p);
}

/* -- validation: LAW_CHECKS interpreted (laws.Check.failure) ---------------------------------- */

static double value_of(const double *r, const int *i, int vr) {
    return VARS[vr].type == T_REAL ? r[vr] : (double)i[vr];
}

static int applies(const LawCheck *c, const double *r, const int *i) {
    int k;
    for (k = 0; k < c->n_when; k++) {
        double x = value_of(r, i, c->when_vr[k]);
        if (c->when_op[k] == WHEN_EQ ? !(x == c->when_value[k]) : !(x > c->when_value[k]))
            return 0;
    }
    return 1;
}

/* 0 if the check holds (or does not apply), else 1 and msg */
static int check_failed(const LawCheck *c, const double *r, const int *i, char *msg,
                        size_t size) {
    double x, low, high;
    const char *mark;
    char text[300], bound[40];
    if (!applies(c, r, i)) return 0;
    x = value_of(r, i, c->vr);
    if (c->finite && !isfinite(x)) return param_invalid_real(msg, size, c->vr, x,
                                                             "a finite number");
    low = c->bound_vr >= 0 ? -r[c->bound_vr] : c->low;
    high = c->upper_vr >= 0 ? r[c->upper_vr] : c->high;
    if ((!(c->has_low || c->bound_vr >= 0) || (c->open_low ? x > low : x >= low)) &&
        (!(c->has_high || c->upper_vr >= 0) || x <= high))
        return 0;
    /* the bound's value, as Python's repr, for {bound} or {upper} (a text has one of them) */
    mark = strstr(c->text, "{bound}");
    if (!mark) mark = strstr(c->text, "{upper}");
    if (mark) {
        repr_double(mark[1] == 'b' ? low : high, bound, sizeof bound);
        snprintf(text, sizeof text, "%.*s%s%s", (int)(mark - c->text), c->text, bound,
                 mark + strlen("{bound}"));
    } else {
        snprintf(text, sizeof text, "%s", c->text);
    }
    return VARS[c->vr].type == T_REAL ? param_invalid_real(msg, size, c->vr, x, text)
                                      : param_invalid_int(msg, size, c->vr, i[c->vr], text);
}

int law_validate(const double *r, const int *i, char *msg, size_t size) {
    int law = i[VR_BEARING_MODEL], k;
    if (law < LAW_MIN || law > LAW_MAX || !LAWS_INFO[law].name[0])
        return param_invalid_int(msg, size, VR_BEARING_MODEL, law, "one of " LAW_NAMES_TEXT);
    for (k = 0; k < LAWS_INFO[law].n_checks; k++)
        if (check_failed(&LAW_CHECKS[LAWS_INFO[law].first_check + k], r, i, msg, size))
            return 1;
    return 0;
}
