/* A small FMI 2.0 driver linked with the native FMU's sources (no dlopen), for memory checkers
 * (tests/fmu/test_native_memory.py runs it under valgrind memcheck and as an
 * AddressSanitizer/UBSan build).
 *
 *   native_driver cycles N   N instantiate / initialise / run / state round trip / free cycles
 *   native_driver abuse      bad value references, calls in wrong states, truncated and
 *                            corrupted serialized states, NaN and huge inputs, bad step sizes,
 *                            null arrays, bad instantiations
 *
 * Every call's status is checked against FMI 2.0's (and the FMU's documented) answer; the
 * driver prints "driver: ok" and exits 0, or names the first mismatch and exits 1. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "interface.h"
#include "model_guid.h"

static unsigned long n_messages, n_errors;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    /* touch every byte: a message built from freed or uninitialised memory shows here */
    n_messages += strlen(name) + strlen(category) + strlen(message) > 0;
    if (status >= fmi2Error) n_errors++;
}

static void *alloc(size_t n, size_t size) { return calloc(n, size); }

static const fmi2CallbackFunctions CB = {logger, alloc, free, NULL, NULL};

static int failures;

#define EXPECT(call, status)                                                                 \
    do {                                                                                     \
        fmi2Status got_ = (call);                                                            \
        if (got_ != (status)) {                                                              \
            fprintf(stderr, "driver: line %d: %s returned %d, expected %d\n", __LINE__,      \
                    #call, (int)got_, (int)(status));                                        \
            failures++;                                                                      \
        }                                                                                    \
    } while (0)

static fmi2Component instantiate(const char *name) {
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, MODEL_GUID, "file:///nowhere",
                                      &CB, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "driver: fmi2Instantiate returned NULL\n");
        exit(1);
    }
    return c;
}

static void initialise(fmi2Component c, int integrator, int fixed_base, int substeps) {
    const fmi2ValueReference vi[] = {VR_INTEGRATOR, VR_SUBSTEPS}, vb[] = {VR_FIXED_BASE};
    const fmi2Integer iv[] = {integrator, substeps};
    const fmi2Boolean bv[] = {fixed_base};
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2SetInteger(c, vi, 2, iv), fmi2OK);
    EXPECT(fmi2SetBoolean(c, vb, 1, bv), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
}

static double run(fmi2Component c, int n, double h, double t0) {
    fmi2ValueReference vin[] = {VR_GROUND_ACCELERATION, VR_GROUND_ACCELERATION_SLOPE};
    fmi2ValueReference out[N_VR];
    fmi2Real y[N_VR], sum = 0.0;
    int k, j, n_out = 0;
    for (j = VR_FIRST_OUTPUT; j <= VR_LAST_CALCULATED; j++) out[n_out++] = (fmi2ValueReference)j;
    for (k = 0; k < n; k++) {
        fmi2Real u[2];
        u[0] = 3.0 * sin(0.7 * k) + cos(2.3 * k);
        u[1] = (3.0 * sin(0.7 * (k + 1)) + cos(2.3 * (k + 1)) - u[0]) / h;
        EXPECT(fmi2SetReal(c, vin, 2, u), fmi2OK);
        EXPECT(fmi2DoStep(c, t0 + k * h, h, fmi2True), fmi2OK);
        EXPECT(fmi2GetReal(c, out, (size_t)n_out, y), fmi2OK);
        for (j = 0; j < n_out; j++) sum += y[j];
    }
    return sum;
}

static int cycles(int n) {
    int i;
    double first[4] = {0};
    for (i = 0; i < n; i++) {
        char name[32];
        fmi2Component c;
        fmi2FMUstate s = NULL, s2 = NULL;
        size_t size = 0;
        fmi2Byte *bytes;
        double a, b;
        snprintf(name, sizeof name, "cycle%d", i);
        c = instantiate(name);
        initialise(c, 1 + i % 2, (i / 2) % 2, 1 + (i % 4 == 3));
        run(c, 50, 0.02, 0.0);
        EXPECT(fmi2GetFMUstate(c, &s), fmi2OK);
        EXPECT(fmi2SerializedFMUstateSize(c, s, &size), fmi2OK);
        bytes = (fmi2Byte *)malloc(size);
        EXPECT(fmi2SerializeFMUstate(c, s, bytes, size), fmi2OK);
        a = run(c, 50, i % 4 == 3 ? 0.005 : 0.02, 1.0);
        EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &s2), fmi2OK);
        EXPECT(fmi2SetFMUstate(c, s2), fmi2OK);
        b = run(c, 50, i % 4 == 3 ? 0.005 : 0.02, 1.0);
        if (a != b) { fprintf(stderr, "driver: cycle %d: the state did not round-trip\n", i);
                      failures++; }
        if (i < 4) first[i] = a;
        else if (a != first[i % 4]) {
            fprintf(stderr, "driver: cycle %d differs from cycle %d\n", i, i % 4);
            failures++;
        }
        EXPECT(fmi2FreeFMUstate(c, &s), fmi2OK);
        EXPECT(fmi2FreeFMUstate(c, &s2), fmi2OK);
        free(bytes);
        if (i % 5 == 0) {  /* reset and run again in the same instance */
            EXPECT(fmi2Reset(c), fmi2OK);
            initialise(c, 2, 0, 2);
            run(c, 20, 0.01, 0.0);
        }
        EXPECT(fmi2Terminate(c), fmi2OK);
        fmi2FreeInstance(c);
    }
    return 0;
}

static void abuse_values(fmi2Component c) {
    const fmi2ValueReference bad[] = {10000}, mixed[] = {VR_STRUCTURE_ACCELERATION, 10000},
                             max[] = {0xffffffffu}, nvr[] = {N_VR};
    const fmi2ValueReference real_vr[] = {VR_GROUND_ACCELERATION}, int_vr[] = {VR_INTEGRATOR},
                             bool_vr[] = {VR_FIXED_BASE}, out_vr[] = {VR_STRUCTURE_ACCELERATION},
                             par_vr[] = {VR_EQUIPMENT_MASS}, calc_vr[] = {VR_NATURAL_FREQUENCY_1};
    fmi2Real r[2] = {1.0, 2.0};
    fmi2Integer i[2] = {1, 2};
    fmi2Boolean b[2] = {1, 0};
    fmi2String s[1] = {"x"};
    EXPECT(fmi2GetReal(c, bad, 1, r), fmi2Error);
    EXPECT(fmi2GetReal(c, mixed, 2, r), fmi2Error);
    EXPECT(fmi2GetReal(c, max, 1, r), fmi2Error);
    EXPECT(fmi2GetReal(c, nvr, 1, r), fmi2Error);
    EXPECT(fmi2SetReal(c, bad, 1, r), fmi2Error);
    EXPECT(fmi2SetReal(c, max, 1, r), fmi2Error);
    EXPECT(fmi2GetInteger(c, bad, 1, i), fmi2Error);
    EXPECT(fmi2SetInteger(c, max, 1, i), fmi2Error);
    EXPECT(fmi2GetBoolean(c, nvr, 1, b), fmi2Error);
    EXPECT(fmi2SetBoolean(c, bad, 1, b), fmi2Error);
    EXPECT(fmi2GetString(c, real_vr, 1, s), fmi2Error);
    EXPECT(fmi2GetString(c, max, 1, s), fmi2Error);
    EXPECT(fmi2SetString(c, real_vr, 1, s), fmi2Error);
    EXPECT(fmi2GetInteger(c, real_vr, 1, i), fmi2Error);   /* wrong types */
    EXPECT(fmi2GetReal(c, bool_vr, 1, r), fmi2Error);
    EXPECT(fmi2SetInteger(c, real_vr, 1, i), fmi2Error);
    EXPECT(fmi2SetReal(c, int_vr, 1, r), fmi2Error);
    EXPECT(fmi2SetBoolean(c, par_vr, 1, b), fmi2Error);
    EXPECT(fmi2SetReal(c, out_vr, 1, r), fmi2Error);       /* not settable */
    EXPECT(fmi2SetReal(c, calc_vr, 1, r), fmi2Error);
    EXPECT(fmi2SetReal(c, par_vr, 1, r), fmi2Error);       /* fixed after initialisation */
    EXPECT(fmi2GetReal(c, NULL, 1, r), fmi2Error);         /* null arrays */
    EXPECT(fmi2GetReal(c, real_vr, 1, NULL), fmi2Error);
    EXPECT(fmi2SetReal(c, NULL, 1, r), fmi2Error);
    EXPECT(fmi2SetInteger(c, int_vr, 1, NULL), fmi2Error);
    EXPECT(fmi2GetBoolean(c, NULL, 1, b), fmi2Error);
    EXPECT(fmi2GetString(c, NULL, 1, s), fmi2Error);
    EXPECT(fmi2GetReal(c, NULL, 0, NULL), fmi2OK);         /* nothing asked, nothing done */
    {
        const fmi2Integer one[] = {1}, two[] = {2};
        EXPECT(fmi2SetRealInputDerivatives(c, real_vr, 1, two, r), fmi2Error);
        EXPECT(fmi2SetRealInputDerivatives(c, out_vr, 1, one, r), fmi2Error);
        EXPECT(fmi2SetRealInputDerivatives(c, max, 1, one, r), fmi2Error);
        EXPECT(fmi2SetRealInputDerivatives(c, NULL, 1, one, r), fmi2Error);
        EXPECT(fmi2SetRealInputDerivatives(c, real_vr, 1, NULL, r), fmi2Error);
        EXPECT(fmi2SetRealInputDerivatives(c, real_vr, 1, one, NULL), fmi2Error);
        EXPECT(fmi2GetRealOutputDerivatives(c, out_vr, 1, one, r), fmi2Error);
    }
}

static void abuse_steps(fmi2Component c) {
    const fmi2ValueReference vin[] = {VR_GROUND_ACCELERATION, VR_GROUND_ACCELERATION_SLOPE};
    const double bad_h[] = {0.0, -0.02, NAN, INFINITY, -INFINITY, 1.7e308, 1e-320};
    const double bad_u[][2] = {{NAN, 0.0}, {0.0, NAN}, {INFINITY, 0.0}, {0.0, -INFINITY},
                               {1e308, 0.0}, {-1e308, 1e308}};
    fmi2Real ok[2] = {1.0, 0.0};
    size_t k;
    for (k = 0; k < sizeof bad_h / sizeof bad_h[0]; k++) {
        EXPECT(fmi2SetReal(c, vin, 2, ok), fmi2OK);
        if (k == 6) {  /* a denormal step is usable (its map is finite) */
            fmi2Status st = fmi2DoStep(c, 0.0, bad_h[k], fmi2True);
            if (st != fmi2OK && st != fmi2Discard) { failures++;
                fprintf(stderr, "driver: denormal step returned %d\n", (int)st); }
        } else {
            EXPECT(fmi2DoStep(c, 0.0, bad_h[k], fmi2True), fmi2Discard);
        }
    }
    for (k = 0; k < sizeof bad_u / sizeof bad_u[0]; k++) {
        fmi2FMUstate before = NULL;
        EXPECT(fmi2GetFMUstate(c, &before), fmi2OK);
        EXPECT(fmi2SetReal(c, vin, 2, bad_u[k]), fmi2OK);
        if (fabs(bad_u[k][0]) == 1e308) {  /* finite: overflows or not, by the state */
            fmi2Status st = fmi2DoStep(c, 0.0, 0.02, fmi2True);
            if (st != fmi2OK && st != fmi2Discard) { failures++;
                fprintf(stderr, "driver: a huge input returned %d\n", (int)st); }
        } else {
            EXPECT(fmi2DoStep(c, 0.0, 0.02, fmi2True), fmi2Discard);
        }
        EXPECT(fmi2SetFMUstate(c, before), fmi2OK);
        EXPECT(fmi2FreeFMUstate(c, &before), fmi2OK);
    }
    EXPECT(fmi2SetReal(c, vin, 2, ok), fmi2OK);
    EXPECT(fmi2DoStep(c, 0.0, 0.02, fmi2True), fmi2OK);    /* the instance goes on */
    {
        fmi2Status st;
        fmi2Real t;
        fmi2Boolean done;
        fmi2Integer ival;
        fmi2String sval;
        EXPECT(fmi2GetStatus(c, fmi2DoStepStatus, &st), fmi2Error);
        EXPECT(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t), fmi2OK);
        EXPECT(fmi2GetRealStatus(c, fmi2DoStepStatus, &t), fmi2Error);
        EXPECT(fmi2GetBooleanStatus(c, fmi2Terminated, &done), fmi2OK);
        EXPECT(fmi2GetBooleanStatus(c, fmi2PendingStatus, &done), fmi2Error);
        EXPECT(fmi2GetIntegerStatus(c, fmi2DoStepStatus, &ival), fmi2Error);
        EXPECT(fmi2GetStringStatus(c, fmi2PendingStatus, &sval), fmi2Error);
        EXPECT(fmi2CancelStep(c), fmi2Error);
    }
}

static void abuse_states(fmi2Component c) {
    fmi2FMUstate s = NULL, s2 = NULL;
    size_t size = 0, k;
    fmi2Byte *bytes, *copy;
    EXPECT(fmi2GetFMUstate(c, &s), fmi2OK);
    EXPECT(fmi2SerializedFMUstateSize(c, s, &size), fmi2OK);
    bytes = (fmi2Byte *)malloc(size);
    copy = (fmi2Byte *)malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, s, bytes, size - 1), fmi2Error);  /* buffer too small */
    EXPECT(fmi2SerializeFMUstate(c, s, bytes, size), fmi2OK);
    /* every truncation (heap copies of exactly that length, so a read past the end shows) */
    for (k = 0; k < size; k += k < 64 ? 1 : 37) {
        fmi2Byte *t = (fmi2Byte *)malloc(k ? k : 1);
        memcpy(t, bytes, k);
        EXPECT(fmi2DeSerializeFMUstate(c, t, k, &s2), fmi2Error);
        free(t);
    }
    EXPECT(fmi2DeSerializeFMUstate(c, NULL, size, &s2), fmi2Error);
    {   /* one byte too many */
        fmi2Byte *t = (fmi2Byte *)malloc(size + 1);
        memcpy(t, bytes, size);
        t[size] = 0;
        EXPECT(fmi2DeSerializeFMUstate(c, t, size + 1, &s2), fmi2Error);
        free(t);
    }
    for (k = 0; k < size; k += 1 + k / 16) {  /* one flipped bit anywhere */
        memcpy(copy, bytes, size);
        copy[k] ^= (fmi2Byte)(1 << (k % 8));
        EXPECT(fmi2DeSerializeFMUstate(c, copy, size, &s2), fmi2Error);
    }
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &s2), fmi2OK);
    EXPECT(fmi2SetFMUstate(c, s2), fmi2OK);
    EXPECT(fmi2SetFMUstate(c, NULL), fmi2Error);
    EXPECT(fmi2GetFMUstate(c, NULL), fmi2Error);
    EXPECT(fmi2FreeFMUstate(c, &s), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &s2), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &s2), fmi2OK);  /* freeing NULL is fine */
    free(bytes);
    free(copy);
}

static int abuse(void) {
    fmi2Component c;
    const fmi2ValueReference vin[] = {VR_GROUND_ACCELERATION}, vs[] = {VR_SUBSTEPS},
                             vm[] = {VR_STRUCTURE_MASS};
    const char *unknown[] = {"nonsense"};
    fmi2Real one[] = {1.0};
    /* instantiation refused: no instance, no leak */
    if (fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &CB, 0, 1) ||
        fmi2Instantiate("x", fmi2CoSimulation, NULL, "", &CB, 0, 1) ||
        fmi2Instantiate("", fmi2CoSimulation, MODEL_GUID, "", &CB, 0, 1) ||
        fmi2Instantiate(NULL, fmi2CoSimulation, MODEL_GUID, "", &CB, 0, 1) ||
        fmi2Instantiate("x", fmi2ModelExchange, MODEL_GUID, "", &CB, 0, 1) ||
        fmi2Instantiate("x", fmi2CoSimulation, MODEL_GUID, "", NULL, 0, 1)) {
        fprintf(stderr, "driver: a bad fmi2Instantiate returned an instance\n");
        failures++;
    }
    fmi2FreeInstance(NULL);
    EXPECT(fmi2DoStep(NULL, 0.0, 0.02, 1), fmi2Error);
    EXPECT(fmi2SetReal(NULL, vin, 1, one), fmi2Error);

    c = instantiate("abuse");
    EXPECT(fmi2SetDebugLogging(c, fmi2True, 1, unknown), fmi2Error);
    EXPECT(fmi2SetDebugLogging(c, fmi2True, 0, NULL), fmi2OK);
    /* calls in the wrong states */
    EXPECT(fmi2DoStep(c, 0.0, 0.02, 1), fmi2Error);
    EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
    EXPECT(fmi2Terminate(c), fmi2Error);
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, NAN, fmi2False, 0.0), fmi2Error);
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, 0.02, 1), fmi2Error);
    abuse_states(c);  /* a state of the initialisation mode */
    {   /* bad parameters fail initialisation; the instance stays in initialisation */
        const fmi2Integer big[] = {20000}, huge[] = {2147483647}, zero[] = {0}, fine[] = {1};
        fmi2Real neg[] = {-1.0}, nan_[] = {NAN}, ok[] = {300000.0};
        EXPECT(fmi2SetInteger(c, vs, 1, big), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
        EXPECT(fmi2SetInteger(c, vs, 1, huge), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
        EXPECT(fmi2SetInteger(c, vs, 1, zero), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
        EXPECT(fmi2SetInteger(c, vs, 1, fine), fmi2OK);
        EXPECT(fmi2SetReal(c, vm, 1, neg), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
        EXPECT(fmi2SetReal(c, vm, 1, nan_), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
        EXPECT(fmi2SetReal(c, vm, 1, ok), fmi2OK);
    }
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2Error);
    EXPECT(fmi2EnterInitializationMode(c), fmi2Error);
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2Error);
    run(c, 10, 0.02, 0.0);
    abuse_values(c);
    abuse_steps(c);
    abuse_states(c);
    run(c, 10, 0.02, 0.2);
    EXPECT(fmi2Terminate(c), fmi2OK);
    EXPECT(fmi2DoStep(c, 0.0, 0.02, 1), fmi2Error);
    EXPECT(fmi2Terminate(c), fmi2Error);
    abuse_states(c);  /* a terminated state */
    EXPECT(fmi2Reset(c), fmi2OK);
    initialise(c, 2, 1, 3);
    run(c, 10, 0.02, 0.0);
    /* Model Exchange entry points of the header */
    EXPECT(fmi2SetTime(c, 0.0), fmi2Error);
    EXPECT(fmi2EnterEventMode(c), fmi2Error);
    fmi2FreeInstance(c);
    return 0;
}

int main(int argc, char **argv) {
    if (argc >= 3 && strcmp(argv[1], "cycles") == 0) cycles(atoi(argv[2]));
    else if (argc >= 2 && strcmp(argv[1], "abuse") == 0) abuse();
    else { fprintf(stderr, "usage: %s cycles N | abuse\n", argv[0]); return 2; }
    if (failures) { fprintf(stderr, "driver: %d failures\n", failures); return 1; }
    printf("driver: ok (%lu log messages, %lu errors logged)\n", n_messages, n_errors);
    return 0;
}
