/*
 * The FMI 2.0 Co-Simulation plumbing the native FMUs share (as modelica/Reference-FMUs' one
 * fmi2Functions.c per FMI version): the state machine as masks (FMI 2.0.4 sec. 4.2.4), logging
 * by category with messages formatted only when they are logged, fmi2Error with a log line for
 * an illegal call, the checks of fmi2Instantiate, and the entry points neither model provides.
 * Each model's face (fmi2Functions.c: the structure, source.c: the ground-motion source) holds
 * an Fmi2Base as its Instance's first member and defines the rest. C99, libc only.
 */
#ifndef ISOFMU_FMI2_COMMON_H
#define ISOFMU_FMI2_COMMON_H

#include <stddef.h>

#include "fmi2Functions.h"

enum {
    S_INSTANTIATED = 1, S_INITIALIZATION = 2, S_STEP_COMPLETE = 4, S_STEP_FAILED = 8,
    S_TERMINATED = 16, S_ERROR = 32, S_FATAL = 64
};
#define S_ANY_BUT_FATAL (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED \
                         | S_TERMINATED | S_ERROR)
#define S_GET (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_SET_PARAMETER (S_INSTANTIATED | S_INITIALIZATION)
#define S_SET_INPUT (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
/* the FMI states a saved FMU state may hold */
#define S_RESTORABLE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_TERMINATED)

enum { CAT_WARNING, CAT_DISCARD, CAT_ERROR, CAT_FATAL, CAT_ALL, N_CATEGORIES };

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on, categories[N_CATEGORIES];
    unsigned state;
    double start_time, time;  /* time: the last successful communication point */
    size_t state_size;        /* of the model's serialized FMU state */
} Fmi2Base;

#if defined(__GNUC__)
#define FMI2_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define FMI2_PRINTF(f, a)
#endif

/* whether a message of the category is emitted (only then is it formatted) */
int fmi2_logs(const Fmi2Base *b, int category);
/* the message formatted here and passed as it is: not every host applies printf formatting
 * (fmpy does not) */
void fmi2_log(Fmi2Base *b, fmi2Status status, int category, const char *fmt, ...)
    FMI2_PRINTF(4, 5);
/* An illegal call or a refused value: fmi2Error with the line "FUNCTION: what" (the instance
 * stays usable unless the standard says otherwise; here it never needs to). */
fmi2Status fmi2_error(Fmi2Base *b, const char *function, const char *fmt, ...) FMI2_PRINTF(3, 4);
/* fmi2OK if the instance is in one of the states of mask, else fmi2Error logged */
fmi2Status fmi2_allowed(Fmi2Base *b, const char *function, unsigned mask);
/* fmi2Error for a value reference that is not of the call's type (the pythonfmu FMUs' words) */
fmi2Status fmi2_not_of_type(Fmi2Base *b, const char *function, fmi2ValueReference vr,
                            const char *kind);

/* fmi2Instantiate's checks (callbacks, name, Co-Simulation, the GUID against model_guid), then
 * an instance of size bytes (its Fmi2Base first) from the host's memory, instantiated with
 * logging as asked, whose FMU states serialize to state_size bytes; NULL, logged, if
 * refused. */
Fmi2Base *fmi2_instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                           const char *model_guid, const fmi2CallbackFunctions *cb,
                           fmi2Boolean logging_on, size_t size, size_t state_size);
void fmi2_free(Fmi2Base *b);
/* fmi2SetupExperiment's checks (state, a finite start time) and the start time set */
fmi2Status fmi2_setup_experiment(Fmi2Base *b, double start);
/* fmi2EnterInitializationMode's check and transition */
fmi2Status fmi2_enter_initialization(Fmi2Base *b);

/* FNV-1a of n bytes: an FMU state's checksum */
unsigned fmi2_checksum(const void *bytes, size_t n);
/* *state if the host passes one back, else size bytes of the host's memory (NULL, logged
 * "out of memory", if there are none) */
void *fmi2_state_memory(Fmi2Base *b, const char *function, fmi2FMUstate state, size_t size);

#endif
