/* Hand-written FMI 2.0 Model Exchange FMUs with events, for the import tests.
 *
 * One source, two models (select with -D):
 *   BALL  a ball falling under gravity g from h0 and bouncing off h = 0 with restitution e:
 *             der(h) = v,  der(v) = -g,  event indicator z = h;
 *         at an event with h <= 0 and v < 0 the FMU sets v := -e*v and reports
 *         valuesOfContinuousStatesChanged.  Outputs: height = h, events.
 *   STEP  a step of the output y from 0 to A at the time event T (announced as nextEventTime
 *         at initialization), integrated into the state x: der(x) = y.  With t_stop > 0 a
 *         second time event at t_stop sets terminateSimulation.  With t_poll > 0 the step
         comes instead as a step event: completedIntegratorStep asks for event mode at the
         first completed step at or after t_poll.  Outputs: y, events.
 * Both count the calls of fmi2EnterEventMode in the output ``events``.
 *
 * The FMI 2.0 state machine of Model Exchange is enforced (each function in the modes the
 * standard allows it, fmi2Error and a log message otherwise), so the tests also check that
 * the importer calls the FMU in a legal order.  Deliberately independent of acausal's
 * exporter.  -DGUID sets the compiled-in GUID.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUID
#define GUID "{events-test}"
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

#if defined(BALL)
/* 0 h, 1 v, 2 der(h), 3 der(v), 4 g, 5 e, 6 h0, 7 height, 8 events */
enum { VR_H, VR_V, VR_DH, VR_DV, VR_G, VR_E, VR_H0, VR_HEIGHT, VR_EVENTS, NVR };
#define NX 2
#define NZ 1
static const fmi2ValueReference STATES[NX] = {VR_H, VR_V};
static const fmi2ValueReference DERIVATIVES[NX] = {VR_DH, VR_DV};
#elif defined(STEP)
/* 0 x, 1 der(x), 2 T, 3 A, 4 t_stop, 5 y, 6 events, 7 t_poll */
enum { VR_X, VR_DX, VR_T, VR_A, VR_TSTOP, VR_Y, VR_EVENTS, VR_TPOLL, NVR };
#define NX 1
#define NZ 0
static const fmi2ValueReference STATES[NX] = {VR_X};
static const fmi2ValueReference DERIVATIVES[NX] = {VR_DX};
#else
#error "define BALL or STEP"
#endif

/* Modes of the FMI 2.0 Model Exchange state machine. */
enum { INSTANTIATED = 1, INIT = 2, EVENT = 4, CONT = 8, TERMINATED = 16 };

typedef struct {
    double r[NVR];
    double time;
    int mode;
    fmi2CallbackFunctions cb;
    char name[64];
} Instance;

static void logmsg(Instance *I, fmi2Status s, const char *msg) {
    if (I->cb.logger) I->cb.logger(I->cb.componentEnvironment, I->name, s, "logAll", "%s", msg);
}

/* fmi2Error unless the instance is in one of the modes `allowed`. */
static int illegal(Instance *I, int allowed, const char *function) {
    char msg[160];
    if (I->mode & allowed) return 0;
    snprintf(msg, sizeof msg, "events: %s called in mode %d (not allowed there)", function,
             I->mode);
    logmsg(I, fmi2Error, msg);
    return 1;
}
#define REQUIRE(allowed) do { if (illegal(I, (allowed), __func__)) return fmi2Error; } while (0)

static void defaults(Instance *I) {
    memset(I->r, 0, sizeof I->r);
#if defined(BALL)
    I->r[VR_G] = 9.81; I->r[VR_E] = 0.8; I->r[VR_H0] = 1.0;
#else
    I->r[VR_T] = 0.5; I->r[VR_A] = 1.0; I->r[VR_TSTOP] = 0.0;
#endif
}

static void rates(Instance *I) {
    double *r = I->r;
#if defined(BALL)
    r[VR_DH] = r[VR_V];
    r[VR_DV] = -r[VR_G];
    r[VR_HEIGHT] = r[VR_H];
#else
    r[VR_DX] = r[VR_Y];
#endif
}

/* The discrete part, evaluated in event mode at the current time and states. */
static void event_update(Instance *I, fmi2EventInfo *e) {
    double *r = I->r;
    memset(e, 0, sizeof *e);
#if defined(BALL)
    if (r[VR_H] <= 0 && r[VR_V] < 0) {
        r[VR_V] = -r[VR_E] * r[VR_V];
        e->valuesOfContinuousStatesChanged = 1;
    }
#else
    if (I->time >= r[VR_T] || (r[VR_TPOLL] > 0 && I->time >= r[VR_TPOLL])) r[VR_Y] = r[VR_A];
    if (r[VR_TSTOP] > 0 && I->time >= r[VR_TSTOP]) e->terminateSimulation = 1;
    if (I->time < r[VR_T]) {
        e->nextEventTimeDefined = 1;
        e->nextEventTime = r[VR_T];
    } else if (r[VR_TSTOP] > 0 && I->time < r[VR_TSTOP]) {
        e->nextEventTimeDefined = 1;
        e->nextEventTime = r[VR_TSTOP];
    }
#endif
    rates(I);
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String location, const fmi2CallbackFunctions *cb,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)location; (void)visible; (void)loggingOn;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, GUID) != 0) return NULL;
    Instance *I = calloc(1, sizeof(Instance));
    if (!I) return NULL;
    I->cb = *cb;
    snprintf(I->name, sizeof I->name, "%s", name ? name : "");
    defaults(I);
    I->mode = INSTANTIATED;
    return I;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                                      fmi2Real t0, fmi2Boolean stopDef, fmi2Real tf) {
    Instance *I = c;
    (void)tolDef; (void)tol; (void)stopDef; (void)tf;
    REQUIRE(INSTANTIATED);
    I->time = t0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *I = c;
    REQUIRE(INSTANTIATED);
    I->mode = INIT;
    return fmi2OK;
}
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *I = c;
    REQUIRE(INIT);
#if defined(BALL)
    I->r[VR_H] = I->r[VR_H0];
    I->r[VR_V] = 0.0;
#else
    I->r[VR_X] = 0.0;
    I->r[VR_Y] = I->time >= I->r[VR_T] ? I->r[VR_A] : 0.0;
#endif
    rates(I);
    I->mode = EVENT;
    return fmi2OK;
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *I = c;
    I->mode = TERMINATED;
    return fmi2OK;
}
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Instance *I = c;
    defaults(I);
    I->time = 0.0;
    I->mode = INSTANTIATED;
    return fmi2OK;
}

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
    /* Only parameters are settable (tunable: in event mode too). */
    REQUIRE(INSTANTIATED | INIT | EVENT);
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
    (void)c; (void)s; return fmi2Error;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)c; (void)s; return fmi2Error;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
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
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du; return fmi2Error;
}

/* Model Exchange */
EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *I = c;
    REQUIRE(CONT);
    I->mode = EVENT;
    I->r[VR_EVENTS] += 1;
    return fmi2OK;
}
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    Instance *I = c;
    REQUIRE(EVENT);
    event_update(I, e);
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *I = c;
    REQUIRE(EVENT);
    I->mode = CONT;
    return fmi2OK;
}
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet,
                                              fmi2Boolean *enter, fmi2Boolean *term) {
    Instance *I = c;
    (void)noSet;
    REQUIRE(CONT);
    *enter = 0; *term = 0;
#if defined(STEP)
    *enter = I->r[VR_TPOLL] > 0 && I->time >= I->r[VR_TPOLL] && I->r[VR_Y] != I->r[VR_A];
#endif
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    Instance *I = c;
    REQUIRE(EVENT | CONT);
    I->time = t;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Instance *I = c;
    REQUIRE(CONT);
    if (n != NX) return fmi2Error;
    for (size_t k = 0; k < NX; k++) I->r[STATES[k]] = x[k];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Instance *I = c;
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NX) return fmi2Error;
    rates(I);
    for (size_t k = 0; k < NX; k++) dx[k] = I->r[DERIVATIVES[k]];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    Instance *I = c;
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NZ) return fmi2Error;
#if defined(BALL)
    z[0] = I->r[VR_H];
#else
    (void)z;
#endif
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Instance *I = c;
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NX) return fmi2Error;
    for (size_t k = 0; k < NX; k++) x[k] = I->r[STATES[k]];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return fmi2OK;
}
