/*
 * The structure of the isolated structure-equipment system (Vibration and Shock Handbook 2005,
 * sec. 22.3) in C99 with libc/libm only: the native twin of fmu_src/kernel.py, algorithm for
 * algorithm (matrices, eigenvalues, calculated parameters, the exact and Newmark-beta maps,
 * the output rows and the linear stepper), so the two agree to round-off.
 *
 * Parameters and outputs are read from / written to the FMU's value arrays, indexed by the
 * value references of the generated interface.h (isofmu.packaging.c_header, from the one
 * interface table): r[] for Reals, i[] for Integers and Booleans.
 */
#ifndef ISOFMU_KERNEL_H
#define ISOFMU_KERNEL_H

#include <stddef.h>

#include "interface.h"

/* the outputs in the table's blocks (kernel.py's STATE_NAMES, ROW_NAMES, PEAK_NAMES): the
 * state, the rows y = Y z + D a_g, the running peaks (the output each one follows is
 * PEAK_SOURCE_VRS of interface.h), then the nonlinear bearing's own outputs from END_LINEAR on
 * (bearings.c writes them; the linear law leaves them 0); offsets from VR_FIRST_OUTPUT */
#define N_STATE 6
#define N_OUTPUTS (VR_LAST_OUTPUT - VR_FIRST_OUTPUT + 1)
#define N_PEAKS N_PEAK_SOURCE_VRS
#define END_LINEAR (VR_BEARING_PLASTIC_DISPLACEMENT - VR_FIRST_OUTPUT)
#define FIRST_PEAK (END_LINEAR - N_PEAKS)
#define N_ROWS (FIRST_PEAK - N_STATE)
#define INTEGRATOR_EXACT 1
#define INTEGRATOR_NEWMARK 2
#define NEWMARK_EQUILIBRIUM 1  /* newmark_start (structure_interface's EQUILIBRIUM, AT_REST) */
#define NEWMARK_AT_REST 2

/* M (diagonal), K, C of eq. 22.11 in DoF order (e, s, b); 2 DoF for a fixed base (eq. 22.14:
 * the base row and column 0). */
typedef struct {
    double m[3], k[3][3], c[3][3];
    int n_dof;
} Matrices;

/* One (sub)step for the input a_g(t_n + tau) = a + r tau: z' = phi z + ga a + gr r. */
typedef struct {
    double phi[N_STATE][N_STATE], ga[N_STATE], gr[N_STATE];
} StepMap;

/* The structure of one parameter set and its integrator. */
typedef struct {
    Matrices mat;
    int integrator, newmark_start, substeps;
    double gamma, beta;
    /* absolute accelerations e, s, b; base shear; bearing force; storey drift; equipment
     * deformation (kernel.output_rows) */
    double rows[N_ROWS][N_STATE];
    double direct_b;  /* a_g's weight in the base acceleration (fixed base) */
} Structure;

/* 0 if the structure's and the integrator's parameters are usable (kernel.validate); else 1
 * and msg holds the first that is not. */
int kernel_validate(const double *r, const int *i, char *msg, size_t size);

/* The matrices with bearing stiffness k_b (the parameter's, or a law's linear spring). */
void kernel_matrices(Matrices *out, const double *r, double k_b, int fixed_base);

/* (A, B) of z' = A z + B a_g on the six-entry state, A row-major (kernel.state_space). */
void kernel_state_space(const Matrices *mat, double a[N_STATE * N_STATE], double b[N_STATE]);

/* The calculated parameters (natural frequencies eq. 22.12, eq. 22.13, w_e, w_s, w_b,
 * eq. 22.26, w_e/w_s) into out[0 .. VR_LAST_CALCULATED - VR_FIRST_CALCULATED]; all NaN where
 * the formulas fail (invalid parameters, as the pythonfmu FMU reports them). */
void kernel_calculated(const double *r, const int *i, double *out);

/* The undamped natural frequencies (rad/s, ascending; a fixed base's third is 0) of the
 * matrices (eq. 22.12, kernel.natural_frequencies). */
void kernel_frequencies(const Matrices *mat, double w[3]);

/* 0 if the parameter set is within the conditioning bound of double precision with the
 * bearing stiffness k_b (kernel.validate_conditioning; bearing_vrs: the law's parameters of
 * k_b); else 1 and msg names the parameter. */
int kernel_validate_conditioning(const double *r, const int *i, double k_b,
                                 const int *bearing_vrs, int n_bearing, char *msg, size_t size);

/* Set up the structure of a validated parameter set. */
void kernel_init(Structure *s, const double *r, const int *i);

/* The maps of one (sub)step of length h: 0, or 1 if not finite. */
int kernel_exact_map(const Structure *s, double h, StepMap *map);
int kernel_newmark_map(const Structure *s, double h, StepMap *map);
/* ... OpenSees' first step: from a_n = 0 (kernel.newmark_map's at_rest) */
int kernel_newmark_map_at_rest(const Structure *s, double h, StepMap *map);

/* One communication step h of the linear law with its substep map on out[0 .. N_OUTPUTS):
 * 0, or 1 and nothing written if an output is not finite (their sum, in kernel.make_stepper's
 * order; the peaks follow them). */
int kernel_step(const Structure *s, const StepMap *map, double h, double *out, double ag,
                double r);

/* The step from the start time with newmark_start 2 (kernel.linear_stepper's first): the
 * first substep with the map start (at rest), the others with map; 0, or 1 and nothing
 * written. */
int kernel_first_step(const Structure *s, const StepMap *start, const StepMap *map, double h,
                      double *out, double ag, double r);

#endif
