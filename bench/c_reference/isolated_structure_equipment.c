/*
 * IsolatedStructureEquipmentC: hand-written FMI 2.0 Co-Simulation reference FMU.
 *
 * Performance baseline for the isofmu benchmark ("<= 1.6x the per-step cost of a hand-written
 * C FMU in the same fmpy loop"). It has the interface of dist/IsolatedStructureEquipment.fmu
 * (same variable names, value references, types and causalities: see VARS below; build.py
 * refuses to build if that table and the Python FMU's modelDescription.xml disagree) and the
 * same physics, Vibration and Shock Handbook (2005) sec. 22.3, eq. 22.11:
 *
 *     M x'' + C x' + K x = -M r a_g,   x = (x_e, x_s, x_b) relative to the ground, r = (1,1,1)
 *
 * Numerics: Newmark-beta (gamma, beta from the parameters; 1/2, 1/4 by default) with
 * `substeps` internal steps per communication step, the ground acceleration a_g held over the
 * step. At the start of each communication step the relative acceleration is recomputed from
 * equilibrium with the newly set input, a_0 = M^-1 (f - C v - K x), f = -M r a_g; within the
 * step the Newmark acceleration of the previous substep is carried (it satisfies the same
 * equilibrium). The effective stiffness S = M + gamma h C + beta h^2 K is inverted at
 * fmi2ExitInitializationMode and again whenever the communication step size changes by more
 * than 1e-9 relative (like the Python FMU, a jittered step size reuses the matrix of the step
 * size it was first computed for).
 *
 * Deliberate simplifications (it is a benchmark reference, not a product):
 *  - the `integrator` parameter is validated like the Python FMU's (1 or 2) but IGNORED: this
 *    FMU always integrates with Newmark-beta. Compare it with the Python FMU at integrator = 2.
 *    The gamma/beta stability checks are applied only when integrator = 2, as in the Python
 *    FMU, so both FMUs accept the same parameter sets.
 *  - the calculated parameters are computed with the same formulas as isofmu_kernel (natural
 *    frequencies by cyclic Jacobi rotations on M^-1/2 K M^-1/2); if a mass is <= 0 or a
 *    stiffness < 0 or any of them is not finite they are all NaN (the Python FMU does the same
 *    whenever its formulas raise).
 *  - no FMU state functions, no input/output derivatives, no asynchronous steps: those entry
 *    points exist and return fmi2Error (canGetAndSetFMUstate = false in modelDescription.xml).
 *  - memory comes from calloc/free (canNotUseMemoryManagementFunctions = true).
 *
 * Fixed base (fixed_base = true, eq. 22.14): the base dof is removed, x_b = v_b = 0,
 * base.acceleration is the ground acceleration held over the last step, bearing.force = 0.
 *
 * Build: python bench/c_reference/build.py (it passes -DMODEL_GUID and the fmpy include dir).
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef MODEL_GUID
#error "compile with -DMODEL_GUID='\"{...}\"' (bench/c_reference/build.py does)"
#endif

/* ---------------------------------------------------------------------------------------- */
/* Interface: value references of dist/IsolatedStructureEquipment.fmu                        */
/* ---------------------------------------------------------------------------------------- */

enum {
    VR_GROUND_ACCELERATION = 0,
    VR_M_E = 1, VR_K_E = 2, VR_C_E = 3,
    VR_M_S = 4, VR_K_S = 5, VR_C_S = 6,
    VR_M_B = 7, VR_K_B = 8, VR_C_B = 9,
    VR_FIXED_BASE = 10, VR_INTEGRATOR = 11, VR_GAMMA = 12, VR_BETA = 13, VR_SUBSTEPS = 14,
    VR_X_E = 15, VR_X_S, VR_X_B, VR_V_E, VR_V_S, VR_V_B,
    VR_A_E = 21, VR_A_S, VR_A_B, VR_BASE_SHEAR, VR_BEARING_FORCE,
    VR_PEAK_A_E = 26, VR_PEAK_A_S, VR_PEAK_A_B, VR_PEAK_X_B,
    VR_CALC_FIRST = 30, VR_CALC_LAST = 38,
    N_VR = 39
};

typedef enum { T_REAL, T_INTEGER, T_BOOLEAN } VarType;
typedef enum { C_INPUT, C_PARAMETER, C_OUTPUT, C_CALCULATED } VarCausality;

typedef struct {
    fmi2ValueReference vr;
    const char *name;
    VarType type;
    VarCausality causality;
    double start; /* parameters and input; 0 for outputs, NaN for calculated parameters */
} VarInfo;

/* build.py parses the rows of this table ({vr, "name", T_..., C_..., start}) and compares
 * them with the Python FMU's model description. Keep one row per line. */
static const VarInfo VARS[N_VR] = {
    {0, "ground_acceleration", T_REAL, C_INPUT, 0.0},
    {1, "equipment.mass", T_REAL, C_PARAMETER, 3000.0},
    {2, "equipment.stiffness", T_REAL, C_PARAMETER, 8.258e6},
    {3, "equipment.damping", T_REAL, C_PARAMETER, 1.574e4},
    {4, "structure.mass", T_REAL, C_PARAMETER, 300000.0},
    {5, "structure.stiffness", T_REAL, C_PARAMETER, 3.3030e7},
    {6, "structure.damping", T_REAL, C_PARAMETER, 3.1479e5},
    {7, "base.mass", T_REAL, C_PARAMETER, 100000.0},
    {8, "bearing.stiffness", T_REAL, C_PARAMETER, 2.546e6},
    {9, "bearing.damping", T_REAL, C_PARAMETER, 5.046e4},
    {10, "fixed_base", T_BOOLEAN, C_PARAMETER, 0.0},
    {11, "integrator", T_INTEGER, C_PARAMETER, 1.0},
    {12, "newmark_gamma", T_REAL, C_PARAMETER, 0.5},
    {13, "newmark_beta", T_REAL, C_PARAMETER, 0.25},
    {14, "substeps", T_INTEGER, C_PARAMETER, 1.0},
    {15, "equipment.displacement", T_REAL, C_OUTPUT, 0.0},
    {16, "structure.displacement", T_REAL, C_OUTPUT, 0.0},
    {17, "base.displacement", T_REAL, C_OUTPUT, 0.0},
    {18, "equipment.velocity", T_REAL, C_OUTPUT, 0.0},
    {19, "structure.velocity", T_REAL, C_OUTPUT, 0.0},
    {20, "base.velocity", T_REAL, C_OUTPUT, 0.0},
    {21, "equipment.acceleration", T_REAL, C_OUTPUT, 0.0},
    {22, "structure.acceleration", T_REAL, C_OUTPUT, 0.0},
    {23, "base.acceleration", T_REAL, C_OUTPUT, 0.0},
    {24, "structure.base_shear", T_REAL, C_OUTPUT, 0.0},
    {25, "bearing.force", T_REAL, C_OUTPUT, 0.0},
    {26, "equipment.peak_acceleration", T_REAL, C_OUTPUT, 0.0},
    {27, "structure.peak_acceleration", T_REAL, C_OUTPUT, 0.0},
    {28, "base.peak_acceleration", T_REAL, C_OUTPUT, 0.0},
    {29, "base.peak_displacement", T_REAL, C_OUTPUT, 0.0},
    {30, "natural_frequency[1]", T_REAL, C_CALCULATED, NAN},
    {31, "natural_frequency[2]", T_REAL, C_CALCULATED, NAN},
    {32, "natural_frequency[3]", T_REAL, C_CALCULATED, NAN},
    {33, "isolation_frequency_estimate", T_REAL, C_CALCULATED, NAN},
    {34, "equipment.frequency", T_REAL, C_CALCULATED, NAN},
    {35, "structure.frequency", T_REAL, C_CALCULATED, NAN},
    {36, "bearing.frequency", T_REAL, C_CALCULATED, NAN},
    {37, "critical_frequency_ratio", T_REAL, C_CALCULATED, NAN},
    {38, "equipment_frequency_ratio", T_REAL, C_CALCULATED, NAN},
};

static const char *const LOG_CATEGORIES[] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll",
};

#define RTOL_STEP 1e-9

/* step size the effective stiffness is first inverted for (build.py passes the default
 * experiment's stepSize); doStep inverts it again if the master uses another step size */
#ifndef DEFAULT_STEP_SIZE
#define DEFAULT_STEP_SIZE 0.02
#endif

/* ---------------------------------------------------------------------------------------- */
/* Instance                                                                                  */
/* ---------------------------------------------------------------------------------------- */

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR } Mode;

typedef struct {
    /* values by value reference: Reals in r[], Integers and Booleans in i[] */
    double r[N_VR];
    int i[N_VR];
    Mode mode;
    int calculated_stale;
    int logging_on;
    char *instance_name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    double last_successful_time;

    /* model, fixed at exitInitializationMode */
    int n;                /* degrees of freedom: 3, or 2 with a fixed base */
    double m[3];          /* diagonal mass matrix */
    double k[3][3], c[3][3];
    double gamma, beta;
    int substeps;
    /* discretisation for the current communication step size */
    double h;             /* communication step size the matrices were computed for; <= 0: none */
    double hs, hs2;       /* substep length and its square */
    double s_inv[3][3];   /* (M + gamma hs C + beta hs^2 K)^-1 */
} Instance;

static void log_msg(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (inst->logger == NULL) return;
    if (status == fmi2OK && !inst->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* the message goes through "%s": the logger interprets it as a format string */
    inst->logger(inst->env, inst->instance_name, status, category, "%s", buf);
}

static void set_defaults(Instance *inst)
{
    int vr;
    for (vr = 0; vr < N_VR; vr++) {
        inst->r[vr] = VARS[vr].type == T_REAL ? VARS[vr].start : 0.0;
        inst->i[vr] = VARS[vr].type == T_REAL ? 0 : (int)VARS[vr].start;
    }
    inst->mode = MODE_INSTANTIATED;
    inst->calculated_stale = 1;
    inst->h = -1.0;
    inst->last_successful_time = 0.0;
}

/* ---------------------------------------------------------------------------------------- */
/* Parameters, matrices, calculated parameters                                               */
/* ---------------------------------------------------------------------------------------- */

static void chain(double a[3][3], double e, double s, double b, int fixed_base)
{
    memset(a, 0, 9 * sizeof(double));
    a[0][0] = e;  a[0][1] = -e;
    a[1][0] = -e; a[1][1] = s + e;
    if (!fixed_base) {
        a[1][2] = -s;
        a[2][1] = -s; a[2][2] = s + b;
    }
}

static void load_matrices(Instance *inst)
{
    const double *r = inst->r;
    int fb = inst->i[VR_FIXED_BASE] != 0;
    inst->n = fb ? 2 : 3;
    inst->m[0] = r[VR_M_E];
    inst->m[1] = r[VR_M_S];
    inst->m[2] = fb ? 0.0 : r[VR_M_B];
    chain(inst->k, r[VR_K_E], r[VR_K_S], r[VR_K_B], fb);
    chain(inst->c, r[VR_C_E], r[VR_C_S], r[VR_C_B], fb);
    inst->gamma = r[VR_GAMMA];
    inst->beta = r[VR_BETA];
    inst->substeps = inst->i[VR_SUBSTEPS];
}

/* Same rules as isofmu_kernel.validate; returns 0 and logs the first problem, or 1. */
static int validate(Instance *inst)
{
    static const int physical[9] = {VR_M_E, VR_K_E, VR_C_E, VR_M_S, VR_K_S, VR_C_S,
                                    VR_M_B, VR_K_B, VR_C_B};
    const double *r = inst->r;
    int j;
    for (j = 0; j < 9; j++) {
        int vr = physical[j];
        double x = r[vr];
        int is_mass = vr == VR_M_E || vr == VR_M_S || vr == VR_M_B;
        if (!isfinite(x) || (is_mass ? !(x > 0.0) : x < 0.0)) {
            log_msg(inst, fmi2Error, "logStatusError",
                    "fmi2ExitInitializationMode: parameter %s = %.17g is invalid: it must be %s",
                    VARS[vr].name, x, !isfinite(x) ? "a finite number"
                                      : is_mass ? "positive" : "non-negative");
            return 0;
        }
    }
    if (inst->i[VR_INTEGRATOR] != 1 && inst->i[VR_INTEGRATOR] != 2) {
        log_msg(inst, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: parameter "
                "integrator = %d is invalid: it must be 1 (exact) or 2 (Newmark-beta)",
                inst->i[VR_INTEGRATOR]);
        return 0;
    }
    if (inst->i[VR_SUBSTEPS] < 1) {
        log_msg(inst, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: parameter "
                "substeps = %d is invalid: it must be an integer >= 1", inst->i[VR_SUBSTEPS]);
        return 0;
    }
    if (!isfinite(r[VR_GAMMA]) || !isfinite(r[VR_BETA])) {
        int vr = !isfinite(r[VR_GAMMA]) ? VR_GAMMA : VR_BETA;
        log_msg(inst, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: parameter "
                "%s = %.17g is invalid: it must be a finite number", VARS[vr].name, r[vr]);
        return 0;
    }
    if (inst->i[VR_INTEGRATOR] == 2
        && (r[VR_GAMMA] < 0.5 || 2.0 * r[VR_BETA] < r[VR_GAMMA])) {
        log_msg(inst, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: newmark_gamma "
                "= %.17g, newmark_beta = %.17g are invalid: unconditional stability needs "
                "2 beta >= gamma >= 1/2", r[VR_GAMMA], r[VR_BETA]);
        return 0;
    }
    return 1;
}

/* Eigenvalues (ascending) of a symmetric n x n matrix (n <= 3), cyclic Jacobi rotations. */
static void eigvals_symmetric(double a[3][3], int n, double *w)
{
    int sweep, p, q, r, i, j;
    for (sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, scale = 0.0;
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++)
                if (i != j) off += a[i][j] * a[i][j];
                else scale += a[i][i] * a[i][i];
        if (scale == 0.0) scale = 1.0;
        if (off <= 1e-32 * scale) break;
        for (p = 0; p < n - 1; p++)
            for (q = p + 1; q < n; q++) {
                double theta, t, cs, sn;
                if (a[p][q] == 0.0) continue;
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                t = copysign(1.0, theta) / (fabs(theta) + sqrt(theta * theta + 1.0));
                cs = 1.0 / sqrt(t * t + 1.0);
                sn = t * cs;
                for (r = 0; r < n; r++) {
                    double arp = a[r][p], arq = a[r][q];
                    a[r][p] = cs * arp - sn * arq;
                    a[r][q] = sn * arp + cs * arq;
                }
                for (r = 0; r < n; r++) {
                    double apr = a[p][r], aqr = a[q][r];
                    a[p][r] = cs * apr - sn * aqr;
                    a[q][r] = sn * apr + cs * aqr;
                }
            }
    }
    for (i = 0; i < n; i++) w[i] = a[i][i];
    for (i = 1; i < n; i++)  /* insertion sort */
        for (j = i; j > 0 && w[j - 1] > w[j]; j--) {
            double tmp = w[j]; w[j] = w[j - 1]; w[j - 1] = tmp;
        }
}

static void refresh_calculated(Instance *inst)
{
    const double *r = inst->r;
    double *out = inst->r + VR_CALC_FIRST;
    double m_e = r[VR_M_E], m_s = r[VR_M_S], m_b = r[VR_M_B];
    double k_e = r[VR_K_E], k_s = r[VR_K_S], k_b = r[VR_K_B];
    double m[3], k[3][3], sym[3][3], w[3], w_e, w_s, w_b;
    int fb = inst->i[VR_FIXED_BASE] != 0, n = fb ? 2 : 3, i, j;

    inst->calculated_stale = 0;
    if (!(m_e > 0.0 && m_s > 0.0 && m_b > 0.0 && k_e >= 0.0 && k_s >= 0.0 && k_b >= 0.0
          && isfinite(m_e + m_s + m_b + k_e + k_s + k_b))) {
        for (i = 0; i <= VR_CALC_LAST - VR_CALC_FIRST; i++) out[i] = NAN;
        return;
    }
    m[0] = m_e; m[1] = m_s; m[2] = m_b;
    chain(k, k_e, k_s, k_b, fb);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            sym[i][j] = k[i][j] * (1.0 / sqrt(m[i])) * (1.0 / sqrt(m[j]));
    eigvals_symmetric(sym, n, w);
    for (i = 0; i < 3; i++) out[i] = i < n ? sqrt(w[i] > 0.0 ? w[i] : 0.0) : 0.0;
    w_e = sqrt(k_e / m_e); w_s = sqrt(k_s / m_s); w_b = sqrt(k_b / m_b);
    out[3] = sqrt(k_b / (m_e + m_s + m_b));                                   /* eq. 22.13 */
    out[4] = w_e;
    out[5] = w_s;
    out[6] = w_b;
    out[7] = k_s > 0.0 ? sqrt((k_b / k_s) / (2.0 * (1.0 + (m_b + m_e) / m_s))) : INFINITY;
    out[8] = w_s > 0.0 ? w_e / w_s : INFINITY;                                /* eq. 22.26 */
}

/* s_inv = (M + gamma hs C + beta hs^2 K)^-1 for the communication step size h. */
static int discretise(Instance *inst, double h)
{
    int n = inst->n, i, j, col, piv, r;
    double aug[3][6];
    inst->h = h;
    inst->hs = h / inst->substeps;
    inst->hs2 = inst->hs * inst->hs;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            aug[i][j] = (i == j ? inst->m[i] : 0.0) + inst->gamma * inst->hs * inst->c[i][j]
                        + inst->beta * inst->hs2 * inst->k[i][j];
            aug[i][n + j] = i == j ? 1.0 : 0.0;
        }
    for (col = 0; col < n; col++) {  /* Gauss-Jordan, partial pivoting */
        piv = col;
        for (r = col + 1; r < n; r++)
            if (fabs(aug[r][col]) > fabs(aug[piv][col])) piv = r;
        if (aug[piv][col] == 0.0) return 0;
        if (piv != col)
            for (j = 0; j < 2 * n; j++) {
                double t = aug[col][j]; aug[col][j] = aug[piv][j]; aug[piv][j] = t;
            }
        for (r = 0; r < n; r++)
            if (r != col && aug[r][col] != 0.0) {
                double f = aug[r][col] / aug[col][col];
                for (j = 0; j < 2 * n; j++) aug[r][j] -= f * aug[col][j];
            }
    }
    memset(inst->s_inv, 0, sizeof inst->s_inv);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) inst->s_inv[i][j] = aug[i][n + j] / aug[i][i];
    return 1;
}

/* ---------------------------------------------------------------------------------------- */
/* The step                                                                                  */
/* ---------------------------------------------------------------------------------------- */

static void newmark_step(Instance *inst, double ag)
{
    double *r = inst->r;
    const int n = inst->n;
    const double g = inst->gamma, be = inst->beta, hs = inst->hs, hs2 = inst->hs2;
    double x[3], v[3], a[3], f[3], xp[3], vp[3], rhs[3], aabs[3];
    double pe = r[VR_PEAK_A_E], ps = r[VR_PEAK_A_S], pb = r[VR_PEAK_A_B], pd = r[VR_PEAK_X_B];
    int i, j, sub;

    for (i = 0; i < 3; i++) {
        x[i] = i < n ? r[VR_X_E + i] : 0.0;
        v[i] = i < n ? r[VR_V_E + i] : 0.0;
        aabs[i] = r[VR_A_E + i];  /* overwritten: substeps >= 1 */
    }
    /* acceleration from equilibrium with the newly set input */
    for (i = 0; i < n; i++) {
        double s = 0.0;
        f[i] = -inst->m[i] * ag;
        for (j = 0; j < n; j++) s += inst->c[i][j] * v[j] + inst->k[i][j] * x[j];
        a[i] = (f[i] - s) / inst->m[i];
    }
    for (sub = 0; sub < inst->substeps; sub++) {
        for (i = 0; i < n; i++) {
            xp[i] = x[i] + hs * v[i] + (0.5 - be) * hs2 * a[i];
            vp[i] = v[i] + (1.0 - g) * hs * a[i];
        }
        for (i = 0; i < n; i++) {
            double s = 0.0;
            for (j = 0; j < n; j++) s += inst->c[i][j] * vp[j] + inst->k[i][j] * xp[j];
            rhs[i] = f[i] - s;
        }
        for (i = 0; i < n; i++) {
            double s = 0.0;
            for (j = 0; j < n; j++) s += inst->s_inv[i][j] * rhs[j];
            a[i] = s;
        }
        for (i = 0; i < n; i++) {
            x[i] = xp[i] + be * hs2 * a[i];
            v[i] = vp[i] + g * hs * a[i];
        }
        /* absolute accelerations from the state, a = -M^-1 (C v + K x) */
        for (i = 0; i < n; i++) {
            double s = 0.0;
            for (j = 0; j < n; j++) s += inst->c[i][j] * v[j] + inst->k[i][j] * x[j];
            aabs[i] = -s / inst->m[i];
        }
        if (n == 2) aabs[2] = ag;  /* fixed base: the base moves with the ground */
        if (fabs(aabs[0]) > pe) pe = fabs(aabs[0]);
        if (fabs(aabs[1]) > ps) ps = fabs(aabs[1]);
        if (fabs(aabs[2]) > pb) pb = fabs(aabs[2]);
        if (fabs(x[2]) > pd) pd = fabs(x[2]);
    }
    for (i = 0; i < 3; i++) {
        r[VR_X_E + i] = x[i];
        r[VR_V_E + i] = v[i];
        r[VR_A_E + i] = aabs[i];
    }
    r[VR_BASE_SHEAR] = r[VR_K_S] * (x[1] - x[2]) + r[VR_C_S] * (v[1] - v[2]);
    r[VR_BEARING_FORCE] = n == 3 ? r[VR_K_B] * x[2] + r[VR_C_B] * v[2] : 0.0;
    r[VR_PEAK_A_E] = pe;
    r[VR_PEAK_A_S] = ps;
    r[VR_PEAK_A_B] = pb;
    r[VR_PEAK_X_B] = pd;
}

/* ---------------------------------------------------------------------------------------- */
/* FMI 2.0: common functions                                                                 */
/* ---------------------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = (Instance *)c;
    size_t j;
    unsigned k;
    if (inst == NULL) return fmi2Error;
    for (j = 0; j < nCategories; j++) {
        int known = 0;
        for (k = 0; k < sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0]; k++)
            if (categories[j] != NULL && strcmp(categories[j], LOG_CATEGORIES[k]) == 0) known = 1;
        if (!known) {
            log_msg(inst, fmi2Error, "logStatusError", "fmi2SetDebugLogging: unknown log "
                    "category %s", categories[j] ? categories[j] : "(null)");
            return fmi2Error;
        }
    }
    inst->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance tmp, *inst;
    (void)fmuResourceLocation;
    (void)visible;
    memset(&tmp, 0, sizeof tmp);
    tmp.logger = functions ? functions->logger : NULL;
    tmp.env = functions ? functions->componentEnvironment : NULL;
    tmp.instance_name = (char *)(instanceName ? instanceName : "?");
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_msg(&tmp, fmi2Error, "logStatusError", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_msg(&tmp, fmi2Error, "logStatusError",
                "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_msg(&tmp, fmi2Error, "logStatusError", "fmi2Instantiate: GUID %s does not match "
                "the binary's %s", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof *inst);
    if (inst == NULL) return NULL;
    inst->instance_name = (char *)malloc(strlen(instanceName) + 1);
    if (inst->instance_name == NULL) {
        free(inst);
        return NULL;
    }
    strcpy(inst->instance_name, instanceName);
    inst->logger = tmp.logger;
    inst->env = tmp.env;
    inst->logging_on = loggingOn != fmi2False;
    set_defaults(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
    free(inst->instance_name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = (Instance *)c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (inst == NULL) return fmi2Error;
    if (inst->mode != MODE_INSTANTIATED) {
        log_msg(inst, fmi2Error, "logStatusError",
                "fmi2SetupExperiment: only allowed after fmi2Instantiate");
        return fmi2Error;
    }
    inst->last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return fmi2Error;
    if (inst->mode != MODE_INSTANTIATED) {
        log_msg(inst, fmi2Error, "logStatusError",
                "fmi2EnterInitializationMode: only allowed after fmi2Instantiate");
        return fmi2Error;
    }
    inst->mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return fmi2Error;
    if (inst->mode != MODE_INIT) {
        log_msg(inst, fmi2Error, "logStatusError",
                "fmi2ExitInitializationMode: not in initialization mode");
        return fmi2Error;
    }
    if (!validate(inst)) {
        inst->mode = MODE_ERROR;
        return fmi2Error;
    }
    load_matrices(inst);
    refresh_calculated(inst);
    if (!discretise(inst, DEFAULT_STEP_SIZE)) {
        log_msg(inst, fmi2Error, "logStatusError",
                "fmi2ExitInitializationMode: singular effective stiffness matrix");
        inst->mode = MODE_ERROR;
        return fmi2Error;
    }
    inst->mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return fmi2Error;
    if (inst->mode != MODE_STEP && inst->mode != MODE_INIT && inst->mode != MODE_ERROR) {
        log_msg(inst, fmi2Error, "logStatusError", "fmi2Terminate: not initialised");
        return fmi2Error;
    }
    inst->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return fmi2Error;
    set_defaults(inst);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------- */
/* FMI 2.0: get and set                                                                      */
/* ---------------------------------------------------------------------------------------- */

static fmi2Status bad_vr(Instance *inst, const char *function, fmi2ValueReference vr,
                         const char *kind)
{
    log_msg(inst, fmi2Error, "logStatusError",
            "%s: value reference %u is not a %s variable of this FMU", function, vr, kind);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    size_t j;
    if (inst == NULL) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        fmi2ValueReference v = vr[j];
        if (v >= N_VR || VARS[v].type != T_REAL) return bad_vr(inst, "fmi2GetReal", v, "Real");
        if (v >= VR_CALC_FIRST && inst->calculated_stale) refresh_calculated(inst);
        value[j] = inst->r[v];
    }
    return fmi2OK;
}

static fmi2Status get_int(Instance *inst, const char *function, VarType type,
                          const fmi2ValueReference vr[], size_t nvr, int value[])
{
    size_t j;
    for (j = 0; j < nvr; j++) {
        if (vr[j] >= N_VR || VARS[vr[j]].type != type)
            return bad_vr(inst, function, vr[j], type == T_INTEGER ? "Integer" : "Boolean");
        value[j] = inst->i[vr[j]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    if (c == NULL) return fmi2Error;
    return get_int((Instance *)c, "fmi2GetInteger", T_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    if (c == NULL) return fmi2Error;
    return get_int((Instance *)c, "fmi2GetBoolean", T_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)value;
    if (c == NULL) return fmi2Error;
    if (nvr > 0) return bad_vr((Instance *)c, "fmi2GetString", vr[0], "String");
    return fmi2OK;
}

/* May the variable vr be set now? Logs and returns 0 if not. */
static int settable(Instance *inst, const char *function, fmi2ValueReference vr)
{
    VarCausality causality = VARS[vr].causality;
    if (causality == C_INPUT) {
        if (inst->mode == MODE_TERMINATED || inst->mode == MODE_ERROR) {
            log_msg(inst, fmi2Error, "logStatusError", "%s: %s cannot be set after "
                    "fmi2Terminate or an error", function, VARS[vr].name);
            return 0;
        }
        return 1;
    }
    if (causality == C_PARAMETER) {
        if (inst->mode != MODE_INSTANTIATED && inst->mode != MODE_INIT) {
            log_msg(inst, fmi2Error, "logStatusError", "%s: parameter %s is fixed after "
                    "initialisation", function, VARS[vr].name);
            return 0;
        }
        inst->calculated_stale = 1;
        return 1;
    }
    log_msg(inst, fmi2Error, "logStatusError", "%s: %s is not an input or parameter",
            function, VARS[vr].name);
    return 0;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    size_t j;
    if (inst == NULL) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        fmi2ValueReference v = vr[j];
        if (v >= N_VR || VARS[v].type != T_REAL) return bad_vr(inst, "fmi2SetReal", v, "Real");
        if (!settable(inst, "fmi2SetReal", v)) return fmi2Error;
        inst->r[v] = value[j];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    Instance *inst = (Instance *)c;
    size_t j;
    if (inst == NULL) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        if (vr[j] >= N_VR || VARS[vr[j]].type != T_INTEGER)
            return bad_vr(inst, "fmi2SetInteger", vr[j], "Integer");
        if (!settable(inst, "fmi2SetInteger", vr[j])) return fmi2Error;
        inst->i[vr[j]] = value[j];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    Instance *inst = (Instance *)c;
    size_t j;
    if (inst == NULL) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        if (vr[j] >= N_VR || VARS[vr[j]].type != T_BOOLEAN)
            return bad_vr(inst, "fmi2SetBoolean", vr[j], "Boolean");
        if (!settable(inst, "fmi2SetBoolean", vr[j])) return fmi2Error;
        inst->i[vr[j]] = value[j] != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)value;
    if (c == NULL) return fmi2Error;
    if (nvr > 0) return bad_vr((Instance *)c, "fmi2SetString", vr[0], "String");
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------- */
/* FMI 2.0 Co-Simulation: the step                                                           */
/* ---------------------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = (Instance *)c;
    double h = communicationStepSize, ag, d;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    if (inst->mode != MODE_STEP) {
        log_msg(inst, fmi2Error, "logStatusError", "fmi2DoStep at t = %.17g: only an "
                "initialised FMU can step", currentCommunicationPoint);
        return fmi2Error;
    }
    ag = inst->r[VR_GROUND_ACCELERATION];
    if (!isfinite(ag)) {
        log_msg(inst, fmi2Discard, "logStatusDiscard", "fmi2DoStep at t = %.17g: input "
                "ground_acceleration = %g is not finite; the step is discarded",
                currentCommunicationPoint, ag);
        return fmi2Discard;
    }
    d = h - inst->h;
    if (d > RTOL_STEP * inst->h || -d > RTOL_STEP * inst->h) {
        if (!(h > 0.0 && isfinite(h))) {
            log_msg(inst, fmi2Discard, "logStatusDiscard", "fmi2DoStep at t = %.17g: "
                    "communication step size %g must be positive and finite",
                    currentCommunicationPoint, h);
            return fmi2Discard;
        }
        if (!discretise(inst, h)) {
            log_msg(inst, fmi2Error, "logStatusError", "fmi2DoStep: singular effective "
                    "stiffness matrix for step size %g", h);
            return fmi2Error;
        }
    }
    newmark_step(inst, ag);
    inst->last_successful_time = currentCommunicationPoint + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    (void)c;
    return fmi2Error; /* steps are never asynchronous */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL || s != fmi2LastSuccessfulTime) return fmi2Error;
    *value = inst->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Error;
}

/* fmpy asks for fmi2Terminated after a discarded step: this FMU never asks to terminate. */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL || s != fmi2Terminated) return fmi2Error;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Error;
}

/* ---------------------------------------------------------------------------------------- */
/* Not supported (canGetAndSetFMUstate = false, no derivatives): all return fmi2Error         */
/* ---------------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c; (void)FMUstate;
    return fmi2Error;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    (void)c; (void)FMUstate;
    return fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c; (void)FMUstate;
    return fmi2Error;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)c; (void)FMUstate; (void)size;
    return fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    (void)c; (void)FMUstate; (void)serializedState; (void)size;
    return fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    (void)c; (void)serializedState; (void)size; (void)FMUstate;
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)c; (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)c; (void)vr; (void)nvr; (void)order; (void)value;
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)c; (void)vr; (void)nvr; (void)order; (void)value;
    return fmi2Error;
}
