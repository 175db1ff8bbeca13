/*
 * The steppers of the nonlinear bearing laws in C99 with libc/libm only: the native twin of
 * fmu_src/bearings.py, algorithm for algorithm (the same event functions, Taylor degree,
 * bisection, RK4 refinement and Newton iterations), so the two FMUs agree to round-off. They
 * call a law only through its laws.h entry, per family:
 *
 * - epp (a linear spring k_lin and the dashpot c_b in parallel with an elastic-perfectly-
 *   plastic element (k_p, F_p); a rigid stick, k_p infinite, holds v_b = 0 while stuck): the
 *   exact integrator locates the events (yield or slip, unload or stop) on the Taylor
 *   polynomial of each segment's exact exponential;
 * - smooth (F_h = k_h z, z' = v_b Phi(z)): RK4 substeps, refined where z moves fast;
 * - every law with Newmark-beta: Newton iterations on the end-of-step equilibrium with the
 *   law's set_trial and commit.
 *
 * The bearing's history lives in the FMU's outputs (plastic displacement, slip state,
 * dissipated energy), so FMU state snapshots carry it with the other outputs.
 */
#ifndef ISOFMU_BEARINGS_H
#define ISOFMU_BEARINGS_H

#include "kernel.h"
#include "laws.h"

#define BEARING_NW 9  /* the augmented state w = (z, a_g, r, F0) */

/* One law on the structure of one parameter set (independent of the step size). */
typedef struct {
    Material mat;
    int smooth, rigid, free_, newmark, newmark_start, substeps;
    double c_b, m_b, k_s, c_s, rho, gamma, beta;
    Matrices mx;                            /* eq. 22.11 with k_b = k_lin */
    double inv_m[3], inv_a;                 /* smooth: 1 / m and 1 / A (smooth_rhs multiplies) */
    double aug[2][BEARING_NW][BEARING_NW];  /* w' = aug w; [1] elastic or stuck, [0] slipping */
    double ev_rows[3][2][BEARING_NW];       /* event functions g = row . w + off >= 0 per mode */
    double ev_off[3][2];                    /* (indexed by mode + 1) */
    int ev_n[3];
    double acc_e[N_STATE], acc_s[N_STATE], shear[N_STATE];  /* the output rows it writes */
} Bearing;

/* What a communication step size h needs: the substeps and (exact epp) each mode's map. */
typedef struct {
    int per, n;  /* event-detection substeps per user substep, and in all */
    double hs;
    double need;  /* the substeps a refused step size needs (bearing_maps' 2) */
    double map[2][N_STATE][BEARING_NW];
} BearingMap;

/* Set up a validated nonlinear parameter set on its structure (whose output rows of the
 * accelerations e, s and the base shear, which do not involve the bearing, it takes). */
void bearing_init(Bearing *b, const double *r, const int *i, const Structure *s);

/* The maps of step size h: 0, 1 if not finite, 2 if it needs more than MAX_SUBSTEPS (map->need
 * of them). */
int bearing_maps(const Bearing *b, double h, BearingMap *map);

/* Why a step fails (bearing_step's and model_step's codes beyond 1, an output not finite) */
#define BEARING_CHATTER 2      /* an EPP law: more than MAX_EVENTS Taylor segments in the step */
#define BEARING_OVER_BUDGET 3  /* Bouc-Wen: more than bearing_bw_budget(n) RK4 steps */
/* RK4 steps a step of n nominal substeps may take: BW_BUDGET each, BW_MAX_STEPS in all
   (bearings.py bw_budget) */
long bearing_bw_budget(long n);

/* One communication step on the outputs: 0, or a code and nothing written (1: an output not
 * finite; BEARING_CHATTER; BEARING_OVER_BUDGET). */
int bearing_step(const Bearing *b, const BearingMap *map, double h, double *out, double ag,
                 double r);

/* The step from the start time: Newmark with newmark_start 2 from a_n = 0 in its first
 * substep (OpenSees'), else bearing_step. */
int bearing_first_step(const Bearing *b, const BearingMap *map, double h, double *out,
                       double ag, double r);

#endif
