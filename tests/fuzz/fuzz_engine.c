/*
 * libFuzzer target: the C engine's run request (engine_run), as a host tool could make it:
 * the parameter arrays from the interface table's start values with up to 12 values of the
 * fuzzer's (any value reference, NaN, infinities, extremes), any step size, up to 40 steps of
 * any input, held or with a slope, requested outputs in and out of range, history, final and
 * peak arrays there or not. Checked: no crash, no sanitizer report, no hang, a status of
 * engine.h's with a message that ends within its buffer, and every output of an ENGINE_OK run
 * finite.
 */
#include "engine.h"
#include "interface.h"
#include "kernel.h"

#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Bytes b = {data, size, 0};
    double r[N_VR], ag[40], slope[40], history[41 * 8], final[8], peak[8];
    int i[N_VR], out[8], j, n_changes;
    EngineRun run;
    unsigned flags;
    memset(&run, 0, sizeof run);
    for (j = 0; j < N_VR; j++) {
        r[j] = VARS[j].type == T_REAL ? VARS[j].start : 0.0;
        i[j] = VARS[j].type == T_REAL ? 0 : (int)VARS[j].start;
        if (isnan(r[j])) r[j] = 0.0;  /* (calculated parameters) */
    }
    n_changes = (int)(take_byte(&b) % 13);
    for (j = 0; j < n_changes; j++) {
        int vr = (int)(take_byte(&b) % N_VR);
        if (VARS[vr].type == T_REAL) r[vr] = take_double(&b);
        else i[vr] = take_int(&b);
    }
    flags = take_byte(&b);
    run.r = r;
    run.i = i;
    run.h = (flags & 1) ? take_double(&b) : 0.02;
    run.n_steps = (long)(take_byte(&b) % 41);
    for (j = 0; j < run.n_steps; j++) {
        ag[j] = take_double(&b);
        slope[j] = take_double(&b);
    }
    run.ag = ag;
    run.slope = (flags & 2) ? slope : NULL;
    run.n_out = (int)(take_byte(&b) % 9);
    for (j = 0; j < run.n_out; j++) {
        int pick = (int)take_byte(&b);
        /* some out of range: -1, N_OUTPUTS, N_OUTPUTS + 1, N_OUTPUTS + 2 */
        out[j] = pick < 251 ? pick % N_OUTPUTS : (pick == 255 ? -1 : N_OUTPUTS + pick - 252);
    }
    run.out = out;
    run.history = (flags & 4) ? history : NULL;
    run.final = (flags & 8) ? final : NULL;
    run.peak = (flags & 16) ? peak : NULL;
    engine_run(&run);
    if (run.status < ENGINE_OK || run.status > ENGINE_BAD_REQUEST) fuzz_fail("a status");
    if (memchr(run.msg, '\0', sizeof run.msg) == NULL) fuzz_fail("an unterminated message");
    if (run.status == ENGINE_OK) {
        for (j = 0; j < run.n_out; j++) {
            if (run.final && !isfinite(final[j])) fuzz_fail("a final output not finite");
            if (run.peak && !isfinite(peak[j])) fuzz_fail("a peak not finite");
        }
        if (run.history)
            for (j = 0; j < (run.n_steps + 1) * run.n_out; j++)
                if (!isfinite(history[j])) fuzz_fail("a history value not finite");
    }
    return 0;
}
