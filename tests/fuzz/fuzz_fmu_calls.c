/*
 * libFuzzer target: sequences of FMI 2.0 calls on the native FMU, as a hostile master makes
 * them: every byte pair an operation and its arguments (any state, any value reference, NaN,
 * infinities, extremes, FMU states taken, restored, serialized, corrupted, round-tripped; up
 * to 48 operations an input). Checked: no crash, no sanitizer report, no hang (libFuzzer's
 * -timeout), every fmi2OK step leaves finite outputs, a status is one of FMI's, and the
 * state machine never lets a step run in a state other than "step".
 */
#include "fmi2Functions.c"  /* the instance's state, to check the state machine */

#include "fuzz_fmi.h"


static void status_ok(fmi2Status s) {
    if ((unsigned)s > fmi2Pending) fuzz_fail("a status that is not FMI's");
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Bytes b = {data, size, 0};
    fmi2Component c;
    fmi2FMUstate saved = NULL;
    double t = 0.0;
    int op;
    c = fmi2Instantiate("fuzz", fmi2CoSimulation, MODEL_GUID, "", &CALLBACKS, fmi2False,
                        (take_byte(&b) & 1) ? fmi2True : fmi2False);
    if (!c) fuzz_fail("fmi2Instantiate");
    for (op = 0; op < 48 && !exhausted(&b); op++) {
        unsigned code = take_byte(&b) % 17;
        fmi2ValueReference vr = (fmi2ValueReference)(take_byte(&b) % (N_VR + 2));
        switch (code) {
        case 0: {
            double start = take_double(&b);
            status_ok(fmi2SetupExperiment(c, fmi2False, 0.0, start, fmi2False, 0.0));
            t = start;
            break;
        }
        case 1: status_ok(fmi2EnterInitializationMode(c)); break;
        case 2: status_ok(fmi2ExitInitializationMode(c)); break;
        case 3: case 4: case 5: {  /* steps: the most common call */
            double h = code == 5 ? take_double(&b) : 0.02;
            unsigned before = ((Instance *)c)->base.state;
            fmi2Status s = fmi2DoStep(c, t, h, fmi2True);
            status_ok(s);
            if (s == fmi2OK) {
                if (before != S_STEP_COMPLETE) fuzz_fail("a step outside the step state");
                outputs_finite(c);
                t += h;
            }
            break;
        }
        case 6: status_ok(fmi2Terminate(c)); break;
        case 7: status_ok(fmi2Reset(c)); t = 0.0; break;
        case 8: case 9: {
            fmi2Real value = take_double(&b);
            if (code == 9) vr = (fmi2ValueReference)(take_byte(&b) & 1);  /* the inputs */
            status_ok(fmi2SetReal(c, &vr, 1, &value));
            break;
        }
        case 10: {
            fmi2Integer value = take_int(&b);
            status_ok((take_byte(&b) & 1) ? fmi2SetBoolean(c, &vr, 1, &value)
                                          : fmi2SetInteger(c, &vr, 1, &value));
            break;
        }
        case 11: {
            fmi2Real value[1];
            fmi2Integer ivalue[1];
            status_ok(fmi2GetReal(c, &vr, 1, value));
            status_ok(fmi2GetInteger(c, &vr, 1, ivalue));
            status_ok(fmi2GetBoolean(c, &vr, 1, ivalue));
            break;
        }
        case 12:  /* take a state (or overwrite the one taken) */
            status_ok(fmi2GetFMUstate(c, &saved));
            break;
        case 13:
            if (saved) status_ok(fmi2SetFMUstate(c, saved));
            break;
        case 14:
            if (saved) {  /* serialize, corrupt one byte (or none), deserialize, restore */
                size_t n = 0;
                fmi2Byte *bytes;
                fmi2FMUstate again = NULL;
                unsigned at = take_byte(&b), flip = take_byte(&b) & 0x0f;
                status_ok(fmi2SerializedFMUstateSize(c, saved, &n));
                bytes = (fmi2Byte *)malloc(n ? n : 1);
                if (!bytes) break;
                if (fmi2SerializeFMUstate(c, saved, bytes, n) == fmi2OK && n) {
                    bytes[at % n] = (fmi2Byte)(bytes[at % n] ^ flip);
                    if (fmi2DeSerializeFMUstate(c, bytes, n, &again) == fmi2OK) {
                        status_ok(fmi2SetFMUstate(c, again));
                        fmi2FreeFMUstate(c, &again);
                    }
                }
                free(bytes);
            }
            break;
        case 15: {
            fmi2Integer order = take_int(&b);
            fmi2Real value = take_double(&b);
            status_ok(fmi2SetRealInputDerivatives(c, &vr, 1, &order, &value));
            break;
        }
        default: {
            fmi2Real last;
            fmi2Boolean done;
            const fmi2String cats[] = {"logStatusError", "logAll", "nonsense"};
            status_ok(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &last));
            status_ok(fmi2GetBooleanStatus(c, fmi2Terminated, &done));
            status_ok(fmi2SetDebugLogging(c, take_byte(&b) & 1, take_byte(&b) % 4, cats));
            break;
        }
        }
    }
    if (saved) fmi2FreeFMUstate(c, &saved);
    fmi2FreeInstance(c);
    return 0;
}
