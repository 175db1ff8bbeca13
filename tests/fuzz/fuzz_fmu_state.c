/*
 * libFuzzer target: the native FMU's FMU-state deserializer (fmi2DeSerializeFMUstate, then
 * fmi2SetFMUstate and a few steps). The first byte chooses: bit 0, make the header and the
 * checksum of the rest valid (so the fuzzer reaches the values behind them: NaN outputs, a
 * parameter set no initialisation would take, an FMI state of another kind); bit 1, logging
 * on (every message formatted). Checked: no crash, no sanitizer report, and every step the
 * FMU takes (fmi2OK) leaves finite outputs. Seeds: real states (tests/fuzz/test_fuzz.py).
 */
#include "fmi2Functions.c"  /* its statics: the Snapshot layout and its checksum */

#include "fuzz_fmi.h"


int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fmi2Component c;
    fmi2FMUstate state = NULL;
    Snapshot s;
    unsigned mode;
    int k;
    if (size < 1) return 0;
    mode = data[0];
    data++;
    size--;
    c = fmi2Instantiate("fuzz", fmi2CoSimulation, MODEL_GUID, "", &CALLBACKS, fmi2False,
                        (mode & 2) ? fmi2True : fmi2False);
    if (!c) fuzz_fail("fmi2Instantiate");
    if (mode & 1) {  /* (a shorter input: the rest zeros) */
        memset(&s, 0, sizeof s);
        memcpy(&s, data, size < sizeof s ? size : sizeof s);
        s.magic = STATE_MAGIC;
        s.version = STATE_VERSION;
        s.size = sizeof s;
        s.checksum = checksum(&s);
        data = (const uint8_t *)&s;
        size = sizeof s;
    }
    if (fmi2DeSerializeFMUstate(c, (const fmi2Byte *)data, size, &state) == fmi2OK) {
        if (fmi2SetFMUstate(c, state) == fmi2OK) {
            fmi2ValueReference in = VR_GROUND_ACCELERATION;
            double t = ((Instance *)c)->base.time;
            for (k = 0; k < 3; k++) {
                fmi2Real u = k == 1 ? -2.5 : 1.0;
                fmi2SetReal(c, &in, 1, &u);
                if (fmi2DoStep(c, t, 0.02, fmi2True) == fmi2OK) {
                    outputs_finite(c);
                    t += 0.02;
                }
            }
        }
        fmi2FreeFMUstate(c, &state);
    }
    fmi2FreeInstance(c);
    return 0;
}
