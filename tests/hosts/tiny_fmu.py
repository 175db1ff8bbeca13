"""A tiny valid FMU written here, for ``isofmu check``'s "no false failure" tests (CI fetches
nothing): Dahlquist's test equation der(x) = -k x, x(0) = 1, k = 1, with one event indicator
z = x - 1/2 (a state event where x falls through 1/2, at t = ln 2). One C source, FMI 2.0 or 3.0
(``-DFMI_VERSION``), Co-Simulation (the exact step x <- x exp(-k h)) and Model Exchange in one
binary, compiled with gcc against fmpy's FMI headers; the functions it does not provide return
fmi2Error/fmi3Error (fmpy binds every FMI 3.0 function, so each must exist).
"""

import re
import subprocess
import zipfile
from pathlib import Path

TOKEN = "{5e0b5d0c-7a35-4c4e-9d2e-1b7c0a3f2d11}"
STOP, STEP = 2.0, 0.1

MODEL_C = r"""
#include <math.h>
#include <stdlib.h>
#include <string.h>
#if FMI_VERSION == 2
#include "fmi2Functions.h"
#define OK fmi2OK
#define ERR fmi2Error
typedef fmi2Status Status;
#else
#include "fmi3Functions.h"
#define OK fmi3OK
#define ERR fmi3Error
typedef fmi3Status Status;
#endif

typedef struct { double time, x, k, next; int me; } M;

/* the event iteration (TIME_EVENTS: time events at 0.55, 1.55, ...; the FMU fails if the host
 * missed one; ENDLESS_EVENTS: it always asks for another iteration): 0 or an error */
static int update(M *m, int *again, int *timed, double *next) {
    *again = 0; *timed = 0; *next = 0;
#ifdef TIME_EVENTS
    if (m->time > m->next + 1e-12) return 1;
    if (fabs(m->time - m->next) <= 1e-12) m->next += 1.0;
    *timed = 1; *next = m->next;
#endif
#ifdef ENDLESS_EVENTS
    *again = 1;
#endif
    (void)m; return 0;
}

static int get(const M *m, unsigned vr, double *v) {
    switch (vr) {
    case 0: *v = m->time; return 1;
    case 1: *v = m->x; return 1;
    case 2: *v = -m->k * m->x; return 1;
    case 3: *v = m->k; return 1;
    case 4: *v = m->x - 0.5; return 1;
    }
    return 0;
}
static int set(M *m, unsigned vr, double v) {
    if (vr == 1) { m->x = v; return 1; }
    if (vr == 3) { m->k = v; return 1; }
    return 0;
}
static M *create(const char *token, int me) {
    if (!token || strcmp(token, TOKEN) != 0) return NULL;
    M *m = calloc(1, sizeof *m);
    if (m) { m->x = 1.0; m->k = 1.0; m->me = me; m->next = 0.55; }
    return m;
}

#if FMI_VERSION == 2
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)name; (void)res; (void)cb; (void)vis; (void)log;
    return create(guid, type == fmi2ModelExchange);
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real stop) {
    (void)td; (void)tol; (void)sd; (void)stop; ((M *)c)->time = t0; return OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return OK; }
fmi2Status fmi2Reset(fmi2Component c) { M *m = c; m->x = 1; m->k = 1; m->time = 0; return OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t i = 0; i < n; i++) if (!get(c, vr[i], &v[i])) return ERR;
    return OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t i = 0; i < n; i++) if (!set(c, vr[i], v[i])) return ERR;
    return OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean np) {
    M *m = c; (void)np;
    m->x *= exp(-m->k * h); m->time = t + h; return OK;
}
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    int again, timed; double next;
    memset(e, 0, sizeof *e);
    if (update(c, &again, &timed, &next)) return ERR;
    e->newDiscreteStatesNeeded = again; e->nextEventTimeDefined = timed; e->nextEventTime = next;
    return OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean np, fmi2Boolean *enter,
                                       fmi2Boolean *term) {
    (void)c; (void)np; *enter = fmi2False; *term = fmi2False; return OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((M *)c)->time = t; return OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (nx != 1) return ERR; ((M *)c)->x = x[0]; return OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
#ifdef FAIL_AFTER
    if (((M *)c)->time > FAIL_AFTER) return ERR;
#endif
    if (nx != 1) return ERR; return get(c, 2, &dx[0]) ? OK : ERR;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (nz != 1) return ERR; return get(c, 4, &z[0]) ? OK : ERR;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (nx != 1) return ERR; x[0] = ((M *)c)->x; return OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c; if (nx != 1) return ERR; x[0] = 1.0; return OK;
}
#else
const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean vis, fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback lm) {
    (void)name; (void)res; (void)vis; (void)log; (void)env; (void)lm;
    return create(token, 1);
}
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean vis, fmi3Boolean log, fmi3Boolean em, fmi3Boolean er,
        const fmi3ValueReference rv[], size_t nrv, fmi3InstanceEnvironment env,
        fmi3LogMessageCallback lm, fmi3IntermediateUpdateCallback iu) {
    (void)name; (void)res; (void)vis; (void)log; (void)er; (void)rv; (void)nrv; (void)env;
    (void)lm; (void)iu;
    return em ? NULL : create(token, 0);
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean vis, fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback lm,
        fmi3ClockUpdateCallback cu, fmi3LockPreemptionCallback lp, fmi3UnlockPreemptionCallback up) {
    (void)name; (void)token; (void)res; (void)vis; (void)log; (void)env; (void)lm; (void)cu;
    (void)lp; (void)up; return NULL;
}
void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return OK;
}
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean td, fmi3Float64 tol,
                                       fmi3Float64 t0, fmi3Boolean sd, fmi3Float64 stop) {
    (void)td; (void)tol; (void)sd; (void)stop; ((M *)c)->time = t0; return OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return OK; }
fmi3Status fmi3EnterEventMode(fmi3Instance c) { (void)c; return OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return OK; }
fmi3Status fmi3Reset(fmi3Instance c) { M *m = c; m->x = 1; m->k = 1; m->time = 0; return OK; }
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nv) {
    if (n != nv) return ERR;
    for (size_t i = 0; i < n; i++) if (!get(c, vr[i], &v[i])) return ERR;
    return OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nv) {
    if (n != nv) return ERR;
    for (size_t i = 0; i < n; i++) if (!set(c, vr[i], v[i])) return ERR;
    return OK;
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *term,
        fmi3Boolean *nominals, fmi3Boolean *values, fmi3Boolean *timed, fmi3Float64 *next) {
    int a, t;
    *term = *nominals = *values = fmi3False;
    if (update(c, &a, &t, next)) return ERR;
    *again = a; *timed = t; return OK;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { (void)c; return OK; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean np, fmi3Boolean *enter,
                                       fmi3Boolean *term) {
    (void)c; (void)np; *enter = fmi3False; *term = fmi3False; return OK;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((M *)c)->time = t; return OK; }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    if (nx != 1) return ERR; ((M *)c)->x = x[0]; return OK;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
#ifdef FAIL_AFTER
    if (((M *)c)->time > FAIL_AFTER) return ERR;
#endif
    if (nx != 1) return ERR; return get(c, 2, &dx[0]) ? OK : ERR;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    if (nz != 1) return ERR; return get(c, 4, &z[0]) ? OK : ERR;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    if (nx != 1) return ERR; x[0] = ((M *)c)->x; return OK;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    (void)c; if (nx != 1) return ERR; x[0] = 1.0; return OK;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { (void)c; *n = 1; return OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { (void)c; *n = 1; return OK; }
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean np,
                      fmi3Boolean *event, fmi3Boolean *term, fmi3Boolean *early,
                      fmi3Float64 *last) {
    M *m = c; (void)np;
    m->x *= exp(-m->k * h); m->time = t + h;
    *event = *term = *early = fmi3False; *last = t + h; return OK;
}
#endif
"""

MD2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{token}"
  generationTool="isofmu tests" numberOfEventIndicators="1">
  {interfaces}
  <DefaultExperiment startTime="0" stopTime="{stop}" stepSize="{step}"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="z" valueReference="4" causality="local" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
    <Derivatives><Unknown index="3" dependencies="2" dependenciesKind="fixed"/></Derivatives>
    <InitialUnknowns><Unknown index="3" dependencies="2 4" dependenciesKind="dependent dependent"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""

MD3 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{token}"
  generationTool="isofmu tests">
  {interfaces}
  <DefaultExperiment startTime="0" stopTime="{stop}" stepSize="{step}"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="exact" start="1"/>
    <Float64 name="der(x)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1"/>
    <Float64 name="k" valueReference="3" causality="parameter" variability="fixed" initial="exact" start="1"/>
    <Float64 name="z" valueReference="4" causality="local" variability="continuous" initial="calculated"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <ContinuousStateDerivative valueReference="2" dependencies="1" dependenciesKind="fixed"/>
    <InitialUnknown valueReference="2" dependencies="1 3" dependenciesKind="dependent dependent"/>
    <EventIndicator valueReference="4" dependencies="1" dependenciesKind="fixed"/>
  </ModelStructure>
</fmiModelDescription>
"""


def stubs(header, version, provided):
    """C definitions returning fmi<version>Error for every fmi<version>Status function of the
    header's typedefs not in ``provided`` (parameters renamed a0, a1, ...)."""
    text = re.sub(r"/\*.*?\*/", "", Path(header).read_text(), flags=re.S)
    out = []
    for ret, name, params in re.findall(r"typedef\s+(fmi\dStatus)\s+(fmi\d\w+)TYPE\s*\((.*?)\);",
                                        text, flags=re.S):
        if name in provided:
            continue
        args = []
        for i, p in enumerate(" ".join(params.split()).split(",")):
            p = p.strip()
            if len([w for w in re.findall(r"\w+", p) if w != "const"]) == 1:  # a type only
                p = p[:-2] + " x[]" if p.endswith("[]") else p + " x"
            args.append(re.sub(r"\w+(\s*\[\])?$", lambda m: f"a{i}{m.group(1) or ''}", p))
        out.append(f"{ret} {name}({', '.join(args)}) {{ return fmi{version}Error; }}")
    return "\n".join(out) + "\n"


def build(dest, version, interfaces=("CS", "ME"), name="Tiny", fail_after=None, token=TOKEN,
          defines=()):
    """The tiny FMU (FMI ``version`` 2 or 3, with ``interfaces``) as ``dest``; returns it.
    Broken ones: ``fail_after`` (s): its derivatives return an error after that time (ME);
    ``token``: the GUID/instantiationToken its model description says (the binary's is
    TOKEN); ``defines``: TIME_EVENTS or ENDLESS_EVENTS (MODEL_C's update)."""
    import fmpy
    headers = Path(fmpy.__file__).parent / "c-code"
    dest = Path(dest)
    work = dest.with_suffix(".build")
    work.mkdir(parents=True, exist_ok=True)
    source = MODEL_C.replace("TOKEN", f'"{TOKEN}"')
    provided = set(re.findall(r"^\S.*?\b(fmi\d\w+)\(", source, flags=re.M))
    source += "\n#if FMI_VERSION == 2\n" + stubs(headers / "fmi2FunctionTypes.h", 2, provided)
    source += "#else\n" + stubs(headers / "fmi3FunctionTypes.h", 3, provided) + "#endif\n"
    (work / "model.c").write_text(source)
    library = work / f"{name}.so"
    subprocess.run(["gcc", "-std=c99", "-O1", "-Wall", "-shared", "-fPIC",
                    f"-DFMI_VERSION={version}", f"-I{headers}", "-o", str(library),
                    *([f"-DFAIL_AFTER={fail_after!r}"] if fail_after is not None else []),
                    *(f"-D{d}" for d in defines),
                    str(work / "model.c"), "-lm"], check=True, capture_output=True, text=True)
    tags = {"CS": "CoSimulation", "ME": "ModelExchange"}
    extra = {"CS": ' canHandleVariableCommunicationStepSize="true"', "ME": ""}
    elements = "\n  ".join(f'<{tags[k]} modelIdentifier="{name}"{extra[k]}/>'
                           for k in ("ME", "CS") if k in interfaces)
    md = (MD2 if version == 2 else MD3).format(name=name, token=token, interfaces=elements,
                                              stop=STOP, step=STEP)
    platform = "linux64" if version == 2 else "x86_64-linux"
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.write(library, f"binaries/{platform}/{name}.so")
    return dest
