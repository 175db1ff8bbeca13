/* A minimal FMI 2.0 co-simulation master, written against the standard's headers only (the copies
 * shipped with fmpy: fmi2FunctionTypes.h, fmi2TypesPlatform.h). It is a host we did not write for
 * the FMU: no pythonfmu, no fmpy, no Python at all on its side.
 *
 * usage: host <unzipped_fmu_dir> <model_identifier> <guid> <input.csv> <output.csv> <step>
 *             <input_vr> <output_vrs> [r:VR=VALUE | i:VR=VALUE | b:VR=0|1 ...]
 *
 *   input.csv    header line, then rows "time,value" (the input value at each time; the rows are
 *                equally spaced by <step>; only the first row's time is used, as the start time)
 *   output_vrs   comma-separated value references of the Real outputs to record
 *   r: i: b:     Real / Integer / Boolean start values, set by value reference after
 *                fmi2Instantiate (before fmi2SetupExperiment)
 *
 * Semantics (those of fmpy.simulate_fmu): the input of row n is set at t_n = t_0 + n h (during
 * initialization mode for row 0) and held over fmi2DoStep(t_n, h); a CSV row "time,outputs..." is
 * written at t_0 after fmi2ExitInitializationMode and after every step, so N input rows give
 * N - 1 steps and N output rows. Then fmi2Terminate, fmi2FreeInstance, dlclose.
 *
 * Messages from the FMU's logger callback go to stderr as "[LOG status category] instance: msg".
 * Exit codes: 0 success (stdout ends with "host: unloaded cleanly"); 2 the binary could not be
 * loaded or lacks a function; 3 an FMI call returned fmi2Discard/Error/Fatal/Pending or
 * fmi2Instantiate returned NULL; 4 usage or I/O error.
 *
 * The FMU's binary (pythonfmu's wrapper) embeds CPython without linking libpython: run this host
 * with LD_PRELOAD=<libpython3.x.so.1.0> and PYTHONHOME=<that Python's prefix> (see
 * tests/test_other_hosts.py).
 */

#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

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

static void *dl_handle = NULL;

static void *need(const char *name)
{
    void *f = dlsym(dl_handle, name);
    if (!f) {
        fprintf(stderr, "host: the FMU binary does not export %s\n", name);
        exit(2);
    }
    return f;
}

static fmi2Component comp = NULL;
static fmi2FreeInstanceTYPE *p_free = NULL;
static int n_warnings = 0;

static void check(fmi2Status s, const char *what)
{
    if (s == fmi2OK) return;
    if (s == fmi2Warning) {
        n_warnings++;
        fprintf(stderr, "host: %s returned fmi2Warning\n", what);
        return;
    }
    fprintf(stderr, "host: %s returned fmi2%s\n", what, status_name(s));
    if (s != fmi2Fatal && comp && p_free) p_free(comp); /* allowed after Error, not after Fatal */
    exit(3);
}

/* file:// URI of an absolute path; everything but unreserved characters and '/' %-encoded */
static char *file_uri(const char *path)
{
    size_t n = strlen(path);
    char *uri = malloc(8 + 3 * n + 1), *o = uri;
    o += sprintf(o, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p; p++) {
        if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p))
            *o++ = (char)*p;
        else
            o += sprintf(o, "%%%02X", *p);
    }
    *o = '\0';
    return uri;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 9) {
        fprintf(stderr, "usage: %s <unzipped_fmu_dir> <model_identifier> <guid> <input.csv> "
                        "<output.csv> <step> <input_vr> <output_vrs> [r:VR=V i:VR=V b:VR=0|1 ...]\n",
                argv[0]);
        return 4;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    const double h = strtod(argv[6], NULL);
    const fmi2ValueReference vin = (fmi2ValueReference)strtoul(argv[7], NULL, 10);

    /* outputs */
    size_t n_out = 0;
    fmi2ValueReference vout[1024];
    for (char *tok = strtok(argv[8], ","); tok; tok = strtok(NULL, ",")) {
        if (n_out == 1024) { fprintf(stderr, "host: too many outputs\n"); return 4; }
        vout[n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    }

    /* input CSV */
    FILE *fin = fopen(argv[4], "r");
    if (!fin) { perror(argv[4]); return 4; }
    size_t cap = 4096, n_in = 0;
    double *tin = malloc(cap * sizeof *tin), *uin = malloc(cap * sizeof *uin);
    char line[512];
    if (!fgets(line, sizeof line, fin)) { fprintf(stderr, "host: empty %s\n", argv[4]); return 4; }
    while (fgets(line, sizeof line, fin)) {
        double t, u;
        if (sscanf(line, "%lf,%lf", &t, &u) != 2) continue;
        if (n_in == cap) {
            cap *= 2;
            tin = realloc(tin, cap * sizeof *tin);
            uin = realloc(uin, cap * sizeof *uin);
        }
        tin[n_in] = t;
        uin[n_in++] = u;
    }
    fclose(fin);
    if (n_in < 2) { fprintf(stderr, "host: need at least 2 input rows\n"); return 4; }

    /* load the binary */
    char so[PATH_MAX];
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", dir, id);
    dl_handle = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!dl_handle) {
        fprintf(stderr, "host: cannot load %s: %s\n", so, dlerror());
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
        fprintf(stderr, "host: FMU reports version %s, platform %s\n", p_version(), p_platform());
        return 2;
    }

    /* instantiate */
    char res[PATH_MAX + 16], abs_dir[PATH_MAX];
    if (!realpath(dir, abs_dir)) { perror(dir); return 4; }
    snprintf(res, sizeof res, "%s/resources", abs_dir);
    char *uri = file_uri(res);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    comp = p_inst("c_host", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
    if (!comp) {
        fprintf(stderr, "host: fmi2Instantiate returned NULL\n");
        return 3;
    }
    free(uri);

    /* parameters */
    for (int k = 9; k < argc; k++) {
        char type;
        unsigned long vr;
        char value[128];
        if (sscanf(argv[k], "%c:%lu=%127s", &type, &vr, value) != 3) {
            fprintf(stderr, "host: bad parameter %s\n", argv[k]);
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
            fprintf(stderr, "host: bad parameter type in %s\n", argv[k]);
            p_free(comp);
            return 4;
        }
    }

    FILE *fout = fopen(argv[5], "w");
    if (!fout) { perror(argv[5]); p_free(comp); return 4; }
    fprintf(fout, "time");
    for (size_t j = 0; j < n_out; j++) fprintf(fout, ",%u", vout[j]);
    fputc('\n', fout);
    double *y = malloc(n_out * sizeof *y);

    const double t0 = tin[0];
    check(p_setup(comp, fmi2False, 0.0, t0, fmi2True, t0 + (n_in - 1) * h), "fmi2SetupExperiment");
    check(p_enter(comp), "fmi2EnterInitializationMode");
    check(p_set_real(comp, &vin, 1, &uin[0]), "fmi2SetReal(input) in initialization mode");
    check(p_exit(comp), "fmi2ExitInitializationMode");

    double t_start = now();
    check(p_get_real(comp, vout, n_out, y), "fmi2GetReal");
    fprintf(fout, "%.17g", t0);
    for (size_t j = 0; j < n_out; j++) fprintf(fout, ",%.17g", y[j]);
    fputc('\n', fout);
    for (size_t n = 0; n + 1 < n_in; n++) {
        const double t = t0 + n * h;
        check(p_set_real(comp, &vin, 1, &uin[n]), "fmi2SetReal(input)");
        check(p_step(comp, t, h, fmi2True), "fmi2DoStep");
        check(p_get_real(comp, vout, n_out, y), "fmi2GetReal");
        fprintf(fout, "%.17g", t0 + (n + 1) * h);
        for (size_t j = 0; j < n_out; j++) fprintf(fout, ",%.17g", y[j]);
        fputc('\n', fout);
    }
    double t_steps = now() - t_start;
    fclose(fout);

    check(p_term(comp), "fmi2Terminate");
    p_free(comp);
    comp = NULL;
    printf("host: %zu steps in %.3f s, %d warnings, %d log messages\n", n_in - 1, t_steps,
           n_warnings, n_log_messages);
    fflush(stdout);
    if (dlclose(dl_handle) != 0) {
        fprintf(stderr, "host: dlclose failed: %s\n", dlerror());
        return 2;
    }
    printf("host: unloaded cleanly\n");
    fflush(stdout);
    free(y);
    free(tin);
    free(uin);
    return 0;
}
