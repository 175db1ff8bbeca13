/*
 * FMI 2.0 Co-Simulation plumbing of the native IsolatedStructureEquipment FMU (C99, libc/libm;
 * the model in model.c, the variables in the generated interface.h): a thin face, whose
 * set/step/get does no work beyond the model's unless a message is logged. What pythonfmu
 * cannot do is done here as the standard prescribes: the state machine with fmi2Error for an
 * illegal call or a refused value and fmi2Discard for a step that cannot be taken,
 * canInterpolateInputs with fmi2SetRealInputDerivatives (order 1 on ground_acceleration: its
 * slope over the step), FMU state get/set/serialize with corrupted or truncated bytes refused,
 * the memory callbacks, fmi2GetRealStatus(fmi2LastSuccessfulTime), the GUID checked at
 * instantiation, logging by category. The GUID comes from model_guid.h (or -DMODEL_GUID),
 * written by isofmu.packaging.build.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "messages.h"
#include "model.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* written by isofmu.build beside the sources shipped in the FMU */
#endif

/* -- the state machine (FMI 2.0.4 sec. 4.2.4) as masks -------------------------------------- */
enum {
    S_INSTANTIATED = 1, S_INITIALIZATION = 2, S_STEP_COMPLETE = 4, S_STEP_FAILED = 8,
    S_TERMINATED = 16, S_ERROR = 32, S_FATAL = 64
};
#define S_ANY_BUT_FATAL (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED \
                         | S_TERMINATED | S_ERROR)
#define S_GET (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_SET_PARAMETER (S_INSTANTIATED | S_INITIALIZATION)
#define S_SET_INPUT (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)

enum { CAT_WARNING, CAT_DISCARD, CAT_ERROR, CAT_FATAL, CAT_ALL, N_CATEGORIES };
static const char *const CATEGORIES[N_CATEGORIES] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};

#define STATE_MAGIC 0x49534f46u  /* "ISOF" */
#define STATE_VERSION 1u

typedef struct {
    unsigned magic, version, state, size;  /* size: of the whole serialized state */
    double r[N_VR];
    int i[N_VR];
    double start_time, time;
    unsigned checksum;
} Snapshot;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on, categories[N_CATEGORIES];
    unsigned state;
    double r[N_VR];
    int i[N_VR];
    double start_time, time;  /* time: the last successful communication point */
    int calculated_stale;
    Model model;
} Instance;

static const char *STATE_NAMES[] = {"instantiated", "initialisation", "step", "step failed",
                                    "terminated", "error", "fatal"};

static const char *state_name(unsigned s) {
    int k = 0;
    while (s > 1 && k < 6) { s >>= 1; k++; }
    return STATE_NAMES[k];
}

/* whether a message of the category is emitted (only then is it formatted) */
static int logs(const Instance *inst, int category) {
    return inst->logging_on && (inst->categories[category] || inst->categories[CAT_ALL]);
}

static void logf_(Instance *inst, fmi2Status status, int category, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    if (!logs(inst, category)) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the message is passed formatted: not every host applies printf formatting (fmpy does
     * not), so it must read right as it is */
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, CATEGORIES[category],
                    msg);
}

/* An illegal call or a refused value: fmi2Error with a log line (the instance stays usable
 * unless the standard says otherwise; here it never needs to). */
static fmi2Status error(Instance *inst, const char *fmt, const char *function, const char *what) {
    logf_(inst, fmi2Error, CAT_ERROR, fmt, function, what);
    return fmi2Error;
}

static fmi2Status allowed(Instance *inst, const char *function, unsigned mask) {
    if (inst->state & mask) return fmi2OK;
    return error(inst, "%s: called in the %s state", function, state_name(inst->state));
}

static void reset_values(Instance *inst) {
    int vr;
    for (vr = 0; vr < N_VR; vr++) {
        inst->r[vr] = VARS[vr].type == T_REAL ? VARS[vr].start : 0.0;
        inst->i[vr] = VARS[vr].type == T_REAL ? 0 : (int)VARS[vr].start;
    }
    inst->calculated_stale = 1;
    inst->start_time = inst->time = 0.0;
}

static void refresh(Instance *inst) {
    if (inst->calculated_stale) {
        kernel_calculated(inst->r, inst->i, inst->r + VR_FIRST_CALCULATED);
        inst->calculated_stale = 0;
    }
}

/* -- life cycle ------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    int k;
    if (!inst) return fmi2Error;
    inst->logging_on = on;
    for (k = 0; k < N_CATEGORIES; k++) inst->categories[k] = n == 0 ? on : 0;
    for (j = 0; j < n; j++) {
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[j] && strcmp(categories[j], CATEGORIES[k]) == 0) break;
        if (k == N_CATEGORIES)
            return error(inst, "%s: unknown log category %s", "fmi2SetDebugLogging",
                         categories[j] ? categories[j] : "(null)");
        inst->categories[k] = on;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *inst;
    (void)resources; (void)visible;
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
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        /* formatted here, as every message: a logger need not apply printf formatting */
        char msg[512];
        snprintf(msg, sizeof msg, "fmi2Instantiate: GUID %.120s does not match this FMU's %s",
                 guid ? guid : "(null)", MODEL_GUID);
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", msg);
        return NULL;
    }
    inst = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->cb = *cb;
    inst->name = (char *)cb->allocateMemory(strlen(name) + 1, 1);
    if (!inst->name) { cb->freeMemory(inst); return NULL; }
    strcpy(inst->name, name);
    inst->logging_on = logging_on;
    {
        int k;
        for (k = 0; k < N_CATEGORIES; k++) inst->categories[k] = logging_on;
    }
    inst->state = S_INSTANTIATED;
    reset_values(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    inst->cb.freeMemory(inst->name);
    inst->cb.freeMemory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop) {
    Instance *inst = (Instance *)c;
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2SetupExperiment", S_INSTANTIATED) != fmi2OK) return fmi2Error;
    if (!isfinite(start)) {
        char text[40];
        repr_double(start, text, sizeof text);
        return error(inst, "%s: start time %s is not finite", "fmi2SetupExperiment", text);
    }
    inst->start_time = inst->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2EnterInitializationMode", S_INSTANTIATED) != fmi2OK)
        return fmi2Error;
    inst->state = S_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    char msg[512];
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2ExitInitializationMode", S_INITIALIZATION) != fmi2OK)
        return fmi2Error;
    if (model_validate(inst->r, inst->i, msg, sizeof msg))
        return error(inst, "%s: %s", "fmi2ExitInitializationMode", msg);
    model_init(&inst->model, inst->r, inst->i);
    refresh(inst);
    inst->state = S_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR) != fmi2OK)
        return fmi2Error;
    inst->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2Reset", S_ANY_BUT_FATAL) != fmi2OK) return fmi2Error;
    reset_values(inst);
    inst->state = S_INSTANTIATED;
    return fmi2OK;
}

/* -- values ---------------------------------------------------------------------------------- */

static fmi2Status check_vr(Instance *inst, const char *function, fmi2ValueReference vr,
                           VarType type) {
    static const char *KIND[] = {"Real", "Integer", "Boolean"};
    char what[96];
    if (vr < N_VR && VARS[vr].type == type) return fmi2OK;
    /* the pythonfmu FMU's wording: the log lines of both builds are the same */
    snprintf(what, sizeof what, "value reference(s) [%u] are not %s variables of this FMU",
             (unsigned)vr, (unsigned)type < 3 ? KIND[type] : "String");
    return error(inst, "%s: %s", function, what);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return error(inst, "%s: %s", "fmi2GetReal", "null array");
    for (j = 0; j < n; j++) {
        if (check_vr(inst, "fmi2GetReal", vr[j], T_REAL) != fmi2OK) return fmi2Error;
        if (vr[j] >= VR_FIRST_CALCULATED) refresh(inst);
        value[j] = inst->r[vr[j]];
    }
    return fmi2OK;
}

static fmi2Status get_int(Instance *inst, const char *function, VarType type,
                          const fmi2ValueReference vr[], size_t n, int value[]) {
    size_t j;
    if (n && (!vr || !value)) return error(inst, "%s: %s", function, "null array");
    for (j = 0; j < n; j++) {
        if (check_vr(inst, function, vr[j], type) != fmi2OK) return fmi2Error;
        value[j] = inst->i[vr[j]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    return c ? get_int((Instance *)c, "fmi2GetInteger", T_INTEGER, vr, n, value) : fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    return c ? get_int((Instance *)c, "fmi2GetBoolean", T_BOOLEAN, vr, n, value) : fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    Instance *inst = (Instance *)c;
    (void)value;
    if (!inst) return fmi2Error;
    if (n) return check_vr(inst, "fmi2GetString", vr ? vr[0] : N_VR, (VarType)-1);
    return fmi2OK;
}

/* May the variable be set now (FMI 2.0 table 4.3)? */
static fmi2Status settable(Instance *inst, const char *function, fmi2ValueReference vr) {
    if (VARS[vr].causality == C_INPUT) return allowed(inst, function, S_SET_INPUT);
    if (VARS[vr].causality == C_PARAMETER) {
        if (inst->state & S_SET_PARAMETER) return fmi2OK;
        return error(inst, "%s: parameter %s is fixed after initialisation", function,
                     VARS[vr].name);
    }
    return error(inst, "%s: %s is not an input or a parameter and cannot be set", function,
                 VARS[vr].name);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return error(inst, "%s: %s", "fmi2SetReal", "null array");
    for (j = 0; j < n; j++)  /* all or nothing */
        if (check_vr(inst, "fmi2SetReal", vr[j], T_REAL) != fmi2OK ||
            settable(inst, "fmi2SetReal", vr[j]) != fmi2OK) return fmi2Error;
    for (j = 0; j < n; j++) {
        inst->r[vr[j]] = value[j];
        if (VARS[vr[j]].causality == C_PARAMETER) inst->calculated_stale = 1;  /* not inputs */
    }
    return fmi2OK;
}

static fmi2Status set_int(Instance *inst, const char *function, VarType type,
                          const fmi2ValueReference vr[], size_t n, const int value[]) {
    size_t j;
    if (n && (!vr || !value)) return error(inst, "%s: %s", function, "null array");
    for (j = 0; j < n; j++)
        if (check_vr(inst, function, vr[j], type) != fmi2OK ||
            settable(inst, function, vr[j]) != fmi2OK) return fmi2Error;
    for (j = 0; j < n; j++) inst->i[vr[j]] = type == T_BOOLEAN ? value[j] != 0 : value[j];
    inst->calculated_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    return c ? set_int((Instance *)c, "fmi2SetInteger", T_INTEGER, vr, n, value) : fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    return c ? set_int((Instance *)c, "fmi2SetBoolean", T_BOOLEAN, vr, n, value) : fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    Instance *inst = (Instance *)c;
    (void)value;
    if (!inst) return fmi2Error;
    if (n) return check_vr(inst, "fmi2SetString", vr ? vr[0] : N_VR, (VarType)-1);
    return fmi2OK;
}

/* -- input and output derivatives -------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    /* FMI 2.0 table 4.3: instantiated, initialisation and step complete, as an input */
    if (allowed(inst, "fmi2SetRealInputDerivatives", S_SET_INPUT) != fmi2OK) return fmi2Error;
    if (n && (!vr || !order || !value))
        return error(inst, "%s: %s", "fmi2SetRealInputDerivatives", "null array");
    for (j = 0; j < n; j++) {
        if (vr[j] != VR_GROUND_ACCELERATION)
            return error(inst, "%s: %s has no input derivative (only ground_acceleration)",
                         "fmi2SetRealInputDerivatives",
                         vr[j] < N_VR ? VARS[vr[j]].name : "an unknown value reference");
        if (order[j] != 1)
            return error(inst, "%s: %s", "fmi2SetRealInputDerivatives",
                         "only the first derivative is used (maxInputDerivativeOrder 1)");
    }
    for (j = 0; j < n; j++) inst->r[VR_GROUND_ACCELERATION_SLOPE] = value[j];
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return c ? error((Instance *)c, "%s: %s", "fmi2GetRealOutputDerivatives",
                     "not provided (maxOutputDerivativeOrder 0)") : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return c ? error((Instance *)c, "%s: %s", "fmi2GetDirectionalDerivative",
                     "not provided (providesDirectionalDerivative false)") : fmi2Error;
}

/* -- stepping --------------------------------------------------------------------------------- */

/* fmi2Discard for the step from t, with why logged (the time formatted only then) */
static fmi2Status discard(Instance *inst, double t, const char *why) {
    if (logs(inst, CAT_DISCARD)) {
        char at[40];
        repr_double(t, at, sizeof at);
        logf_(inst, fmi2Discard, CAT_DISCARD, "fmi2DoStep at t = %s: %s", at, why);
    }
    return fmi2Discard;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = (Instance *)c;
    double u, slope, d;
    int failed;
    char why[512];  /* written only where a message is logged (discard reads it only then) */
    (void)no_prior;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2DoStep", S_STEP_COMPLETE) != fmi2OK) return fmi2Error;
    u = inst->r[VR_GROUND_ACCELERATION];
    slope = inst->r[VR_GROUND_ACCELERATION_SLOPE];
    if (!isfinite(u) || !isfinite(slope)) {
        if (logs(inst, CAT_DISCARD)) step_input_not_finite(why, sizeof why, u, slope);
        return discard(inst, t, why);
    }
    d = h - inst->model.h;
    if (!(d <= inst->model.h_tol && -d <= inst->model.h_tol) &&
        model_select(&inst->model, h, why, sizeof why))
        return discard(inst, t, why);
    /* nothing written if the step fails: the state of before the step is kept */
    /* the step from the start time may start otherwise (newmark_start 2: OpenSees') */
    failed = (t == inst->start_time ? model_first_step : model_step)(
        &inst->model, inst->r + VR_FIRST_OUTPUT, u, slope);
    if (failed) {
        if (logs(inst, CAT_DISCARD)) model_failure(&inst->model, failed, u, slope, why, sizeof why);
        return discard(inst, t, why);
    }
    inst->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return c ? error((Instance *)c, "%s: %s", "fmi2CancelStep",
                     "steps are never asynchronous") : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "%s: %s", "fmi2GetStatus", "no asynchronous step")
             : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return error(inst, "%s: %s", "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "%s: %s", "fmi2GetIntegerStatus", "no integer status")
             : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated)
        return error(inst, "%s: %s", "fmi2GetBooleanStatus", "only fmi2Terminated");
    *value = fmi2False;  /* the model never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "%s: %s", "fmi2GetStringStatus", "no string status")
             : fmi2Error;
}

/* -- FMU state --------------------------------------------------------------------------------- */

static unsigned checksum(const Snapshot *s) {
    const unsigned char *p = (const unsigned char *)s;
    size_t n = offsetof(Snapshot, checksum), j;
    unsigned h = 2166136261u;  /* FNV-1a */
    for (j = 0; j < n; j++) h = (h ^ p[j]) * 16777619u;
    return h;
}

static void snapshot(const Instance *inst, Snapshot *s) {
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->version = STATE_VERSION;
    s->state = inst->state;
    s->size = sizeof *s;
    memcpy(s->r, inst->r, sizeof s->r);
    memcpy(s->i, inst->i, sizeof s->i);
    s->start_time = inst->start_time;
    s->time = inst->time;
    s->checksum = checksum(s);
}

/* Why s is not a state of this FMU (into why), or NULL: its bytes (magic, version, size,
 * checksum), its FMI state, then values no run reaches: a step never leaves an output that is
 * not finite (it is discarded instead), and the times are finite. A valid checksum says only
 * that the bytes are as written, not by whom. */
static const char *state_problem(const Snapshot *s, char *why, size_t size) {
    int vr;
    char text[40];
    if (s->magic != STATE_MAGIC || s->version != STATE_VERSION || s->size != sizeof *s ||
        s->checksum != checksum(s))
        return "not a state of this FMU (corrupted)";
    if (!(s->state & (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_TERMINATED)))
        return "not a state of this FMU (FMI state)";
    for (vr = VR_FIRST_OUTPUT; vr <= VR_LAST_OUTPUT; vr++)
        if (!isfinite(s->r[vr])) {
            repr_double(s->r[vr], text, sizeof text);
            snprintf(why, size, "not a state of this FMU (%s = %s is not finite)",
                     VARS[vr].name, text);
            return why;
        }
    if (!isfinite(s->start_time) || !isfinite(s->time)) {
        int start = !isfinite(s->start_time);
        repr_double(start ? s->start_time : s->time, text, sizeof text);
        snprintf(why, size, "not a state of this FMU (its %s time %s is not finite)",
                 start ? "start" : "last successful", text);
        return why;
    }
    return NULL;
}

static fmi2Status restore(Instance *inst, const Snapshot *s, const char *function) {
    char msg[512];
    const char *why = state_problem(s, msg, sizeof msg);
    if (why) return error(inst, "%s: %s", function, why);
    if ((s->state & (S_STEP_COMPLETE | S_TERMINATED)) &&
        model_validate(s->r, s->i, msg, sizeof msg))
        return error(inst, "%s: %s", function, msg);
    memcpy(inst->r, s->r, sizeof inst->r);
    memcpy(inst->i, s->i, sizeof inst->i);
    inst->start_time = s->start_time;
    inst->time = s->time;
    inst->state = s->state;
    inst->calculated_stale = 1;
    if (s->state & (S_STEP_COMPLETE | S_TERMINATED)) model_init(&inst->model, s->r, s->i);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    Snapshot *s;
    if (!inst || !state) return fmi2Error;
    s = (Snapshot *)(*state ? *state : inst->cb.allocateMemory(1, sizeof(Snapshot)));
    if (!s) return error(inst, "%s: %s", "fmi2GetFMUstate", "out of memory");
    snapshot(inst, s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (!state) return error(inst, "%s: %s", "fmi2SetFMUstate", "no state");
    return restore(inst, (const Snapshot *)state, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    if (!inst || !state) return fmi2Error;
    if (*state) inst->cb.freeMemory(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)state;
    if (!c || !size) return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    Instance *inst = (Instance *)c;
    if (!inst || !state) return fmi2Error;
    if (size < sizeof(Snapshot))
        return error(inst, "%s: %s", "fmi2SerializeFMUstate", "the buffer is too small");
    memcpy(bytes, state, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    Snapshot s;
    char msg[512];
    const char *why;
    if (!inst || !state) return fmi2Error;
    if (!bytes || size != sizeof s)
        return error(inst, "%s: %s", "fmi2DeSerializeFMUstate",
                     "not a state of this FMU (wrong size: truncated?)");
    memcpy(&s, bytes, sizeof s);
    why = state_problem(&s, msg, sizeof msg);
    if (why) return error(inst, "%s: %s", "fmi2DeSerializeFMUstate", why);
    if (!*state) *state = inst->cb.allocateMemory(1, sizeof s);
    if (!*state) return error(inst, "%s: %s", "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(*state, &s, sizeof s);
    return fmi2OK;
}

/* -- Model Exchange entry points of the header: not this FMU's interface --------------------- */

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
