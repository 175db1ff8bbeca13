/*
 * FMI 2.0 Co-Simulation face of the native GroundMotionSource FMU (C99, libc/libm): the twin of
 * fmu_src/ground_motion_fmu.py on the sampler's twin (sampler.c), the variables from the
 * generated interface.h (ground_motion_interface.py), the record from resources/record.json as
 * the pythonfmu source reads it. Outputs at a communication point t: scale * record(t) and the
 * slope of scale * record over the interval starting at t; at the start time from
 * initialisation on, at t + h after fmi2DoStep(t, h) (a Jacobi master thus feeds the structure
 * the record's first-order hold, as isofmu run does). As the native structure's face
 * (fmi2Functions.c), whose plumbing it shares (fmi2_common.c: the state machine as masks,
 * fmi2Error with a log line for an illegal call or value, the GUID checked, the calls neither
 * model provides): fmi2Discard for a step that cannot be taken, FMU state get/set/serialize
 * with corrupted bytes refused, the host's memory callbacks.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "interface.h"
#include "messages.h"
#include "sampler.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* written by isofmu.packaging.build beside the shipped sources */
#endif

#define RECORD_FILE "record.json" /* ground_motion_interface.RECORD_FILE */

#define STATE_MAGIC 0x4953474du  /* "ISGM" */
#define STATE_VERSION 2u  /* 2: the FMI state as fmi2_common.h's masks */

typedef struct {
    unsigned magic, version, state, size;
    double r[N_VR];
    double start_time, time;
    unsigned checksum;
} Snapshot;

typedef struct {
    Fmi2Base base;            /* first: the shared plumbing's (fmi2_common.h) */
    double r[N_VR];
    int stale;                /* calculated values (and, before stepping, outputs) to refresh */
    SampledRecord record;     /* record.accel NULL: not usable, why in record_error */
    char record_error[400];
} Instance;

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
        if (inst->base.state & (S_INSTANTIATED | S_INITIALIZATION))
            play(inst, inst->base.start_time);
    } else {
        inst->r[VR_PEAK_GROUND_ACCELERATION] = inst->r[VR_RECORD_END_TIME] = NAN;
    }
}

static void reset_values(Instance *inst) {
    int vr;
    for (vr = 0; vr < N_VR; vr++) inst->r[vr] = VARS[vr].start;
    inst->base.start_time = inst->base.time = 0.0;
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

/* -- life cycle (fmi2SetDebugLogging and fmi2Terminate: fmi2_common.c) ----------------------- */

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *inst;
    char path[4096];
    (void)visible;
    inst = (Instance *)fmi2_instantiate(name, type, guid, MODEL_GUID, cb, logging_on,
                                        sizeof(Instance), sizeof(Snapshot));
    if (!inst) return NULL;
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
    if (inst->record.accel) inst->base.cb.freeMemory(inst->record.accel);
    fmi2_free(&inst->base);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop) {
    Instance *inst = (Instance *)c;
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    if (!inst) return fmi2Error;
    if (fmi2_setup_experiment(&inst->base, start) != fmi2OK) return fmi2Error;
    inst->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (fmi2_enter_initialization(&inst->base) != fmi2OK) return fmi2Error;
    inst->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    static const char *const FUNCTION = "fmi2ExitInitializationMode";
    Instance *inst = (Instance *)c;
    char what[500];
    if (!inst) return fmi2Error;
    if (fmi2_allowed(&inst->base, FUNCTION, S_INITIALIZATION) != fmi2OK) return fmi2Error;
    if (!inst->record.accel)
        return fmi2_error(&inst->base, FUNCTION, "the ground-motion record cannot be used: %s",
                          inst->record_error);
    if (!isfinite(inst->r[VR_SCALE])) {
        param_invalid_real(what, sizeof what, VR_SCALE, inst->r[VR_SCALE], "finite");
        return fmi2_error(&inst->base, FUNCTION, "%s", what);
    }
    inst->stale = 1;
    refresh(inst);  /* still initialising: the outputs at the start time */
    inst->base.state = S_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    reset_values(inst);
    inst->base.state = S_INSTANTIATED;
    return fmi2OK;
}

/* -- values ------------------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return fmi2_error(&inst->base, "fmi2GetReal", "null array");
    for (j = 0; j < n; j++)
        if (vr[j] >= N_VR) return fmi2_not_of_type(&inst->base, "fmi2GetReal", vr[j], "Real");
    refresh(inst);
    for (j = 0; j < n; j++) value[j] = inst->r[vr[j]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return fmi2_error(&inst->base, "fmi2SetReal", "null array");
    for (j = 0; j < n; j++) {  /* all or nothing */
        if (vr[j] >= N_VR) return fmi2_not_of_type(&inst->base, "fmi2SetReal", vr[j], "Real");
        if (VARS[vr[j]].causality != C_PARAMETER)
            return fmi2_error(&inst->base, "fmi2SetReal",
                              "%s is not an input or a parameter and cannot be set",
                              VARS[vr[j]].name);
        if (!(inst->base.state & S_SET_PARAMETER))
            return fmi2_error(&inst->base, "fmi2SetReal",
                              "parameter %s is fixed after initialisation", VARS[vr[j]].name);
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
        if (n) return fmi2_not_of_type((Fmi2Base *)c, #function, vr ? vr[0] : 0, kind);      \
        return fmi2OK;                                                                        \
    }
NO_VARIABLES(fmi2GetInteger, "Integer", fmi2Integer, )
NO_VARIABLES(fmi2GetBoolean, "Boolean", fmi2Boolean, )
NO_VARIABLES(fmi2GetString, "String", fmi2String, )
NO_VARIABLES(fmi2SetInteger, "Integer", fmi2Integer, const)
NO_VARIABLES(fmi2SetBoolean, "Boolean", fmi2Boolean, const)
NO_VARIABLES(fmi2SetString, "String", fmi2String, const)

/* (output and directional derivatives: fmi2_common.c) */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return c ? fmi2_error((Fmi2Base *)c, "fmi2SetRealInputDerivatives", "this FMU has no inputs")
             : fmi2Error;
}

/* -- stepping (the asynchronous calls and the status: fmi2_common.c) --------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = (Instance *)c;
    double next = t + h;
    (void)no_prior;
    if (!inst) return fmi2Error;
    if (fmi2_allowed(&inst->base, "fmi2DoStep", S_STEP_COMPLETE) != fmi2OK) return fmi2Error;
    if (!(h > 0.0) || next - next != 0.0) {  /* ground_motion_fmu.step's test and words */
        if (fmi2_logs(&inst->base, CAT_DISCARD)) {
            char at[40], step[40];
            repr_double(t, at, sizeof at);
            repr_double(h, step, sizeof step);
            fmi2_log(&inst->base, fmi2Discard, CAT_DISCARD, "fmi2DoStep at t = %s: "
                     "communication step size %s from %s must be positive and finite", at,
                     step, at);
        }
        return fmi2Discard;
    }
    play(inst, next);
    inst->base.time = next;
    return fmi2OK;
}

/* -- FMU state: the values, the FMI state and the times (the record is the FMU's, not state) -- */
/* (its size, fmi2SerializeFMUstate, fmi2FreeFMUstate: fmi2_common.c) */

static unsigned checksum(const Snapshot *s) {
    return fmi2_checksum(s, offsetof(Snapshot, checksum));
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
    s = (Snapshot *)fmi2_state_memory(&inst->base, "fmi2GetFMUstate", *state, sizeof *s);
    if (!s) return fmi2Error;
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->version = STATE_VERSION;
    s->state = inst->base.state;
    s->size = sizeof *s;
    memcpy(s->r, inst->r, sizeof s->r);
    s->start_time = inst->base.start_time;
    s->time = inst->base.time;
    s->checksum = checksum(s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    const Snapshot *s = (const Snapshot *)state;
    if (!inst) return fmi2Error;
    if (!s) return fmi2_error(&inst->base, "fmi2SetFMUstate", "no state");
    if (corrupted(s))
        return fmi2_error(&inst->base, "fmi2SetFMUstate", "not a state of this FMU (corrupted)");
    if (!(s->state & S_RESTORABLE))
        return fmi2_error(&inst->base, "fmi2SetFMUstate", "not a state of this FMU (FMI state)");
    memcpy(inst->r, s->r, sizeof inst->r);
    inst->base.start_time = s->start_time;
    inst->base.time = s->time;
    inst->base.state = s->state;
    inst->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    static const char *const FUNCTION = "fmi2DeSerializeFMUstate";
    Instance *inst = (Instance *)c;
    Snapshot s;
    if (!inst || !state) return fmi2Error;
    if (!bytes || size != sizeof s)
        return fmi2_error(&inst->base, FUNCTION,
                          "not a state of this FMU (wrong size: truncated?)");
    memcpy(&s, bytes, sizeof s);
    if (corrupted(&s))
        return fmi2_error(&inst->base, FUNCTION, "not a state of this FMU (corrupted)");
    *state = fmi2_state_memory(&inst->base, FUNCTION, *state, sizeof s);
    if (!*state) return fmi2Error;
    memcpy(*state, &s, sizeof s);
    return fmi2OK;
}
