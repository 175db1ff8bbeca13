/*
 * FMI 2.0 Co-Simulation face of the native GroundMotionSource FMU (C99, libc/libm): the twin of
 * fmu_src/ground_motion_fmu.py on the sampler's twin (sampler.c), the variables from the
 * generated interface.h (ground_motion_interface.py), the record from resources/record.json as
 * the pythonfmu source reads it. Outputs at a communication point t: scale * record(t) and the
 * slope of scale * record over the interval starting at t; at the start time from
 * initialisation on, at t + h after fmi2DoStep(t, h) (a Jacobi master thus feeds the structure
 * the record's first-order hold, as isofmu run does). As the native structure's face
 * (fmi2Functions.c): the state machine as masks, fmi2Error with a log line for an illegal call
 * or value, fmi2Discard for a step that cannot be taken, the GUID checked, FMU state
 * get/set/serialize with corrupted bytes refused, the host's memory callbacks.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "interface.h"
#include "messages.h"
#include "sampler.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* written by isofmu.packaging.build beside the shipped sources */
#endif

#define RECORD_FILE "record.json" /* ground_motion_interface.RECORD_FILE */

enum { S_INSTANTIATED = 1, S_INITIALIZATION = 2, S_STEP_COMPLETE = 4, S_TERMINATED = 8,
       S_ERROR = 16 };
#define S_ANY (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_TERMINATED | S_ERROR)
#define S_SET_PARAMETER (S_INSTANTIATED | S_INITIALIZATION)
static const char *STATE_NAMES[] = {"instantiated", "initialisation", "step", "terminated",
                                    "error"};

enum { CAT_WARNING, CAT_DISCARD, CAT_ERROR, CAT_FATAL, CAT_ALL, N_CATEGORIES };
static const char *const CATEGORIES[N_CATEGORIES] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};

#define STATE_MAGIC 0x4953474du  /* "ISGM" */
#define STATE_VERSION 1u

typedef struct {
    unsigned magic, version, state, size;
    double r[N_VR];
    double start_time, time;
    unsigned checksum;
} Snapshot;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on, categories[N_CATEGORIES];
    unsigned state;
    double r[N_VR];
    double start_time, time;
    int stale;                /* calculated values (and, before stepping, outputs) to refresh */
    SampledRecord record;     /* record.accel NULL: not usable, why in record_error */
    char record_error[400];
} Instance;

static const char *state_name(unsigned s) {
    int k = 0;
    while (s > 1 && k < 4) { s >>= 1; k++; }
    return STATE_NAMES[k];
}

static int logs(const Instance *inst, int category) {
    return inst->logging_on && (inst->categories[category] || inst->categories[CAT_ALL]);
}

static void logf_(Instance *inst, fmi2Status status, int category, const char *fmt, ...) {
    char msg[600];
    va_list ap;
    if (!logs(inst, category)) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, CATEGORIES[category],
                    msg);  /* formatted here: not every host applies printf formatting */
}

static fmi2Status error(Instance *inst, const char *function, const char *what) {
    logf_(inst, fmi2Error, CAT_ERROR, "%s: %s", function, what);
    return fmi2Error;
}

static fmi2Status allowed(Instance *inst, const char *function, unsigned mask) {
    char what[64];
    if (inst->state & mask) return fmi2OK;
    snprintf(what, sizeof what, "called in the %s state", state_name(inst->state));
    return error(inst, function, what);
}

static int usable(const Instance *inst) {
    return inst->record.accel && isfinite(inst->r[VR_SCALE]);
}

static void play(Instance *inst, double t) {
    inst->r[VR_GROUND_ACCELERATION] = record_at(&inst->record, inst->r[VR_SCALE], t);
    inst->r[VR_GROUND_ACCELERATION_SLOPE] = record_slope_at(&inst->record, inst->r[VR_SCALE], t);
}

/* ground_motion_fmu.refresh: the calculated parameters, and the outputs at the start time
 * until the first step */
static void refresh(Instance *inst) {
    if (!inst->stale) return;
    inst->stale = 0;
    if (usable(inst)) {
        inst->r[VR_PEAK_GROUND_ACCELERATION] = fabs(inst->r[VR_SCALE]) * inst->record.pga;
        inst->r[VR_RECORD_END_TIME] = inst->record.t_end;
        if (inst->state & (S_INSTANTIATED | S_INITIALIZATION)) play(inst, inst->start_time);
    } else {
        inst->r[VR_PEAK_GROUND_ACCELERATION] = inst->r[VR_RECORD_END_TIME] = NAN;
    }
}

static void reset_values(Instance *inst) {
    int vr;
    for (vr = 0; vr < N_VR; vr++) inst->r[vr] = VARS[vr].start;
    inst->start_time = inst->time = 0.0;
    inst->stale = 1;
}

/* the resources folder of a file: URI (file:///p, file:/p, file://localhost/p; %XX decoded;
 * file:///C:/p is C:/p) with the record's file name */
static int record_path(const char *uri, char *out, size_t size) {
    const char *p = uri;
    size_t n = 0;
    if (!p) return 1;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    if (p[0] == '/' && p[1] && p[2] == ':') p++;  /* /C:/... on Windows */
    for (; *p && n + 1 < size; p++) {
        unsigned hex;
        if (*p == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &hex) == 1) {
            out[n++] = (char)hex;
            p += 2;
        } else {
            out[n++] = *p;
        }
    }
    if (n && out[n - 1] != '/' && out[n - 1] != '\\' && n + 1 < size) out[n++] = '/';
    out[n] = '\0';
    if (n + strlen(RECORD_FILE) + 1 > size) return 1;
    strcat(out, RECORD_FILE);
    return 0;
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
        if (k == N_CATEGORIES) {
            logf_(inst, fmi2Error, CAT_ERROR, "fmi2SetDebugLogging: unknown log category %s",
                  categories[j] ? categories[j] : "(null)");
            return fmi2Error;
        }
        inst->categories[k] = on;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *inst;
    char path[4096];
    int k;
    (void)visible;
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
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: GUID %s does not match this FMU's %s",
                   guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->cb = *cb;
    inst->name = (char *)cb->allocateMemory(strlen(name) + 1, 1);
    if (!inst->name) { cb->freeMemory(inst); return NULL; }
    strcpy(inst->name, name);
    inst->logging_on = logging_on;
    for (k = 0; k < N_CATEGORIES; k++) inst->categories[k] = logging_on;
    inst->state = S_INSTANTIATED;
    reset_values(inst);
    /* a record that cannot be read fails initialisation (as the pythonfmu source does), so a
     * host may still read the parameters */
    if (record_path(resources, path, sizeof path))
        snprintf(inst->record_error, sizeof inst->record_error, "resources location %s does "
                 "not name a folder", resources ? resources : "(null)");
    else
        record_read(path, &inst->record, cb->allocateMemory, cb->freeMemory,
                    inst->record_error, sizeof inst->record_error);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    if (inst->record.accel) inst->cb.freeMemory(inst->record.accel);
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
        char text[40], what[80];
        repr_double(start, text, sizeof text);
        snprintf(what, sizeof what, "start time %s is not finite", text);
        return error(inst, "fmi2SetupExperiment", what);
    }
    inst->start_time = inst->time = start;
    inst->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2EnterInitializationMode", S_INSTANTIATED) != fmi2OK)
        return fmi2Error;
    inst->state = S_INITIALIZATION;
    inst->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    char what[500];
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2ExitInitializationMode", S_INITIALIZATION) != fmi2OK)
        return fmi2Error;
    if (!inst->record.accel) {
        snprintf(what, sizeof what, "the ground-motion record cannot be used: %s",
                 inst->record_error);
        return error(inst, "fmi2ExitInitializationMode", what);
    }
    if (!isfinite(inst->r[VR_SCALE])) {
        param_invalid_real(what, sizeof what, VR_SCALE, inst->r[VR_SCALE], "finite");
        return error(inst, "fmi2ExitInitializationMode", what);
    }
    inst->stale = 1;
    refresh(inst);  /* still initialising: the outputs at the start time */
    inst->state = S_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2Terminate", S_STEP_COMPLETE | S_ERROR) != fmi2OK) return fmi2Error;
    inst->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    reset_values(inst);
    inst->state = S_INSTANTIATED;
    return fmi2OK;
}

/* -- values ------------------------------------------------------------------------------------ */

static fmi2Status not_of_type(Instance *inst, const char *function, fmi2ValueReference vr,
                              const char *kind) {
    char what[96];  /* the pythonfmu FMUs' wording */
    snprintf(what, sizeof what, "value reference(s) [%u] are not %s variables of this FMU",
             (unsigned)vr, kind);
    return error(inst, function, what);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return error(inst, "fmi2GetReal", "null array");
    for (j = 0; j < n; j++)
        if (vr[j] >= N_VR) return not_of_type(inst, "fmi2GetReal", vr[j], "Real");
    refresh(inst);
    for (j = 0; j < n; j++) value[j] = inst->r[vr[j]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    char what[160];
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return error(inst, "fmi2SetReal", "null array");
    for (j = 0; j < n; j++) {  /* all or nothing */
        if (vr[j] >= N_VR) return not_of_type(inst, "fmi2SetReal", vr[j], "Real");
        if (VARS[vr[j]].causality != C_PARAMETER) {
            snprintf(what, sizeof what, "%s is not an input or a parameter and cannot be set",
                     VARS[vr[j]].name);
            return error(inst, "fmi2SetReal", what);
        }
        if (!(inst->state & S_SET_PARAMETER)) {
            snprintf(what, sizeof what, "parameter %s is fixed after initialisation",
                     VARS[vr[j]].name);
            return error(inst, "fmi2SetReal", what);
        }
    }
    for (j = 0; j < n; j++) inst->r[vr[j]] = value[j];
    if (n) inst->stale = 1;
    return fmi2OK;
}

/* no Integer, Boolean or String variables: n = 0 is fine, any reference is refused */
#define NO_VARIABLES(function, kind, ctype, constness)                                        \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t n,            \
                        constness ctype value[]) {                                            \
        (void)value;                                                                          \
        if (!c) return fmi2Error;                                                             \
        if (n) return not_of_type((Instance *)c, #function, vr ? vr[0] : 0, kind);           \
        return fmi2OK;                                                                        \
    }
NO_VARIABLES(fmi2GetInteger, "Integer", fmi2Integer, )
NO_VARIABLES(fmi2GetBoolean, "Boolean", fmi2Boolean, )
NO_VARIABLES(fmi2GetString, "String", fmi2String, )
NO_VARIABLES(fmi2SetInteger, "Integer", fmi2Integer, const)
NO_VARIABLES(fmi2SetBoolean, "Boolean", fmi2Boolean, const)
NO_VARIABLES(fmi2SetString, "String", fmi2String, const)

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return c ? error((Instance *)c, "fmi2SetRealInputDerivatives", "this FMU has no inputs")
             : fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return c ? error((Instance *)c, "fmi2GetRealOutputDerivatives",
                     "not provided (maxOutputDerivativeOrder 0)") : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return c ? error((Instance *)c, "fmi2GetDirectionalDerivative",
                     "not provided (providesDirectionalDerivative false)") : fmi2Error;
}

/* -- stepping ------------------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = (Instance *)c;
    double next = t + h;
    (void)no_prior;
    if (!inst) return fmi2Error;
    if (allowed(inst, "fmi2DoStep", S_STEP_COMPLETE) != fmi2OK) return fmi2Error;
    if (!(h > 0.0) || next - next != 0.0) {  /* ground_motion_fmu.step's test and words */
        if (logs(inst, CAT_DISCARD)) {
            char at[40], step[40];
            repr_double(t, at, sizeof at);
            repr_double(h, step, sizeof step);
            logf_(inst, fmi2Discard, CAT_DISCARD, "fmi2DoStep at t = %s: communication step "
                  "size %s from %s must be positive and finite", at, step, at);
        }
        return fmi2Discard;
    }
    play(inst, next);
    inst->time = next;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return c ? error((Instance *)c, "fmi2CancelStep", "steps are never asynchronous")
             : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "fmi2GetStatus", "no asynchronous step") : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value)
        return error(inst, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "fmi2GetIntegerStatus", "no integer status") : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated || !value)
        return error(inst, "fmi2GetBooleanStatus", "only fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return c ? error((Instance *)c, "fmi2GetStringStatus", "no string status") : fmi2Error;
}

/* -- FMU state: the values, the FMI state and the times (the record is the FMU's, not state) -- */

static unsigned checksum(const Snapshot *s) {
    const unsigned char *p = (const unsigned char *)s;
    size_t n = offsetof(Snapshot, checksum), j;
    unsigned h = 2166136261u;  /* FNV-1a */
    for (j = 0; j < n; j++) h = (h ^ p[j]) * 16777619u;
    return h;
}

static int corrupted(const Snapshot *s) {
    return s->magic != STATE_MAGIC || s->version != STATE_VERSION || s->size != sizeof *s ||
           s->checksum != checksum(s);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    Snapshot *s;
    if (!inst || !state) return fmi2Error;
    refresh(inst);
    s = (Snapshot *)(*state ? *state : inst->cb.allocateMemory(1, sizeof(Snapshot)));
    if (!s) return error(inst, "fmi2GetFMUstate", "out of memory");
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->version = STATE_VERSION;
    s->state = inst->state;
    s->size = sizeof *s;
    memcpy(s->r, inst->r, sizeof s->r);
    s->start_time = inst->start_time;
    s->time = inst->time;
    s->checksum = checksum(s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    const Snapshot *s = (const Snapshot *)state;
    if (!inst) return fmi2Error;
    if (!s) return error(inst, "fmi2SetFMUstate", "no state");
    if (corrupted(s)) return error(inst, "fmi2SetFMUstate", "not a state of this FMU (corrupted)");
    if (!(s->state & (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_TERMINATED)))
        return error(inst, "fmi2SetFMUstate", "not a state of this FMU (FMI state)");
    memcpy(inst->r, s->r, sizeof inst->r);
    inst->start_time = s->start_time;
    inst->time = s->time;
    inst->state = s->state;
    inst->stale = 1;
    return fmi2OK;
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
    if (!inst || !state || !bytes) return fmi2Error;
    if (size < sizeof(Snapshot))
        return error(inst, "fmi2SerializeFMUstate", "the buffer is too small");
    memcpy(bytes, state, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    Snapshot s;
    if (!inst || !state) return fmi2Error;
    if (!bytes || size != sizeof s)
        return error(inst, "fmi2DeSerializeFMUstate",
                     "not a state of this FMU (wrong size: truncated?)");
    memcpy(&s, bytes, sizeof s);
    if (corrupted(&s))
        return error(inst, "fmi2DeSerializeFMUstate", "not a state of this FMU (corrupted)");
    if (!*state) *state = inst->cb.allocateMemory(1, sizeof s);
    if (!*state) return error(inst, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(*state, &s, sizeof s);
    return fmi2OK;
}

/* -- Model Exchange entry points of the header: not this FMU's interface ----------------------- */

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
