/*
 * Physics of the isolated structure-equipment system (Vibration and Shock Handbook 2005,
 * sec. 22.3) in C99 with libc/libm only: the native twin of fmu_src/kernel.py, algorithm for
 * algorithm (the same balancing, Taylor degree and squarings in the matrix exponential, the
 * same Newmark-beta recurrence, the same stepper), so the two agree to round-off.
 *
 * Parameters and outputs are read from / written to the FMU's value arrays, indexed by the
 * value references of the generated interface.h (isofmu.c_header, from the one interface
 * table): r[] for Reals, i[] for Integers and Booleans. The FMI plumbing is elsewhere.
 */
#ifndef ISOFMU_MODEL_H
#define ISOFMU_MODEL_H

#include <stddef.h>

#include "interface.h"
#include "bearings.h"

#define MODEL_N_STATE 6
#define MODEL_N_OUTPUTS (VR_LAST_OUTPUT - VR_FIRST_OUTPUT + 1)
/* the outputs in the table's blocks (as the Python kernel's STATE_NAMES, ROW_NAMES,
 * PEAK_NAMES): the state, the rows y = Y z + D a_g, the running peaks (the output each one
 * follows is PEAK_SOURCE_VRS of interface.h), then the nonlinear bearing's own outputs, from
 * bearing.plastic_displacement on (bearings.c writes them; the linear law leaves them 0) */
#define MODEL_N_PEAKS N_PEAK_SOURCE_VRS
#define MODEL_END_LINEAR (VR_BEARING_PLASTIC_DISPLACEMENT - VR_FIRST_OUTPUT)
#define MODEL_FIRST_PEAK (MODEL_END_LINEAR - MODEL_N_PEAKS)
#define MODEL_N_ROWS (MODEL_FIRST_PEAK - MODEL_N_STATE)
#define MODEL_CACHE 8
#define MODEL_RTOL_STEP 1e-9
#define MODEL_EXACT 1
#define MODEL_NEWMARK 2

/* One (sub)step for the input a_g(t_n + tau) = a + r tau: z' = phi z + ga a + gr r. */
typedef struct {
    double phi[MODEL_N_STATE][MODEL_N_STATE], ga[MODEL_N_STATE], gr[MODEL_N_STATE];
} StepMap;

/* A validated parameter set with its maps cached per communication step size (a nonlinear
 * bearing's in bmap, its material in bearing). */
typedef struct {
    double m[3], k[3][3], c[3][3];  /* eq. 22.11 (2 DoF used for a fixed base, eq. 22.14) */
    int n_dof, integrator, substeps;
    double gamma, beta;
    /* absolute accelerations e, s, b; base shear; bearing force; storey drift; equipment
     * deformation (the kernel's output_rows) */
    double rows[MODEL_N_ROWS][MODEL_N_STATE];
    double direct_b;                /* a_g's weight in the base acceleration (fixed base) */
    struct { double h; StepMap map; BearingMap bmap; } cache[MODEL_CACHE];
    int n_cache;
    double h, h_tol;                /* the current step size (NaN: none) and its tolerance */
    StepMap current;                /* its map (a copy: the cache reorders) */
    int nonlinear;                  /* a nonlinear bearing law (bearings.h) */
    Bearing bearing;
    BearingMap bcurrent;
} Model;

/* 0 if the parameters are usable; else 1 and msg holds "parameter NAME = VALUE is invalid:
 * it must be ...", the Python kernel's wording. */
int model_validate(const double *r, const int *i, char *msg, size_t size);

/* The calculated parameters (natural frequencies eq. 22.12, eq. 22.13, w_e, w_s, w_b,
 * eq. 22.26, w_e/w_s) into r[VR_FIRST_CALCULATED ..]; NaN where a formula fails. */
void model_calculated(const double *r, const int *i, double *out);

/* Set up a validated parameter set (call model_validate first). */
void model_init(Model *model, const double *r, const int *i);

/* Make h the current step size: NULL, or why it cannot be used (written into why). */
const char *model_select(Model *model, double h, char *why, size_t size);

/* One communication step of the current size on the outputs out[0 .. MODEL_N_OUTPUTS): the
 * state (x_e, x_s, x_b, v_e, v_s, v_b) first, then the rows (accelerations, forces, drift,
 * deformation), then the running peaks, then the bearing's. 0, or 1 if a nonlinear bearing's
 * step failed (nothing written); a linear step's outputs are checked by the caller. */
int model_step(const Model *model, double *out, double ag, double r);

/* The maps of one (sub)step of length h (0 on success, 1 if not finite). */
int model_exact_map(const Model *model, double h, StepMap *map);
int model_newmark_map(const Model *model, double h, StepMap *map);

/* x as Python's repr writes it (the log lines match the pythonfmu FMU's). */
void model_repr_double(double x, char *out, size_t size);

/* sizeof(Model), for callers through a foreign-function interface (the tests). */
size_t model_sizeof(void);

/* The matrix exponential of an n x n matrix (n <= 9), row-major, in place of out. */
void model_expm(int n, const double *a, double *out);

/* D^-1 A D with powers of two (Parlett-Reinsch), in place; d gets D's diagonal. */
void model_balance(int n, double *a, double *d);

/* "parameter NAME = VALUE is invalid: it must be REQUIREMENT" into msg; returns 1. */
int model_invalid(char *msg, size_t size, int vr, const char *value, const char *requirement);
int model_invalid_real(char *msg, size_t size, int vr, double x, const char *requirement);

#endif
