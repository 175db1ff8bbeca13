/* A minimal Windows FMI 2.0 co-simulation master for the native FMU's binaries/win64 DLL, written
 * against the standard's headers only (fmpy's copies). Cross-compiled with x86_64-w64-mingw32-gcc
 * and run under Wine by tests/hosts/test_win64.py; it runs on Windows as it is.
 *
 * usage: win_host <unzipped_fmu_dir> <model_identifier> <guid> <record.csv> <scale> <step>
 *                 <vr_input> <vr_input_slope> <output_vrs> [r:VR=VALUE | i:VR=VALUE | b:VR=0|1 ...]
 *
 *   unzipped_fmu_dir  a Windows path (under Wine: Z:\tmp\...); the DLL loaded is
 *                     <dir>\binaries\win64\<model_identifier>.dll
 *   record.csv        header line, then rows "time,value": a record sampled every <step> seconds
 *                     (only the values are used: row k is the value at t = k * step)
 *   scale             every value is multiplied by it (a_k = scale * value_k)
 *   vr_input, vr_input_slope
 *                     value references of the input and of its slope (first-order hold): over
 *                     step k, [k h, (k+1) h), they are a_k and (a_{k+1} - a_k) / h
 *   output_vrs        comma-separated value references of Real outputs
 *   r: i: b:          Real / Integer / Boolean parameters, set after fmi2SetupExperiment
 *
 * Semantics (those of isofmu.runner.FmuRunner with isofmu.motion.step_inputs(..., "linear")):
 * fmi2Instantiate, fmi2SetupExperiment(0, stop = (N - 1) h), parameters, enter and exit
 * initialization mode, then for k = 0 .. N-2: fmi2SetReal(input, slope), fmi2DoStep(k h, h).
 * N record rows give N - 1 steps. Then fmi2Terminate, fmi2FreeInstance, FreeLibrary.
 *
 * Output (stdout): one line "peak <vr> <max |value|>" per output, the maximum over the outputs
 * after fmi2ExitInitializationMode and after every step, printed with %.17g; then
 * "win_host: <n> steps, <w> warnings, <m> log messages" and "win_host: unloaded cleanly".
 * FMU log messages go to stderr. Exit codes: 0 success; 2 the DLL could not be loaded or lacks a
 * function; 3 an FMI call returned fmi2Discard/Error/Fatal/Pending or fmi2Instantiate returned
 * NULL; 4 usage or I/O error.
 */

#include <windows.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK: return "OK";
    case fmi2Warning: return "Warning";
    case fmi2Discard: return "Discard";
    case fmi2Error: return "Error";
    case fmi2Fatal: return "Fatal";
    case fmi2Pending: return "Pending";
    }
    return "?";
}

static int n_log_messages = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    va_list args;
    n_log_messages++;
    fprintf(stderr, "[LOG %s %s] %s: ", status_name(status), category ? category : "",
            instance ? instance : "");
    va_start(args, message);
    vfprintf(stderr, message ? message : "", args); /* the standard: message is a format string */
    va_end(args);
    fputc('\n', stderr);
    fflush(stderr);
}

static HMODULE dll = NULL;

static void *need(const char *name)
{
    FARPROC f = GetProcAddress(dll, name);
    if (!f) {
        fprintf(stderr, "win_host: the DLL does not export %s\n", name);
        exit(2);
    }
    void *p;
    memcpy(&p, &f, sizeof p); /* function pointer -> void * without a pedantic warning */
    return p;
}

static fmi2Component comp = NULL;
static fmi2FreeInstanceTYPE *p_free = NULL;
static int n_warnings = 0;

static void check(fmi2Status s, const char *what)
{
    if (s == fmi2OK) return;
    if (s == fmi2Warning) {
        n_warnings++;
        fprintf(stderr, "win_host: %s returned fmi2Warning\n", what);
        return;
    }
    fprintf(stderr, "win_host: %s returned fmi2%s\n", what, status_name(s));
    if (s != fmi2Fatal && comp && p_free) p_free(comp); /* allowed after Error, not after Fatal */
    exit(3);
}

/* file:///C:/... URI of a Windows path; everything but unreserved characters, ':' and '/'
 * %-encoded, backslashes turned into slashes */
static char *file_uri(const char *path)
{
    size_t n = strlen(path);
    char *uri = malloc(8 + 3 * n + 1), *o = uri;
    o += sprintf(o, "file:///");
    for (const unsigned char *p = (const unsigned char *)path; *p; p++) {
        if (*p == '\\')
            *o++ = '/';
        else if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') ||
                 (*p >= '0' && *p <= '9') || strchr("-._~/:", *p))
            *o++ = (char)*p;
        else
            o += sprintf(o, "%%%02X", *p);
    }
    *o = '\0';
    return uri;
}

int main(int argc, char **argv)
{
    if (argc < 10) {
        fprintf(stderr, "usage: %s <unzipped_fmu_dir> <model_identifier> <guid> <record.csv> "
                        "<scale> <step> <vr_input> <vr_input_slope> <output_vrs> "
                        "[r:VR=V i:VR=V b:VR=0|1 ...]\n", argv[0]);
        return 4;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    const double scale = strtod(argv[5], NULL), h = strtod(argv[6], NULL);
    const fmi2ValueReference vin[2] = {(fmi2ValueReference)strtoul(argv[7], NULL, 10),
                                       (fmi2ValueReference)strtoul(argv[8], NULL, 10)};
    if (!(h > 0.0) || !isfinite(scale)) {
        fprintf(stderr, "win_host: bad scale %s or step %s\n", argv[5], argv[6]);
        return 4;
    }

    /* outputs */
    size_t n_out = 0;
    fmi2ValueReference vout[1024];
    for (char *tok = strtok(argv[9], ","); tok; tok = strtok(NULL, ",")) {
        if (n_out == 1024) { fprintf(stderr, "win_host: too many outputs\n"); return 4; }
        vout[n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    }
    if (n_out == 0) { fprintf(stderr, "win_host: no outputs\n"); return 4; }

    /* the record */
    FILE *fin = fopen(argv[4], "r");
    if (!fin) { perror(argv[4]); return 4; }
    size_t cap = 4096, n_in = 0;
    double *a = malloc(cap * sizeof *a);
    char line[512];
    if (!fgets(line, sizeof line, fin)) { fprintf(stderr, "win_host: empty %s\n", argv[4]); return 4; }
    while (fgets(line, sizeof line, fin)) {
        double t, u;
        if (sscanf(line, "%lf,%lf", &t, &u) != 2) continue;
        if (n_in == cap) {
            cap *= 2;
            a = realloc(a, cap * sizeof *a);
        }
        a[n_in++] = u * scale;
    }
    fclose(fin);
    if (n_in < 2) { fprintf(stderr, "win_host: need at least 2 record rows\n"); return 4; }

    /* load the DLL */
    char path[MAX_PATH];
    snprintf(path, sizeof path, "%s\\binaries\\win64\\%s.dll", dir, id);
    dll = LoadLibraryA(path);
    if (!dll) {
        fprintf(stderr, "win_host: cannot load %s: error %lu\n", path, (unsigned long)GetLastError());
        return 2;
    }
    fmi2GetTypesPlatformTYPE *p_platform = need("fmi2GetTypesPlatform");
    fmi2GetVersionTYPE *p_version = need("fmi2GetVersion");
    fmi2InstantiateTYPE *p_inst = need("fmi2Instantiate");
    p_free = need("fmi2FreeInstance");
    fmi2SetupExperimentTYPE *p_setup = need("fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *p_enter = need("fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *p_exit = need("fmi2ExitInitializationMode");
    fmi2TerminateTYPE *p_term = need("fmi2Terminate");
    fmi2SetRealTYPE *p_set_real = need("fmi2SetReal");
    fmi2SetIntegerTYPE *p_set_int = need("fmi2SetInteger");
    fmi2SetBooleanTYPE *p_set_bool = need("fmi2SetBoolean");
    fmi2GetRealTYPE *p_get_real = need("fmi2GetReal");
    fmi2DoStepTYPE *p_step = need("fmi2DoStep");

    if (strcmp(p_version(), "2.0") != 0 || strcmp(p_platform(), fmi2TypesPlatform) != 0) {
        fprintf(stderr, "win_host: FMU reports version %s, platform %s\n", p_version(),
                p_platform());
        return 2;
    }

    /* instantiate */
    char res[MAX_PATH + 16];
    snprintf(res, sizeof res, "%s\\resources", dir);
    char *uri = file_uri(res);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    comp = p_inst("win_host", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
    free(uri);
    if (!comp) {
        fprintf(stderr, "win_host: fmi2Instantiate returned NULL\n");
        return 3;
    }

    const size_t n_steps = n_in - 1;
    check(p_setup(comp, fmi2False, 0.0, 0.0, fmi2True, 0.0 + n_steps * h), "fmi2SetupExperiment");

    /* parameters */
    for (int k = 10; k < argc; k++) {
        char type;
        unsigned long vr;
        char value[128];
        if (sscanf(argv[k], "%c:%lu=%127s", &type, &vr, value) != 3) {
            fprintf(stderr, "win_host: bad parameter %s\n", argv[k]);
            p_free(comp);
            return 4;
        }
        fmi2ValueReference r = (fmi2ValueReference)vr;
        if (type == 'r') {
            fmi2Real v = strtod(value, NULL);
            check(p_set_real(comp, &r, 1, &v), argv[k]);
        } else if (type == 'i') {
            fmi2Integer v = (fmi2Integer)strtol(value, NULL, 10);
            check(p_set_int(comp, &r, 1, &v), argv[k]);
        } else if (type == 'b') {
            fmi2Boolean v = strcmp(value, "0") != 0 && strcmp(value, "false") != 0;
            check(p_set_bool(comp, &r, 1, &v), argv[k]);
        } else {
            fprintf(stderr, "win_host: bad parameter type in %s\n", argv[k]);
            p_free(comp);
            return 4;
        }
    }

    check(p_enter(comp), "fmi2EnterInitializationMode");
    check(p_exit(comp), "fmi2ExitInitializationMode");

    double *y = malloc(n_out * sizeof *y), *peak = calloc(n_out, sizeof *peak);
    check(p_get_real(comp, vout, n_out, y), "fmi2GetReal");
    for (size_t j = 0; j < n_out; j++) peak[j] = fabs(y[j]);
    for (size_t k = 0; k < n_steps; k++) {
        const fmi2Real u[2] = {a[k], (a[k + 1] - a[k]) / h};
        check(p_set_real(comp, vin, 2, u), "fmi2SetReal(input, slope)");
        check(p_step(comp, 0.0 + k * h, h, fmi2True), "fmi2DoStep");
        check(p_get_real(comp, vout, n_out, y), "fmi2GetReal");
        for (size_t j = 0; j < n_out; j++)
            if (fabs(y[j]) > peak[j] || isnan(y[j])) peak[j] = fabs(y[j]);
    }

    check(p_term(comp), "fmi2Terminate");
    p_free(comp);
    comp = NULL;
    for (size_t j = 0; j < n_out; j++) printf("peak %u %.17g\n", (unsigned)vout[j], peak[j]);
    printf("win_host: %zu steps, %d warnings, %d log messages\n", n_steps, n_warnings,
           n_log_messages);
    fflush(stdout);
    if (!FreeLibrary(dll)) {
        fprintf(stderr, "win_host: FreeLibrary failed: error %lu\n", (unsigned long)GetLastError());
        return 2;
    }
    printf("win_host: unloaded cleanly\n");
    fflush(stdout);
    free(peak);
    free(y);
    free(a);
    return 0;
}
