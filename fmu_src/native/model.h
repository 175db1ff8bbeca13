/*
 * The model the native FMU steps (the twin of fmu_src/model.py): a parameter set validated as
 * a whole (the substeps cap, the structure's and integrator's checks, the bearing law's) with
 * its discrete maps cached per communication step size -- the linear law's (kernel.h) or a
 * nonlinear law's (bearings.h). C99, libc/libm only; the FMI plumbing is fmi2Functions.c, whole
 * runs engine.c.
 */
#ifndef ISOFMU_MODEL_H
#define ISOFMU_MODEL_H

#include <stddef.h>

#include "bearings.h"
#include "constants.h"
#include "kernel.h"

/* A validated parameter set with its maps cached per communication step size (a nonlinear
 * bearing's in bmap). The structure comes first: a Model * is also its Structure *. */
typedef struct {
    Structure s;
    struct { double h; StepMap map, start; BearingMap bmap; } cache[CACHE_SIZE];
    int n_cache;
    double h, h_tol;                /* the current step size (NaN: none) and its tolerance */
    StepMap current;                /* its map (a copy: the cache reorders) */
    StepMap start;                  /* OpenSees' first substep's (newmark_start 2) */
    int nonlinear;                  /* a nonlinear bearing law (laws.h) */
    Bearing bearing;
    BearingMap bcurrent;
    double r[N_VR];                 /* the parameter set's Reals, and its law: the messages */
    int law;
} Model;

/* 0 if the parameters are usable; else 1 and msg holds "parameter NAME = VALUE is invalid:
 * it must be ...", the Python model's wording (model.validate). */
int model_validate(const double *r, const int *i, char *msg, size_t size);

/* Set up a validated parameter set (call model_validate first). */
void model_init(Model *model, const double *r, const int *i);

/* Make h the current step size: NULL, or why it cannot be used (written into why). */
const char *model_select(Model *model, double h, char *why, size_t size);

/* One communication step of the current size on the outputs out[0 .. N_OUTPUTS): the state
 * (x_e, x_s, x_b, v_e, v_s, v_b) first, then the rows (accelerations, forces, drift,
 * deformation), then the running peaks, then the bearing's. 0, or a code and nothing written
 * if the step failed (1: an output not finite; a nonlinear bearing's budget, bearings.h):
 * model_failure says why. */
int model_step(const Model *model, double *out, double ag, double r);

/* The step from the start time (model.py's Model.first): model_step, but with newmark_start 2
 * Newmark's first substep from a_n = 0 (OpenSees'). */
int model_first_step(const Model *model, double *out, double ag, double r);

/* Why a step from the input line (ag, r) failed with model_step's code into why: an output
 * not finite (1), or a nonlinear bearing's budget (bearings.h's codes), in the pythonfmu
 * FMU's words. */
void model_failure(const Model *model, int code, double ag, double r, char *why, size_t size);

/* sizeof(Model), for callers through a foreign-function interface (the tests). */
size_t model_sizeof(void);

#endif
