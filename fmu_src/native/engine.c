/*
 * Whole runs of the model: see engine.h.
 */
#include "engine.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine_id.h" /* written by isofmu.packaging.build beside the engine's sources */
#include "messages.h"
#include "model.h"

/* the id with a marker, so a host finds it in the library's bytes without loading it */
static const char ENGINE_ID_TEXT[] = "isofmu-engine-id:" ENGINE_ID;

const char *engine_id(void) { return ENGINE_ID_TEXT + sizeof "isofmu-engine-id:" - 1; }

static int fail(EngineRun *run, int status, const char *why) {
    run->status = status;
    snprintf(run->msg, sizeof run->msg, "%s", why);
    return status;
}

static void write_final(EngineRun *run, const double *out) {
    int j;
    if (run->final)
        for (j = 0; j < run->n_out; j++) run->final[j] = out[run->out[j]];
}

/* the requested outputs of out[] at row k of the history, and into the peaks */
static void record(EngineRun *run, const double *out, long k) {
    double *row = run->history ? run->history + k * run->n_out : NULL;
    int j;
    for (j = 0; j < run->n_out; j++) {
        double x = out[run->out[j]];
        if (row) row[j] = x;
        if (run->peak && fabs(x) > run->peak[j]) run->peak[j] = fabs(x);
    }
}

int engine_run(EngineRun *run) {
    Model model;
    double out[N_OUTPUTS];
    char why[512];
    long k;
    int j;
    run->status = ENGINE_OK;
    run->failed_step = -1;
    run->msg[0] = '\0';
    if (!run->r || !run->i || run->n_steps < 0 || (run->n_steps > 0 && !run->ag) ||
        run->n_out < 0 || (run->n_out > 0 && !run->out))
        return fail(run, ENGINE_BAD_REQUEST, "a parameter array, the input or the outputs are "
                    "missing, or a count is negative");
    for (j = 0; j < run->n_out; j++)
        if (run->out[j] < 0 || run->out[j] >= N_OUTPUTS)
            return fail(run, ENGINE_BAD_REQUEST, "an output offset is outside 0 .. "
                        "VR_LAST_OUTPUT - VR_FIRST_OUTPUT");
    if (model_validate(run->r, run->i, why, sizeof why))
        return fail(run, ENGINE_INVALID_PARAMETERS, why);
    model_init(&model, run->r, run->i);
    if (model_select(&model, run->h, why, sizeof why))
        return fail(run, ENGINE_UNUSABLE_STEP, why);
    for (j = 0; j < N_OUTPUTS; j++) out[j] = VARS[VR_FIRST_OUTPUT + j].start;  /* from rest */
    for (j = 0; j < run->n_out && run->peak; j++) run->peak[j] = 0.0;
    record(run, out, 0);
    for (k = 0; k < run->n_steps; k++) {
        double u = run->ag[k], slope = run->slope ? run->slope[k] : 0.0;
        int bad = !isfinite(u) || !isfinite(slope), failed = 0;  /* the FMU's input check */
        /* the FMU's step from the start time is model_first_step (newmark_start 2) */
        if (bad || (failed = (k ? model_step : model_first_step)(&model, out, u, slope))) {
            char at[32], step[400];  /* (the longest repr is 24 characters) */
            if (bad) step_input_not_finite(step, sizeof step, u, slope);
            else model_failure(&model, failed, u, slope, step, sizeof step);
            repr_double(k * run->h, at, sizeof at);
            write_final(run, out);
            run->status = ENGINE_STEP_FAILED;
            run->failed_step = k;
            snprintf(run->msg, sizeof run->msg, "step %ld at t = %s: %s", k, at, step);
            return run->status;
        }
        record(run, out, k + 1);
    }
    write_final(run, out);
    return ENGINE_OK;
}

int engine_run_many(int n, EngineRun *runs) {
    int j, failed = 0;
    for (j = 0; j < n; j++) failed += engine_run(&runs[j]) != ENGINE_OK;
    return failed;
}
