/*
 * The structure (Vibration and Shock Handbook 2005, sec. 22.3), the native twin of
 * fmu_src/kernel.py: see kernel.h.
 *
 *     M x'' + C x' + K x = -M r a_g,   x = (x_e, x_s, x_b) relative to the ground  (eq. 22.11)
 *
 * State z = (x, v); over a communication step the input is the line a_g = a + r tau, so a step
 * is z' = Phi z + Ga a + Gr r (exact: the matrix exponential of the augmented state (z, a_g, r);
 * Newmark-beta: the textbook recurrence with equilibrium at both ends).
 */
#include "kernel.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "constants.h"
#include "linalg.h"
#include "messages.h"

/* pi as Python's math.pi (M_PI is not C99) */
#define M_PI_VALUE 3.141592653589793

/* -- parameters (kernel.validate) ----------------------------------------------------------- */

/* the physical parameters (masses positive, the rest non-negative) and the masses, from the
 * interface table (interface.h's groups) */
static const int PHYSICAL[] = PHYSICAL_VRS;
static const int MASSES[] = MASS_VRS;
#define N_PHYSICAL ((int)(sizeof PHYSICAL / sizeof PHYSICAL[0]))

static int is_mass(int vr) {
    size_t k;
    for (k = 0; k < sizeof MASSES / sizeof MASSES[0]; k++) if (MASSES[k] == vr) return 1;
    return 0;
}

/* 0 if the physical parameter vr holds x usably, else 1 and msg (if any) set */
static int physical_invalid(int vr, double x, char *msg, size_t size) {
    if (!isfinite(x)) return msg ? param_invalid_real(msg, size, vr, x, "a finite number") : 1;
    if (is_mass(vr) ? !(x > 0.0) : x < 0.0)
        return msg ? param_invalid_real(msg, size, vr, x, is_mass(vr) ? "positive"
                                                                      : "non-negative") : 1;
    return 0;
}

int kernel_validate(const double *r, const int *i, char *msg, size_t size) {
    int k;
    double g = r[VR_NEWMARK_GAMMA], b = r[VR_NEWMARK_BETA];
    char text[128], half[40];
    for (k = 0; k < N_PHYSICAL; k++)
        if (physical_invalid(PHYSICAL[k], r[PHYSICAL[k]], msg, size)) return 1;
    if (i[VR_INTEGRATOR] != INTEGRATOR_EXACT && i[VR_INTEGRATOR] != INTEGRATOR_NEWMARK)
        return param_invalid_int(msg, size, VR_INTEGRATOR, i[VR_INTEGRATOR],
                                 "1 (exact) or 2 (Newmark-beta)");
    if (i[VR_NEWMARK_START] != NEWMARK_EQUILIBRIUM && i[VR_NEWMARK_START] != NEWMARK_AT_REST)
        return param_invalid_int(msg, size, VR_NEWMARK_START, i[VR_NEWMARK_START],
                                 "1 (equilibrium) or 2 (at rest, OpenSees')");
    if (i[VR_SUBSTEPS] < 1)
        return param_invalid_int(msg, size, VR_SUBSTEPS, i[VR_SUBSTEPS], "an integer >= 1");
    if (!isfinite(g)) return param_invalid_real(msg, size, VR_NEWMARK_GAMMA, g, "a finite number");
    if (!isfinite(b)) return param_invalid_real(msg, size, VR_NEWMARK_BETA, b, "a finite number");
    if (i[VR_INTEGRATOR] == INTEGRATOR_NEWMARK) {
        if (g < 0.5)
            return param_invalid_real(msg, size, VR_NEWMARK_GAMMA, g,
                                      ">= 1/2 (unconditional stability: 2 beta >= gamma >= 1/2)");
        if (2.0 * b < g) {
            repr_double(g / 2, half, sizeof half);
            snprintf(text, sizeof text, ">= gamma/2 = %s (unconditional stability: 2 beta >= "
                     "gamma >= 1/2)", half);
            return param_invalid_real(msg, size, VR_NEWMARK_BETA, b, text);
        }
    }
    return 0;
}

/* -- matrices (eq. 22.11; fixed base eq. 22.14) --------------------------------------------- */

static void chain(double out[3][3], double k_e, double k_s, double k_b, int fixed_base) {
    memset(out, 0, 9 * sizeof(double));
    out[0][0] = k_e; out[0][1] = -k_e; out[1][0] = -k_e; out[1][1] = k_s + k_e;
    if (!fixed_base) { out[1][2] = -k_s; out[2][1] = -k_s; out[2][2] = k_s + k_b; }
}

void kernel_matrices(Matrices *out, const double *r, double k_b, int fixed_base) {
    out->m[0] = r[VR_EQUIPMENT_MASS];
    out->m[1] = r[VR_STRUCTURE_MASS];
    out->m[2] = fixed_base ? 0.0 : r[VR_BASE_MASS];
    chain(out->k, r[VR_EQUIPMENT_STIFFNESS], r[VR_STRUCTURE_STIFFNESS], k_b, fixed_base);
    chain(out->c, r[VR_EQUIPMENT_DAMPING], r[VR_STRUCTURE_DAMPING], r[VR_BEARING_DAMPING],
          fixed_base);
    out->n_dof = fixed_base ? 2 : 3;
}

void kernel_state_space(const Matrices *mat, double a[N_STATE * N_STATE], double b[N_STATE]) {
    int p, q;
    memset(a, 0, N_STATE * N_STATE * sizeof *a);
    memset(b, 0, N_STATE * sizeof *b);
    for (p = 0; p < mat->n_dof; p++) {
        a[p * N_STATE + 3 + p] = 1.0;
        for (q = 0; q < mat->n_dof; q++) {
            a[(3 + p) * N_STATE + q] = -mat->k[p][q] / mat->m[p];
            a[(3 + p) * N_STATE + 3 + q] = -mat->c[p][q] / mat->m[p];
        }
        b[3 + p] = -1.0;
    }
}

void kernel_frequencies(const Matrices *mat, double w[3]) {
    double sym[3][3], lam[3] = {0, 0, 0};
    int n = mat->n_dof, a, b;
    for (a = 0; a < n; a++)
        for (b = 0; b < n; b++)
            sym[a][b] = mat->k[a][b] * (1.0 / sqrt(mat->m[a])) * (1.0 / sqrt(mat->m[b]));
    linalg_eigvals_symmetric(n, sym, lam);
    /* Python's max(lam, 0.0): lam unless 0.0 > lam (NaN stays NaN) */
    for (a = 0; a < 3; a++) w[a] = a < n ? sqrt(0.0 > lam[a] ? 0.0 : lam[a]) : 0.0;
}

void kernel_calculated(const double *r, const int *i, double *out) {
    Matrices mat;
    double m_e = r[VR_EQUIPMENT_MASS], m_s = r[VR_STRUCTURE_MASS], m_b = r[VR_BASE_MASS];
    double k_e = r[VR_EQUIPMENT_STIFFNESS], k_s = r[VR_STRUCTURE_STIFFNESS];
    double k_b = r[VR_BEARING_STIFFNESS], w_s;
    int j;
    /* the Python kernel's formulas raise where these are not usable: then all are NaN */
    for (j = 0; j < N_PHYSICAL; j++)
        if (physical_invalid(PHYSICAL[j], r[PHYSICAL[j]], NULL, 0)) {
            for (j = 0; j <= VR_LAST_CALCULATED - VR_FIRST_CALCULATED; j++) out[j] = NAN;
            return;
        }
    kernel_matrices(&mat, r, k_b, i[VR_FIXED_BASE] != 0);
    kernel_frequencies(&mat, out);
    w_s = sqrt(k_s / m_s);
    out[3] = sqrt(k_b / (m_e + m_s + m_b));                          /* eq. 22.13 */
    out[4] = sqrt(k_e / m_e);
    out[5] = w_s;
    out[6] = sqrt(k_b / m_b);
    out[7] = k_s > 0.0 ? sqrt((k_b / k_s) / (2.0 * (1.0 + (m_b + m_e) / m_s))) : INFINITY;
    out[8] = w_s > 0.0 ? out[4] / w_s : INFINITY;                      /* eq. 22.26 above */
}

/* -- the conditioning bound (kernel.validate_conditioning) ----------------------------------- */

/* the degrees of freedom (kernel.DOFS): name, mass, the springs and dashpots of its row of K
 * and C (-1: none; BEARING_VR: the law's parameters of k_b) */
#define BEARING_VR (-2)
static const struct { const char *name; int mass, springs[2], dashpots[2]; } DOFS[3] = {
    {"equipment", VR_EQUIPMENT_MASS, {VR_EQUIPMENT_STIFFNESS, -1}, {VR_EQUIPMENT_DAMPING, -1}},
    {"superstructure", VR_STRUCTURE_MASS, {VR_STRUCTURE_STIFFNESS, VR_EQUIPMENT_STIFFNESS},
     {VR_STRUCTURE_DAMPING, VR_EQUIPMENT_DAMPING}},
    {"base mat", VR_BASE_MASS, {VR_STRUCTURE_STIFFNESS, BEARING_VR},
     {VR_STRUCTURE_DAMPING, VR_BEARING_DAMPING}}};

static void add_candidate(int *list, int *n, const double *r, int vr) {
    int j;
    if (!(r[vr] > 0.0)) return;
    for (j = 0; j < *n; j++) if (list[j] == vr) return;
    list[(*n)++] = vr;
}

int kernel_validate_conditioning(const double *r, const int *i, double k_b,
                                 const int *bearing_vrs, int n_bearing, char *msg,
                                 size_t size) {
    Matrices mat;
    double w[3], floor_ = 2.0 * M_PI_VALUE / CONDITION_PERIOD, w_ref, w_n, kappa, ratio[3];
    double worst = -1.0;
    int n, j, q, dof = 0, bad, candidates[8], n_candidates = 0, blame;
    char text[256], value[40];
    kernel_matrices(&mat, r, k_b, i[VR_FIXED_BASE] != 0);
    n = mat.n_dof;
    kernel_frequencies(&mat, w);
    bad = isnan(w[0]) || isnan(w[1]) || isnan(w[2]);
    w_ref = w[0] > floor_ && !bad ? w[0] : floor_;
    w_n = w[0];
    for (j = 1; j < 3; j++) if (w[j] > w_n) w_n = w[j];
    w_n = w_n / w_ref;
    kappa = w_n * w_n;
    for (j = 0; j < n; j++) {
        double stiff = mat.k[j][j] / mat.m[j] / (w_ref * w_ref);
        double damped = mat.c[j][j] / mat.m[j] / w_ref;
        ratio[j] = damped > stiff ? damped : stiff;
        if (damped > kappa) kappa = damped;
    }
    if (bad || !isfinite(kappa)) kappa = INFINITY;
    if (kappa <= CONDITION_BOUND) return 0;
    for (j = 1; j < n; j++) if (ratio[j] > ratio[dof]) dof = j;
    candidates[n_candidates++] = DOFS[dof].mass;
    for (j = 0; j < 4; j++) {
        int vr = j < 2 ? DOFS[dof].springs[j] : DOFS[dof].dashpots[j - 2];
        if (vr == BEARING_VR)
            for (q = 0; q < n_bearing; q++) add_candidate(candidates, &n_candidates, r,
                                                          bearing_vrs[q]);
        else if (vr >= 0)
            add_candidate(candidates, &n_candidates, r, vr);
    }
    blame = DOFS[dof].mass;
    for (j = 0; j < n_candidates; j++) {
        int vr = candidates[j];
        double ref = VARS[vr].start > 0.0 ? VARS[vr].start : VARS[VR_BEARING_STIFFNESS].start;
        double off = fabs(log10(r[vr]) - log10(ref));
        if (off > worst) { blame = vr; worst = off; }
    }
    repr_double(r[blame], value, sizeof value);
    snprintf(text, sizeof text, "such that its fastest mode (the %s's) is at most %.0e times as "
             "stiff as omega_1 = %.4g rad/s (here %.3g times: its accelerations lose up to "
             "1e-14 of that to round-off; take it as rigid)", DOFS[dof].name, CONDITION_BOUND,
             w_ref, kappa);
    return param_invalid(msg, size, blame, value, text);
}

/* -- set-up: the output rows (kernel.output_rows) ------------------------------------------- */

void kernel_init(Structure *s, const double *r, const int *i) {
    int p, q, n, fb = i[VR_FIXED_BASE] != 0;
    memset(s, 0, sizeof *s);
    kernel_matrices(&s->mat, r, r[VR_BEARING_STIFFNESS], fb);
    n = s->mat.n_dof;
    s->integrator = i[VR_INTEGRATOR];
    s->newmark_start = i[VR_NEWMARK_START];
    s->substeps = i[VR_SUBSTEPS];
    s->gamma = r[VR_NEWMARK_GAMMA];
    s->beta = r[VR_NEWMARK_BETA];
    for (p = 0; p < n; p++)  /* absolute accelerations -(M^-1 (C v + K x)) */
        for (q = 0; q < n; q++) {
            s->rows[p][q] = -s->mat.k[p][q] / s->mat.m[p];
            s->rows[p][3 + q] = -s->mat.c[p][q] / s->mat.m[p];
        }
    s->rows[3][1] = r[VR_STRUCTURE_STIFFNESS];  /* base shear k_s (x_s - x_b) + c_s (...) */
    s->rows[3][4] = r[VR_STRUCTURE_DAMPING];
    if (n == 3) {
        s->rows[3][2] = -r[VR_STRUCTURE_STIFFNESS];
        s->rows[3][5] = -r[VR_STRUCTURE_DAMPING];
        s->rows[4][2] = r[VR_BEARING_STIFFNESS];  /* bearing force k_b x_b + c_b v_b */
        s->rows[4][5] = r[VR_BEARING_DAMPING];
    }
    s->rows[5][1] = 1.0;  /* storey drift x_s - x_b (fixed base: x_s) */
    if (n == 3) s->rows[5][2] = -1.0;
    s->rows[6][0] = 1.0;  /* equipment deformation x_e - x_s */
    s->rows[6][1] = -1.0;
    s->direct_b = n == 3 ? 0.0 : 1.0;  /* a fixed base moves with the ground */
}

/* -- discretisation of one (sub)step -------------------------------------------------------- */

static int map_finite(const StepMap *map) {
    int p, q;
    for (p = 0; p < N_STATE; p++) {
        if (!isfinite(map->ga[p]) || !isfinite(map->gr[p])) return 0;
        for (q = 0; q < N_STATE; q++) if (!isfinite(map->phi[p][q])) return 0;
    }
    return 1;
}

int kernel_exact_map(const Structure *s, double h, StepMap *map) {
    enum { N = N_STATE, NA = N_STATE + 2 };
    double a[N * N], b[N], aug[NA * NA], e[NA * NA];
    int p, q;
    kernel_state_space(&s->mat, a, b);
    memset(aug, 0, sizeof aug);  /* h [[A, B, 0], [0, 0, 1], [0, 0, 0]] (kernel.exact_generator) */
    for (p = 0; p < N; p++) {
        for (q = 0; q < N; q++) aug[p * NA + q] = a[p * N + q] * h;
        aug[p * NA + N] = b[p] * h;
    }
    aug[N * NA + N + 1] = h;
    linalg_expm(NA, aug, e);
    for (p = 0; p < N; p++) {
        for (q = 0; q < N; q++) map->phi[p][q] = e[p * NA + q];
        map->ga[p] = e[p * NA + N];
        map->gr[p] = e[p * NA + N + 1];
    }
    return !map_finite(map);
}

/* One Newmark-beta step of the n DoF from (x, v) under the line (ag, slope), as the kernel's
 * newmark_map: a_0 from equilibrium at the start (at_rest: 0, OpenSees' first step), the
 * effective-stiffness solve at the end. */
static void newmark_step(const Structure *st, double s_inv[3][3], double h, const double *x,
                         const double *v, double ag, double slope, int at_rest, double *x1,
                         double *v1) {
    const Matrices *md = &st->mat;
    int n = md->n_dof, p, q;
    double g = st->gamma, be = st->beta, a0[3], xp[3], vp[3], rhs[3];
    for (p = 0; p < n; p++) {
        double sum = 0.0;
        for (q = 0; q < n; q++) sum += md->c[p][q] * v[q] + md->k[p][q] * x[q];
        a0[p] = at_rest ? 0.0 : (-md->m[p] * ag - sum) / md->m[p];
    }
    for (p = 0; p < n; p++) {
        xp[p] = x[p] + h * v[p] + (0.5 - be) * h * h * a0[p];
        vp[p] = v[p] + (1.0 - g) * h * a0[p];
    }
    for (p = 0; p < n; p++) {
        double sum = 0.0;
        for (q = 0; q < n; q++) sum += md->c[p][q] * vp[q] + md->k[p][q] * xp[q];
        rhs[p] = -md->m[p] * (ag + slope * h) - sum;
    }
    for (p = 0; p < n; p++) {
        double a1 = 0.0;
        for (q = 0; q < n; q++) a1 += s_inv[p][q] * rhs[q];
        x1[p] = xp[p] + be * h * h * a1;
        v1[p] = vp[p] + g * h * a1;
    }
}

static int newmark_map(const Structure *st, double h, int at_rest, StepMap *map) {
    const Matrices *md = &st->mat;
    int n = md->n_dof, p, q, col;
    double s[3][3], s_inv[3][3], x[3], v[3], x1[3], v1[3];
    static const double zero[3] = {0.0, 0.0, 0.0};
    for (p = 0; p < n; p++)
        for (q = 0; q < n; q++)
            s[p][q] = (p == q ? md->m[p] : 0.0) + st->gamma * h * md->c[p][q]
                      + st->beta * h * h * md->k[p][q];
    memset(map, 0, sizeof *map);
    if (linalg_invert(n, s, s_inv)) return 1;
    for (col = 0; col < 2 * n; col++) {  /* the columns of Phi: unit states, no input */
        int j = col < n ? col : 3 + col - n;
        for (p = 0; p < n; p++) { x[p] = (col == p); v[p] = (col == n + p); }
        newmark_step(st, s_inv, h, x, v, 0.0, 0.0, at_rest, x1, v1);
        for (p = 0; p < n; p++) { map->phi[p][j] = x1[p]; map->phi[3 + p][j] = v1[p]; }
    }
    newmark_step(st, s_inv, h, zero, zero, 1.0, 0.0, at_rest, x1, v1);
    for (p = 0; p < n; p++) { map->ga[p] = x1[p]; map->ga[3 + p] = v1[p]; }
    newmark_step(st, s_inv, h, zero, zero, 0.0, 1.0, at_rest, x1, v1);
    for (p = 0; p < n; p++) { map->gr[p] = x1[p]; map->gr[3 + p] = v1[p]; }
    return !map_finite(map);
}

int kernel_newmark_map(const Structure *st, double h, StepMap *map) {
    return newmark_map(st, h, 0, map);
}

int kernel_newmark_map_at_rest(const Structure *st, double h, StepMap *map) {
    return newmark_map(st, h, 1, map);
}

/* -- the linear stepper (kernel.make_stepper) ------------------------------------------------ */

/* the running peaks' outputs, as offsets into out[] (state entries or rows) */
static const int PEAK_SOURCES[N_PEAKS] = PEAK_SOURCE_VRS;

/* kernel_step with n substeps of the step h */
static int step_n(const Structure *s, const StepMap *mp, double h, int n, double *out, double ag,
                  double r) {
    /* y: the state, then the rows, as out[] holds them */
    double y[FIRST_PEAK], zn[N_STATE], a = ag, peak[N_PEAKS], sum = 0.0;
    double *z = y, *row = y + N_STATE;
    int j, p, q;
    memcpy(z, out, N_STATE * sizeof *z);
    memcpy(peak, out + FIRST_PEAK, sizeof peak);
    for (j = 1; j <= n; j++) {
        /* the substep's end within the step; the last one is h itself */
        double tau = j == n ? h : h * j / n;
        for (p = 0; p < N_STATE; p++) {
            double acc = 0.0;
            for (q = 0; q < N_STATE; q++) acc += mp->phi[p][q] * z[q];
            zn[p] = acc + mp->ga[p] * a + mp->gr[p] * r;
        }
        memcpy(z, zn, sizeof zn);
        a = ag + r * tau;  /* the ground acceleration at the substep's end */
        for (p = 0; p < N_ROWS; p++) {
            double acc = 0.0;
            for (q = 0; q < N_STATE; q++) acc += s->rows[p][q] * z[q];
            row[p] = acc;
        }
        row[2] += s->direct_b * a;
        for (p = 0; p < N_PEAKS; p++) {
            double v = fabs(y[PEAK_SOURCES[p] - VR_FIRST_OUTPUT]);
            if (v > peak[p]) peak[p] = v;
        }
    }
    for (j = 0; j < FIRST_PEAK; j++) sum += y[j];  /* NaN or +-inf: the others follow them */
    if (!isfinite(sum)) return 1;
    memcpy(out, y, sizeof y);
    memcpy(out + FIRST_PEAK, peak, sizeof peak);
    return 0;
}

int kernel_step(const Structure *s, const StepMap *map, double h, double *out, double ag,
                double r) {
    return step_n(s, map, h, s->substeps, out, ag, r);
}

int kernel_first_step(const Structure *s, const StepMap *start, const StepMap *map, double h,
                      double *out, double ag, double r) {
    double tmp[N_OUTPUTS], hs = h / s->substeps;
    memcpy(tmp, out, sizeof tmp);
    if (step_n(s, start, hs, 1, tmp, ag, r)) return 1;
    if (s->substeps > 1 && step_n(s, map, h - hs, s->substeps - 1, tmp, ag + r * hs, r))
        return 1;
    memcpy(out, tmp, sizeof tmp);
    return 0;
}
