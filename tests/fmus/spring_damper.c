/* A hand-written FMI 2.0 FMU (Model Exchange and Co-Simulation) for the import tests.
 *
 * A mass m on a spring c and a damper d, driven by the input force F:
 *     der(x) = v,   der(v) = (F - c*x - d*v) / m,   output y = x.
 * Deliberately independent of acausal's exporter: own types, own state handling, fixed-step
 * RK4 in Co-Simulation.
 *
 * Build options (-D):
 *   WITH_DIRECTIONAL     implement fmi2GetDirectionalDerivative
 *   ZERO_PARAMETER_DD    ... but report zero derivatives with respect to the parameters
 *                        (the trap of FMUs whose dependency lists omit parameters)
 *   GUID                 the GUID string compiled in (must match modelDescription.xml)
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUID
#define GUID "{spring-damper-test}"
#endif

#define EXPORT __attribute__((visibility("default")))

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded, terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

/* Value references: 0 x, 1 v, 2 der(x), 3 der(v), 4 F, 5 y, 6 m, 7 c, 8 d, 9 x0, 10 v0 */
enum { VR_X, VR_V, VR_DX, VR_DV, VR_F, VR_Y, VR_M, VR_C, VR_D, VR_X0, VR_V0, NVR };

typedef struct {
    double r[NVR];
    double time;
    fmi2CallbackFunctions cb;
    char name[64];
} Instance;

static void logmsg(Instance *I, fmi2Status s, const char *msg) {
    if (I->cb.logger) I->cb.logger(I->cb.componentEnvironment, I->name, s, "logAll", "%s", msg);
}

static void rates(Instance *I) {
    double *r = I->r;
    r[VR_DX] = r[VR_V];
    r[VR_DV] = (r[VR_F] - r[VR_C] * r[VR_X] - r[VR_D] * r[VR_V]) / r[VR_M];
    r[VR_Y] = r[VR_X];
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String location, const fmi2CallbackFunctions *cb,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)type; (void)location; (void)visible; (void)loggingOn;
    if (!guid || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logAll",
                       "spring_damper: GUID %s does not match the compiled-in %s",
                       guid ? guid : "(null)", GUID);
        return NULL;
    }
    Instance *I = calloc(1, sizeof(Instance));
    if (!I) return NULL;
    I->cb = *cb;
    snprintf(I->name, sizeof I->name, "%s", name ? name : "");
    I->r[VR_M] = 1.0; I->r[VR_C] = 4.0; I->r[VR_D] = 0.4; I->r[VR_X0] = 0.1;
    return I;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                                      fmi2Real t0, fmi2Boolean stopDef, fmi2Real tf) {
    (void)tolDef; (void)tol; (void)stopDef; (void)tf;
    ((Instance *)c)->time = t0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *I = c;
    if (I->r[VR_M] <= 0) {
        logmsg(I, fmi2Error, "spring_damper: the mass m must be positive");
        return fmi2Error;
    }
    I->r[VR_X] = I->r[VR_X0];
    I->r[VR_V] = I->r[VR_V0];
    rates(I);
    return fmi2OK;
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              fmi2Real value[]) {
    Instance *I = c;
    rates(I);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NVR) { logmsg(I, fmi2Error, "fmi2GetReal: bad value reference"); return fmi2Error; }
        value[k] = I->r[vr[k]];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real value[]) {
    Instance *I = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NVR) { logmsg(I, fmi2Error, "fmi2SetReal: bad value reference"); return fmi2Error; }
        I->r[vr[k]] = value[k];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *I = c, *copy = *s ? *s : malloc(sizeof(Instance));
    if (!copy) return fmi2Error;
    *copy = *I;
    *s = copy;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    *(Instance *)c = *(Instance *)s;
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; free(*s); *s = NULL; return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; *n = 0; return fmi2Error;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                               size_t nu, const fmi2ValueReference z[],
                                               size_t nz, const fmi2Real dz[], fmi2Real du[]) {
#ifdef WITH_DIRECTIONAL
    Instance *I = c;
    double *r = I->r, dr[NVR] = {0};
    for (size_t k = 0; k < nz; k++) {
        if (z[k] >= NVR) return fmi2Error;
        dr[z[k]] += dz[k];
    }
#ifdef ZERO_PARAMETER_DD
    dr[VR_M] = dr[VR_C] = dr[VR_D] = 0.0;
#endif
    double acc = (r[VR_F] - r[VR_C] * r[VR_X] - r[VR_D] * r[VR_V]) / r[VR_M];
    double ddx = dr[VR_V];
    double ddv = (dr[VR_F] - dr[VR_C] * r[VR_X] - r[VR_C] * dr[VR_X] - dr[VR_D] * r[VR_V]
                  - r[VR_D] * dr[VR_V] - acc * dr[VR_M]) / r[VR_M];
    for (size_t k = 0; k < nu; k++) {
        switch (u[k]) {
        case VR_DX: du[k] = ddx; break;
        case VR_DV: du[k] = ddv; break;
        case VR_Y: du[k] = dr[VR_X]; break;
        default: du[k] = u[k] < NVR ? dr[u[k]] : 0.0;
        }
    }
    return fmi2OK;
#else
    (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du;
    logmsg(c, fmi2Error, "fmi2GetDirectionalDerivative is not provided");
    return fmi2Error;
#endif
}

/* Model Exchange */
EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    (void)c; memset(e, 0, sizeof *e); return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet,
                                              fmi2Boolean *enter, fmi2Boolean *term) {
    (void)c; (void)noSet; *enter = 0; *term = 0; return fmi2OK;
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Instance *)c)->time = t; return fmi2OK; }
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Instance *I = c;
    if (n != 2) return fmi2Error;
    I->r[VR_X] = x[0]; I->r[VR_V] = x[1];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Instance *I = c;
    if (n != 2) return fmi2Error;
    rates(I);
    dx[0] = I->r[VR_DX]; dx[1] = I->r[VR_DV];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    (void)c; (void)z; return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Instance *I = c;
    if (n != 2) return fmi2Error;
    x[0] = I->r[VR_X]; x[1] = I->r[VR_V];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return fmi2OK;
}

/* Co-Simulation: classical RK4 with substeps of at most 1e-3 s. */
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    Instance *I = c;
    int n = (int)(h / 1e-3) + 1;
    double dt = h / n, *r = I->r;
    for (int k = 0; k < n; k++) {
        double x = r[VR_X], v = r[VR_V], k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
        rates(I); k1x = r[VR_DX]; k1v = r[VR_DV];
        r[VR_X] = x + 0.5 * dt * k1x; r[VR_V] = v + 0.5 * dt * k1v;
        rates(I); k2x = r[VR_DX]; k2v = r[VR_DV];
        r[VR_X] = x + 0.5 * dt * k2x; r[VR_V] = v + 0.5 * dt * k2v;
        rates(I); k3x = r[VR_DX]; k3v = r[VR_DV];
        r[VR_X] = x + dt * k3x; r[VR_V] = v + dt * k3v;
        rates(I); k4x = r[VR_DX]; k4v = r[VR_DV];
        r[VR_X] = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
        r[VR_V] = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
    rates(I);
    I->time = t + h;
    return fmi2OK;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *I = c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = I->time;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
