/*
 * The FMI 2.0 plumbing of the native FMUs: see fmi2_common.h.
 */
#include "fmi2_common.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "messages.h"

static const char *const CATEGORIES[N_CATEGORIES] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};

static const char *STATE_NAMES[] = {"instantiated", "initialisation", "step", "step failed",
                                    "terminated", "error", "fatal"};

static const char *state_name(unsigned s) {
    int k = 0;
    while (s > 1 && k < 6) { s >>= 1; k++; }
    return STATE_NAMES[k];
}

int fmi2_logs(const Fmi2Base *b, int category) {
    return b->logging_on && (b->categories[category] || b->categories[CAT_ALL]);
}

static void vlog(Fmi2Base *b, fmi2Status status, int category, const char *prefix,
                 const char *fmt, va_list ap) {
    char msg[1024];
    size_t n = 0;
    if (prefix) n = (size_t)snprintf(msg, sizeof msg, "%s: ", prefix);
    if (n < sizeof msg) vsnprintf(msg + n, sizeof msg - n, fmt, ap);
    b->cb.logger(b->cb.componentEnvironment, b->name, status, CATEGORIES[category], msg);
}

void fmi2_log(Fmi2Base *b, fmi2Status status, int category, const char *fmt, ...) {
    va_list ap;
    if (!fmi2_logs(b, category)) return;
    va_start(ap, fmt);
    vlog(b, status, category, NULL, fmt, ap);
    va_end(ap);
}

fmi2Status fmi2_error(Fmi2Base *b, const char *function, const char *fmt, ...) {
    va_list ap;
    if (!fmi2_logs(b, CAT_ERROR)) return fmi2Error;
    va_start(ap, fmt);
    vlog(b, fmi2Error, CAT_ERROR, function, fmt, ap);
    va_end(ap);
    return fmi2Error;
}

fmi2Status fmi2_allowed(Fmi2Base *b, const char *function, unsigned mask) {
    if (b->state & mask) return fmi2OK;
    return fmi2_error(b, function, "called in the %s state", state_name(b->state));
}

fmi2Status fmi2_not_of_type(Fmi2Base *b, const char *function, fmi2ValueReference vr,
                            const char *kind) {
    return fmi2_error(b, function, "value reference(s) [%u] are not %s variables of this FMU",
                      (unsigned)vr, kind);
}

/* -- life cycle ------------------------------------------------------------------------------ */

Fmi2Base *fmi2_instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                           const char *model_guid, const fmi2CallbackFunctions *cb,
                           fmi2Boolean logging_on, size_t size, size_t state_size) {
    Fmi2Base *b;
    int k;
    if (!cb || !cb->logger || !cb->allocateMemory || !cb->freeMemory) return NULL;
    if (!name || !name[0]) {
        cb->logger(cb->componentEnvironment, "?", fmi2Error, "logStatusError",
                   "fmi2Instantiate: an instance name is required");
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: this FMU is for Co-Simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, model_guid) != 0) {
        char msg[512];  /* formatted here, as every message */
        snprintf(msg, sizeof msg, "fmi2Instantiate: GUID %.120s does not match this FMU's %s",
                 guid ? guid : "(null)", model_guid);
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", msg);
        return NULL;
    }
    b = (Fmi2Base *)cb->allocateMemory(1, size);
    if (!b) return NULL;
    b->cb = *cb;
    b->name = (char *)cb->allocateMemory(strlen(name) + 1, 1);
    if (!b->name) { cb->freeMemory(b); return NULL; }
    strcpy(b->name, name);
    b->logging_on = logging_on;
    for (k = 0; k < N_CATEGORIES; k++) b->categories[k] = logging_on;
    b->state = S_INSTANTIATED;
    b->state_size = state_size;
    return b;
}

void fmi2_free(Fmi2Base *b) {
    b->cb.freeMemory(b->name);
    b->cb.freeMemory(b);
}

fmi2Status fmi2_setup_experiment(Fmi2Base *b, double start) {
    if (fmi2_allowed(b, "fmi2SetupExperiment", S_INSTANTIATED) != fmi2OK) return fmi2Error;
    if (!isfinite(start)) {
        char text[40];
        repr_double(start, text, sizeof text);
        return fmi2_error(b, "fmi2SetupExperiment", "start time %s is not finite", text);
    }
    b->start_time = b->time = start;
    return fmi2OK;
}

fmi2Status fmi2_enter_initialization(Fmi2Base *b) {
    if (fmi2_allowed(b, "fmi2EnterInitializationMode", S_INSTANTIATED) != fmi2OK)
        return fmi2Error;
    b->state = S_INITIALIZATION;
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    Fmi2Base *b = (Fmi2Base *)c;
    size_t j;
    int k;
    if (!b) return fmi2Error;
    b->logging_on = on;
    for (k = 0; k < N_CATEGORIES; k++) b->categories[k] = n == 0 ? on : 0;
    for (j = 0; j < n; j++) {
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[j] && strcmp(categories[j], CATEGORIES[k]) == 0) break;
        if (k == N_CATEGORIES)
            return fmi2_error(b, "fmi2SetDebugLogging", "unknown log category %s",
                              categories[j] ? categories[j] : "(null)");
        b->categories[k] = on;
    }
    return fmi2OK;
}

/* a step from the step state (neither model's step fails the instance) or after an error */
fmi2Status fmi2Terminate(fmi2Component c) {
    Fmi2Base *b = (Fmi2Base *)c;
    if (!b) return fmi2Error;
    if (fmi2_allowed(b, "fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR) != fmi2OK)
        return fmi2Error;
    b->state = S_TERMINATED;
    return fmi2OK;
}

/* -- what neither model provides ------------------------------------------------------------- */

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2GetRealOutputDerivatives",
                          "not provided (maxOutputDerivativeOrder 0)") : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2GetDirectionalDerivative",
                          "not provided (providesDirectionalDerivative false)") : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return c ? fmi2_error((Fmi2Base *)c, "fmi2CancelStep", "steps are never asynchronous")
             : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2GetStatus", "no asynchronous step") : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Fmi2Base *b = (Fmi2Base *)c;
    if (!b) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value)
        return fmi2_error(b, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
    *value = b->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2GetIntegerStatus", "no integer status")
             : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Fmi2Base *b = (Fmi2Base *)c;
    if (!b) return fmi2Error;
    if (s != fmi2Terminated || !value)
        return fmi2_error(b, "fmi2GetBooleanStatus", "only fmi2Terminated");
    *value = fmi2False;  /* neither model ever asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2GetStringStatus", "no string status")
             : fmi2Error;
}

/* -- FMU state ------------------------------------------------------------------------------- */

unsigned fmi2_checksum(const void *bytes, size_t n) {
    const unsigned char *p = (const unsigned char *)bytes;
    size_t j;
    unsigned h = 2166136261u;  /* FNV-1a */
    for (j = 0; j < n; j++) h = (h ^ p[j]) * 16777619u;
    return h;
}

void *fmi2_state_memory(Fmi2Base *b, const char *function, fmi2FMUstate state, size_t size) {
    void *s = state ? state : b->cb.allocateMemory(1, size);
    if (!s) fmi2_error(b, function, "out of memory");
    return s;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)state;
    if (!c || !size) return fmi2Error;
    *size = ((Fmi2Base *)c)->state_size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    Fmi2Base *b = (Fmi2Base *)c;
    if (!b || !state || !bytes) return fmi2Error;
    if (size < b->state_size)
        return fmi2_error(b, "fmi2SerializeFMUstate", "the buffer is too small");
    memcpy(bytes, state, b->state_size);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Fmi2Base *b = (Fmi2Base *)c;
    if (!b || !state) return fmi2Error;
    if (*state) b->cb.freeMemory(*state);
    *state = NULL;
    return fmi2OK;
}

/* -- Model Exchange entry points of the header: not these FMUs' interface -------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    (void)c; (void)e; return fmi2Error;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean b, fmi2Boolean *e,
                                       fmi2Boolean *t) {
    (void)c; (void)b; (void)e; (void)t; return fmi2Error;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)c; (void)t; return fmi2Error; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t n) {
    (void)c; (void)d; (void)n; return fmi2Error;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n) {
    (void)c; (void)e; (void)n; return fmi2Error;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
