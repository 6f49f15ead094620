/* acausal FMU runtime core: instance, initialization, integrator, value references.
 *
 * Value references: [0, nv) the model's reported variables in the order of the casadi
 * function am_vars, then np parameters, nu inputs and finally time (the independent
 * variable). Which variables can be set, and when, follows from the generated tables:
 * am_var_start[k] >= 0 marks a variable whose start value is fixed (an initial condition,
 * FMI initial="exact"), am_var_state[k] >= 0 a continuous state (for non-fixed states the
 * start value is the Newton guess, FMI initial="approx").
 *
 * Co-Simulation of a continuous model integrates with a variable-order BDF/NDF (below, at
 * AM_BDF_MAX_ORDER) and its interpolating polynomial as dense output; of a hybrid model, and
 * of a continuous one whose inputs change at short communication steps (use_bdf), with
 * Rodas3 (Sandu et al. 1997: 4-stage, order 3 with an embedded order-2 estimate, L-stable,
 * stiffly accurate) and cubic Hermite dense output. Both take a variable step size from the
 * tolerance and a banded LU with partial pivoting (the generator orders the Jacobian to a
 * small bandwidth). Internal steps do not stop at communication points, so the results do
 * not depend on the communication step size; they restart where inputs or parameters
 * change, and stop exactly at time events.
 *
 * Hybrid models (acausal/reduced.py): every model function also takes d = [event
 * conditions; pre() values of the discrete variables; initial()], held constant between
 * events. The event iteration (acausal.simulation._Run._event_iteration, Modelica's) updates
 * d: with the pre() values fixed, the conditions are solved to consistency with the
 * relations they imply (the mixed system, acausal.events.consistent_conditions: fixed-point
 * iteration, and a search where it cycles), then the pre() values become the discrete
 * variables (am_disc) and the when-clauses that became true fire (reinit of states), until
 * nothing changes. Model Exchange reports the relations' zero-crossing functions
 * (am_cross) as event indicators and iterates in fmi2NewDiscreteStates /
 * fmi3UpdateDiscreteStates. Co-Simulation compares the relations after each accepted step
 * with the held conditions and, where one flipped, locates the first event by bisection on
 * re-steps from the step's start (as simulate() does with its integrator), iterates there
 * and restarts; many events in a row within one communication step (Model Exchange: within
 * 1/500 of the experiment) are chattering, an error (acausal.events.ChatterGuard). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "acausal_fmu.h"

/* Must agree with the casadi_int option given to casadi's CodeGenerator. */
typedef long long int casadi_int;
typedef int (*CasadiFunction)(const double **arg, double **res, casadi_int *iw, double *w,
                              int mem);
typedef int (*CasadiWork)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                          casadi_int *sz_w);

#define AM_DECLARE(f)                                                                  \
    int f(const double **arg, double **res, casadi_int *iw, double *w, int mem);       \
    int f##_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,            \
                 casadi_int *sz_w);                                                    \
    const casadi_int *f##_sparsity_out(casadi_int i);
AM_DECLARE(am_ode)      /* (t, x, u, p, d) -> xdot */
AM_DECLARE(am_vars)     /* (t, x, u, p, d) -> every reported variable */
AM_DECLARE(am_jac)      /* (t, x, u, p, d) -> d xdot/dx (sparse), d xdot/dt */
AM_DECLARE(am_init)     /* (t, y, u, p, d, s) -> residual of the initial system in y = (x, w) */
AM_DECLARE(am_init_jac) /* (t, y, u, p, d, s) -> its Jacobian d r/dy (sparse) */
AM_DECLARE(am_vars_fwd) /* (t, x, u, p, d, dx, du, dp) -> d vars */
AM_DECLARE(am_init_fwd) /* (t, y, u, p, d, s, dy, du, dp, ds) -> d r */
AM_DECLARE(am_starts)   /* (t, x, u, p, d, s) -> residual of every fixed start value,
                         * then of each left-over initial equation */
AM_DECLARE(am_rel)      /* (t, x, u, p, d) -> truth (0/1) of each event relation */
AM_DECLARE(am_ties)     /* (t, x, u, p, d) -> 1 where a relation's sides are equal up to
                           rounding (acausal.events.relation_ties) */
AM_DECLARE(am_cross)    /* (t, x, u, p, d) -> zero-crossing function of each relation */
AM_DECLARE(am_disc)     /* (t, x, u, p, d) -> discrete variables (pre sources), when
                           conditions, reinit values */
AM_DECLARE(am_loop)     /* (t, x, u, p, d) -> residuals of the implicit algebraic variables
                           at Newton's solution, their bounds, that solution */
AM_DECLARE(am_events)   /* (p) -> the time events, in any order */

/* Generated model data (acausal_model_data.c). */
extern const double am_p0[], am_s0[], am_xguess[], am_xnominal[], am_d0[];
extern const double am_wguess[];
/* Co-Simulation's relative tolerance when the importer defines none: the experiment's. */
extern const double am_rtol0;
extern const int am_ny;
extern const int am_var_state[], am_var_start[], am_red[], am_state_var[], am_start_var[];
extern const int am_reinit_state[], am_reinit_when[];
/* States whose fixed start is a selected initial condition on the state itself
 * (ReducedModel.exact_starts): after Newton they take it exactly. */
extern const int am_nexact, am_exact_state[], am_exact_start[];
/* The variable (index into am_names) of each pre() value held in d, and the names of the
 * event conditions, for messages. */
extern const int am_pre_var[];
extern const char *const am_cond_names[];
extern const char *const am_names[];
extern const char *const am_init_rows[], *const am_init_cols[];
/* Implicit algebraic variables (acausal/fmi/implicit.py): how many, their names, and per
 * residual the variables it contains. */
extern const int am_nz;
extern const char *const am_loop_rows[], *const am_loop_cols[];
extern const int am_nredinit;
extern const char *const am_red_init[];
extern const int am_jpos[], am_jkl, am_jku, am_irow[], am_icol[], am_icol_old[], am_ikl, am_iku;

#define AM_MAGIC 0x61634632u /* "acF2": layout tag of snapshots and serialized states */
#define AM_MAX_STEPS 5000000L
#define AM_NEWTON_ITER 50
/* Co-Simulation's absolute tolerance per unit of a state's nominal, relative to the
 * tolerance: FMI's recommended nominal * tolerance * 0.01, and simulate()'s default
 * atol / rtol. At tolerance * nominal, PreLoad's outer contact (its deflection approaching
 * s_rel0 at 1e-5 m/s) opened 2 ms early and the dense output of its 2 s stiff steps put
 * the spool at 6e-3 m/s instead of 1e-5. */
#define AM_ATOL_FACTOR 0.01
/* As acausal.services.DENSE_FALLBACK: the largest initial system whose singular Jacobian
 * gives a least-squares Newton step (dense, n^2 doubles) instead of an error. */
#define AM_DENSE_FALLBACK 2000
/* As acausal.simulation: event iterations at one instant, and the relative width to which
 * Co-Simulation brackets an event time. */
#define AM_MAX_EVENT_ITER 50
#define AM_EVENT_TOL 1e-13
#define AM_HYSTERESIS 1e-10
/* Co-Simulation of a hybrid model: the relations are also checked at this many interior
 * points of each step's dense output (a step may cross a relation twice), and steps are
 * at most AM_HYBRID_MAX_STEP of the experiment's duration, or without a stop time at most
 * the communication step (the error estimate alone lets a step of an exactly integrated
 * motion, such as a free flight, grow past several events). */
#define AM_DENSE_CHECKS 4
#define AM_HYBRID_MAX_STEP 0.02
/* Co-Simulation of a continuous model (no event conditions) integrates with a variable
 * order (1 to 5), variable step BDF/NDF (scipy.integrate.BDF, after Shampine and
 * Reichelt's ode15s), its Newton iteration reusing the Jacobian and the LU as CVODE does:
 * the Newton convergence test and the rate estimate are CVODE's (nlscoef 0.1, crdown
 * 0.3, rdiv 2, at most 4 iterations), a Jacobian is evaluated at a start, after a
 * Newton failure and after AM_BDF_JAC_AGE steps, and the iteration matrix I - c J is
 * refactorized where c moved by more than AM_BDF_DGMAX (the solve rescaled for the
 * change in between, CVODE's 2 / (1 + gamrat)). */
#define AM_BDF_MAX_ORDER 5
#define AM_BDF_NEWTON_ITER 4
#define AM_BDF_NLS_COEF 0.1
#define AM_BDF_CRDOWN 0.3
#define AM_BDF_RDIV 2.0
#define AM_BDF_JAC_AGE 50
#define AM_BDF_DGMAX 0.3
#define AM_BDF_MIN_FACTOR 0.2
#define AM_BDF_MAX_FACTOR 10.0
#define AM_BDF_MIN_SPAN 20.0
/* As acausal.events: fixed-point iterations of the mixed system before its cycle is
 * searched, the relations searched exhaustively there (2^14 evaluations at most), and the
 * events in a row, all within one communication step, that count as chattering. Model
 * Exchange has no communication step: its window is simulate()'s default output interval,
 * the experiment's duration over AM_ME_CHATTER_POINTS. */
#define AM_MAX_MIXED_ITER 100
#define AM_MAX_SEARCH_BITS 14
#define AM_CHATTER_EVENTS 100
#define AM_ME_CHATTER_POINTS 500

/* Banded matrix in LAPACK gbtrf layout: element (i, j) at ab[kl + ku + i - j + j*ld]. */
typedef struct {
    int n, kl, ku, ld;
    double *ab;
    int *ipiv;
} Band;

/* Everything an FMU state holds: the snapshot is one allocation, copied as a whole. */
typedef struct {
    unsigned magic;
    int nx, nu, np, ns;
    int mode, ig_valid, init_dirty, stop_defined;
    int pending; /* CS: an event (state or time) at ig_t1 waits for its event iteration (a
                  * continuous model's BDF: for its restart at a time event) */
    /* CS chattering guard: events in the current row, the first one's time (a restored
     * state restores the row with it) */
    int chatter_n;
    double chatter_t0;
    double t, ig_t0, ig_t1, ig_h, rtol, t_start, t_stop;
    /* CS BDF (continuous models): order, accepted steps at the current step size and
     * since the Jacobian in bjac (-1: none), the Newton convergence rate, and c = h/alpha
     * of the factorized iteration matrix (0: none); solver_rodas: Rodas3 integrates the
     * continuous model for now (use_bdf). The history and Jacobian are part of
     * the state so that a restored state continues bit for bit as the original did. */
    int bdf_order, bdf_equal, bdf_jac_age, solver_rodas;
    double bdf_crate, bdf_lu_c;
    double data[]; /* x, u, p, s, ig_x0, ig_f0, ig_x1, ig_f1, d, chatter, bdf_D, bjac */
} Snapshot;

struct AmInstance {
    char name[256];
    int co_simulation, logging_on;
    void *env;
    AmLogger logger;
    AmAlloc alloc;
    AmFree dealloc;
    Snapshot *st;
    size_t snapshot_bytes;
    /* views into st->data; chatter: per condition and pre() value, how often it changed
     * at the events of the current row */
    double *x, *u, *p, *s, *ig_x0, *ig_f0, *ig_x1, *ig_f1, *d, *chatter;
    /* BDF: the differences of the interpolating polynomial, AM_BDF_MAX_ORDER + 3 rows of
     * nx (scipy.integrate.BDF's D), and the Jacobian's nonzeros */
    double *bdf_D, *bjac;
    /* scratch, not part of the state */
    double *v, *xdot, *k[4], *ytmp, *rhs, *ft, *jnz, *atol, *r, *dx, *du, *dp, *ds, *dv;
    double *bsc; /* BDF: the error scale */
    double *zeros;
    /* initial system in y = (x, w): unknowns, trial point, residual, step, scratch,
     * Jacobian nonzeros, zero seeds */
    double *y, *yt, *yr, *ystep, *yrhs, *ynz, *yzeros;
    /* its dense copy and scratch for a least-squares step, allocated on first use */
    double *ydense, *ywork;
    int *yperm;
    /* hybrid scratch: relations, their ties, new d, discretes, whens (now, before), reinit
     * values, crossings, a re-stepped state, the initial guess */
    double *c, *tie, *dnew, *q, *wh, *wh0, *rv, *g, *xe, *xguess;
    int *fired;
    /* the mixed system: its iterates (AM_MAX_MIXED_ITER + 1 vectors of nc), a candidate,
     * its relations, the best consistent one, the relations searched, those that rejected
     * candidates flip outside them (0/1 per relation); d before an event */
    double *hist, *cand, *crel, *cbest, *dprev;
    int *bits, *more;
    double window; /* the chattering guard's window: CS the communication step, ME
                    * simulate()'s default output interval */
    int v_valid;
    /* the time events at the current parameters, sorted; valid until a parameter changes */
    double *tev;
    int tev_valid;
    Band w, ij;
    int lu_ok; /* w holds the LU of I - bdf_lu_c J(bjac): false after a restored state */
    const double **arg;
    double **res;
    casadi_int *iw;
    double *work;
    long steps, rejected, events, jacs, lus; /* CS statistics, logged at termination */
    /* residuals, bounds and values of the implicit algebraic variables, and the diagnosis
     * of the last unconverged solution, logged before the next error */
    double *loop_r, *loop_b, *loop_z;
    char loop_msg[512];
};

/* ---------------------------------------------------------------- small helpers */

static int imax(int a, int b) { return a > b ? a : b; }
static int imin(int a, int b) { return a < b ? a : b; }

static void *take(AmInstance *I, size_t n, size_t size) {
    return I->alloc(n > 0 ? n : 1, size);
}

void am_log(AmInstance *I, int status, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    if (!I->logger || (status < AM_WARNING && !I->logging_on)) return;
    if (status >= AM_ERROR && I->loop_msg[0]) {
        /* The cause of the error being logged: say it first. */
        I->logger(I, AM_ERROR, "logStatusError", I->loop_msg);
        I->loop_msg[0] = '\0';
    }
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    I->logger(I, status,
              status >= AM_ERROR ? "logStatusError"
              : status == AM_WARNING ? "logStatusWarning" : "logAll",
              msg);
}

static const char *mode_name(int mode) {
    switch (mode) {
    case AM_INSTANTIATED: return "Instantiated";
    case AM_INIT: return "Initialization Mode";
    case AM_EVENT: return "Event Mode";
    case AM_CONT: return "Continuous-Time Mode";
    case AM_STEP: return "Step Mode";
    case AM_TERMINATED: return "Terminated";
    default: return "an error state";
    }
}

int am_check_mode(AmInstance *I, int allowed, const char *function) {
    if (!(I->st->mode & allowed)) {
        am_log(I, AM_ERROR, "%s must not be called in %s", function,
               mode_name(I->st->mode));
        return AM_ERROR;
    }
    return AM_OK;
}

int am_mode(const AmInstance *I) { return I->st->mode; }
const char *am_instance_name(const AmInstance *I) { return I->name; }
void *am_environment(const AmInstance *I) { return I->env; }
int am_logging_on(const AmInstance *I) { return I->logging_on; }
void am_set_logging(AmInstance *I, int on) { I->logging_on = on; }
int am_is_co_simulation(const AmInstance *I) { return I->co_simulation; }
double am_time(const AmInstance *I) { return I->st->t; }

static const char *vr_name(unsigned vr) {
    return vr <= (unsigned)(am_nv + am_np + am_nu + am_nc) ? am_names[vr] : "(unknown)";
}

static int fail(AmInstance *I, const char *fmt, const char *what, double t) {
    am_log(I, AM_ERROR, fmt, what, t);
    I->st->mode = AM_FAILED;
    return AM_ERROR;
}

/* ---------------------------------------------------------------- casadi calls */

/* A model function of (t, x, u, p, d, ...) refused because Newton's method did not solve
 * the implicit algebraic variables there: name an unknown that diverged, else the residual
 * furthest above its bound (NaN first), and keep the message for the error that follows. */
static void diagnose_loop(AmInstance *I, const double *const *in) {
    static const char what[] = "Newton's method for the implicit algebraic variables did "
                               "not converge at";
    double worst = -1.0;
    int i, k = 0;
    for (i = 0; i < 5; i++) I->arg[i] = in[i];
    I->res[0] = I->loop_r;
    I->res[1] = I->loop_b;
    I->res[2] = I->loop_z;
    if (am_loop(I->arg, I->res, I->iw, I->work, 0)) return;
    for (i = 0; i < am_nz; i++) {
        if (!isfinite(I->loop_z[i])) {
            snprintf(I->loop_msg, sizeof I->loop_msg, "%s: %s t=%.17g: it diverged (%s = %g)",
                     I->name, what, in[0][0], am_loop_cols[i], I->loop_z[i]);
            return;
        }
    }
    for (i = 0; i < am_nz; i++) {
        double q = fabs(I->loop_r[i]) / I->loop_b[i];
        if (isnan(q)) { k = i; break; }
        if (q > worst) { worst = q; k = i; }
    }
    snprintf(I->loop_msg, sizeof I->loop_msg,
             "%s: %s t=%.17g: residual %d of %d (an equation in %s) is %g, above its "
             "tolerance %g", I->name, what, in[0][0], k + 1, am_nz, am_loop_rows[k],
             I->loop_r[k], I->loop_b[k]);
}

static int call(AmInstance *I, CasadiFunction f, int n_in, const double *const *in,
                int n_out, double *const *out) {
    int i, status;
    for (i = 0; i < n_in; i++) I->arg[i] = in[i];
    for (i = 0; i < n_out; i++) I->res[i] = out[i];
    status = f(I->arg, I->res, I->iw, I->work, 0);
    /* The initial system solves z with the other unknowns; every other function solves z
     * inside and refuses an unconverged solution. */
    if (status && am_nz > 0 && f != am_init && f != am_init_jac && f != am_init_fwd)
        diagnose_loop(I, in);
    return status;
}

static int eval_ode(AmInstance *I, double t, const double *x, double *xdot) {
    const double *in[5] = {&t, x, I->u, I->p, I->d};
    double *out[1] = {xdot};
    return call(I, am_ode, 5, in, 1, out);
}

static int eval_vars(AmInstance *I) {
    if (!I->v_valid) {
        const double *in[5] = {&I->st->t, I->x, I->u, I->p, I->d};
        double *out[1] = {I->v};
        if (call(I, am_vars, 5, in, 1, out)) return AM_ERROR;
        I->v_valid = 1;
    }
    return AM_OK;
}

static int eval_rel(AmInstance *I, double t, const double *x, const double *d, double *c) {
    const double *in[5] = {&t, x, I->u, I->p, d};
    double *out[1] = {c};
    return call(I, am_rel, 5, in, 1, out);
}

static int eval_ties(AmInstance *I, double t, const double *x, const double *d,
                     double *tie) {
    const double *in[5] = {&t, x, I->u, I->p, d};
    double *out[1] = {tie};
    return call(I, am_ties, 5, in, 1, out);
}

/* The event indicators: each relation's zero-crossing function g (the relation holds
 * where g > 0, or g >= 0 for <=) moved by AM_HYSTERESIS away from the held condition, so
 * that at the root an importer locates, the relation has flipped (an importer's root can
 * land on g = 0 exactly, where a strict relation has not). */
static int eval_cross(AmInstance *I, double t, const double *x, double *g) {
    const double *in[5] = {&t, x, I->u, I->p, I->d};
    double *out[1] = {g};
    int i;
    if (call(I, am_cross, 5, in, 1, out)) return 1;
    for (i = 0; i < am_nc; i++) g[i] += I->d[i] > 0.5 ? AM_HYSTERESIS : -AM_HYSTERESIS;
    return 0;
}

/* Discrete variables into I->q, when-conditions into I->wh, reinit values into I->rv. */
static int eval_disc(AmInstance *I, double t, const double *x, const double *d) {
    const double *in[5] = {&t, x, I->u, I->p, d};
    double *out[3] = {I->q, I->wh, I->rv};
    return call(I, am_disc, 5, in, 3, out);
}

/* 1 when a relation at (t, x) differs from its held condition, 0 if none, -1 on failure.
 * One whose sides are equal up to rounding has not flipped (acausal.simulation._Run._flipped):
 * the event iteration may have held it either way there. */
static int flipped(AmInstance *I, double t, const double *x) {
    int i, changed = 0;
    if (am_nc == 0) return 0;
    if (eval_rel(I, t, x, I->d, I->c)) return -1;
    for (i = 0; i < am_nc && !changed; i++) changed = I->c[i] != I->d[i];
    if (!changed) return 0;
    /* The ties only where something changed: most checks find nothing. */
    if (eval_ties(I, t, x, I->d, I->tie)) return -1;
    for (i = 0; i < am_nc; i++)
        if (I->c[i] != I->d[i] && !(I->tie[i] > 0.5)) return 1;
    return 0;
}

static int has_initial_flag(void) { return am_nd > am_nc + am_npre; }

/* ---------------------------------------------------------------- banded LU */

static int band_alloc(AmInstance *I, Band *b, int n, int kl, int ku) {
    b->n = n;
    b->kl = kl;
    b->ku = ku;
    b->ld = 2 * kl + ku + 1;
    b->ab = take(I, (size_t)b->ld * (size_t)n, sizeof(double));
    b->ipiv = take(I, (size_t)n, sizeof(int));
    return b->ab && b->ipiv;
}

static void band_clear(Band *b) { memset(b->ab, 0, sizeof(double) * b->ld * b->n); }

static double *band_at(Band *b, int i, int j) {
    return &b->ab[b->kl + b->ku + i - j + j * b->ld];
}

/* LU with partial pivoting (LAPACK dgbtf2). Returns 0, or 1 + the first zero pivot. */
static int band_lu(Band *b) {
    int n = b->n, kl = b->kl, kv = b->ku + b->kl, ld = b->ld, ju = 0, j, i, c;
    double *ab = b->ab;
    for (j = 0; j < n; j++) {
        int km = imin(kl, n - 1 - j), jp = 0;
        double best = fabs(ab[kv + j * ld]), piv;
        for (i = 1; i <= km; i++) {
            double a = fabs(ab[kv + i + j * ld]);
            if (a > best) { best = a; jp = i; }
        }
        b->ipiv[j] = j + jp;
        if (best == 0.0 || !isfinite(best)) return j + 1;
        ju = imax(ju, imin(j + b->ku + jp, n - 1));
        if (jp != 0)
            for (c = j; c <= ju; c++) {
                double *pa = &ab[kv + j - c + c * ld], *pb = &ab[kv + j + jp - c + c * ld];
                double tmp = *pa;
                *pa = *pb;
                *pb = tmp;
            }
        piv = ab[kv + j * ld];
        for (i = 1; i <= km; i++) ab[kv + i + j * ld] /= piv;
        for (c = j + 1; c <= ju; c++) {
            double a = ab[kv + j - c + c * ld];
            if (a != 0.0)
                for (i = 1; i <= km; i++) ab[kv + j + i - c + c * ld] -= ab[kv + i + j * ld] * a;
        }
    }
    return 0;
}

static void band_solve(const Band *b, double *x) {
    int n = b->n, kl = b->kl, kv = b->ku + b->kl, ld = b->ld, j, i;
    const double *ab = b->ab;
    for (j = 0; j < n - 1 && kl > 0; j++) {
        int lm = imin(kl, n - 1 - j), l = b->ipiv[j];
        if (l != j) { double tmp = x[l]; x[l] = x[j]; x[j] = tmp; }
        for (i = 1; i <= lm; i++) x[j + i] -= ab[kv + i + j * ld] * x[j];
    }
    for (j = n - 1; j >= 0; j--) {
        x[j] /= ab[kv + j * ld];
        for (i = imax(0, j - kv); i < j; i++) x[i] -= ab[kv + i - j + j * ld] * x[j];
    }
}

/* casadi's generated code compresses a dense pattern to {nrow, ncol, 1} (a CCS pattern
 * has colind[0] = 0 there): a Jacobian all of whose entries are structurally nonzero, as
 * the temperatures of two heat capacitors joined by a conductor. */
static int sp_dense(const casadi_int *sp) { return sp[2] == 1; }

static size_t sp_nnz(const casadi_int *sp) {
    return (size_t)(sp_dense(sp) ? sp[0] * sp[1] : sp[2 + sp[1]]);
}

/* Scatter a casadi matrix (sparsity sp, nonzeros nz) times `scale` into the band, with
 * row i going to rowpos[i] and column j to colpos[j]. */
static void band_scatter(Band *b, const casadi_int *sp, const double *nz, double scale,
                         const int *rowpos, const int *colpos) {
    casadi_int nrow = sp[0], ncol = sp[1], i, j, k;
    const casadi_int *colind = sp + 2, *row = sp + 2 + ncol + 1;
    if (sp_dense(sp)) {
        for (j = 0; j < ncol; j++)
            for (i = 0; i < nrow; i++)
                *band_at(b, rowpos[i], colpos[j]) += scale * nz[i + j * nrow];
        return;
    }
    for (j = 0; j < ncol; j++)
        for (k = colind[j]; k < colind[j + 1]; k++)
            *band_at(b, rowpos[row[k]], colpos[j]) += scale * nz[k];
}

/* The minimum-norm least-squares solution of A x = b, as numpy.linalg.lstsq, by the
 * complete orthogonal decomposition of LAPACK's dgelsy: A P = Q [R11 R12; 0 R22] by
 * Householder QR with column pivoting, rank r where |R_kk| > n eps |R_00| (numpy's default
 * cut-off, relative to the largest diagonal instead of the largest singular value), then
 * [R11 R12] = [T 0] Z by Householder reflections from the right, x = P Z^T [T^-1 (Q^T b)_1;
 * 0]. a (n x n, column-major) and b are overwritten; tau: n doubles, perm: n ints.
 * Returns |A x - b| / |b| (2-norms; 0 for b = 0): 0 up to rounding where A x = b is
 * consistent. */
static double dense_min_norm(int n, double *a, double *b, double *x, double *tau,
                             int *perm) {
    double cut, bn = 0.0, rn = 0.0;
    int i, j, k, r;
    for (i = 0; i < n; i++) bn += b[i] * b[i];
    for (j = 0; j < n; j++) perm[j] = j;
    for (k = 0; k < n; k++) {
        double alpha, xn = 0.0, beta, best = -1.0;
        int p = k;
        /* Pivot: the remaining column of largest norm below row k (recomputed, not
         * downdated: this runs only on singular Jacobians). */
        for (j = k; j < n; j++) {
            double s = 0.0;
            for (i = k; i < n; i++) s += a[i + j * n] * a[i + j * n];
            if (s > best) { best = s; p = j; }
        }
        if (p != k) {
            for (i = 0; i < n; i++) {
                double t = a[i + k * n];
                a[i + k * n] = a[i + p * n];
                a[i + p * n] = t;
            }
            j = perm[k]; perm[k] = perm[p]; perm[p] = j;
        }
        alpha = a[k + k * n];
        for (i = k + 1; i < n; i++) xn += a[i + k * n] * a[i + k * n];
        tau[k] = 0.0;
        if (xn == 0.0) continue;
        beta = alpha >= 0.0 ? -sqrt(alpha * alpha + xn) : sqrt(alpha * alpha + xn);
        tau[k] = (beta - alpha) / beta;
        for (i = k + 1; i < n; i++) a[i + k * n] /= alpha - beta;
        a[k + k * n] = beta;
        /* H = I - tau v v^T, v = (1, a[k+1 .. n, k]), on the columns right of k and b. */
        for (j = k + 1; j <= n; j++) {
            double *col = j < n ? a + j * n : b, s = col[k];
            for (i = k + 1; i < n; i++) s += a[i + k * n] * col[i];
            s *= tau[k];
            col[k] -= s;
            for (i = k + 1; i < n; i++) col[i] -= s * a[i + k * n];
        }
    }
    cut = n * 2.220446049250313e-16 * fabs(a[0]);
    for (r = 0; r < n && fabs(a[r + r * n]) > cut; r++) continue;
    /* Annihilate R12, row r-1 first; row k's reflector works on columns k and r .. n. */
    for (k = r - 1; k >= 0 && r < n; k--) {
        double alpha = a[k + k * n], xn = 0.0, beta;
        for (j = r; j < n; j++) xn += a[k + j * n] * a[k + j * n];
        tau[k] = 0.0;
        if (xn == 0.0) continue;
        beta = alpha >= 0.0 ? -sqrt(alpha * alpha + xn) : sqrt(alpha * alpha + xn);
        tau[k] = (beta - alpha) / beta;
        for (j = r; j < n; j++) a[k + j * n] /= alpha - beta;
        a[k + k * n] = beta;
        for (i = 0; i < k; i++) {
            double s = a[i + k * n];
            for (j = r; j < n; j++) s += a[i + j * n] * a[k + j * n];
            s *= tau[k];
            a[i + k * n] -= s;
            for (j = r; j < n; j++) a[i + j * n] -= s * a[k + j * n];
        }
    }
    for (k = r; k < n; k++) rn += b[k] * b[k];
    /* w = [T^-1 c_1; 0] (in b), then Z^T w = H_(r-1) .. H_0 w. */
    for (k = r - 1; k >= 0; k--) {
        double s = b[k];
        for (j = k + 1; j < r; j++) s -= a[k + j * n] * b[j];
        b[k] = s / a[k + k * n];
    }
    for (j = r; j < n; j++) b[j] = 0.0;
    for (k = 0; k < r && r < n; k++) {
        double s = b[k];
        for (j = r; j < n; j++) s += a[k + j * n] * b[j];
        s *= tau[k];
        b[k] -= s;
        for (j = r; j < n; j++) b[j] -= s * a[k + j * n];
    }
    for (j = 0; j < n; j++) x[perm[j]] = b[j];
    return bn > 0.0 ? sqrt(rn / bn) : 0.0;
}

/* Solve the permuted system for x in place (tmp: n scratch values). */
static void permuted_solve(const Band *b, const int *rowpos, const int *colpos, double *x,
                           double *tmp) {
    int i;
    for (i = 0; i < b->n; i++) tmp[rowpos[i]] = x[i];
    band_solve(b, tmp);
    for (i = 0; i < b->n; i++) x[i] = tmp[colpos[i]];
}

/* ---------------------------------------------------------------- lifecycle */

/* The BDF's history and Jacobian: only a continuous model integrates with it. */
static size_t bdf_doubles(void) {
    return am_nd > 0 ? 0
                     : (size_t)(AM_BDF_MAX_ORDER + 3) * (size_t)am_nx +
                           sp_nnz(am_jac_sparsity_out(0));
}

static size_t snapshot_doubles(void) {
    return (size_t)(5 * am_nx + am_nu + am_np + am_ns + am_nd + am_nc + am_npre) +
           bdf_doubles();
}

static void bind_views(AmInstance *I) {
    double *d = I->st->data;
    I->x = d; d += am_nx;
    I->u = d; d += am_nu;
    I->p = d; d += am_np;
    I->s = d; d += am_ns;
    I->ig_x0 = d; d += am_nx;
    I->ig_f0 = d; d += am_nx;
    I->ig_x1 = d; d += am_nx;
    I->ig_f1 = d; d += am_nx;
    I->d = d; d += am_nd;
    I->chatter = d; d += am_nc + am_npre;
    I->bdf_D = d;
    I->bjac = am_nd > 0 ? d : d + (AM_BDF_MAX_ORDER + 3) * am_nx;
}

static void set_defaults(AmInstance *I) {
    Snapshot *st = I->st;
    memset(st, 0, I->snapshot_bytes);
    st->magic = AM_MAGIC;
    st->nx = am_nx; st->nu = am_nu; st->np = am_np; st->ns = am_ns;
    st->mode = AM_INSTANTIATED;
    st->init_dirty = 1;
    st->rtol = am_rtol0;
    st->bdf_jac_age = -1;
    bind_views(I);
    memcpy(I->x, am_xguess, sizeof(double) * am_nx);
    memcpy(I->p, am_p0, sizeof(double) * am_np);
    memcpy(I->s, am_s0, sizeof(double) * am_ns);
    memcpy(I->d, am_d0, sizeof(double) * am_nd);
    I->v_valid = 0;
    I->tev_valid = 0;
    I->steps = I->rejected = I->events = I->jacs = I->lus = 0;
    I->window = 0.0;
    I->lu_ok = 0;
    I->loop_msg[0] = '\0';
}

static void update_work(casadi_int *sz, CasadiWork work) {
    casadi_int a, r, i, w;
    work(&a, &r, &i, &w);
    if (a > sz[0]) sz[0] = a;
    if (r > sz[1]) sz[1] = r;
    if (i > sz[2]) sz[2] = i;
    if (w > sz[3]) sz[3] = w;
}

AmInstance *am_instantiate(const char *name, int co_simulation, int logging_on, void *env,
                           AmLogger logger, AmAlloc alloc, AmFree dealloc) {
    AmInstance *I;
    casadi_int sz[4] = {8, 2, 0, 0};
    const casadi_int *jsp = am_jac_sparsity_out(0);
    int i, ok;
    if (!alloc || !dealloc) return NULL;
    I = alloc(1, sizeof(AmInstance));
    if (!I) return NULL;
    snprintf(I->name, sizeof I->name, "%s", name ? name : "");
    I->co_simulation = co_simulation;
    I->logging_on = logging_on;
    I->env = env;
    I->logger = logger;
    I->alloc = alloc;
    I->dealloc = dealloc;
    I->snapshot_bytes = sizeof(Snapshot) + sizeof(double) * snapshot_doubles();
    I->st = take(I, 1, I->snapshot_bytes);
    update_work(sz, am_ode_work);
    update_work(sz, am_vars_work);
    update_work(sz, am_jac_work);
    update_work(sz, am_init_work);
    update_work(sz, am_init_jac_work);
    update_work(sz, am_vars_fwd_work);
    update_work(sz, am_init_fwd_work);
    update_work(sz, am_starts_work);
    update_work(sz, am_rel_work);
    update_work(sz, am_ties_work);
    update_work(sz, am_cross_work);
    update_work(sz, am_disc_work);
    update_work(sz, am_loop_work);
    update_work(sz, am_events_work);
    I->arg = take(I, (size_t)sz[0], sizeof(double *));
    I->res = take(I, (size_t)sz[1], sizeof(double *));
    I->iw = take(I, (size_t)sz[2], sizeof(casadi_int));
    I->work = take(I, (size_t)sz[3], sizeof(double));
    I->v = take(I, (size_t)am_nv, sizeof(double));
    I->xdot = take(I, (size_t)am_nx, sizeof(double));
    for (i = 0; i < 4; i++) I->k[i] = take(I, (size_t)am_nx, sizeof(double));
    I->ytmp = take(I, (size_t)am_nx, sizeof(double));
    I->rhs = take(I, (size_t)am_nx, sizeof(double));
    I->ft = take(I, (size_t)am_nx, sizeof(double));
    I->jnz = take(I, sp_nnz(jsp), sizeof(double));
    I->y = take(I, (size_t)am_ny, sizeof(double));
    I->yt = take(I, (size_t)am_ny, sizeof(double));
    I->yr = take(I, (size_t)am_ny, sizeof(double));
    I->ystep = take(I, (size_t)am_ny, sizeof(double));
    I->yrhs = take(I, (size_t)am_ny, sizeof(double));
    I->yzeros = take(I, (size_t)am_ny, sizeof(double));
    {
        const casadi_int *isp = am_init_jac_sparsity_out(0);
        I->ynz = take(I, sp_nnz(isp), sizeof(double));
    }
    I->zeros = take(I, (size_t)imax(am_nu, imax(am_np, am_ns)), sizeof(double));
    I->atol = take(I, (size_t)am_nx, sizeof(double));
    I->bsc = take(I, (size_t)am_nx, sizeof(double));
    I->r = take(I, (size_t)imax(am_nx, am_ns + am_nredinit), sizeof(double));
    I->dx = take(I, (size_t)am_nx, sizeof(double));
    I->du = take(I, (size_t)am_nu, sizeof(double));
    I->dp = take(I, (size_t)am_np, sizeof(double));
    I->ds = take(I, (size_t)am_ns, sizeof(double));
    I->dv = take(I, (size_t)am_nv, sizeof(double));
    I->c = take(I, (size_t)am_nc, sizeof(double));
    I->tie = take(I, (size_t)am_nc, sizeof(double));
    I->dnew = take(I, (size_t)am_nd, sizeof(double));
    I->q = take(I, (size_t)am_npre, sizeof(double));
    I->wh = take(I, (size_t)am_nwhen, sizeof(double));
    I->wh0 = take(I, (size_t)am_nwhen, sizeof(double));
    I->rv = take(I, (size_t)am_nreinit, sizeof(double));
    I->g = take(I, (size_t)am_nc, sizeof(double));
    I->xe = take(I, (size_t)am_nx, sizeof(double));
    I->xguess = take(I, (size_t)am_nx, sizeof(double));
    I->fired = take(I, (size_t)am_nwhen, sizeof(int));
    I->hist = take(I, (size_t)(AM_MAX_MIXED_ITER + 1) * (size_t)am_nc, sizeof(double));
    I->cand = take(I, (size_t)am_nc, sizeof(double));
    I->crel = take(I, (size_t)am_nc, sizeof(double));
    I->cbest = take(I, (size_t)am_nc, sizeof(double));
    I->dprev = take(I, (size_t)am_nd, sizeof(double));
    I->bits = take(I, (size_t)(am_nc + am_npre), sizeof(int));
    I->more = take(I, (size_t)am_nc, sizeof(int));
    I->loop_r = take(I, (size_t)am_nz, sizeof(double));
    I->loop_b = take(I, (size_t)am_nz, sizeof(double));
    I->loop_z = take(I, (size_t)am_nz, sizeof(double));
    I->tev = take(I, (size_t)am_nev, sizeof(double));
    I->loop_msg[0] = '\0';
    ok = I->c && I->tie && I->dnew && I->q && I->wh && I->wh0 && I->rv && I->g && I->xe &&
         I->xguess && I->fired && I->hist && I->cand && I->crel && I->cbest && I->dprev &&
         I->bits && I->more && I->loop_r && I->loop_b && I->loop_z && I->tev && I->st &&
         I->arg &&
         I->res && I->iw && I->work && I->v && I->xdot && I->ytmp &&
         I->rhs && I->ft && I->jnz && I->atol && I->bsc && I->r && I->dx && I->du && I->dp &&
         I->ds &&
         I->dv && I->y && I->yt && I->yr && I->ystep && I->yrhs && I->yzeros && I->ynz &&
         I->zeros && I->k[0] && I->k[1] && I->k[2] &&
         I->k[3] && band_alloc(I, &I->w, am_nx, am_jkl, am_jku);
    if (!ok) {
        am_log(I, AM_ERROR, "out of memory while instantiating %s", I->name);
        am_free_instance(I);
        return NULL;
    }
    set_defaults(I);
    return I;
}

void am_free_instance(AmInstance *I) {
    void *blocks[] = {I->st, I->arg, I->res, I->iw, I->work, I->v, I->xdot, I->k[0],
                      I->k[1], I->k[2], I->k[3], I->ytmp, I->rhs, I->ft, I->jnz, I->atol,
                      I->bsc, I->r, I->dx, I->du, I->dp, I->ds, I->dv, I->y, I->yt,
                      I->yr, I->ystep, I->yrhs, I->ynz, I->yzeros, I->zeros, I->w.ab, I->w.ipiv,
                      I->ij.ab, I->ij.ipiv, I->ydense, I->ywork, I->yperm, I->c, I->tie,
                      I->dnew, I->q, I->wh, I->wh0, I->rv, I->g, I->xe, I->xguess, I->fired,
                      I->hist, I->cand, I->crel, I->cbest, I->dprev, I->bits, I->more,
                      I->loop_r, I->loop_b, I->loop_z, I->tev};
    size_t i;
    if (!I) return;
    for (i = 0; i < sizeof blocks / sizeof blocks[0]; i++)
        if (blocks[i]) I->dealloc(blocks[i]);
    I->dealloc(I);
}

int am_reset(AmInstance *I) {
    set_defaults(I);
    return AM_OK;
}

int am_setup_experiment(AmInstance *I, int tolerance_defined, double tolerance,
                        double start_time, int stop_defined, double stop_time) {
    if (tolerance_defined) {
        if (!(tolerance > 0.0 && tolerance < 1.0)) {
            am_log(I, AM_ERROR, "tolerance must be in (0, 1), got %g", tolerance);
            return AM_ERROR;
        }
        I->st->rtol = tolerance;
    }
    if (stop_defined && !(stop_time >= start_time)) {
        am_log(I, AM_ERROR, "stop time %g is before the start time %g", stop_time, start_time);
        return AM_ERROR;
    }
    I->st->t = start_time;
    I->st->t_start = start_time;
    I->st->stop_defined = stop_defined;
    I->st->t_stop = stop_time;
    I->v_valid = 0;
    return AM_OK;
}

/* ---------------------------------------------------------------- initialization */

static double max_abs(const double *a, int n) {
    double m = 0.0;
    int i;
    for (i = 0; i < n; i++) m = fabs(a[i]) > m || isnan(a[i]) ? fabs(a[i]) : m;
    return m;
}

static int init_residual(AmInstance *I, const double *y, double *r) {
    const double *in[6] = {&I->st->t, y, I->u, I->p, I->d, I->s};
    double *out[1] = {r};
    return call(I, am_init, 6, in, 1, out);
}

/* Factorize d r/dy at y into I->ij. The band is allocated on first use and released
 * after initialization. */
static int init_factorize(AmInstance *I, const double *y) {
    const double *in[6] = {&I->st->t, y, I->u, I->p, I->d, I->s};
    double *out[1] = {I->ynz};
    if (!I->ij.ab && !band_alloc(I, &I->ij, am_ny, am_ikl, am_iku)) {
        am_log(I, AM_ERROR, "out of memory for the Jacobian of the initial system");
        return -1;
    }
    if (call(I, am_init_jac, 6, in, 1, out)) return -1;
    band_clear(&I->ij);
    band_scatter(&I->ij, am_init_jac_sparsity_out(0), I->ynz, 1.0, am_irow, am_icol);
    return band_lu(&I->ij);
}

static void release_init_band(AmInstance *I) {
    void **blocks[] = {(void **)&I->ij.ab, (void **)&I->ij.ipiv, (void **)&I->ydense,
                       (void **)&I->ywork, (void **)&I->yperm};
    size_t i;
    for (i = 0; i < sizeof blocks / sizeof blocks[0]; i++) {
        if (*blocks[i]) I->dealloc(*blocks[i]);
        *blocks[i] = NULL;
    }
}

/* Newton's step dy for the singular Jacobian whose nonzeros init_factorize left in
 * I->ynz, as acausal.services.newton_run: the minimum-norm least-squares solution of
 * J dy = -r. Discrete unknowns enter the Jacobian with zero derivatives, so a transient
 * iterate (LossyGearDemo2's trial modes at their second iterate) can make it singular;
 * this step carries on to the solution. Returns 0, 1 when J dy = -r has no solution (the
 * step only reduces the residual), or -1 when the system is too large or memory runs
 * out. */
static int least_squares_step(AmInstance *I, const double *r, double *dy) {
    const casadi_int *sp = am_init_jac_sparsity_out(0);
    const casadi_int *colind = sp + 2, *row = sp + 2 + sp[1] + 1;
    size_t n = (size_t)am_ny;
    casadi_int j, k;
    if (am_ny > AM_DENSE_FALLBACK) return -1;
    if (!I->ydense) {
        I->ydense = take(I, n * n, sizeof(double));
        I->ywork = take(I, n, sizeof(double));
        I->yperm = take(I, n, sizeof(int));
        if (!I->ydense || !I->ywork || !I->yperm) return -1;
    }
    memset(I->ydense, 0, sizeof(double) * n * n);
    for (j = 0; j < sp[1]; j++)
        for (k = colind[j]; k < colind[j + 1]; k++) I->ydense[row[k] + j * n] = I->ynz[k];
    for (k = 0; k < am_ny; k++) I->yrhs[k] = -r[k];
    return dense_min_norm(am_ny, I->ydense, I->yrhs, dy, I->ywork, I->yperm) > 1e-6;
}

static int check_redundant_starts(AmInstance *I) {
    const double *in[6] = {&I->st->t, I->x, I->u, I->p, I->d, I->s};
    double *out[1] = {I->r};
    double size = 1.0;
    int k;
    if (am_nred == 0 && am_nredinit == 0) return AM_OK;
    if (call(I, am_starts, 6, in, 1, out)) return fail(I, "%s: evaluation failed at t=%g",
                                                         "initial conditions", I->st->t);
    for (k = 0; k < am_nx; k++) size = fmax(size, 1.0 + fabs(I->x[k]));
    for (k = 0; k < am_nredinit; k++) {
        double r = I->r[am_ns + k];
        if (!(fabs(r) <= 1e-8 * size)) {
            am_log(I, AM_ERROR,
                   "conflicting initial conditions: %s does not hold (residual %g) once the "
                   "other conditions determine the initial state", am_red_init[k], r);
            I->st->mode = AM_FAILED;
            return AM_ERROR;
        }
    }
    for (k = 0; k < am_nred; k++) {
        int j = am_red[k];
        if (fabs(I->r[j]) > 1e-8 * (1.0 + fabs(I->s[j]))) {
            am_log(I, AM_ERROR,
                   "conflicting initial conditions: the start value %g of %s contradicts "
                   "the other initial conditions (they imply %g)",
                   I->s[j], am_names[am_start_var[j]], I->s[j] + I->r[j]);
            I->st->mode = AM_FAILED;
            return AM_ERROR;
        }
    }
    return AM_OK;
}

/* One Newton run on r(t, y, u, p, d, s) = 0 in y = (x, w) from the current x and the
 * generated guesses of w, banded LU on the generated sparse Jacobian (a least-squares step
 * where it is singular); with `damped`, the step is halved while the residual grows.
 * Returns the final residual norm (NaN when an evaluation failed), or -1 - k when the
 * Jacobian is singular at column k and too large for a least-squares step or the run ends
 * on a least-squares step that cannot zero the linearized residual (-1 - ny when its
 * evaluation failed). The residual test alone would take that end: a diverged unknown
 * (a saturating spring's 7e12 m where its force cannot reach the load) scales it. */
static double newton_run(AmInstance *I, int damped, int ones) {
    double *y = I->y, *r = I->yr, *dy = I->ystep, *yt = I->yt, rn, rt;
    int it, i, converged = 0, stuck = -1;
    memcpy(y, I->x, sizeof(double) * am_nx);
    memcpy(y + am_nx, am_wguess, sizeof(double) * (am_ny - am_nx));
    if (ones)
        for (i = 0; i < am_ny; i++)
            if (y[i] == 0.0) y[i] = 1.0;
    if (init_residual(I, y, r)) return NAN;
    rn = max_abs(r, am_ny);
    for (it = 0; it < AM_NEWTON_ITER && !converged; it++) {
        double lambda = 1.0;
        int bad = init_factorize(I, y);
        if (bad < 0) return -1.0 - am_ny;
        stuck = -1;
        if (bad > 0) {
            int ls = least_squares_step(I, r, dy);
            if (ls < 0) return -1.0 - am_icol_old[bad - 1];
            if (ls > 0) stuck = am_icol_old[bad - 1];
        } else {
            for (i = 0; i < am_ny; i++) dy[i] = -r[i];
            permuted_solve(&I->ij, am_irow, am_icol, dy, I->yrhs);
        }
        for (;;) {
            for (i = 0; i < am_ny; i++) yt[i] = y[i] + lambda * dy[i];
            if (init_residual(I, yt, r)) rt = NAN;
            else rt = max_abs(r, am_ny);
            if (!damped || (rt <= rn || rn == 0.0) || lambda < 1.0 / 1024) break;
            lambda *= 0.5;
        }
        converged = 1;
        for (i = 0; i < am_ny; i++)
            if (!(fabs(lambda * dy[i]) <=
                  1e-12 * (fabs(yt[i]) + (i < am_nx ? am_xnominal[i] : 1.0))))
                converged = 0;
        memcpy(y, yt, sizeof(double) * am_ny);
        rn = rt;
        if (!isfinite(rn)) break;
    }
    return stuck >= 0 ? -1.0 - stuck : rn;
}

/* Newton on the initial system as acausal.services.newton: full steps first (initial
 * systems of mechanics are linear up to power terms such as f*v, for which full steps
 * converge in two iterations while a monotone line search crawls), damped steps only if
 * full steps fail. */
static int newton_initial(AmInstance *I) {
    double rn = 0.0;
    int damped, i, ones;
    if (am_nx > 0) {
        /* As ReducedModel.initial_state: a guess whose residual stays not finite (0 in a
         * divisor, 1/eta) is retried with the unknowns at 0 set to 1, as is one whose
         * Jacobian is singular beyond the least-squares step's size. */
        for (ones = 0; ones < 2; ones++) {
            for (damped = 0; damped < 2; damped++) {
                rn = newton_run(I, damped, ones);
                if (rn < 0.0 || rn <= 1e-6 * (1.0 + max_abs(I->y, am_ny))) break;
            }
            if (rn >= 0.0 && isfinite(rn)) break;
        }
        if (rn < 0.0) {
            int col = (int)(-1.0 - rn);
            am_log(I, AM_ERROR,
                   "initialization of %s failed: %s with respect to %s", I->name,
                   col < am_ny ? "the initial system is singular" : "evaluation failed",
                   col < am_ny ? am_init_cols[col] : "the states");
            I->st->mode = AM_FAILED;
            return AM_ERROR;
        }
        if (isnan(rn))
            return fail(I, "%s: evaluation of the initial system failed at t=%g",
                        I->name, I->st->t);
        if (!(rn <= 1e-6 * (1.0 + max_abs(I->y, am_ny)))) {
            int worst = 0;
            for (i = 1; i < am_ny; i++)
                if (!(fabs(I->yr[i]) <= fabs(I->yr[worst]))) worst = i;
            am_log(I, AM_ERROR,
                   "initialization of %s failed: Newton's method did not converge "
                   "(largest residual %g in the %s)",
                   I->name, rn, am_init_rows[worst]);
            I->st->mode = AM_FAILED;
            return AM_ERROR;
        }
        memcpy(I->x, I->y, sizeof(double) * am_nx);
        for (i = 0; i < am_nexact; i++)
            I->x[am_exact_state[i]] = I->s[am_exact_start[i]];
    }
    I->v_valid = 0;
    return AM_OK;
}

/* ---------------------------------------------------------------- event iteration */

static int same_conditions(const double *a, const double *b) {
    int i;
    for (i = 0; i < am_nc; i++)
        if (a[i] != b[i]) return 0;
    return 1;
}

/* Entry i of [conditions; pre() values] by name. */
static const char *held_name(int i) {
    return i < am_nc ? am_cond_names[i] : am_names[am_pre_var[i - am_nc]];
}

/* "a, b, c" of the held entries which[0 .. n) into buf, cut with "..." when too long. */
static const char *list_names(char *buf, size_t size, const int *which, int n) {
    size_t len = 0;
    int k;
    buf[0] = '\0';
    for (k = 0; k < n; k++) {
        int w = snprintf(buf + len, size - len, "%s%s", k ? ", " : "", held_name(which[k]));
        if (w < 0 || (size_t)w >= size - len) {
            if (size > 4) strcpy(buf + size - 4, "...");
            break;
        }
        len += (size_t)w;
    }
    return buf;
}

static int failed_with(AmInstance *I) {
    I->st->mode = AM_FAILED;
    return AM_ERROR;
}

/* R(c) of the mixed system: the relations at t with the conditions held at c (copied into
 * dt, whose pre() values and initial() stay fixed), into out. In initialization (dt is
 * I->d, x is I->x) the initial system is first solved for c, from the same guess for every
 * c: the initial state depends on the modes that c selects. */
static int mixed_eval(AmInstance *I, double t, double *x, double *dt, const double *c,
                      int initial, double *out) {
    memcpy(dt, c, sizeof(double) * am_nc);
    if (initial) {
        memcpy(I->x, I->xguess, sizeof(double) * am_nx);
        if (newton_initial(I) != AM_OK) return AM_ERROR;
    }
    if (am_nc > 0 && eval_rel(I, t, x, dt, out))
        return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name, t);
    return AM_OK;
}

/* One round of the search (acausal.events._combinations): every combination of the
 * relations bits[0 .. nb) in base, in the order of itertools.product. A consistent one
 * wins by (consistent only up to ties, discrete values it changes, distance to start),
 * the first found on equals: one whose mismatches are all at ties is taken after every
 * exact one (two friction elements locked on one motion have no consistent mode in exact
 * arithmetic, and their motion is the same either way). Rejected candidates mark the
 * relations they get wrong in I->more (entries of bits are 2 there, the others 1).
 * *found: a winner is in I->cbest, *best its combination. */
static int search_round(AmInstance *I, double t, double *x, double *dt, int initial,
                        const double *base, int nb, int *found, long *best) {
    const double *start = I->hist;
    int i, j, best_inexact = 0, best_changes = 0, best_dist = 0;
    long m, last = (1L << nb) - 1;
    *found = 0;
    for (m = 0; m <= last; m++) {
        int changes = 0, dist = 0, inexact = 0, wrong = 0;
        memcpy(I->cand, base, sizeof(double) * am_nc);
        for (j = 0; j < nb; j++) I->cand[I->bits[j]] = (m >> (nb - 1 - j)) & 1 ? 1.0 : 0.0;
        if (mixed_eval(I, t, x, dt, I->cand, initial, I->crel) != AM_OK) return AM_ERROR;
        if (!same_conditions(I->crel, I->cand)) {
            if (eval_ties(I, t, x, dt, I->tie))
                return fail(I, "%s: evaluation of the event conditions failed at t=%g",
                            I->name, t);
            for (i = 0; i < am_nc; i++)
                if (I->crel[i] != I->cand[i] && !(I->tie[i] > 0.5)) wrong = 1;
            if (wrong) {
                for (i = 0; i < am_nc; i++)
                    if (I->crel[i] != I->cand[i] && !I->more[i]) I->more[i] = 1;
                continue;
            }
            inexact = 1;
        }
        if (am_npre > 0) {
            if (eval_disc(I, t, x, dt))
                return fail(I, "%s: evaluation of the discrete variables failed at t=%g",
                            I->name, t);
            for (i = 0; i < am_npre; i++) changes += I->q[i] != dt[am_nc + i];
        }
        for (i = 0; i < am_nc; i++) dist += I->cand[i] != start[i];
        if (!*found || inexact < best_inexact ||
            (inexact == best_inexact &&
             (changes < best_changes || (changes == best_changes && dist < best_dist)))) {
            *found = 1;
            *best = m;
            best_inexact = inexact;
            best_changes = changes;
            best_dist = dist;
            memcpy(I->cbest, I->cand, sizeof(double) * am_nc);
        }
    }
    return AM_OK;
}

/* No consistent combination of the relations with the pre() values held: at an event
 * (not in initialization) take R of the held relations, hist[1], as one round of
 * Modelica's event iteration, whose update of pre() lets the next round's mixed system find
 * a consistent mode (EventIteration.consistent_or_step: MSL's OneWayClutch leaving its
 * lock through pre(startForward) and sa > tau0). Returns 1 when it did. */
static int step_instead(AmInstance *I, double *dt, int initial) {
    if (initial) return 0;
    memcpy(dt, I->hist + am_nc, sizeof(double) * am_nc);
    return 1;
}

/* The fixed-point iteration of the mixed system cycled through hist[from .. to): search
 * the combinations of the relations that change along the cycle (acausal.events._search;
 * search_round for the order). Where none is consistent, the relations that the rejected
 * combinations flip outside them join the search, and it is repeated while that adds
 * relations: a hypothesis can be refuted by a relation that the cycle itself never
 * moved. */
static int search_cycle(AmInstance *I, double t, double *x, double *dt, int initial,
                        int from, int to) {
    const double *base = I->hist + (size_t)from * am_nc;
    int nb = 0, i, k, found = 0, added;
    long best = -1;
    char names[512];
    for (i = 0; i < am_nc; i++) {
        I->more[i] = 0;
        for (k = from + 1; k < to; k++)
            if (I->hist[(size_t)k * am_nc + i] != base[i]) {
                I->bits[nb++] = i;
                I->more[i] = 2;
                break;
            }
    }
    for (;;) {
        if (nb > AM_MAX_SEARCH_BITS) {
            if (step_instead(I, dt, initial)) return AM_OK;
            am_log(I, AM_ERROR,
                   "%s: at t=%g the event iteration cycles through %d relations (%s); too "
                   "many to search for a consistent combination (at most %d)",
                   I->name, t, nb, list_names(names, sizeof names, I->bits, nb),
                   AM_MAX_SEARCH_BITS);
            return failed_with(I);
        }
        if (search_round(I, t, x, dt, initial, base, nb, &found, &best) != AM_OK)
            return AM_ERROR;
        if (found) break;
        /* Widen to every marked relation, in index order as native sorts them. */
        for (i = 0, added = 0, nb = 0; i < am_nc; i++) {
            added |= I->more[i] == 1;
            if (I->more[i]) {
                I->more[i] = 2;
                I->bits[nb++] = i;
            }
        }
        if (!added) break;
    }
    if (!found) {
        if (step_instead(I, dt, initial)) return AM_OK;
        am_log(I, AM_ERROR,
               "%s: at t=%g no combination of the relations %s is consistent with the "
               "equations (each choice of modes implies another)",
               I->name, t, list_names(names, sizeof names, I->bits, nb));
        return failed_with(I);
    }
    /* dt (and in initialization x) hold the last candidate: back to the best. */
    if (initial && best != (1L << nb) - 1)
        return mixed_eval(I, t, x, dt, I->cbest, 1, I->crel);
    memcpy(dt, I->cbest, sizeof(double) * am_nc);
    return AM_OK;
}

/* The mixed system at t (acausal.events.consistent_conditions): conditions c with c = R(c)
 * for the pre() values held in dt, by fixed-point iteration from the held conditions
 * dt[0 .. nc); where it revisits a c, the cycle is searched. The result is left in dt, and
 * in initialization the initial state for it in x. Iterating c and pre() together instead
 * loops forever where two hypotheses imply each other (a clutch's start forward and start
 * backward while it locks). */
static int consistent(AmInstance *I, double t, double *x, double *dt, int initial) {
    double *h = I->hist;
    int n = 1, it, k;
    memcpy(h, dt, sizeof(double) * am_nc);
    for (it = 0; it < AM_MAX_MIXED_ITER; it++) {
        double *c = h + (size_t)(n - 1) * am_nc, *c1 = c + am_nc;
        if (mixed_eval(I, t, x, dt, c, initial, c1) != AM_OK) return AM_ERROR;
        if (same_conditions(c1, c)) return AM_OK;
        for (k = 0; k < n && !same_conditions(h + (size_t)k * am_nc, c1); k++) continue;
        if (k < n) return search_cycle(I, t, x, dt, initial, k, n);
        n++;
    }
    return search_cycle(I, t, x, dt, initial, n - 2, n);
}

/* The event iteration at (t, x) (x is updated in place by reinit), as
 * acausal.simulation._Run._event_iteration: the mixed system solved for the conditions with
 * the pre() values fixed, then the pre() values from the discrete variables, rising
 * when-conditions fire their reinits; repeated until neither d changes nor a when-clause
 * fires. */
static int event_iteration(AmInstance *I, double t, double *x, int *states_changed) {
    double *d = I->d, *d1 = I->dnew;
    int it, i, n = 0;
    char names[512];
    *states_changed = 0;
    if (am_nd == 0) return AM_OK;
    I->v_valid = 0;
    if (eval_disc(I, t, x, d)) goto failed;
    memcpy(I->wh0, I->wh, sizeof(double) * am_nwhen);
    for (it = 0; it < AM_MAX_EVENT_ITER; it++) {
        int fired = 0, changed = 0;
        memcpy(d1, d, sizeof(double) * am_nd);
        if (consistent(I, t, x, d1, 0) != AM_OK) return AM_ERROR; /* d1[0 .. nc) */
        if (eval_disc(I, t, x, d1)) goto failed;
        memcpy(d1 + am_nc, I->q, sizeof(double) * am_npre);
        if (eval_disc(I, t, x, d1)) goto failed;
        for (i = 0; i < am_nwhen; i++) {
            I->fired[i] = I->wh[i] > 0.5 && I->wh0[i] <= 0.5;
            fired |= I->fired[i];
        }
        if (fired) {
            for (i = 0; i < am_nreinit; i++)
                if (I->fired[am_reinit_when[i]]) x[am_reinit_state[i]] = I->rv[i];
            *states_changed = 1;
        }
        memcpy(I->wh0, I->wh, sizeof(double) * am_nwhen);
        n = 0;
        for (i = 0; i < am_nd; i++)
            if (d1[i] != d[i]) {
                changed = 1;
                if (i < am_nc + am_npre) I->bits[n++] = i;
            }
        memcpy(d, d1, sizeof(double) * am_nd);
        if (!changed && !fired) return AM_OK;
    }
    am_log(I, AM_ERROR,
           "%s: the event iteration at t=%g did not converge within %d iterations (%s%s)",
           I->name, t, AM_MAX_EVENT_ITER,
           n ? "changing at each: " : "a when-clause fires at every one",
           list_names(names, sizeof names, I->bits, n));
    return failed_with(I);
failed:
    return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name, t);
}

/* Initial values (acausal.simulation._Run._initialize): initial() = 1 and pre() = start
 * values, the initial mixed system solved (each candidate of the conditions solves the
 * initial system anew); then pre() = the discrete values, initial() = 0 and the event
 * iteration. */
static int solve_initial(AmInstance *I) {
    double t = I->st->t;
    int changed;
    if (!I->st->init_dirty) return AM_OK;
    memcpy(I->d, am_d0, sizeof(double) * am_nd);
    if (has_initial_flag()) I->d[am_nd - 1] = 1.0;
    memcpy(I->xguess, I->x, sizeof(double) * am_nx);
    if (consistent(I, t, I->x, I->d, 1) != AM_OK) return AM_ERROR;
    if (check_redundant_starts(I) != AM_OK) return AM_ERROR;
    if (am_nd > 0) {
        if (eval_disc(I, t, I->x, I->d))
            return fail(I, "%s: evaluation of the discrete variables failed at t=%g",
                        I->name, t);
        memcpy(I->d + am_nc, I->q, sizeof(double) * am_npre);
        if (has_initial_flag()) I->d[am_nd - 1] = 0.0;
        if (event_iteration(I, t, I->x, &changed) != AM_OK) return AM_ERROR;
    }
    I->st->init_dirty = 0;
    I->v_valid = 0;
    return AM_OK;
}

int am_enter_initialization(AmInstance *I) {
    I->st->mode = AM_INIT;
    return AM_OK;
}

int am_exit_initialization(AmInstance *I) {
    int status = solve_initial(I);
    if (status != AM_OK) return status;
    release_init_band(I);
    I->st->ig_valid = 0;
    I->st->ig_h = 0.0;
    I->st->bdf_jac_age = -1;
    I->st->mode = I->co_simulation ? AM_STEP : AM_EVENT;
    return AM_OK;
}

int am_enter_event_mode(AmInstance *I) {
    I->st->mode = AM_EVENT;
    return AM_OK;
}

int am_enter_continuous_time_mode(AmInstance *I) {
    I->st->mode = AM_CONT;
    return AM_OK;
}

/* The index in I->tev of the first time event after t, or -1. */
static int next_time_event(AmInstance *I, double t) {
    int i, j, k;
    double v;
    if (!I->tev_valid) {
        const double *in[1] = {I->p};
        double *out[1] = {I->tev};
        call(I, am_events, 1, in, 1, out);
        /* Insertion sort: few events, or a pulse's edges already in order. */
        for (i = 1; i < am_nev; i++) {
            v = I->tev[i];
            for (j = i; j > 0 && I->tev[j - 1] > v; j--) I->tev[j] = I->tev[j - 1];
            I->tev[j] = v;
        }
        I->tev_valid = 1;
    }
    for (k = 0; k < am_nev; k++)
        if (I->tev[k] > t + 1e-12 * (1.0 + fabs(t))) return k;
    return -1;
}

static int chatter_guard(AmInstance *I, double t);

/* Model Exchange event mode: the event iteration at the current point (after a state
 * event, a time event, or whenever the importer asks), then the next time event. */
int am_event_update(AmInstance *I, int *next_defined, double *next_time,
                    int *states_changed) {
    Snapshot *st = I->st;
    int k;
    *states_changed = 0;
    memcpy(I->dprev, I->d, sizeof(double) * am_nd);
    if (event_iteration(I, st->t, I->x, states_changed) != AM_OK) return AM_ERROR;
    /* The importer locates the events: without a stop time there is no scale for a
     * window, and no guard. */
    if (st->stop_defined && st->t_stop > st->t_start) {
        I->window = (st->t_stop - st->t_start) / AM_ME_CHATTER_POINTS;
        if (chatter_guard(I, st->t) != AM_OK) return AM_ERROR;
    }
    k = next_time_event(I, I->st->t);
    *next_defined = k >= 0;
    *next_time = k >= 0 ? I->tev[k] : 0.0;
    I->v_valid = 0;
    return AM_OK;
}

int am_terminate(AmInstance *I) {
    if (I->co_simulation)
        am_log(I, AM_OK, "%s: Co-Simulation statistics: %ld steps (%ld rejected), %ld "
                         "Jacobians, %ld LU factorizations, %ld events", I->name, I->steps,
               I->rejected, I->jacs, I->lus, I->events);
    I->st->mode = AM_TERMINATED;
    return AM_OK;
}

/* ---------------------------------------------------------------- get / set */

int am_get_real(AmInstance *I, const unsigned int vr[], size_t n, double values[]) {
    size_t i;
    unsigned nv = (unsigned)am_nv, np = (unsigned)am_np, nu = (unsigned)am_nu;
    if (n > 0 && (!vr || !values)) {
        am_log(I, AM_ERROR, "get: null value reference or value array");
        return AM_ERROR;
    }
    for (i = 0; i < n; i++) {
        unsigned r = vr[i];
        if (r < nv) {
            if (I->st->mode == AM_INIT && solve_initial(I) != AM_OK) return AM_ERROR;
            if (eval_vars(I) != AM_OK) {
                am_log(I, AM_ERROR, "evaluation of the model variables failed at t=%g",
                       I->st->t);
                return AM_ERROR;
            }
            values[i] = I->v[r];
        } else if (r < nv + np) {
            values[i] = I->p[r - nv];
        } else if (r < nv + np + nu) {
            values[i] = I->u[r - nv - np];
        } else if (r == nv + np + nu) {
            values[i] = I->st->t;
        } else if (r <= nv + np + nu + (unsigned)am_nc) {
            if (I->st->mode == AM_INIT && solve_initial(I) != AM_OK) return AM_ERROR;
            if (eval_cross(I, I->st->t, I->x, I->g)) {
                am_log(I, AM_ERROR, "evaluation of the event indicators failed at t=%g",
                       I->st->t);
                return AM_ERROR;
            }
            values[i] = I->g[r - nv - np - nu - 1];
        } else {
            am_log(I, AM_ERROR, "get: unknown value reference %u", r);
            return AM_ERROR;
        }
    }
    return AM_OK;
}

static void inputs_changed(AmInstance *I) {
    I->v_valid = 0;
    I->tev_valid = 0; /* a parameter may move a time event */
    I->st->ig_valid = 0; /* the integrator restarts from the current point */
    if (I->st->mode & (AM_INSTANTIATED | AM_INIT)) I->st->init_dirty = 1;
}

int am_set_real(AmInstance *I, const unsigned int vr[], size_t n, const double values[]) {
    size_t i;
    unsigned nv = (unsigned)am_nv, np = (unsigned)am_np, nu = (unsigned)am_nu;
    int mode = I->st->mode;
    if (n > 0 && (!vr || !values)) {
        am_log(I, AM_ERROR, "set: null value reference or value array");
        return AM_ERROR;
    }
    for (i = 0; i < n; i++) {
        unsigned r = vr[i];
        double value = values[i];
        if (r > nv + np + nu + (unsigned)am_nc) {
            am_log(I, AM_ERROR, "set: unknown value reference %u", r);
            return AM_ERROR;
        }
        if (!isfinite(value)) {
            am_log(I, AM_ERROR, "set: value %g for %s is not finite", value, vr_name(r));
            return AM_ERROR;
        }
        if (r < nv) {
            int k = am_var_start[r], g = am_var_state[r];
            if (k >= 0 && (mode & (AM_INSTANTIATED | AM_INIT))) {
                I->s[k] = value;
                inputs_changed(I);
            } else if (g >= 0 && mode == AM_INSTANTIATED) {
                I->x[g] = value; /* a guess for the initial state */
                inputs_changed(I);
            } else {
                am_log(I, AM_ERROR,
                       "%s cannot be set in %s (only fixed start values, before and during "
                       "initialization, and state guesses before it)",
                       am_names[r], mode_name(mode));
                return AM_ERROR;
            }
        } else if (r < nv + np) {
            if (!(mode & (AM_INSTANTIATED | AM_INIT | AM_EVENT | AM_STEP))) {
                am_log(I, AM_ERROR, "parameter %s cannot be set in %s", am_names[r],
                       mode_name(mode));
                return AM_ERROR;
            }
            if (I->p[r - nv] != value) {
                I->p[r - nv] = value;
                inputs_changed(I);
            }
        } else if (r < nv + np + nu) {
            if (!(mode & (AM_INSTANTIATED | AM_INIT | AM_EVENT | AM_CONT | AM_STEP))) {
                am_log(I, AM_ERROR, "input %s cannot be set in %s", am_names[r],
                       mode_name(mode));
                return AM_ERROR;
            }
            if (I->u[r - nv - np] != value) {
                I->u[r - nv - np] = value;
                inputs_changed(I);
            }
        } else if (r == nv + np + nu) {
            am_log(I, AM_ERROR, "set: %s is the independent variable", am_names[r]);
            return AM_ERROR;
        } else {
            am_log(I, AM_ERROR, "set: %s is an event indicator (calculated)", am_names[r]);
            return AM_ERROR;
        }
    }
    return AM_OK;
}

int am_no_such_variables(AmInstance *I, const unsigned int vr[], size_t n,
                         const char *function) {
    if (n == 0) return AM_OK;
    am_log(I, AM_ERROR, "%s: unknown value reference %u (this model has only Real variables)",
           function, vr ? vr[0] : 0u);
    return AM_ERROR;
}

/* ---------------------------------------------------------------- Model Exchange */

int am_set_time(AmInstance *I, double t) {
    I->st->t = t;
    I->v_valid = 0;
    return AM_OK;
}

static int check_count(AmInstance *I, size_t n, int expected, const char *what) {
    if ((long)n != expected) {
        am_log(I, AM_ERROR, "%s: expected %d values, got %lu", what, expected,
               (unsigned long)n);
        return AM_ERROR;
    }
    return AM_OK;
}

int am_set_states(AmInstance *I, const double x[], size_t n) {
    if (check_count(I, n, am_nx, "set continuous states")) return AM_ERROR;
    memcpy(I->x, x, sizeof(double) * n);
    I->v_valid = 0;
    return AM_OK;
}

int am_get_states(AmInstance *I, double x[], size_t n) {
    if (check_count(I, n, am_nx, "get continuous states")) return AM_ERROR;
    if (I->st->mode == AM_INIT && solve_initial(I) != AM_OK) return AM_ERROR;
    memcpy(x, I->x, sizeof(double) * n);
    return AM_OK;
}

int am_get_derivatives(AmInstance *I, double dx[], size_t n) {
    if (check_count(I, n, am_nx, "get derivatives")) return AM_ERROR;
    if (I->st->mode == AM_INIT && solve_initial(I) != AM_OK) return AM_ERROR;
    if (am_nx > 0 && eval_ode(I, I->st->t, I->x, dx)) {
        am_log(I, AM_ERROR, "evaluation of the derivatives failed at t=%g", I->st->t);
        return AM_ERROR;
    }
    return AM_OK;
}

int am_get_nominals(AmInstance *I, double nominal[], size_t n) {
    if (check_count(I, n, am_nx, "get nominals of continuous states")) return AM_ERROR;
    memcpy(nominal, am_xnominal, sizeof(double) * n);
    return AM_OK;
}

int am_get_event_indicators(AmInstance *I, double z[], size_t n) {
    if (check_count(I, n, am_nc, "get event indicators")) return AM_ERROR;
    if (am_nc == 0) return AM_OK;
    if (I->st->mode == AM_INIT && solve_initial(I) != AM_OK) return AM_ERROR;
    if (eval_cross(I, I->st->t, I->x, z)) {
        am_log(I, AM_ERROR, "evaluation of the event indicators failed at t=%g", I->st->t);
        return AM_ERROR;
    }
    return AM_OK;
}

/* ---------------------------------------------------------------- Co-Simulation */

/* Rodas3 in the formulation of Hairer & Wanner / KPP: (1/(h g) I - J) K_i =
 * f(t + alpha_i h, y + sum a_ij K_j) + sum (c_ij / h) K_j + h gamma_i f_t. */
static const double RA[4][3] = {{0, 0, 0}, {0, 0, 0}, {2, 0, 0}, {2, 0, 1}};
static const double RC[4][3] = {{0, 0, 0}, {4, 0, 0}, {1, -1, 0}, {1, -1, -8.0 / 3.0}};
static const double RM[4] = {2, 0, 1, 1};
static const double RE[4] = {0, 0, 0, 1};
static const double RALPHA[4] = {0, 0, 1, 1};
static const double RGAMMA[4] = {0.5, 1.5, 0, 0};
static const int RNEWF[4] = {1, 0, 1, 1};
#define RG 0.5

static double error_norm(AmInstance *I, const double *y, const double *ynew,
                         const double *err) {
    double sum = 0.0;
    int i;
    for (i = 0; i < am_nx; i++) {
        double sc = I->atol[i] + I->st->rtol * fmax(fabs(y[i]), fabs(ynew[i]));
        double e = err[i] / sc;
        sum += e * e;
    }
    return am_nx > 0 ? sqrt(sum / am_nx) : 0.0;
}

/* One step from (t, y) with f0 = f(t, y). Returns 0 and ynew/err_norm, 1 when W is
 * singular or an evaluation failed (the caller reduces h). */
static int rodas_step(AmInstance *I, double t, const double *y, const double *f0, double h,
                      double *ynew, double *err_norm) {
    const double *in[5] = {&t, y, I->u, I->p, I->d};
    double *out[2] = {I->jnz, I->ft};
    double *fi = I->rhs, *yi = I->ytmp;
    int s, i, j;
    if (call(I, am_jac, 5, in, 2, out)) return 1;
    band_clear(&I->w);
    band_scatter(&I->w, am_jac_sparsity_out(0), I->jnz, -1.0, am_jpos, am_jpos);
    for (i = 0; i < am_nx; i++) *band_at(&I->w, i, i) += 1.0 / (h * RG);
    I->jacs++;
    I->lus++;
    I->lu_ok = 0; /* w no longer holds the BDF's matrix */
    if (band_lu(&I->w)) return 1;
    for (s = 0; s < 4; s++) {
        double *K = I->k[s];
        if (s == 0) {
            memcpy(K, f0, sizeof(double) * am_nx);
        } else {
            if (RNEWF[s]) {
                for (i = 0; i < am_nx; i++) {
                    yi[i] = y[i];
                    for (j = 0; j < s; j++) yi[i] += RA[s][j] * I->k[j][i];
                }
                if (eval_ode(I, t + RALPHA[s] * h, yi, fi)) return 1;
            } else if (s == 1) {
                memcpy(fi, f0, sizeof(double) * am_nx);
            }
            for (i = 0; i < am_nx; i++) {
                K[i] = fi[i];
                for (j = 0; j < s; j++) K[i] += RC[s][j] / h * I->k[j][i];
            }
        }
        if (RGAMMA[s] != 0.0)
            for (i = 0; i < am_nx; i++) K[i] += h * RGAMMA[s] * I->ft[i];
        permuted_solve(&I->w, am_jpos, am_jpos, K, I->dx);
    }
    for (i = 0; i < am_nx; i++) {
        double e = 0.0;
        ynew[i] = y[i];
        for (s = 0; s < 4; s++) {
            ynew[i] += RM[s] * I->k[s][i];
            e += RE[s] * I->k[s][i];
        }
        I->dx[i] = e;
        if (!isfinite(ynew[i]) || !isfinite(e)) return 1;
    }
    *err_norm = error_norm(I, y, ynew, I->dx);
    return 0;
}

static double initial_step(AmInstance *I, const double *y, const double *f) {
    double d0 = 0.0, d1 = 0.0;
    int i;
    for (i = 0; i < am_nx; i++) {
        double sc = I->atol[i] + I->st->rtol * fabs(y[i]);
        d0 += (y[i] / sc) * (y[i] / sc);
        d1 += (f[i] / sc) * (f[i] / sc);
    }
    d0 = sqrt(d0 / am_nx);
    d1 = sqrt(d1 / am_nx);
    return (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
}

static void hermite(double t0, const double *x0, const double *f0, double t1,
                    const double *x1, const double *f1, double t, double *x) {
    double h = t1 - t0, th = (t - t0) / h, th2 = th * th, th3 = th2 * th;
    double h00 = 2 * th3 - 3 * th2 + 1, h10 = th3 - 2 * th2 + th, h01 = -2 * th3 + 3 * th2,
           h11 = th3 - th2;
    int i;
    for (i = 0; i < am_nx; i++)
        x[i] = h00 * x0[i] + h10 * h * f0[i] + h01 * x1[i] + h11 * h * f1[i];
}

/* Restart the integrator at the current point (after initialization, or where inputs or
 * parameters changed). A relation that the change flipped is an event right here. */
static int restart(AmInstance *I) {
    Snapshot *st = I->st;
    int f;
    st->ig_t0 = st->ig_t1 = st->t;
    st->pending = 0;
    memcpy(I->ig_x1, I->x, sizeof(double) * am_nx);
    f = flipped(I, st->t, I->x);
    if (f < 0)
        return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name,
                    st->t);
    st->pending = f;
    if (eval_ode(I, st->t, I->x, I->ig_f1))
        return fail(I, "%s: evaluation of the derivatives failed at t=%g", I->name, st->t);
    memcpy(I->ig_x0, I->ig_x1, sizeof(double) * am_nx);
    memcpy(I->ig_f0, I->ig_f1, sizeof(double) * am_nx);
    if (!(st->ig_h > 0.0)) st->ig_h = initial_step(I, I->x, I->ig_f1);
    st->ig_valid = 1;
    return AM_OK;
}

/* After an accepted step of a hybrid model: find the first of AM_DENSE_CHECKS interior
 * points of the dense output and the step's end where a relation differs from its held
 * condition. Then bisect on re-steps from (ig_t0, ig_x0) to the first point, within
 * AM_EVENT_TOL, where it has flipped, and end the step there with an event pending. */
static int locate_event(AmInstance *I) {
    Snapshot *st = I->st;
    double lo = st->ig_t0, hi = st->ig_t1, err;
    double tol = AM_EVENT_TOL * fmax(1.0, fabs(hi));
    int j, f, found = 0;
    for (j = 1; j <= AM_DENSE_CHECKS + 1 && !found; j++) {
        double tj = j > AM_DENSE_CHECKS
                        ? st->ig_t1
                        : st->ig_t0 + (st->ig_t1 - st->ig_t0) * j / (AM_DENSE_CHECKS + 1);
        if (j > AM_DENSE_CHECKS) {
            memcpy(I->xe, I->ig_x1, sizeof(double) * am_nx);
        } else {
            hermite(st->ig_t0, I->ig_x0, I->ig_f0, st->ig_t1, I->ig_x1, I->ig_f1, tj, I->xe);
            if (!(flipped(I, tj, I->xe) > 0)) continue;
            /* Confirm on the integrator's own solution at tj. */
            if (rodas_step(I, st->ig_t0, I->ig_x0, I->ig_f0, tj - st->ig_t0, I->xe, &err))
                return fail(I, "%s: integration failed while locating an event near "
                               "t=%.17g", I->name, tj);
        }
        f = flipped(I, tj, I->xe);
        if (f < 0)
            return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name,
                        tj);
        if (f) {
            found = 1;
            hi = tj;
            memcpy(I->ig_x1, I->xe, sizeof(double) * am_nx);
        }
    }
    if (!found) return AM_OK;
    while (hi - lo > tol) {
        double mid = 0.5 * (lo + hi);
        if (!(mid > lo && mid < hi)) break;
        if (rodas_step(I, st->ig_t0, I->ig_x0, I->ig_f0, mid - st->ig_t0, I->xe, &err))
            return fail(I, "%s: integration failed while locating an event near t=%.17g",
                        I->name, mid);
        f = flipped(I, mid, I->xe);
        if (f < 0)
            return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name,
                        mid);
        if (f) {
            hi = mid;
            memcpy(I->ig_x1, I->xe, sizeof(double) * am_nx);
        } else {
            lo = mid;
        }
    }
    st->ig_t1 = hi;
    if (eval_ode(I, hi, I->ig_x1, I->ig_f1))
        return fail(I, "%s: evaluation of the derivatives failed at t=%g", I->name, hi);
    st->pending = 1;
    return AM_OK;
}

/* Order of the first la and lb characters of a and b, as Python orders strings. */
static int prefix_cmp(const char *a, size_t la, const char *b, size_t lb) {
    int r = strncmp(a, b, la < lb ? la : lb);
    return r ? r : (la > lb) - (la < lb);
}

/* acausal.events.ChatterGuard: the event at t just changed d from I->dprev. At
 * AM_CHATTER_EVENTS events in a row, all within I->window, the step (CS) or the event
 * update (ME) fails naming the time and what changes at them (most often first), instead
 * of stepping on between mode flips ever closer together. */
static int chatter_guard(AmInstance *I, double t) {
    Snapshot *st = I->st;
    int n = am_nc + am_npre, top = 0, ncomp = 0, i, j, k;
    const char *comp[8];
    size_t clen[8], len = 0;
    char names[512], comps[256];
    if (st->chatter_n > 0 && t - st->chatter_t0 > I->window) {
        st->chatter_n = 0;
        memset(I->chatter, 0, sizeof(double) * n);
    }
    if (st->chatter_n == 0) st->chatter_t0 = t;
    st->chatter_n++;
    for (i = 0; i < n; i++)
        if (I->d[i] != I->dprev[i]) I->chatter[i] += 1.0;
    if (st->chatter_n < AM_CHATTER_EVENTS) return AM_OK;
    for (k = 0; k < 8; k++) {
        int b = -1;
        for (i = 0; i < n; i++) {
            for (j = 0; j < top && I->bits[j] != i; j++) continue;
            if (j == top && I->chatter[i] > 0.0 && (b < 0 || I->chatter[i] > I->chatter[b]))
                b = i;
        }
        if (b < 0) break;
        I->bits[top++] = b;
    }
    /* Their components (the names up to the last '.'), sorted, each once. */
    for (k = 0; k < top; k++) {
        const char *name = held_name(I->bits[k]), *dot = strrchr(name, '.');
        size_t l = dot ? (size_t)(dot - name) : 0;
        if (!dot) continue;
        for (j = 0; j < ncomp && prefix_cmp(comp[j], clen[j], name, l); j++) continue;
        if (j < ncomp) continue;
        for (j = ncomp++; j > 0 && prefix_cmp(comp[j - 1], clen[j - 1], name, l) > 0; j--) {
            comp[j] = comp[j - 1];
            clen[j] = clen[j - 1];
        }
        comp[j] = name;
        clen[j] = l;
    }
    comps[0] = '\0';
    for (j = 0; j < ncomp && len < sizeof comps; j++) {
        int w = snprintf(comps + len, sizeof comps - len, "%s%.*s",
                         j ? ", " : " (components ", (int)clen[j], comp[j]);
        if (w < 0) break;
        len += (size_t)w;
    }
    if (ncomp && len + 1 < sizeof comps) strcat(comps, ")");
    am_log(I, AM_ERROR,
           "%s: chattering: %d events in a row between t=%.10g and t=%.10g (less than %s "
           "%g); changing at each: %s%s",
           I->name, st->chatter_n, st->chatter_t0, t,
           I->co_simulation ? "the communication step" : "1/500 of the experiment,",
           I->window, top ? list_names(names, sizeof names, I->bits, top) : "nothing",
           comps);
    return failed_with(I);
}

/* The pending event at ig_t1: event iteration there, then the next step starts from it. */
static int handle_event(AmInstance *I) {
    Snapshot *st = I->st;
    int changed;
    memcpy(I->dprev, I->d, sizeof(double) * am_nd);
    if (event_iteration(I, st->ig_t1, I->ig_x1, &changed) != AM_OK) return AM_ERROR;
    I->events++;
    am_log(I, AM_OK, "%s: event at t=%.17g%s", I->name, st->ig_t1,
           changed ? " (states reinitialized)" : "");
    if (chatter_guard(I, st->ig_t1) != AM_OK) return AM_ERROR;
    st->pending = 0;
    st->ig_t0 = st->ig_t1;
    if (eval_ode(I, st->ig_t1, I->ig_x1, I->ig_f1))
        return fail(I, "%s: evaluation of the derivatives failed at t=%g", I->name,
                    st->ig_t1);
    memcpy(I->ig_x0, I->ig_x1, sizeof(double) * am_nx);
    memcpy(I->ig_f0, I->ig_f1, sizeof(double) * am_nx);
    return AM_OK;
}

/* ---------------------------------------------------------------- Co-Simulation: BDF */

/* NDF's kappa per order (Shampine & Reichelt 1997; 0 at order 5, which is BDF5), as
 * scipy.integrate.BDF: gamma_k = sum_{j <= k} 1/j, alpha_k = (1 - kappa_k) gamma_k and the
 * error constants kappa_k gamma_k + 1/(k + 1). */
static const double BKAPPA[AM_BDF_MAX_ORDER + 1] = {0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415,
                                                    0};

static double bdf_gamma(int k) {
    double g = 0.0;
    int j;
    for (j = 1; j <= k; j++) g += 1.0 / j;
    return g;
}

static double bdf_alpha(int k) { return (1.0 - BKAPPA[k]) * bdf_gamma(k); }

static double bdf_error_const(int k) { return BKAPPA[k] * bdf_gamma(k) + 1.0 / (k + 1); }

/* The root mean square of v / scale. */
static double bdf_norm(const double *v, const double *scale) {
    double sum = 0.0;
    int i;
    for (i = 0; i < am_nx; i++) {
        double e = v[i] / scale[i];
        sum += e * e;
    }
    return sqrt(sum / am_nx);
}

static void bdf_scale(AmInstance *I, const double *y, double *scale) {
    int i;
    for (i = 0; i < am_nx; i++) scale[i] = I->atol[i] + I->st->rtol * fabs(y[i]);
}

/* scipy's compute_R: R[i][j] = prod_{k=1..i} (k - 1 - factor j) / k. */
static void bdf_R(int order, double factor, double R[][AM_BDF_MAX_ORDER + 1]) {
    int i, j;
    for (j = 0; j <= order; j++) R[0][j] = 1.0;
    for (i = 1; i <= order; i++)
        for (j = 0; j <= order; j++)
            R[i][j] = R[i - 1][j] * (j == 0 ? 0.0 : (i - 1 - factor * j) / i);
}

/* The differences of the same polynomial at step size factor * h: D <- (R U)^T D. */
static void bdf_rescale(AmInstance *I, int order, double factor) {
    double R[AM_BDF_MAX_ORDER + 1][AM_BDF_MAX_ORDER + 1];
    double U[AM_BDF_MAX_ORDER + 1][AM_BDF_MAX_ORDER + 1];
    double RU[AM_BDF_MAX_ORDER + 1][AM_BDF_MAX_ORDER + 1], v[AM_BDF_MAX_ORDER + 1];
    double *D = I->bdf_D;
    int i, j, k, n = order + 1;
    bdf_R(order, factor, R);
    bdf_R(order, 1.0, U);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (k = 0; k < n; k++) s += R[i][k] * U[k][j];
            RU[i][j] = s;
        }
    for (i = 0; i < am_nx; i++) {
        for (k = 0; k < n; k++) v[k] = D[(size_t)k * am_nx + i];
        for (j = 0; j < n; j++) {
            double s = 0.0;
            for (k = 0; k < n; k++) s += RU[k][j] * v[k];
            D[(size_t)j * am_nx + i] = s;
        }
    }
}

/* The interpolating polynomial of the last step at t (scipy's BdfDenseOutput). */
static void bdf_interpolate(AmInstance *I, double t, double *x) {
    const Snapshot *st = I->st;
    double p[AM_BDF_MAX_ORDER], h = st->ig_h;
    int k, i;
    for (k = 0; k < st->bdf_order; k++)
        p[k] = (k ? p[k - 1] : 1.0) * (t - (st->ig_t1 - h * k)) / (h * (k + 1));
    for (i = 0; i < am_nx; i++) {
        double s = I->bdf_D[i];
        for (k = 0; k < st->bdf_order; k++) s += I->bdf_D[(size_t)(k + 1) * am_nx + i] * p[k];
        x[i] = s;
    }
}

/* The Jacobian at (t, y) into bjac. */
static int bdf_jacobian(AmInstance *I, double t, const double *y) {
    const double *in[5] = {&t, y, I->u, I->p, I->d};
    double *out[2] = {I->bjac, I->ft};
    if (call(I, am_jac, 5, in, 2, out)) return 1;
    I->st->bdf_jac_age = 0;
    I->jacs++;
    return 0;
}

/* LU of I - c J into w; a new one (fresh) restarts the convergence rate estimate. */
static int bdf_factorize(AmInstance *I, double c, int fresh) {
    int i;
    band_clear(&I->w);
    band_scatter(&I->w, am_jac_sparsity_out(0), I->bjac, -c, am_jpos, am_jpos);
    for (i = 0; i < am_nx; i++) *band_at(&I->w, i, i) += 1.0;
    I->st->bdf_lu_c = c;
    I->lus++;
    if (fresh) I->st->bdf_crate = 1.0;
    I->lu_ok = !band_lu(&I->w);
    if (!I->lu_ok) I->st->bdf_lu_c = 0.0;
    return !I->lu_ok;
}

/* Newton's iteration on d = c f(t, ypred + d) - psi with the factorized I - c' J (c' the
 * iteration matrix's c); y = ypred + d. Returns 0 when converged (CVODE's test), else 1. */
static int bdf_newton(AmInstance *I, double t, double c, double econst, const double *scale,
                      int *iters) {
    Snapshot *st = I->st;
    const double *ypred = I->k[0], *psi = I->k[1];
    double *y = I->k[2], *d = I->k[3], *f = I->rhs, *dy = I->ytmp;
    double gamrat = c / st->bdf_lu_c, delp = 0.0;
    int m, i;
    memcpy(y, ypred, sizeof(double) * am_nx);
    memset(d, 0, sizeof(double) * am_nx);
    for (m = 0; m < AM_BDF_NEWTON_ITER; m++) {
        double del;
        if (eval_ode(I, t, y, f)) return 1;
        for (i = 0; i < am_nx; i++) dy[i] = c * f[i] - psi[i] - d[i];
        permuted_solve(&I->w, am_jpos, am_jpos, dy, I->dx);
        if (gamrat != 1.0)
            for (i = 0; i < am_nx; i++) dy[i] *= 2.0 / (1.0 + gamrat);
        del = bdf_norm(dy, scale);
        if (!isfinite(del)) return 1;
        for (i = 0; i < am_nx; i++) {
            y[i] += dy[i];
            d[i] += dy[i];
        }
        if (m > 0) st->bdf_crate = fmax(AM_BDF_CRDOWN * st->bdf_crate, del / delp);
        if (del * fmin(1.0, st->bdf_crate) * econst <= AM_BDF_NLS_COEF) {
            *iters = m + 1;
            return 0;
        }
        if (m > 0 && del > AM_BDF_RDIV * delp) return 1;
        delp = del;
    }
    return 1;
}

/* The predictor (k[0]), psi (k[1]) and the error scale at the predictor, for order q. */
static void bdf_predict(AmInstance *I, int q, double *scale) {
    const double *D = I->bdf_D;
    double a = bdf_alpha(q), g[AM_BDF_MAX_ORDER + 1];
    int i, k;
    for (k = 1; k <= q; k++) g[k] = bdf_gamma(k) / a;
    for (i = 0; i < am_nx; i++) {
        double y = D[i], psi = 0.0;
        for (k = 1; k <= q; k++) {
            y += D[(size_t)k * am_nx + i];
            psi += g[k] * D[(size_t)k * am_nx + i];
        }
        I->k[0][i] = y;
        I->k[1][i] = psi;
    }
    bdf_scale(I, I->k[0], scale);
}

/* The iteration matrix for c: a new Jacobian when there is none or it is old (jac_fresh
 * set), refactorized when c moved by more than AM_BDF_DGMAX; a restored state's LU from
 * its own Jacobian and c. Returns 0, or 1 when a function failed or the matrix is
 * singular. */
static int bdf_setup(AmInstance *I, double t, double c, int *jac_fresh) {
    Snapshot *st = I->st;
    int new_jac = st->bdf_jac_age < 0 || st->bdf_jac_age >= AM_BDF_JAC_AGE;
    if (new_jac) {
        *jac_fresh = 1;
        if (bdf_jacobian(I, t, I->k[0])) return 1;
    }
    if (!new_jac && !I->lu_ok && st->bdf_lu_c > 0.0 && bdf_factorize(I, st->bdf_lu_c, 0))
        return 1;
    if (new_jac || !(st->bdf_lu_c > 0.0) || fabs(c / st->bdf_lu_c - 1.0) > AM_BDF_DGMAX)
        return bdf_factorize(I, c, 1);
    return 0;
}

/* After an accepted step at order q with n_equal_steps = q + 1: the order (q - 1, q or
 * q + 1) and step size whose error estimates allow the largest step (scipy's BDF). */
static void bdf_order_change(AmInstance *I, double err, double safety, const double *scale) {
    Snapshot *st = I->st;
    int q = st->bdf_order, dq = -1, k;
    double e[3], best = -1.0;
    e[0] = q > 1 ? bdf_error_const(q - 1) * bdf_norm(I->bdf_D + (size_t)q * am_nx, scale)
                 : INFINITY;
    e[1] = err;
    e[2] = q < AM_BDF_MAX_ORDER
               ? bdf_error_const(q + 1) * bdf_norm(I->bdf_D + (size_t)(q + 2) * am_nx, scale)
               : INFINITY;
    for (k = 0; k < 3; k++) {
        double fac = pow(e[k], -1.0 / (q + k));
        if (fac > best) {
            best = fac;
            dq = k - 1;
        }
    }
    st->bdf_order = q + dq;
    best = fmin(AM_BDF_MAX_FACTOR, safety * best);
    st->ig_h *= best;
    bdf_rescale(I, st->bdf_order, best);
    st->bdf_equal = 0;
}

/* One accepted BDF step from ig_t1, not past `limit`; then ig_t0 is its start, ig_t1 its
 * end and bdf_D the differences there. */
static int bdf_step(AmInstance *I, double limit) {
    Snapshot *st = I->st;
    double t = st->ig_t1, h = st->ig_h, eps = 1e-13 * fmax(1.0, fabs(limit));
    double *D = I->bdf_D, *scale = I->bsc, *d = I->k[3], t_new, econst, err = 0.0, safety = 1.0;
    int q = st->bdf_order, jac_fresh = 0, iters = 0, i, k;
    size_t n = (size_t)am_nx;
    for (;;) {
        double c, factor;
        if (!(h > 1e-14 * fmax(1.0, fabs(t))))
            return fail(I, "%s: the step size became too small at t=%.17g", I->name, t);
        t_new = t + h;
        if (t_new >= limit - eps) {
            bdf_rescale(I, q, (limit - t) / h);
            st->bdf_equal = 0;
            h = limit - t;
            t_new = limit;
        }
        I->loop_msg[0] = '\0';
        bdf_predict(I, q, scale);
        c = h / bdf_alpha(q);
        econst = bdf_error_const(q);
        if (bdf_setup(I, t_new, c, &jac_fresh) || bdf_newton(I, t_new, c, econst, scale,
                                                             &iters)) {
            I->rejected++;
            if (!jac_fresh) {
                st->bdf_jac_age = -1; /* retry with a Jacobian at the predictor */
                continue;
            }
            factor = 0.25;
        } else {
            safety = 0.9 * (2 * AM_BDF_NEWTON_ITER + 1) / (2 * AM_BDF_NEWTON_ITER + iters);
            bdf_scale(I, I->k[2], scale);
            err = econst * bdf_norm(d, scale);
            if (err <= 1.0) break;
            I->rejected++;
            factor = fmax(AM_BDF_MIN_FACTOR, safety * pow(err, -1.0 / (q + 1)));
        }
        h *= factor;
        bdf_rescale(I, q, factor);
        st->bdf_equal = 0;
    }
    st->ig_t0 = t;
    st->ig_t1 = t_new;
    st->ig_h = h;
    st->bdf_equal++;
    st->bdf_jac_age++;
    /* D^{j+1} y_n = D^j y_n - D^j y_{n-1}, and d = D^{q+1} y_n (scipy). */
    for (i = 0; i < am_nx; i++) {
        D[(q + 2) * n + i] = d[i] - D[(q + 1) * n + i];
        D[(q + 1) * n + i] = d[i];
    }
    for (k = q; k >= 0; k--)
        for (i = 0; i < am_nx; i++) D[k * n + i] += D[(k + 1) * n + i];
    if (st->bdf_equal >= q + 1) bdf_order_change(I, err, safety, scale);
    return AM_OK;
}

/* scipy's select_initial_step for an order-1 method at (t, y) with f = f(t, y). */
static double bdf_initial_step(AmInstance *I, double t, const double *y, const double *f) {
    Snapshot *st = I->st;
    double *scale = I->bsc, *y1 = I->k[0], *f1 = I->k[1], d0, d1, d2, h0, h1, span = INFINITY;
    int i;
    bdf_scale(I, y, scale);
    d0 = bdf_norm(y, scale);
    d1 = bdf_norm(f, scale);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (st->stop_defined && st->t_stop > t) span = st->t_stop - t;
    h0 = fmin(h0, span);
    for (i = 0; i < am_nx; i++) y1[i] = y[i] + h0 * f[i];
    if (eval_ode(I, t + h0, y1, f1)) return h0;
    for (i = 0; i < am_nx; i++) f1[i] -= f[i];
    d2 = bdf_norm(f1, scale) / h0;
    if (!isfinite(d2)) return h0;
    h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : sqrt(0.01 / fmax(d1, d2));
    return fmin(fmin(100.0 * h0, h1), span);
}

/* Start the BDF at order 1 from (ig_t1, ig_x1) with ig_f1 = f there (after restart()).
 * The Jacobian carries over (a Newton failure renews it). */
static void bdf_start(AmInstance *I) {
    Snapshot *st = I->st;
    double h = bdf_initial_step(I, st->ig_t1, I->ig_x1, I->ig_f1);
    int i;
    memcpy(I->bdf_D, I->ig_x1, sizeof(double) * am_nx);
    for (i = 0; i < am_nx; i++) I->bdf_D[am_nx + i] = h * I->ig_f1[i];
    st->ig_h = h;
    st->bdf_order = 1;
    st->bdf_equal = 0;
}

/* Integrate a continuous model from the current point to t_end with the BDF. */
static int advance_bdf(AmInstance *I, double t_end) {
    Snapshot *st = I->st;
    double eps = 1e-13 * fmax(1.0, fabs(t_end));
    long steps = 0;
    if (!st->ig_valid) {
        if (restart(I) != AM_OK) return AM_ERROR;
        bdf_start(I);
    }
    while (st->ig_t1 < t_end - eps) {
        double limit = INFINITY;
        int ev;
        if (st->pending) {
            /* The right-hand side may jump at the time event the last step ended on: start
             * afresh from there (only now: the step's polynomial serves the points before
             * it). */
            memcpy(I->x, I->bdf_D, sizeof(double) * am_nx);
            st->t = st->ig_t1;
            if (restart(I) != AM_OK) return AM_ERROR;
            bdf_start(I);
        }
        ev = next_time_event(I, st->ig_t1);
        if (ev >= 0) limit = I->tev[ev];
        if (st->stop_defined && st->t_stop > st->ig_t1 + eps) limit = fmin(limit, st->t_stop);
        if (bdf_step(I, limit) != AM_OK) return AM_ERROR;
        I->steps++;
        if (++steps > AM_MAX_STEPS)
            return fail(I, "%s: more than 5e6 integrator steps in one communication step "
                           "(at t=%g)", I->name, st->ig_t1);
        st->pending = ev >= 0 && st->ig_t1 == I->tev[ev];
    }
    if (fabs(st->ig_t1 - t_end) <= eps)
        memcpy(I->x, I->bdf_D, sizeof(double) * am_nx);
    else
        bdf_interpolate(I, t_end, I->x);
    st->t = t_end;
    I->v_valid = 0;
    return AM_OK;
}

/* Whether a continuous model's step to t_end integrates with the BDF (else Rodas3). The
 * BDF restarts at order 1, so after inputs or parameters changed it takes a few steps to
 * reach its order: where that would happen at nearly every communication step (steps of
 * less than AM_BDF_MIN_SPAN of the last step size), Rodas3 integrates, which restarts at
 * its full order (a controller at 1 ms steps). Back to the BDF on a longer step. */
static int use_bdf(AmInstance *I, double t_end) {
    Snapshot *st = I->st;
    int long_span = !(st->ig_h > 0.0) || t_end - st->t >= AM_BDF_MIN_SPAN * st->ig_h;
    if (!st->ig_valid) {
        st->solver_rodas = !long_span;
    } else if (st->solver_rodas && long_span) {
        st->solver_rodas = 0;
        st->ig_valid = 0; /* the BDF starts from the current point */
    }
    return !st->solver_rodas;
}

/* Integrate from the current point to t_end. */
static int advance(AmInstance *I, double t_end) {
    Snapshot *st = I->st;
    double eps = 1e-13 * fmax(1.0, fabs(t_end)), h_max = INFINITY;
    long steps = 0;
    int i, reject_before = 0;
    if (am_nc > 0)
        h_max = st->stop_defined && st->t_stop > st->t_start
                    ? AM_HYBRID_MAX_STEP * (st->t_stop - st->t_start)
                    : t_end - st->t;
    for (i = 0; i < am_nx; i++) I->atol[i] = AM_ATOL_FACTOR * st->rtol * am_xnominal[i];
    if (am_nd == 0 && use_bdf(I, t_end)) return advance_bdf(I, t_end);
    if (!st->ig_valid && restart(I) != AM_OK) return AM_ERROR;
    for (;;) {
        double limit = INFINITY, h, err = 0.0, t1 = st->ig_t1;
        int ev, truncated = 0, status;
        if (st->pending && st->ig_t1 <= t_end + eps) {
            if (handle_event(I) != AM_OK) return AM_ERROR;
            continue;
        }
        if (st->ig_t1 >= t_end - eps) break;
        /* Steps may pass t_end (dense output covers it) but not a time event, where the
         * right-hand side jumps, nor the stop time, past which the model may be undefined. */
        ev = next_time_event(I, t1);
        if (ev >= 0) limit = I->tev[ev];
        if (st->stop_defined && st->t_stop > t1 + eps) limit = fmin(limit, st->t_stop);
        h = st->ig_h;
        if (h_max > 0.0) h = fmin(h, h_max);
        if (t1 + h >= limit - eps) { h = limit - t1; truncated = 1; }
        for (;;) {
            double fac;
            if (!(h > 1e-14 * fmax(1.0, fabs(t1))))
                return fail(I, "%s: the step size became too small at t=%.17g", I->name, t1);
            /* Only the last of the attempts can be the cause of an error. */
            I->loop_msg[0] = '\0';
            status = rodas_step(I, t1, I->ig_x1, I->ig_f1, h, I->xdot, &err);
            if (status) {
                h *= 0.25;
                truncated = 0;
                I->rejected++;
                continue;
            }
            fac = err > 0.0 ? 0.9 * pow(err, -1.0 / 3.0) : 6.0;
            fac = fmin(reject_before ? 1.0 : 6.0, fmax(0.2, fac));
            if (err <= 1.0) {
                if (!truncated || h * fac < st->ig_h) st->ig_h = h * fac;
                reject_before = 0;
                break;
            }
            h *= fac;
            truncated = 0;
            reject_before = 1;
            I->rejected++;
        }
        st->ig_t0 = t1;
        memcpy(I->ig_x0, I->ig_x1, sizeof(double) * am_nx);
        memcpy(I->ig_f0, I->ig_f1, sizeof(double) * am_nx);
        st->ig_t1 = truncated ? limit : t1 + h;
        memcpy(I->ig_x1, I->xdot, sizeof(double) * am_nx);
        if (eval_ode(I, st->ig_t1, I->ig_x1, I->ig_f1))
            return fail(I, "%s: evaluation of the derivatives failed at t=%g", I->name,
                        st->ig_t1);
        I->steps++;
        if (++steps > AM_MAX_STEPS)
            return fail(I, "%s: more than 5e6 integrator steps in one communication step "
                           "(at t=%g)", I->name, st->ig_t1);
        if (am_nd == 0) continue;
        /* Hybrid: a relation that differs from its held condition inside the step is a
         * state event; reaching a time event is an event too. */
        if (locate_event(I) != AM_OK) return AM_ERROR;
        if (!st->pending && truncated && ev >= 0 && limit == I->tev[ev]) st->pending = 1;
    }
    if (fabs(st->ig_t1 - t_end) <= eps)
        memcpy(I->x, I->ig_x1, sizeof(double) * am_nx);
    else
        hermite(st->ig_t0, I->ig_x0, I->ig_f0, st->ig_t1, I->ig_x1, I->ig_f1, t_end, I->x);
    st->t = t_end;
    I->v_valid = 0;
    return AM_OK;
}

/* Without continuous states only events happen: time events and relations that the
 * inputs or time flip, handled at the time events and at the communication points. */
static int advance_discrete(AmInstance *I, double t_end) {
    Snapshot *st = I->st;
    double eps = 1e-13 * fmax(1.0, fabs(t_end));
    int k, changed, f;
    for (k = next_time_event(I, st->t); k >= 0 && I->tev[k] <= t_end + eps;
         k = next_time_event(I, st->t)) {
        st->t = I->tev[k];
        if (event_iteration(I, st->t, I->x, &changed) != AM_OK) return AM_ERROR;
        I->events++;
    }
    st->t = t_end;
    f = flipped(I, st->t, I->x);
    if (f < 0)
        return fail(I, "%s: evaluation of the event conditions failed at t=%g", I->name,
                    st->t);
    if (f && event_iteration(I, st->t, I->x, &changed) != AM_OK) return AM_ERROR;
    I->v_valid = 0;
    return AM_OK;
}

int am_do_step(AmInstance *I, double t, double h, double *reached) {
    Snapshot *st = I->st;
    *reached = st->t;
    if (!(h >= 0.0)) {
        am_log(I, AM_ERROR, "communication step size must not be negative, got %g", h);
        return AM_ERROR;
    }
    if (fabs(t - st->t) > 1e-9 * fmax(1.0, fabs(t))) {
        am_log(I, AM_ERROR, "current communication point %.17g differs from the FMU's time "
                            "%.17g", t, st->t);
        return AM_ERROR;
    }
    I->window = h;
    if (am_nx == 0 && am_nd == 0) {
        st->t = t + h;
        I->v_valid = 0;
    } else if ((am_nx == 0 ? advance_discrete(I, t + h) : advance(I, t + h)) != AM_OK) {
        return AM_ERROR;
    }
    *reached = st->t;
    return AM_OK;
}

/* ---------------------------------------------------------------- derivatives */

int am_directional_derivative(AmInstance *I, const unsigned int unknowns[], size_t nun,
                              const unsigned int knowns[], size_t nkn, const double seed[],
                              double sensitivity[]) {
    unsigned nv = (unsigned)am_nv, np = (unsigned)am_np, nu = (unsigned)am_nu;
    int in_init = I->st->mode == AM_INIT;
    size_t i;
    memset(I->dx, 0, sizeof(double) * am_nx);
    memset(I->du, 0, sizeof(double) * am_nu);
    memset(I->dp, 0, sizeof(double) * am_np);
    memset(I->ds, 0, sizeof(double) * am_ns);
    for (i = 0; i < nkn; i++) {
        unsigned r = knowns[i];
        if (r < nv && in_init && am_var_start[r] >= 0) {
            I->ds[am_var_start[r]] += seed[i];
        } else if (r < nv && !in_init && am_var_state[r] >= 0) {
            I->dx[am_var_state[r]] += seed[i];
        } else if (r >= nv && r < nv + np) {
            I->dp[r - nv] += seed[i];
        } else if (r >= nv + np && r < nv + np + nu) {
            I->du[r - nv - np] += seed[i];
        } else {
            am_log(I, AM_ERROR,
                   "directional derivative: %s (value reference %u) is not a known in %s "
                   "(knowns: %s, inputs and parameters)",
                   vr_name(r), r, mode_name(I->st->mode),
                   in_init ? "fixed start values" : "states");
            return AM_ERROR;
        }
    }
    if (in_init) {
        const double *in[10] = {&I->st->t, I->y, I->u, I->p, I->d, I->s, I->yzeros, I->du,
                                I->dp, I->ds};
        double *out[1] = {I->yr};
        int k;
        if (solve_initial(I) != AM_OK) return AM_ERROR;
        if (am_nx > 0) {
            /* y holds the solution of the initial system (w) and the states after the
             * initial event iteration. */
            memcpy(I->y, I->x, sizeof(double) * am_nx);
            if (call(I, am_init_fwd, 10, in, 1, out) || init_factorize(I, I->y)) {
                am_log(I, AM_ERROR, "directional derivative: the initial system is singular");
                return AM_ERROR;
            }
            for (k = 0; k < am_ny; k++) I->ystep[k] = -I->yr[k];
            permuted_solve(&I->ij, am_irow, am_icol, I->ystep, I->yrhs);
            memcpy(I->dx, I->ystep, sizeof(double) * am_nx);
        }
    }
    {
        const double *in[8] = {&I->st->t, I->x, I->u, I->p, I->d, I->dx, I->du, I->dp};
        double *out[1] = {I->dv};
        if (call(I, am_vars_fwd, 8, in, 1, out)) {
            am_log(I, AM_ERROR, "directional derivative: evaluation failed at t=%g", I->st->t);
            return AM_ERROR;
        }
    }
    for (i = 0; i < nun; i++) {
        unsigned r = unknowns[i];
        if (r < nv) sensitivity[i] = I->dv[r];
        else if (r < nv + np) sensitivity[i] = I->dp[r - nv];
        else if (r < nv + np + nu) sensitivity[i] = I->du[r - nv - np];
        else {
            am_log(I, AM_ERROR, "directional derivative: unknown value reference %u", r);
            return AM_ERROR;
        }
    }
    return AM_OK;
}

/* ---------------------------------------------------------------- FMU state */

int am_get_state(AmInstance *I, void **state) {
    Snapshot *copy = *state ? *state : take(I, 1, I->snapshot_bytes);
    if (!copy) {
        am_log(I, AM_ERROR, "out of memory while saving the FMU state");
        return AM_ERROR;
    }
    memcpy(copy, I->st, I->snapshot_bytes);
    *state = copy;
    return AM_OK;
}

static int valid_snapshot(AmInstance *I, const Snapshot *s) {
    if (!s || s->magic != AM_MAGIC || s->nx != am_nx || s->nu != am_nu || s->np != am_np ||
        s->ns != am_ns) {
        am_log(I, AM_ERROR, "the FMU state does not belong to this model");
        return 0;
    }
    return 1;
}

int am_set_state(AmInstance *I, const void *state) {
    if (!valid_snapshot(I, state)) return AM_ERROR;
    memcpy(I->st, state, I->snapshot_bytes);
    bind_views(I);
    I->v_valid = 0;
    I->tev_valid = 0;
    I->lu_ok = 0; /* refactorized from the restored Jacobian and c, to the same bits */
    return AM_OK;
}

int am_free_state(AmInstance *I, void **state) {
    if (state && *state) {
        I->dealloc(*state);
        *state = NULL;
    }
    return AM_OK;
}

size_t am_serialized_size(const AmInstance *I) { return I->snapshot_bytes; }

int am_serialize(AmInstance *I, const void *state, unsigned char *buffer, size_t size) {
    if (!valid_snapshot(I, state)) return AM_ERROR;
    if (size < I->snapshot_bytes) {
        am_log(I, AM_ERROR, "serialization buffer too small (%lu < %lu bytes)",
               (unsigned long)size, (unsigned long)I->snapshot_bytes);
        return AM_ERROR;
    }
    memcpy(buffer, state, I->snapshot_bytes);
    return AM_OK;
}

int am_deserialize(AmInstance *I, const unsigned char *buffer, size_t size, void **state) {
    Snapshot *copy;
    if (size != I->snapshot_bytes) {
        am_log(I, AM_ERROR, "serialized FMU state has %lu bytes, expected %lu",
               (unsigned long)size, (unsigned long)I->snapshot_bytes);
        return AM_ERROR;
    }
    copy = take(I, 1, I->snapshot_bytes);
    if (!copy) return AM_ERROR;
    memcpy(copy, buffer, size);
    if (!valid_snapshot(I, copy)) {
        I->dealloc(copy);
        return AM_ERROR;
    }
    *state = copy;
    return AM_OK;
}
