/*
 * The engine: whole runs of the model for host tools (isofmu/engine/native.py, through
 * ctypes), C99 with libc/libm only. A run is exactly the native FMU driven step by step from
 * rest: the outputs at their start values (0) at t_0, model_validate, model_init,
 * model_select(h) once, then per step the FMU's input check and model_step with (ag[k],
 * slope[k] or 0) (model_first_step for the step from t_0, as the FMU's from its start time),
 * so every output equals the FMU's bit for bit. Nothing is allocated; the history is written
 * in place.
 */
#ifndef ISOFMU_ENGINE_H
#define ISOFMU_ENGINE_H

#if defined(_WIN32)
#define ENGINE_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define ENGINE_EXPORT __attribute__((visibility("default")))
#else
#define ENGINE_EXPORT
#endif

/* status of a run */
enum {
    ENGINE_OK = 0,
    ENGINE_INVALID_PARAMETERS = 1,  /* msg: the FMU's validation message */
    ENGINE_UNUSABLE_STEP = 2,       /* msg: model_select's */
    ENGINE_STEP_FAILED = 3,         /* msg: which step, t, and the FMU's discard words */
    ENGINE_BAD_REQUEST = 4          /* msg: what of the request is malformed */
};

typedef struct {
    const double *r; const int *i;     /* the parameter set: FMU value arrays (N_VR each) */
    double h; long n_steps;            /* communication step, number of steps from rest */
    const double *ag;                  /* a_g at the start of each step (n_steps values) */
    const double *slope;               /* its slope over each step (first-order hold), or
                                          NULL: held (zero-order hold) */
    int n_out; const int *out;         /* requested outputs: offsets from VR_FIRST_OUTPUT */
    double *history;                   /* (n_steps + 1) x n_out row-major, or NULL */
    double *final;                     /* n_out: the outputs after the last step, or NULL */
    double *peak;                      /* n_out: max |output| over t_0 .. t_n, or NULL */
    int status; long failed_step; char msg[512];   /* out */
} EngineRun;

/* Run one: 0, or its status (msg set). A failed step k (failed_step; else -1) leaves the
 * history's rows 0 .. k written and final and peak those after step k - 1, as the FMU keeps
 * the state of before a discarded step. */
ENGINE_EXPORT int engine_run(EngineRun *run);

/* Each run on its own; returns how many failed. */
ENGINE_EXPORT int engine_run_many(int n, EngineRun *runs);

/* The build's id: a hash of the engine's sources and generated headers (engine_id.h), so a
 * host refuses a stale library. */
ENGINE_EXPORT const char *engine_id(void);

#endif
