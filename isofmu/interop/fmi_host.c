/* isofmu's one C host of FMUs: a plain C99 FMI 2.0 co-simulation master written against the
 * standard's headers only (the copies shipped with fmpy), with no Python of its own. It talks to
 * any FMU through FMI alone. Three subcommands share one run (load, instantiate, parameters,
 * set up, initialise, the step loop, terminate, free, unload):
 *
 *   fmi_host smoke  <dir> <model_identifier> <guid> <start_time> <stop_time> <step> [PARAM...]
 *       isofmu check's smoke run (isofmu.interop.check): steps of <step> from the start time
 *       to the stop time (the last one shortened to end there), no input or output; every
 *       call is one stdout line "call <name>: <status>" (the steps one line for all of them),
 *       the FMU's logging off.
 *   fmi_host csv    <dir> <model_identifier> <guid> <input.csv> <output.csv> <step> <input_vr>
 *                   <output_vrs> [PARAM...]
 *       fmpy.simulate_fmu's semantics (tests/hosts/test_other_hosts.py): input.csv is a header
 *       line, then rows "time,value" equally spaced by <step> (the first row's time is the start
 *       time t_0); the value of row n is set at t_n = t_0 + n h (row 0 in initialization mode)
 *       and held over fmi2DoStep(t_n, h). output.csv gets a header "time,<vr>..." and a row
 *       "time,outputs..." after initialization and after every step: N rows in, N - 1 steps,
 *       N rows out.
 *   fmi_host record <dir> <model_identifier> <guid> <record.csv> <scale> <step> <vr_input>
 *                   <vr_input_slope> <output_vrs> [PARAM...]
 *       isofmu.engine.runner.FmuRunner's semantics with the first-order hold
 *       (tests/hosts/test_win64.py): the record's values times <scale> are a_k at t = k h; over
 *       step k the input is a_k and its slope (a_{k+1} - a_k) / h. Prints "peak <vr> <max |y|>"
 *       (%.17g) for every output, over initialization and every step.
 *
 *   <dir>        the unzipped FMU; the binary is <dir>/binaries/<platform>/<id><suffix>
 *                (FMI 2.0: linux64 .so, win64 .dll, darwin64 .dylib; FMI 3.0: x86_64-linux,
 *                x86_64-windows, aarch64-darwin, ...) and resources/ its resources
 *   <output_vrs> comma-separated value references of Real outputs
 *   PARAM        r:VR=VALUE, i:VR=VALUE or b:VR=0|1: Real, Integer or Boolean start values, set
 *                after fmi2Instantiate (before fmi2SetupExperiment)
 *
 * stdout: the trace (smoke), the results, then "host: <n> steps in <t> s, <w> warnings, <m> log
 * messages" and, once the binary is unloaded, "host: unloaded cleanly". stderr: the FMU's log
 * messages "[LOG <status> <category>] <instance>: <message>" and one line "host: ..." for each
 * problem (in the trace, a call's status is its "call" line instead).
 *
 * Exit codes: 0 every call returned OK; 1 a call returned a Warning (the run goes on);
 * 2 the binary cannot be loaded or unloaded, lacks a function or reports another FMI version or
 * types platform; 3 a call returned Discard/Error/Fatal/Pending (fmi2Discard from fmi2DoStep
 * with fmi2Terminated true is the FMU ending the run: not an error), an instantiate function
 * returned NULL, or a Model Exchange FMU broke the event rules (an event iteration that does
 * not end, a nextEventTime not after the current time) (the run stops; the instance is freed
 * unless the status was Fatal); 4 usage or I/O error.
 *
 * A pythonfmu FMU's binary embeds CPython without linking libpython: run this host with
 * LD_PRELOAD=<libpython3.x.so.1.0> and PYTHONHOME=<that Python's prefix> for it.
 *
 * Options (anywhere after the subcommand):
 *   --face=fmi2cs|fmi2me|fmi3cs|fmi3me  the FMI version and interface (default fmi2cs)
 *   --nx=N --nz=N  FMI 2.0 Model Exchange: the numbers of continuous states and event
 *                  indicators (the model description's; FMI 3.0 asks the FMU)
 *
 * The run calls the FMU through a Face (the calls of one FMI version and interface). The Model
 * Exchange Faces integrate with explicit Euler on the step grid inside step(): one Euler step
 * per grid step, cut at a time event; a state event is a sign change of an event indicator
 * over a step (FMI 2.0 sec. 3.1, FMI 3.0 sec. 3.1: z > 0 vs z <= 0), found at the step's end
 * (not located); every event (also CompletedIntegratorStep's enterEventMode) goes through
 * Event Mode and the NewDiscreteStates/UpdateDiscreteStates iteration until no update is
 * needed, the states read back when valuesOfContinuousStatesChanged (FMI 2.0 fig. 6, FMI 3.0
 * fig. 39). terminateSimulation ends the run early (reported, not an error).
 */

#ifndef _WIN32
#define _XOPEN_SOURCE 700 /* realpath, clock_gettime */
#endif

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

/* FMI 3.0's <arch>: binaries/<arch>-<sys> (FMI 3.0 sec. 2.5.1.1) */
#if defined(__x86_64__) || defined(_M_X64)
#define ARCH3 "x86_64"
#elif defined(__aarch64__) || defined(_M_ARM64)
#define ARCH3 "aarch64"
#elif defined(__i386__) || defined(_M_IX86)
#define ARCH3 "x86"
#else
#define ARCH3 "unknown"
#endif

/* -- the platform shim -------------------------------------------------------------------- */

#ifdef _WIN32
#include <windows.h>
#define PLATFORM (sizeof(void *) == 8 ? "win64" : "win32")
#define PLATFORM3 ARCH3 "-windows"
#define LIB_SUFFIX ".dll"
#define SEP "\\"
#define URI_KEEP "-._~/:" /* the drive's colon stays: file:///C:/... */

static void *lib_open(const char *path) { return (void *)LoadLibraryA(path); }

static void *lib_symbol(void *lib, const char *name)
{
    FARPROC f = GetProcAddress((HMODULE)lib, name);
    void *p;
    memcpy(&p, &f, sizeof p); /* function pointer -> void * without a pedantic warning */
    return p;
}

static int lib_close(void *lib) { return FreeLibrary((HMODULE)lib) ? 0 : -1; }

static const char *lib_error(void)
{
    static char text[32];
    snprintf(text, sizeof text, "error %lu", (unsigned long)GetLastError());
    return text;
}

static int absolute_path(const char *path, char *out, size_t size)
{
    DWORD n = GetFullPathNameA(path, (DWORD)size, out, NULL);
    return n > 0 && n < size ? 0 : -1;
}

static double now(void)
{
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
}
#else
#include <dlfcn.h>
#include <limits.h>
#include <time.h>
#ifdef __APPLE__
#define PLATFORM "darwin64"
#define PLATFORM3 ARCH3 "-darwin"
#define LIB_SUFFIX ".dylib"
#else
#define PLATFORM (sizeof(void *) == 8 ? "linux64" : "linux32")
#define PLATFORM3 ARCH3 "-linux"
#define LIB_SUFFIX ".so"
#endif
#define SEP "/"
#define URI_KEEP "-._~/"

static void *lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static int lib_close(void *lib) { return dlclose(lib); }
static const char *lib_error(void)
{
    const char *e = dlerror();
    return e ? e : "no reason given";
}

static int absolute_path(const char *path, char *out, size_t size)
{
    char full[PATH_MAX];
    if (!realpath(path, full)) return -1;
    return snprintf(out, size, "%s", full) < (int)size ? 0 : -1;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
#endif

#define PATH_SIZE 4096

static void fail(int code, const char *format, ...);

/* a path of at most PATH_SIZE - 1 characters, printed into out */
static void path_of(char *out, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    const int n = vsnprintf(out, PATH_SIZE, format, args);
    va_end(args);
    if (n < 0 || n >= PATH_SIZE) fail(4, "a path is too long: %s...", out);
}

/* -- messages and the state of the run ---------------------------------------------------- */

/* a start value from the command line: r:VR=VALUE, i:VR=VALUE or b:VR=0|1 */
typedef struct {
    char type; /* 'r', 'i' or 'b' */
    unsigned vr;
    double real;
    long integer; /* Integer and Boolean */
    const char *text;
} Param;

/* what a Face does, the same for every FMI version and interface */
typedef struct Face {
    const char *prefix;    /* "fmi2": the names of its calls and statuses */
    const char *step_call; /* what step() calls, for the trace's one line for all steps */
    const char *platform;  /* binaries/<platform> */
    int resource_uri;      /* resources as a file:// URI (FMI 2.0), else a path ending in SEP */
    /* find the functions (values: the get/set ones too) and check the version; exits 2 */
    void (*load)(void *lib, int values);
    void (*instantiate)(const char *name, const char *guid, const char *resources,
                        int logging_on);
    void (*setup)(double t0, double t_stop);
    void (*enter_init)(void);
    void (*exit_init)(void);
    void (*set_parameter)(const Param *p);
    void (*set_real)(const unsigned *vr, size_t n, const double *v, const char *what);
    void (*get_real)(const unsigned *vr, size_t n, double *v);
    void (*step)(double t, double h);
    void (*terminate)(void);
    void (*free_instance)(void);
} Face;

static struct {
    const Face *face;
    int trace;          /* every call's status on stdout (smoke) */
    int live;           /* an instance that may be freed */
    long step, n_steps; /* the step under way, 1-based (0: outside the loop) */
    int n_warnings, n_log_messages;
    int stopped;        /* the FMU asked to end the simulation (terminateSimulation) */
    double t_stopped;
    long n_events;      /* Model Exchange: event iterations after initialization */
    size_t nx, nz;      /* Model Exchange: continuous states and event indicators */
    double t0;          /* the start time */
} host;

/* the statuses' names without the prefix (fmi2Status and fmi3Status share the values) */
static const char *status_name(int s)
{
    static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return s >= 0 && s < (int)(sizeof names / sizeof *names) ? names[s] : "?";
}

static void say(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vprintf(format, args);
    va_end(args);
    putchar('\n');
    fflush(stdout); /* the last line tells where a crashing FMU stopped the host */
}

static void quit(int code)
{
    if (host.live) host.face->free_instance();
    exit(code);
}

/* one line "host: ..." on stderr, then exit with code */
static void fail(int code, const char *format, ...)
{
    va_list args;
    fputs("host: ", stderr);
    va_start(args, format);
    vfprintf(stderr, format, args);
    va_end(args);
    fputc('\n', stderr);
    quit(code);
}

static void *xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) fail(4, "out of memory");
    return p;
}

/* what a call returned: its trace line, else one line on stderr */
static void tell(const char *call, const char *outcome)
{
    if (host.trace)
        say("call %s: %s", call, outcome);
    else
        fprintf(stderr, "host: %s returned %s\n", call, outcome);
}

/* one FMI call's status: traced outside the step loop, counted if a warning, exit 3 if worse */
static void check(int s, const char *call)
{
    char what[256], status[32];
    if (host.step)
        snprintf(what, sizeof what, "%s (step %ld of %ld)", call, host.step, host.n_steps);
    else
        snprintf(what, sizeof what, "%s", call);
    snprintf(status, sizeof status, "%s%s", host.face->prefix, status_name(s));
    if (s == fmi2OK) {
        if (host.trace && !host.step) tell(what, status);
        return;
    }
    tell(what, status);
    if (s == fmi2Warning) {
        host.n_warnings++;
        return;
    }
    if (s == fmi2Fatal) host.live = 0; /* fmi2FreeInstance is allowed after Error, not Fatal */
    quit(3);
}

/* the FMU's log messages (message is a printf format, the standard says) */
static void log_message(const char *status, const char *category, const char *instance,
                        const char *format, va_list args)
{
    host.n_log_messages++;
    fprintf(stderr, "[LOG %s %s] %s: ", status, category ? category : "",
            instance ? instance : "");
    vfprintf(stderr, format ? format : "", args);
    fputc('\n', stderr);
    fflush(stderr);
}

/* file:// URI of an absolute path; everything but unreserved characters and URI_KEEP
 * %-encoded, the separators turned into slashes */
static char *file_uri(const char *path)
{
    char *uri = xcalloc(9 + 3 * strlen(path), 1), *o = uri;
    o += sprintf(o, path[0] == '/' ? "file://" : "file:///");
    for (const unsigned char *p = (const unsigned char *)path; *p; p++) {
        if (*p == SEP[0])
            *o++ = '/';
        else if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') ||
                 (*p >= '0' && *p <= '9') || strchr(URI_KEEP, *p))
            *o++ = (char)*p;
        else
            o += sprintf(o, "%%%02X", *p);
    }
    *o = '\0';
    return uri;
}

/* -- the FMI 2.0 Faces: co-simulation and Model Exchange -------------------------------- */

static struct {
    void *lib;
    fmi2Component c;
    fmi2GetTypesPlatformTYPE *GetTypesPlatform;
    fmi2GetVersionTYPE *GetVersion;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2DoStepTYPE *DoStep;
    fmi2GetBooleanStatusTYPE *GetBooleanStatus; /* optional: a discarded step's reason */
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2TerminateTYPE *Terminate;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2GetRealTYPE *GetReal;
    /* Model Exchange */
    fmi2EnterEventModeTYPE *EnterEventMode;
    fmi2NewDiscreteStatesTYPE *NewDiscreteStates;
    fmi2EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi2CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi2SetTimeTYPE *SetTime;
    fmi2SetContinuousStatesTYPE *SetContinuousStates;
    fmi2GetDerivativesTYPE *GetDerivatives;
    fmi2GetEventIndicatorsTYPE *GetEventIndicators;
    fmi2GetContinuousStatesTYPE *GetContinuousStates;
    fmi2Type type;
} f2;

/* *function = the binary's function name (copied: ISO C has no void * -> function pointer) */
static void need_in(void *lib, const char *name, void *function)
{
    void *f = lib_symbol(lib, name);
    if (!f) fail(2, "the FMU binary does not export %s", name);
    memcpy(function, &f, sizeof f);
}

/* f2.<name> = fmi2<name> of the binary */
#define NEED(name) need_in(f2.lib, "fmi2" #name, &f2.name)

static void f2_load(void *lib, int values)
{
    f2.lib = lib;
    NEED(GetTypesPlatform); NEED(GetVersion); NEED(Instantiate); NEED(FreeInstance);
    NEED(SetupExperiment); NEED(EnterInitializationMode); NEED(ExitInitializationMode);
    NEED(Terminate);
    if (f2.type == fmi2CoSimulation) {
        NEED(DoStep);
        void *b = lib_symbol(lib, "fmi2GetBooleanStatus"), *r = lib_symbol(lib,
                                                                           "fmi2GetRealStatus");
        memcpy(&f2.GetBooleanStatus, &b, sizeof b);
        memcpy(&f2.GetRealStatus, &r, sizeof r);
    } else {
        NEED(EnterEventMode); NEED(NewDiscreteStates); NEED(EnterContinuousTimeMode);
        NEED(CompletedIntegratorStep); NEED(SetTime); NEED(SetContinuousStates);
        NEED(GetDerivatives); NEED(GetEventIndicators); NEED(GetContinuousStates);
    }
    if (values) { /* a smoke run sets and gets nothing: it asks for no more than it calls */
        NEED(SetReal); NEED(SetInteger); NEED(SetBoolean); NEED(GetReal);
    }
    const char *version = f2.GetVersion(), *platform = f2.GetTypesPlatform();
    if (!version || strcmp(version, "2.0") != 0 || !platform ||
        strcmp(platform, fmi2TypesPlatform) != 0)
        fail(2, "the FMU reports FMI version %s, types platform %s (expected 2.0, %s)",
             version ? version : "NULL", platform ? platform : "NULL", fmi2TypesPlatform);
    if (host.trace) say("host: loaded the binary (FMI %s, types platform %s)", version, platform);
}

static void f2_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                      fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    va_start(args, message);
    log_message(status_name(status), category, instance, message, args);
    va_end(args);
}

static void f2_instantiate(const char *name, const char *guid, const char *resources,
                           int logging_on)
{
    static fmi2CallbackFunctions callbacks; /* the instance keeps a pointer to it */
    callbacks.logger = f2_logger;
    callbacks.allocateMemory = calloc;
    callbacks.freeMemory = free;
    f2.c = f2.Instantiate(name, f2.type, guid, resources, &callbacks, fmi2False,
                          logging_on ? fmi2True : fmi2False);
    if (!f2.c) {
        tell("fmi2Instantiate", "NULL");
        quit(3);
    }
    host.live = 1;
    if (host.trace) say("call fmi2Instantiate: an instance");
}

static void f2_setup(double t0, double t_stop)
{
    check(f2.SetupExperiment(f2.c, fmi2False, 0.0, t0, fmi2True, t_stop), "fmi2SetupExperiment");
}

static void f2_enter_init(void)
{
    check(f2.EnterInitializationMode(f2.c), "fmi2EnterInitializationMode");
}

static void f2_exit_init(void)
{
    check(f2.ExitInitializationMode(f2.c), "fmi2ExitInitializationMode");
}

/* "<call>(<what>)" for the messages */
static const char *named(const char *call, const char *what)
{
    static char text[256];
    snprintf(text, sizeof text, "%s(%s)", call, what);
    return text;
}

static void f2_set_real(const unsigned *vr, size_t n, const double *v, const char *what)
{
    check(f2.SetReal(f2.c, vr, n, v), named("fmi2SetReal", what));
}

static void f2_set_parameter(const Param *p)
{
    const fmi2Integer i = (fmi2Integer)p->integer;
    const fmi2Boolean b = p->integer ? fmi2True : fmi2False;
    if (p->type == 'r') f2_set_real(&p->vr, 1, &p->real, p->text);
    if (p->type == 'i') check(f2.SetInteger(f2.c, &p->vr, 1, &i), named("fmi2SetInteger", p->text));
    if (p->type == 'b') check(f2.SetBoolean(f2.c, &p->vr, 1, &b), named("fmi2SetBoolean", p->text));
}

static void f2_get_real(const unsigned *vr, size_t n, double *v)
{
    check(f2.GetReal(f2.c, vr, n, v), "fmi2GetReal");
}

/* fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated) true is the FMU ending the simulation
 * (FMI 2.0 sec. 4.2.3), not an error */
static void f2_step(double t, double h)
{
    const fmi2Status s = f2.DoStep(f2.c, t, h, fmi2True);
    fmi2Boolean terminated = fmi2False;
    if (s == fmi2Discard && f2.GetBooleanStatus &&
        f2.GetBooleanStatus(f2.c, fmi2Terminated, &terminated) == fmi2OK && terminated) {
        fmi2Real last = t;
        if (f2.GetRealStatus) f2.GetRealStatus(f2.c, fmi2LastSuccessfulTime, &last);
        host.stopped = 1;
        host.t_stopped = last;
        return;
    }
    check(s, "fmi2DoStep");
}

static void f2_terminate(void) { check(f2.Terminate(f2.c), "fmi2Terminate"); }

static void f2_free_instance(void)
{
    host.live = 0;
    f2.FreeInstance(f2.c);
    if (host.trace) say("call fmi2FreeInstance: done");
}

static const Face FMI2_CS = {"fmi2", "fmi2DoStep", PLATFORM, 1, f2_load, f2_instantiate,
                             f2_setup, f2_enter_init, f2_exit_init, f2_set_parameter,
                             f2_set_real, f2_get_real, f2_step, f2_terminate,
                             f2_free_instance};

/* -- Model Exchange: explicit Euler and the event iteration, for either FMI version ------- */

/* what the solver calls; each exits through check() on a status worse than a warning */
typedef struct {
    void (*set_time)(double t);
    void (*set_states)(const double *x);
    void (*get_states)(double *x);
    void (*get_derivatives)(double *dx);
    void (*get_indicators)(double *z);
    /* *enter: enter Event Mode now; *stop: terminateSimulation */
    void (*completed_step)(int *enter, int *stop);
    void (*enter_event_mode)(void);
    /* one NewDiscreteStates/UpdateDiscreteStates: *again (newDiscreteStatesNeeded), *stop,
     * *changed (valuesOfContinuousStatesChanged), *timed and *t_next (nextEventTime) */
    void (*update)(int *again, int *stop, int *changed, int *timed, double *t_next);
    void (*enter_ct_mode)(void);
} MeCalls;

#define MAX_EVENT_ITERATIONS 1000

static struct {
    const MeCalls *calls;
    double t, t_next; /* the solver's time; the next time event if timed */
    int timed;
    double *x, *dx, *z, *z_before;
} me;

/* the event iteration in Event Mode (super-dense time), then Continuous-Time Mode; the states
 * read again if the FMU changed them (and always at the start) */
static void me_event_iteration(int first)
{
    int again = 1, stop = 0, changed = 0, n = 0;
    while (again && !stop) {
        if (++n > MAX_EVENT_ITERATIONS)
            fail(3, "the event iteration at t = %.17g did not end after %d calls of %s",
                 me.t, MAX_EVENT_ITERATIONS, host.face->prefix[3] == '2' ?
                 "fmi2NewDiscreteStates" : "fmi3UpdateDiscreteStates");
        int changed_now = 0;
        me.calls->update(&again, &stop, &changed_now, &me.timed, &me.t_next);
        changed |= changed_now;
    }
    if (stop) {
        host.stopped = 1;
        host.t_stopped = me.t;
        return;
    }
    if (me.timed && !(me.t_next > me.t))
        fail(3, "nextEventTime %.17g is not after the current time %.17g", me.t_next, me.t);
    me.calls->enter_ct_mode();
    if (first || changed) me.calls->get_states(me.x);
    me.calls->get_indicators(me.z);
    memcpy(me.z_before, me.z, host.nz * sizeof *me.z);
}

/* one grid step [t, t + h]: Euler steps cut at time events, an event iteration after each
 * event */
static void me_step(double t, double h)
{
    const double t_end = t + h;
    me.t = t;
    while (me.t < t_end && !host.stopped) {
        double t_next = t_end;
        if (me.timed && me.t_next < t_end) t_next = me.t_next;
        me.calls->get_derivatives(me.dx);
        for (size_t i = 0; i < host.nx; i++) me.x[i] += (t_next - me.t) * me.dx[i];
        me.t = t_next;
        me.calls->set_time(me.t);
        me.calls->set_states(me.x);
        me.calls->get_indicators(me.z);
        int state_event = 0, enter = 0, stop = 0;
        for (size_t i = 0; i < host.nz; i++)
            state_event |= (me.z_before[i] > 0) != (me.z[i] > 0);
        memcpy(me.z_before, me.z, host.nz * sizeof *me.z);
        me.calls->completed_step(&enter, &stop);
        if (stop) {
            host.stopped = 1;
            host.t_stopped = me.t;
            return;
        }
        const int time_event = me.timed && me.t >= me.t_next;
        if (state_event || time_event || enter) {
            host.n_events++;
            me.calls->enter_event_mode();
            me_event_iteration(0);
        }
    }
}

/* ExitInitializationMode leaves an ME FMU in Event Mode (FMI 2.0 sec. 3.2.3, FMI 3.0 fig. 39):
 * the solver's arrays, then the first event iteration; calls: the face's */
static void me_start(const MeCalls *calls)
{
    me.calls = calls;
    me.t = host.t0;
    me.x = xcalloc(host.nx, sizeof *me.x);
    me.dx = xcalloc(host.nx, sizeof *me.dx);
    me.z = xcalloc(host.nz, sizeof *me.z);
    me.z_before = xcalloc(host.nz, sizeof *me.z_before);
    me_event_iteration(1);
}

/* An ME call on the instance with an array of host.nx or host.nz values, the same in FMI 2.0
 * and 3.0 but for the API (f2, f3), the prefix of the call's name and the function's name. */
#define ARRAY_CALL(function, api, prefix, call, array, n)                                     \
    static void function(array v) { check(api.call(api.c, v, host.n), prefix #call); }

/* -- the FMI 2.0 Model Exchange Face -------------------------------------------------------- */

static void f2me_set_time(double t) { check(f2.SetTime(f2.c, t), "fmi2SetTime"); }
ARRAY_CALL(f2me_set_states, f2, "fmi2", SetContinuousStates, const double *, nx)
ARRAY_CALL(f2me_get_states, f2, "fmi2", GetContinuousStates, double *, nx)
ARRAY_CALL(f2me_get_derivatives, f2, "fmi2", GetDerivatives, double *, nx)
ARRAY_CALL(f2me_get_indicators, f2, "fmi2", GetEventIndicators, double *, nz)
static void f2me_completed_step(int *enter, int *stop)
{
    fmi2Boolean e = fmi2False, s = fmi2False;
    check(f2.CompletedIntegratorStep(f2.c, fmi2True, &e, &s), "fmi2CompletedIntegratorStep");
    *enter = e == fmi2True;
    *stop = s == fmi2True;
}
static void f2me_enter_event_mode(void) { check(f2.EnterEventMode(f2.c), "fmi2EnterEventMode"); }
static void f2me_update(int *again, int *stop, int *changed, int *timed, double *t_next)
{
    fmi2EventInfo e = {0};
    check(f2.NewDiscreteStates(f2.c, &e), "fmi2NewDiscreteStates");
    *again = e.newDiscreteStatesNeeded == fmi2True;
    *stop = e.terminateSimulation == fmi2True;
    *changed = e.valuesOfContinuousStatesChanged == fmi2True;
    *timed = e.nextEventTimeDefined == fmi2True;
    *t_next = e.nextEventTime;
}
static void f2me_enter_ct_mode(void)
{
    check(f2.EnterContinuousTimeMode(f2.c), "fmi2EnterContinuousTimeMode");
}

static const MeCalls F2ME_CALLS = {f2me_set_time, f2me_set_states, f2me_get_states,
                                   f2me_get_derivatives, f2me_get_indicators,
                                   f2me_completed_step, f2me_enter_event_mode, f2me_update,
                                   f2me_enter_ct_mode};

static void f2me_exit_init(void)
{
    f2_exit_init();
    me_start(&F2ME_CALLS);
}

static const Face FMI2_ME = {"fmi2", "Euler step (fmi2GetDerivatives, fmi2SetTime, "
                             "fmi2SetContinuousStates, fmi2GetEventIndicators, "
                             "fmi2CompletedIntegratorStep)", PLATFORM, 1, f2_load,
                             f2_instantiate, f2_setup, f2_enter_init, f2me_exit_init,
                             f2_set_parameter, f2_set_real, f2_get_real, me_step, f2_terminate,
                             f2_free_instance};

/* -- the FMI 3.0 Faces: co-simulation and Model Exchange -------------------------------------- */

static struct {
    void *lib;
    fmi3Instance c;
    int me;
    double t0, t_stop;
    fmi3GetVersionTYPE *GetVersion;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3InstantiateModelExchangeTYPE *InstantiateModelExchange;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3DoStepTYPE *DoStep;
    fmi3TerminateTYPE *Terminate;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3SetInt32TYPE *SetInt32;
    fmi3SetBooleanTYPE *SetBoolean;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3EnterEventModeTYPE *EnterEventMode;
    fmi3UpdateDiscreteStatesTYPE *UpdateDiscreteStates;
    fmi3EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi3CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi3SetTimeTYPE *SetTime;
    fmi3SetContinuousStatesTYPE *SetContinuousStates;
    fmi3GetContinuousStateDerivativesTYPE *GetContinuousStateDerivatives;
    fmi3GetEventIndicatorsTYPE *GetEventIndicators;
    fmi3GetContinuousStatesTYPE *GetContinuousStates;
    fmi3GetNumberOfContinuousStatesTYPE *GetNumberOfContinuousStates;
    fmi3GetNumberOfEventIndicatorsTYPE *GetNumberOfEventIndicators;
} f3;

#define NEED3(name) need_in(f3.lib, "fmi3" #name, &f3.name)

static void f3_load(void *lib, int values)
{
    f3.lib = lib;
    NEED3(GetVersion); NEED3(FreeInstance); NEED3(EnterInitializationMode);
    NEED3(ExitInitializationMode); NEED3(Terminate);
    if (!f3.me) {
        NEED3(InstantiateCoSimulation); NEED3(DoStep);
    } else {
        NEED3(InstantiateModelExchange); NEED3(EnterEventMode); NEED3(UpdateDiscreteStates);
        NEED3(EnterContinuousTimeMode); NEED3(CompletedIntegratorStep); NEED3(SetTime);
        NEED3(SetContinuousStates); NEED3(GetContinuousStateDerivatives);
        NEED3(GetEventIndicators); NEED3(GetContinuousStates);
        NEED3(GetNumberOfContinuousStates); NEED3(GetNumberOfEventIndicators);
    }
    if (values) {
        NEED3(SetFloat64); NEED3(SetInt32); NEED3(SetBoolean); NEED3(GetFloat64);
    }
    const char *version = f3.GetVersion();
    if (!version || strncmp(version, "3.", 2) != 0)
        fail(2, "the FMU reports FMI version %s (expected 3.x)", version ? version : "NULL");
    if (host.trace) say("host: loaded the binary (FMI %s)", version);
}

static void f3_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                      fmi3String message)
{
    host.n_log_messages++;
    fprintf(stderr, "[LOG %s %s] %s: %s\n", status_name(status), category ? category : "",
            env ? (const char *)env : "", message ? message : "");
    fflush(stderr);
}

static void f3_instantiate(const char *name, const char *token, const char *resources,
                           int logging_on)
{
    static char instance_name[64];
    snprintf(instance_name, sizeof instance_name, "%s", name);
    const char *call = f3.me ? "fmi3InstantiateModelExchange" : "fmi3InstantiateCoSimulation";
    if (f3.me)
        f3.c = f3.InstantiateModelExchange(name, token, resources, fmi3False,
                                           logging_on ? fmi3True : fmi3False, instance_name,
                                           f3_logger);
    else
        f3.c = f3.InstantiateCoSimulation(name, token, resources, fmi3False,
                                          logging_on ? fmi3True : fmi3False,
                                          fmi3False /* eventModeUsed */,
                                          fmi3False /* earlyReturnAllowed */, NULL, 0,
                                          instance_name, f3_logger, NULL);
    if (!f3.c) {
        tell(call, "NULL");
        quit(3);
    }
    host.live = 1;
    if (host.trace) say("call %s: an instance", call);
    if (f3.me) {
        check(f3.GetNumberOfContinuousStates(f3.c, &host.nx), "fmi3GetNumberOfContinuousStates");
        check(f3.GetNumberOfEventIndicators(f3.c, &host.nz), "fmi3GetNumberOfEventIndicators");
        if (host.trace) say("host: %zu continuous states, %zu event indicators", host.nx, host.nz);
    }
}

/* FMI 3.0 has no SetupExperiment: EnterInitializationMode takes the times */
static void f3_setup(double t0, double t_stop)
{
    f3.t0 = t0;
    f3.t_stop = t_stop;
}

static void f3_enter_init(void)
{
    check(f3.EnterInitializationMode(f3.c, fmi3False, 0.0, f3.t0, fmi3True, f3.t_stop),
          "fmi3EnterInitializationMode");
}

static void f3_exit_init(void)
{
    check(f3.ExitInitializationMode(f3.c), "fmi3ExitInitializationMode");
}

static void f3_set_real(const unsigned *vr, size_t n, const double *v, const char *what)
{
    check(f3.SetFloat64(f3.c, vr, n, v, n), named("fmi3SetFloat64", what));
}

static void f3_set_parameter(const Param *p)
{
    const fmi3Int32 i = (fmi3Int32)p->integer;
    const fmi3Boolean b = p->integer != 0;
    if (p->type == 'r') f3_set_real(&p->vr, 1, &p->real, p->text);
    if (p->type == 'i') check(f3.SetInt32(f3.c, &p->vr, 1, &i, 1), named("fmi3SetInt32", p->text));
    if (p->type == 'b')
        check(f3.SetBoolean(f3.c, &p->vr, 1, &b, 1), named("fmi3SetBoolean", p->text));
}

static void f3_get_real(const unsigned *vr, size_t n, double *v)
{
    check(f3.GetFloat64(f3.c, vr, n, v, n), "fmi3GetFloat64");
}

static void f3_step(double t, double h)
{
    fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
    fmi3Float64 last = t;
    check(f3.DoStep(f3.c, t, h, fmi3True, &event, &stop, &early, &last), "fmi3DoStep");
    if (stop) {
        host.stopped = 1;
        host.t_stopped = last;
    }
}

static void f3_terminate(void) { check(f3.Terminate(f3.c), "fmi3Terminate"); }

static void f3_free_instance(void)
{
    host.live = 0;
    f3.FreeInstance(f3.c);
    if (host.trace) say("call fmi3FreeInstance: done");
}

static const Face FMI3_CS = {"fmi3", "fmi3DoStep", PLATFORM3, 0, f3_load, f3_instantiate,
                             f3_setup, f3_enter_init, f3_exit_init, f3_set_parameter,
                             f3_set_real, f3_get_real, f3_step, f3_terminate,
                             f3_free_instance};

static void f3me_set_time(double t) { check(f3.SetTime(f3.c, t), "fmi3SetTime"); }
ARRAY_CALL(f3me_set_states, f3, "fmi3", SetContinuousStates, const double *, nx)
ARRAY_CALL(f3me_get_states, f3, "fmi3", GetContinuousStates, double *, nx)
ARRAY_CALL(f3me_get_derivatives, f3, "fmi3", GetContinuousStateDerivatives, double *, nx)
ARRAY_CALL(f3me_get_indicators, f3, "fmi3", GetEventIndicators, double *, nz)
static void f3me_completed_step(int *enter, int *stop)
{
    fmi3Boolean e = fmi3False, s = fmi3False;
    check(f3.CompletedIntegratorStep(f3.c, fmi3True, &e, &s), "fmi3CompletedIntegratorStep");
    *enter = e;
    *stop = s;
}
static void f3me_enter_event_mode(void) { check(f3.EnterEventMode(f3.c), "fmi3EnterEventMode"); }
static void f3me_update(int *again, int *stop, int *changed, int *timed, double *t_next)
{
    fmi3Boolean a = fmi3False, s = fmi3False, nominals = fmi3False, c = fmi3False,
                d = fmi3False;
    fmi3Float64 t = 0.0;
    check(f3.UpdateDiscreteStates(f3.c, &a, &s, &nominals, &c, &d, &t),
          "fmi3UpdateDiscreteStates");
    *again = a;
    *stop = s;
    *changed = c;
    *timed = d;
    *t_next = t;
}
static void f3me_enter_ct_mode(void)
{
    check(f3.EnterContinuousTimeMode(f3.c), "fmi3EnterContinuousTimeMode");
}

static const MeCalls F3ME_CALLS = {f3me_set_time, f3me_set_states, f3me_get_states,
                                   f3me_get_derivatives, f3me_get_indicators,
                                   f3me_completed_step, f3me_enter_event_mode, f3me_update,
                                   f3me_enter_ct_mode};

static void f3me_exit_init(void)
{
    f3_exit_init();
    me_start(&F3ME_CALLS);
}

static const Face FMI3_ME = {"fmi3", "Euler step (fmi3GetContinuousStateDerivatives, "
                             "fmi3SetTime, fmi3SetContinuousStates, fmi3GetEventIndicators, "
                             "fmi3CompletedIntegratorStep)", PLATFORM3, 0, f3_load,
                             f3_instantiate, f3_setup, f3_enter_init, f3me_exit_init,
                             f3_set_parameter, f3_set_real, f3_get_real, me_step, f3_terminate,
                             f3_free_instance};



/* -- a run --------------------------------------------------------------------------------- */

typedef struct Run {
    const char *dir, *id, *guid;
    int logging_on;
    double t0, h;
    long n_steps;
    double t_stop;  /* smoke: the last step is shortened to end here (0 < it <= h) */
    int clamp_last;
    Param *params;
    int n_params;
    unsigned in_vr[2];
    size_t n_in;        /* 0 no input, 1 the value held, 2 the value and its slope */
    int inputs_in_init; /* fmpy's semantics: the first value set in initialization mode */
    double *u;          /* the input at t0 + k h, k = 0 .. n_steps */
    unsigned *out_vr;
    size_t n_out;
    /* the outputs y at t after initialization and after every step; the end after the run */
    void (*observe)(struct Run *run, double t, const double *y);
    void (*finish)(struct Run *run);
    const char *out_path; /* csv */
    FILE *out;
    double *peak; /* record */
} Run;

static void set_inputs(const Run *run, long k)
{
    double u[2] = {run->u[k], 0.0};
    if (run->n_in == 2) u[1] = (run->u[k + 1] - run->u[k]) / run->h;
    host.face->set_real(run->in_vr, run->n_in, u, run->n_in == 2 ? "input, slope" : "input");
}

/* the outputs at t0 + k h, after initialization (k = 0) or step k */
static void outputs_at(Run *run, long k, double *y)
{
    if (!run->n_out) return;
    host.face->get_real(run->out_vr, run->n_out, y);
    run->observe(run, run->t0 + k * run->h, y);
}

static void drive(const Face *face, Run *run)
{
    char dir[PATH_SIZE], path[PATH_SIZE], resources[PATH_SIZE];
    host.face = face;
    host.t0 = run->t0;
    if (absolute_path(run->dir, dir, sizeof dir) != 0)
        fail(4, "cannot find the folder %s: %s", run->dir, strerror(errno));
    path_of(path, "%s" SEP "binaries" SEP "%s" SEP "%s" LIB_SUFFIX, dir, face->platform,
            run->id);
    void *lib = lib_open(path);
    if (!lib) fail(2, "cannot load %s: %s", path, lib_error());
    face->load(lib, run->n_params > 0 || run->n_in > 0 || run->n_out > 0);

    /* FMI 2.0: a file:// URI of resources/; FMI 3.0: its path ending in a separator */
    path_of(resources, "%s" SEP "resources%s", dir, face->resource_uri ? "" : SEP);
    char *uri = face->resource_uri ? file_uri(resources) : NULL;
    face->instantiate("c_host", run->guid, uri ? uri : resources, run->logging_on);
    free(uri);
    for (int k = 0; k < run->n_params; k++) face->set_parameter(&run->params[k]);
    face->setup(run->t0, run->clamp_last ? run->t_stop : run->t0 + run->n_steps * run->h);
    face->enter_init();
    if (run->n_in && run->inputs_in_init) set_inputs(run, 0);
    face->exit_init();

    double *y = xcalloc(run->n_out, sizeof *y);
    const double start = now();
    const int warnings = host.n_warnings;
    host.n_steps = run->n_steps;
    outputs_at(run, 0, y);
    long done = 0;
    for (long k = 0; k < run->n_steps && !host.stopped; k++) {
        host.step = k + 1;
        if (run->n_in) set_inputs(run, k);
        const double t = run->t0 + k * run->h;
        face->step(t, run->clamp_last && k == run->n_steps - 1 ? run->t_stop - t : run->h);
        done = k + 1;
        if (!host.stopped) outputs_at(run, k + 1, y);
    }
    host.step = 0;
    const double seconds = now() - start;
    if (host.trace && host.n_warnings == warnings && done)
        say("call %s x%ld: %sOK", face->step_call, done, face->prefix);
    if (host.stopped)
        say("host: the FMU ended the simulation (terminateSimulation) at t = %.17g in step %ld "
            "of %ld", host.t_stopped, done, run->n_steps);
    if (face->step == me_step)
        say("host: Model Exchange: %zu states, %zu event indicators, %ld events after "
            "initialization", host.nx, host.nz, host.n_events);
    face->terminate();
    face->free_instance();
    if (run->finish) run->finish(run);
    say("host: %ld steps in %.3f s, %d warnings, %d log messages", done, seconds,
        host.n_warnings, host.n_log_messages);
    if (lib_close(lib) != 0) fail(2, "unloading %s failed: %s", path, lib_error());
    say("host: unloaded cleanly");
    free(y);
}

/* -- the command line ------------------------------------------------------------------- */

static double number(const char *text, const char *what)
{
    char *end;
    const double v = strtod(text, &end);
    if (end == text || *end || !isfinite(v)) fail(4, "bad %s %s", what, text);
    return v;
}

static long integer(const char *text, const char *what)
{
    char *end;
    errno = 0;
    const long v = strtol(text, &end, 10);
    if (end == text || *end || errno) fail(4, "bad %s %s", what, text);
    return v;
}

static unsigned value_reference(const char *text)
{
    const long v = integer(text, "value reference");
    if (v < 0 || (unsigned long)v > 0xffffffffUL) fail(4, "bad value reference %s", text);
    return (unsigned)v;
}

/* comma-separated value references */
static unsigned *value_references(const char *text, size_t *n)
{
    char *copy = xcalloc(strlen(text) + 1, 1), *field = copy;
    unsigned *vr = xcalloc(strlen(text) / 2 + 1, sizeof *vr); /* "1,2,3": 3 in 5 chars */
    strcpy(copy, text);
    for (*n = 0; field; (*n)++) {
        char *comma = strchr(field, ',');
        if (comma) *comma = '\0';
        vr[*n] = value_reference(field);
        field = comma ? comma + 1 : NULL;
    }
    free(copy);
    return vr;
}

static void parameter(const char *text, Param *p)
{
    int at = 0; /* where the value starts */
    p->text = text;
    if (sscanf(text, "%c:%u=%n", &p->type, &p->vr, &at) != 2 || !at || !strchr("rib", p->type))
        fail(4, "bad parameter %s (expected r:VR=VALUE, i:VR=VALUE or b:VR=0|1)", text);
    const char *value = text + at;
    if (p->type == 'r') p->real = number(value, "parameter value");
    if (p->type == 'i') p->integer = integer(value, "parameter value");
    if (p->type == 'b') {
        p->integer = !strcmp(value, "1") || !strcmp(value, "true");
        if (!p->integer && strcmp(value, "0") && strcmp(value, "false"))
            fail(4, "bad parameter %s (a Boolean is 0, 1, false or true)", text);
    }
}

/* the values of a CSV file's rows "time,value" after its header line (others skipped), at
 * least 2; t0: the first row's time */
static long read_series(const char *path, double *t0, double **v)
{
    FILE *f = fopen(path, "r");
    if (!f) fail(4, "cannot read %s: %s", path, strerror(errno));
    char line[512];
    long n = 0, cap = 4096;
    *v = xcalloc(cap, sizeof **v);
    if (!fgets(line, sizeof line, f)) fail(4, "%s is empty", path);
    while (fgets(line, sizeof line, f)) {
        double t;
        if (n == cap && !(*v = realloc(*v, (cap *= 2) * sizeof **v))) fail(4, "out of memory");
        if (sscanf(line, "%lf,%lf", &t, &(*v)[n]) != 2) continue;
        if (n++ == 0) *t0 = t;
    }
    fclose(f);
    if (n < 2) fail(4, "%s has fewer than 2 rows", path);
    return n;
}

static void csv_observe(Run *run, double t, const double *y)
{
    if (!run->out) { /* opened once the FMU is initialised: no file from a failed start */
        run->out = fopen(run->out_path, "w");
        if (!run->out) fail(4, "cannot write %s: %s", run->out_path, strerror(errno));
        fputs("time", run->out);
        for (size_t j = 0; j < run->n_out; j++) fprintf(run->out, ",%u", run->out_vr[j]);
        fputc('\n', run->out);
    }
    fprintf(run->out, "%.17g", t);
    for (size_t j = 0; j < run->n_out; j++) fprintf(run->out, ",%.17g", y[j]);
    fputc('\n', run->out);
}

static void csv_finish(Run *run)
{
    if (fclose(run->out) != 0) fail(4, "cannot write %s: %s", run->out_path, strerror(errno));
}

static void record_observe(Run *run, double t, const double *y)
{
    (void)t;
    for (size_t j = 0; j < run->n_out; j++) /* a NaN stays */
        if (fabs(y[j]) > run->peak[j] || isnan(y[j])) run->peak[j] = fabs(y[j]);
}

static void record_finish(Run *run)
{
    for (size_t j = 0; j < run->n_out; j++) say("peak %u %.17g", run->out_vr[j], run->peak[j]);
}

static double step_size(const char *text)
{
    const double h = number(text, "step");
    if (!(h > 0)) fail(4, "bad step %s", text);
    return h;
}

static void smoke_args(Run *run, char **a)
{
    run->t0 = number(a[0], "start time");
    run->t_stop = number(a[1], "stop time");
    run->h = step_size(a[2]);
    if (!(run->t_stop > run->t0)) fail(4, "bad stop time %s (not after the start time)", a[1]);
    /* the grid t0 + k h; a last step shorter than 1e-9 h is merged into the one before */
    run->n_steps = (long)ceil((run->t_stop - run->t0) / run->h - 1e-9);
    if (run->n_steps < 1) run->n_steps = 1;
    run->clamp_last = 1;
}

static void csv_args(Run *run, char **a)
{
    run->n_steps = read_series(a[0], &run->t0, &run->u) - 1;
    run->out_path = a[1];
    run->h = step_size(a[2]);
    run->in_vr[0] = value_reference(a[3]);
    run->n_in = 1;
    run->inputs_in_init = 1;
    run->out_vr = value_references(a[4], &run->n_out);
    run->observe = csv_observe;
    run->finish = csv_finish;
}

static void record_args(Run *run, char **a)
{
    double t0; /* the record starts at 0 */
    run->n_steps = read_series(a[0], &t0, &run->u) - 1;
    const double scale = number(a[1], "scale");
    for (long k = 0; k <= run->n_steps; k++) run->u[k] *= scale;
    run->h = step_size(a[2]);
    run->in_vr[0] = value_reference(a[3]);
    run->in_vr[1] = value_reference(a[4]);
    run->n_in = 2;
    run->out_vr = value_references(a[5], &run->n_out);
    run->peak = xcalloc(run->n_out, sizeof *run->peak); /* max |y| >= 0 */
    run->observe = record_observe;
    run->finish = record_finish;
}

static const struct {
    const char *name;
    int n_args;     /* after <dir> <model_identifier> <guid> */
    int trace;      /* every call's status on stdout */
    int logging_on; /* fmi2Instantiate's loggingOn */
    void (*args)(Run *run, char **args);
    const char *usage;
} MODES[] = {
    {"smoke", 3, 1, 0, smoke_args, "<start_time> <stop_time> <step>"},
    {"csv", 5, 0, 1, csv_args, "<input.csv> <output.csv> <step> <input_vr> <output_vrs>"},
    {"record", 6, 0, 1, record_args,
     "<record.csv> <scale> <step> <vr_input> <vr_input_slope> <output_vrs>"},
};

/* --face=..., --nx=N, --nz=N taken out of argv (the rest keeps its order) */
static const Face *options(int *argc, char **argv)
{
    const Face *face = &FMI2_CS;
    int out = 1;
    for (int k = 1; k < *argc; k++) {
        const char *a = argv[k];
        if (strncmp(a, "--face=", 7) == 0) {
            if (!strcmp(a + 7, "fmi2cs")) face = &FMI2_CS;
            else if (!strcmp(a + 7, "fmi2me")) face = &FMI2_ME;
            else if (!strcmp(a + 7, "fmi3cs")) face = &FMI3_CS;
            else if (!strcmp(a + 7, "fmi3me")) face = &FMI3_ME;
            else fail(4, "bad %s (expected fmi2cs, fmi2me, fmi3cs or fmi3me)", a);
        } else if (strncmp(a, "--nx=", 5) == 0 || strncmp(a, "--nz=", 5) == 0) {
            const long n = integer(a + 5, "count");
            if (n < 0) fail(4, "bad %s", a);
            *(a[3] == 'x' ? &host.nx : &host.nz) = (size_t)n;
        } else {
            argv[out++] = argv[k];
        }
    }
    *argc = out;
    f2.type = face == &FMI2_ME ? fmi2ModelExchange : fmi2CoSimulation;
    f3.me = face == &FMI3_ME;
    return face;
}

int main(int argc, char **argv)
{
    const Face *face = options(&argc, argv);
    const size_t n_modes = sizeof MODES / sizeof *MODES;
    size_t m = 0;
    while (m < n_modes && !(argc > 1 && strcmp(argv[1], MODES[m].name) == 0)) m++;
    if (m == n_modes) {
        fprintf(stderr, "usage: %s smoke|csv|record <unzipped_fmu_dir> <model_identifier> "
                "<guid> ... (the top of fmi_host.c says the rest)\n", argv[0]);
        return 4;
    }
    if (argc < 5 + MODES[m].n_args) {
        fprintf(stderr, "usage: %s %s <unzipped_fmu_dir> <model_identifier> <guid> %s "
                "[r:VR=V i:VR=V b:VR=0|1 ...]\n", argv[0], MODES[m].name, MODES[m].usage);
        return 4;
    }
    Run run = {0};
    host.trace = MODES[m].trace;
    run.logging_on = MODES[m].logging_on;
    run.dir = argv[2];
    run.id = argv[3];
    run.guid = argv[4];
    MODES[m].args(&run, argv + 5);
    run.n_params = argc - 5 - MODES[m].n_args;
    run.params = xcalloc((size_t)run.n_params, sizeof *run.params);
    for (int k = 0; k < run.n_params; k++)
        parameter(argv[5 + MODES[m].n_args + k], &run.params[k]);
    drive(face, &run);
    free(run.params);
    free(run.out_vr);
    free(run.u);
    free(run.peak);
    return host.n_warnings ? 1 : 0;
}
