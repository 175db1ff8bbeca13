/*
 * What the FMU targets of tests/fuzz/ share (after the native FMU's fmi2Functions.c, whose
 * types and statics they use): FMI callbacks whose logger checks what the FMU says, and the
 * invariant of both: a call that returned fmi2OK after a step leaves every output finite.
 */
#ifndef ISOFMU_FUZZ_FMI_H
#define ISOFMU_FUZZ_FMI_H

#include "fuzz_common.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    if ((unsigned)status > fmi2Pending) fuzz_fail("a log status that is not FMI's");
    if (strlen(message) >= 1024) fuzz_fail("a log message longer than the FMU's buffer");
}

static void *allocate(size_t n, size_t size) { return calloc(n, size); }

static const fmi2CallbackFunctions CALLBACKS = {logger, allocate, free, NULL, NULL};

static void outputs_finite(fmi2Component c) {
    fmi2ValueReference vr[N_VR];
    fmi2Real value[N_VR];
    size_t n = 0;
    int j;
    for (j = VR_FIRST_OUTPUT; j <= VR_LAST_OUTPUT; j++) vr[n++] = (fmi2ValueReference)j;
    if (fmi2GetReal(c, vr, n, value) != fmi2OK) fuzz_fail("fmi2GetReal of the outputs");
    for (j = 0; j < (int)n; j++)
        if (!isfinite(value[j])) fuzz_fail("an output not finite after fmi2OK");
}

#endif
