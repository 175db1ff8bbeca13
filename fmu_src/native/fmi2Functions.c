/*
 * FMI 2.0 Co-Simulation plumbing of the native IsolatedStructureEquipment FMU (C99, libc/libm;
 * the model in model.c, the variables in the generated interface.h): a thin face, whose
 * set/step/get does no work beyond the model's unless a message is logged. What pythonfmu
 * cannot do is done here as the standard prescribes: the state machine with fmi2Error for an
 * illegal call or a refused value and fmi2Discard for a step that cannot be taken,
 * canInterpolateInputs with fmi2SetRealInputDerivatives (order 1 on ground_acceleration: its
 * slope over the step), FMU state get/set/serialize with corrupted or truncated bytes refused,
 * the memory callbacks, fmi2GetRealStatus(fmi2LastSuccessfulTime), the GUID checked at
 * instantiation, logging by category (the plumbing shared with the native source's face is in
 * fmi2_common.c). The GUID comes from model_guid.h (or -DMODEL_GUID), written by
 * isofmu.packaging.build.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "messages.h"
#include "model.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* written by isofmu.build beside the sources shipped in the FMU */
#endif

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
    Fmi2Base base;  /* first: the shared plumbing's (fmi2_common.h) */
    double r[N_VR];
    int i[N_VR];
    int calculated_stale;
    Model model;
} Instance;

static void reset_values(Instance *inst) {
    int vr;
    for (vr = 0; vr < N_VR; vr++) {
        inst->r[vr] = VARS[vr].type == T_REAL ? VARS[vr].start : 0.0;
        inst->i[vr] = VARS[vr].type == T_REAL ? 0 : (int)VARS[vr].start;
    }
    inst->calculated_stale = 1;
    inst->base.start_time = inst->base.time = 0.0;
}

static void refresh(Instance *inst) {
    if (inst->calculated_stale) {
        kernel_calculated(inst->r, inst->i, inst->r + VR_FIRST_CALCULATED);
        inst->calculated_stale = 0;
    }
}

/* -- life cycle (fmi2SetDebugLogging and fmi2Terminate: fmi2_common.c) ----------------------- */

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *inst;
    (void)resources; (void)visible;
    inst = (Instance *)fmi2_instantiate(name, type, guid, MODEL_GUID, cb, logging_on,
                                        sizeof(Instance), sizeof(Snapshot));
    if (inst) reset_values(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c) fmi2_free((Fmi2Base *)c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop) {
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    return c ? fmi2_setup_experiment((Fmi2Base *)c, start) : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return c ? fmi2_enter_initialization((Fmi2Base *)c) : fmi2Error;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    char msg[512];
    if (!inst) return fmi2Error;
    if (fmi2_allowed(&inst->base, "fmi2ExitInitializationMode", S_INITIALIZATION) != fmi2OK)
        return fmi2Error;
    if (model_validate(inst->r, inst->i, msg, sizeof msg))
        return fmi2_error(&inst->base, "fmi2ExitInitializationMode", "%s", msg);
    model_init(&inst->model, inst->r, inst->i);
    refresh(inst);
    inst->base.state = S_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (fmi2_allowed(&inst->base, "fmi2Reset", S_ANY_BUT_FATAL) != fmi2OK) return fmi2Error;
    reset_values(inst);
    inst->base.state = S_INSTANTIATED;
    return fmi2OK;
}

/* -- values ---------------------------------------------------------------------------------- */

static fmi2Status check_vr(Instance *inst, const char *function, fmi2ValueReference vr,
                           VarType type) {
    static const char *KIND[] = {"Real", "Integer", "Boolean"};
    if (vr < N_VR && VARS[vr].type == type) return fmi2OK;
    return fmi2_not_of_type(&inst->base, function, vr,
                            (unsigned)type < 3 ? KIND[type] : "String");
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return fmi2_error(&inst->base, "fmi2GetReal", "null array");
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
    if (n && (!vr || !value)) return fmi2_error(&inst->base, function, "null array");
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
    if (VARS[vr].causality == C_INPUT) return fmi2_allowed(&inst->base, function, S_SET_INPUT);
    if (VARS[vr].causality == C_PARAMETER) {
        if (inst->base.state & S_SET_PARAMETER) return fmi2OK;
        return fmi2_error(&inst->base, function, "parameter %s is fixed after initialisation",
                          VARS[vr].name);
    }
    return fmi2_error(&inst->base, function,
                      "%s is not an input or a parameter and cannot be set", VARS[vr].name);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    if (n && (!vr || !value)) return fmi2_error(&inst->base, "fmi2SetReal", "null array");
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
    if (n && (!vr || !value)) return fmi2_error(&inst->base, function, "null array");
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

/* -- input derivatives (output and directional derivatives: fmi2_common.c) ------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    static const char *const FUNCTION = "fmi2SetRealInputDerivatives";
    Instance *inst = (Instance *)c;
    size_t j;
    if (!inst) return fmi2Error;
    /* FMI 2.0 table 4.3: instantiated, initialisation and step complete, as an input */
    if (fmi2_allowed(&inst->base, FUNCTION, S_SET_INPUT) != fmi2OK) return fmi2Error;
    if (n && (!vr || !order || !value)) return fmi2_error(&inst->base, FUNCTION, "null array");
    for (j = 0; j < n; j++) {
        if (vr[j] != VR_GROUND_ACCELERATION)
            return fmi2_error(&inst->base, FUNCTION,
                              "%s has no input derivative (only ground_acceleration)",
                              vr[j] < N_VR ? VARS[vr[j]].name : "an unknown value reference");
        if (order[j] != 1)
            return fmi2_error(&inst->base, FUNCTION,
                              "only the first derivative is used (maxInputDerivativeOrder 1)");
    }
    for (j = 0; j < n; j++) inst->r[VR_GROUND_ACCELERATION_SLOPE] = value[j];
    return fmi2OK;
}

/* -- stepping (the asynchronous calls and the status: fmi2_common.c) ------------------------- */

/* fmi2Discard for the step from t, with why logged (the time formatted only then) */
static fmi2Status discard(Instance *inst, double t, const char *why) {
    if (fmi2_logs(&inst->base, CAT_DISCARD)) {
        char at[40];
        repr_double(t, at, sizeof at);
        fmi2_log(&inst->base, fmi2Discard, CAT_DISCARD, "fmi2DoStep at t = %s: %s", at, why);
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
    if (fmi2_allowed(&inst->base, "fmi2DoStep", S_STEP_COMPLETE) != fmi2OK) return fmi2Error;
    u = inst->r[VR_GROUND_ACCELERATION];
    slope = inst->r[VR_GROUND_ACCELERATION_SLOPE];
    if (!isfinite(u) || !isfinite(slope)) {
        if (fmi2_logs(&inst->base, CAT_DISCARD))
            step_input_not_finite(why, sizeof why, u, slope);
        return discard(inst, t, why);
    }
    d = h - inst->model.h;
    if (!(d <= inst->model.h_tol && -d <= inst->model.h_tol) &&
        model_select(&inst->model, h, why, sizeof why))
        return discard(inst, t, why);
    /* nothing written if the step fails: the state of before the step is kept */
    /* the step from the start time may start otherwise (newmark_start 2: OpenSees') */
    failed = (t == inst->base.start_time ? model_first_step : model_step)(
        &inst->model, inst->r + VR_FIRST_OUTPUT, u, slope);
    if (failed) {
        if (fmi2_logs(&inst->base, CAT_DISCARD))
            model_failure(&inst->model, failed, u, slope, why, sizeof why);
        return discard(inst, t, why);
    }
    inst->base.time = t + h;
    return fmi2OK;
}

/* -- FMU state (its size, fmi2SerializeFMUstate, fmi2FreeFMUstate: fmi2_common.c) ------------ */

static unsigned checksum(const Snapshot *s) {
    return fmi2_checksum(s, offsetof(Snapshot, checksum));
}

static void snapshot(const Instance *inst, Snapshot *s) {
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->version = STATE_VERSION;
    s->state = inst->base.state;
    s->size = sizeof *s;
    memcpy(s->r, inst->r, sizeof s->r);
    memcpy(s->i, inst->i, sizeof s->i);
    s->start_time = inst->base.start_time;
    s->time = inst->base.time;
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
    if (!(s->state & S_RESTORABLE)) return "not a state of this FMU (FMI state)";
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
    if (why) return fmi2_error(&inst->base, function, "%s", why);
    if ((s->state & (S_STEP_COMPLETE | S_TERMINATED)) &&
        model_validate(s->r, s->i, msg, sizeof msg))
        return fmi2_error(&inst->base, function, "%s", msg);
    memcpy(inst->r, s->r, sizeof inst->r);
    memcpy(inst->i, s->i, sizeof inst->i);
    inst->base.start_time = s->start_time;
    inst->base.time = s->time;
    inst->base.state = s->state;
    inst->calculated_stale = 1;
    if (s->state & (S_STEP_COMPLETE | S_TERMINATED)) model_init(&inst->model, s->r, s->i);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    Snapshot *s;
    if (!inst || !state) return fmi2Error;
    s = (Snapshot *)fmi2_state_memory(&inst->base, "fmi2GetFMUstate", *state, sizeof *s);
    if (!s) return fmi2Error;
    snapshot(inst, s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (!state) return fmi2_error(&inst->base, "fmi2SetFMUstate", "no state");
    return restore(inst, (const Snapshot *)state, "fmi2SetFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    static const char *const FUNCTION = "fmi2DeSerializeFMUstate";
    Instance *inst = (Instance *)c;
    Snapshot s;
    char msg[512];
    const char *why;
    if (!inst || !state) return fmi2Error;
    if (!bytes || size != sizeof s)
        return fmi2_error(&inst->base, FUNCTION,
                          "not a state of this FMU (wrong size: truncated?)");
    memcpy(&s, bytes, sizeof s);
    why = state_problem(&s, msg, sizeof msg);
    if (why) return fmi2_error(&inst->base, FUNCTION, "%s", why);
    *state = fmi2_state_memory(&inst->base, FUNCTION, *state, sizeof s);
    if (!*state) return fmi2Error;
    memcpy(*state, &s, sizeof s);
    return fmi2OK;
}
