/* The models of the hand-written event FMUs (events.c: FMI 2.0, events3.c: FMI 3.0),
 * independent of the FMI version.
 *
 * Two models (select with -D):
 *   BALL  a ball falling under gravity g from h0 and bouncing off h = 0 with restitution e:
 *             der(h) = v,  der(v) = -g,  event indicator z = h;
 *         at an event with h <= 0 and v < 0 the FMU sets v := -e*v and reports that its
 *         continuous states changed.  Outputs: height = h, events.
 *   STEP  a step of the output y from 0 to A at the time event T (announced as the next
 *         event time at initialization), integrated into the state x: der(x) = y.  With
 *         t_stop > 0 a second time event at t_stop asks to terminate the simulation.  With
 *         t_poll > 0 the step comes instead as a step event: completedIntegratorStep asks
 *         for event mode at the first completed step at or after t_poll.  Outputs: y,
 *         events.
 * Both count the calls of enterEventMode in the output ``events``.
 *
 * The Model Exchange state machine is enforced (each function in the modes the standard
 * allows it, an error status and a log message otherwise), so the tests also check that the
 * importer calls the FMU in a legal order.  Deliberately independent of acausal's exporter.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUID
#define GUID "{events-test}"
#endif

#define EXPORT __attribute__((visibility("default")))

/* The status codes of FMI 2.0 and 3.0 agree (fmi2OK / fmi3OK, fmi2Error / fmi3Error). */
#define STATUS_OK 0
#define STATUS_ERROR 3

#if defined(BALL)
/* 0 h, 1 v, 2 der(h), 3 der(v), 4 g, 5 e, 6 h0, 7 height, 8 events, 9 z (FMI 3.0) */
enum { VR_H, VR_V, VR_DH, VR_DV, VR_G, VR_E, VR_H0, VR_HEIGHT, VR_EVENTS, VR_Z, NVR };
#define NX 2
#define NZ 1
static const unsigned STATES[NX] = {VR_H, VR_V};
static const unsigned DERIVATIVES[NX] = {VR_DH, VR_DV};
#elif defined(STEP)
/* 0 x, 1 der(x), 2 T, 3 A, 4 t_stop, 5 y, 6 events, 7 t_poll */
enum { VR_X, VR_DX, VR_T, VR_A, VR_TSTOP, VR_Y, VR_EVENTS, VR_TPOLL, NVR };
#define NX 1
#define NZ 0
static const unsigned STATES[NX] = {VR_X};
static const unsigned DERIVATIVES[NX] = {VR_DX};
#else
#error "define BALL or STEP"
#endif

/* Modes of the Model Exchange state machine. */
enum { INSTANTIATED = 1, INIT = 2, EVENT = 4, CONT = 8, TERMINATED = 16 };

typedef struct Instance Instance;
struct Instance {
    double r[NVR];
    double time;
    int mode;
    char name[64];
    void (*log)(Instance *, int status, const char *message);   /* set by the FMI layer */
    void *environment;                                           /* ... and its data */
    const void *callbacks;
};

/* What one event update reports (fmi2EventInfo / the outputs of fmi3UpdateDiscreteStates). */
typedef struct {
    int terminate, states_changed, time_defined;
    double next_time;
} Update;

/* Nonzero (and a log message) unless the instance is in one of the modes `allowed`. */
static int illegal(Instance *I, int allowed, const char *function) {
    char msg[160];
    if (I->mode & allowed) return 0;
    snprintf(msg, sizeof msg, "events: %s called in mode %d (not allowed there)", function,
             I->mode);
    I->log(I, STATUS_ERROR, msg);
    return 1;
}
#define REQUIRE(allowed) do { if (illegal(I, (allowed), __func__)) return STATUS_ERROR; } while (0)

static void defaults(Instance *I) {
    memset(I->r, 0, sizeof I->r);
    I->time = 0.0;
#if defined(BALL)
    I->r[VR_G] = 9.81; I->r[VR_E] = 0.8; I->r[VR_H0] = 1.0;
#else
    I->r[VR_T] = 0.5; I->r[VR_A] = 1.0;
#endif
}

static void rates(Instance *I) {
    double *r = I->r;
#if defined(BALL)
    r[VR_DH] = r[VR_V];
    r[VR_DV] = -r[VR_G];
    r[VR_HEIGHT] = r[VR_H];
    r[VR_Z] = r[VR_H];
#else
    r[VR_DX] = r[VR_Y];
#endif
}

static void initial_values(Instance *I) {
#if defined(BALL)
    I->r[VR_H] = I->r[VR_H0];
    I->r[VR_V] = 0.0;
#else
    I->r[VR_X] = 0.0;
    I->r[VR_Y] = I->time >= I->r[VR_T] ? I->r[VR_A] : 0.0;
#endif
    rates(I);
}

/* The discrete part, evaluated in event mode at the current time and states. */
static void event_update(Instance *I, Update *u) {
    double *r = I->r;
    memset(u, 0, sizeof *u);
#if defined(BALL)
    if (r[VR_H] <= 0 && r[VR_V] < 0) {
        r[VR_V] = -r[VR_E] * r[VR_V];
        u->states_changed = 1;
    }
#else
    if (I->time >= r[VR_T] || (r[VR_TPOLL] > 0 && I->time >= r[VR_TPOLL])) r[VR_Y] = r[VR_A];
    if (r[VR_TSTOP] > 0 && I->time >= r[VR_TSTOP]) u->terminate = 1;
    if (I->time < r[VR_T]) {
        u->time_defined = 1;
        u->next_time = r[VR_T];
    } else if (r[VR_TSTOP] > 0 && I->time < r[VR_TSTOP]) {
        u->time_defined = 1;
        u->next_time = r[VR_TSTOP];
    }
#endif
    rates(I);
}

/* completedIntegratorStep: whether the model asks for event mode (a step event). */
static int step_event(Instance *I) {
#if defined(STEP)
    return I->r[VR_TPOLL] > 0 && I->time >= I->r[VR_TPOLL] && I->r[VR_Y] != I->r[VR_A];
#else
    (void)I;
    return 0;
#endif
}

static int get_values(Instance *I, const unsigned vr[], size_t n, double value[]) {
    rates(I);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NVR) { I->log(I, STATUS_ERROR, "events: bad value reference"); return STATUS_ERROR; }
        value[k] = I->r[vr[k]];
    }
    return STATUS_OK;
}

/* Only parameters are settable (tunable ones in event mode too). */
static int set_values(Instance *I, const unsigned vr[], size_t n, const double value[]) {
    REQUIRE(INSTANTIATED | INIT | EVENT);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NVR) { I->log(I, STATUS_ERROR, "events: bad value reference"); return STATUS_ERROR; }
        I->r[vr[k]] = value[k];
    }
    return STATUS_OK;
}

static int set_states(Instance *I, const double x[], size_t n) {
    REQUIRE(CONT);
    if (n != NX) return STATUS_ERROR;
    for (size_t k = 0; k < NX; k++) I->r[STATES[k]] = x[k];
    return STATUS_OK;
}

static int get_states(Instance *I, double x[], size_t n) {
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NX) return STATUS_ERROR;
    for (size_t k = 0; k < NX; k++) x[k] = I->r[STATES[k]];
    return STATUS_OK;
}

static int get_derivatives(Instance *I, double dx[], size_t n) {
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NX) return STATUS_ERROR;
    rates(I);
    for (size_t k = 0; k < NX; k++) dx[k] = I->r[DERIVATIVES[k]];
    return STATUS_OK;
}

static int get_indicators(Instance *I, double z[], size_t n) {
    REQUIRE(INIT | EVENT | CONT | TERMINATED);
    if (n != NZ) return STATUS_ERROR;
#if defined(BALL)
    z[0] = I->r[VR_H];
#else
    (void)z;
#endif
    return STATUS_OK;
}

static int enter_event_mode(Instance *I) {
    REQUIRE(CONT);
    I->mode = EVENT;
    I->r[VR_EVENTS] += 1;
    return STATUS_OK;
}

static int enter_continuous_time_mode(Instance *I) {
    REQUIRE(EVENT);
    I->mode = CONT;
    return STATUS_OK;
}

static int set_time(Instance *I, double t) {
    REQUIRE(EVENT | CONT);
    I->time = t;
    return STATUS_OK;
}

static Instance *new_instance(const char *name) {
    Instance *I = calloc(1, sizeof(Instance));
    if (!I) return NULL;
    snprintf(I->name, sizeof I->name, "%s", name ? name : "");
    defaults(I);
    I->mode = INSTANTIATED;
    return I;
}
