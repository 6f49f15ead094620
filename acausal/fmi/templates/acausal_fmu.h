/* acausal FMU runtime: the model-independent core behind the FMI 2.0 and FMI 3.0 wrappers.
 *
 * The core knows nothing of FMI types; the wrappers translate. Model data (sizes, start
 * values, names, matrix orderings) comes from the generated acausal_model_data.c, the model
 * functions from the casadi-generated am_*.c files. Every instance owns all of its memory,
 * so instances are independent. */
#ifndef ACAUSAL_FMU_H
#define ACAUSAL_FMU_H

#include <stddef.h>

/* Status values coincide with fmi2Status and fmi3Status (OK .. Fatal). */
enum { AM_OK = 0, AM_WARNING = 1, AM_DISCARD = 2, AM_ERROR = 3, AM_FATAL = 4 };

/* Modes of the FMI state machines, as bits so that a call can list where it is legal. */
enum {
    AM_INSTANTIATED = 1, AM_INIT = 2, AM_EVENT = 4, AM_CONT = 8, AM_STEP = 16,
    AM_TERMINATED = 32, AM_FAILED = 64
};
#define AM_ANY_MODE 127
#define AM_AFTER_INIT (AM_EVENT | AM_CONT | AM_STEP | AM_TERMINATED | AM_FAILED)

typedef struct AmInstance AmInstance;
typedef void (*AmLogger)(AmInstance *inst, int status, const char *category,
                         const char *message);
typedef void *(*AmAlloc)(size_t n, size_t size);
typedef void (*AmFree)(void *p);

/* Model constants, from the generated acausal_model_data.c. */
extern const char am_token[];
extern const int am_nx, am_nu, am_np, am_ns, am_nv, am_nred, am_nev;
/* Hybrid part: held values d = [nc event conditions; npre pre() values; initial()],
 * nwhen when-clauses with nreinit reinit actions in all. All zero for a continuous model. */
extern const int am_nd, am_nc, am_npre, am_nwhen, am_nreinit;

AmInstance *am_instantiate(const char *name, int co_simulation, int logging_on,
                           void *env, AmLogger logger, AmAlloc alloc, AmFree dealloc);
void am_free_instance(AmInstance *inst);
const char *am_instance_name(const AmInstance *inst);
void *am_environment(const AmInstance *inst);
int am_logging_on(const AmInstance *inst);
void am_set_logging(AmInstance *inst, int on);
int am_is_co_simulation(const AmInstance *inst);

/* Logs through the wrapper's callback (errors always, the rest when logging is on). */
void am_log(AmInstance *inst, int status, const char *fmt, ...);
/* AM_OK when the instance is in one of the modes of `allowed`, else logs and errors. */
int am_check_mode(AmInstance *inst, int allowed, const char *function);
int am_mode(const AmInstance *inst);

int am_setup_experiment(AmInstance *inst, int tolerance_defined, double tolerance,
                        double start_time, int stop_defined, double stop_time);
int am_enter_initialization(AmInstance *inst);
int am_exit_initialization(AmInstance *inst);
int am_enter_event_mode(AmInstance *inst);
int am_enter_continuous_time_mode(AmInstance *inst);
/* The event iteration at the current time and state; *states_changed is set when a
 * reinit changed the continuous states. */
int am_event_update(AmInstance *inst, int *next_event_defined, double *next_event_time,
                    int *states_changed);
int am_terminate(AmInstance *inst);
int am_reset(AmInstance *inst);

int am_get_real(AmInstance *inst, const unsigned int vr[], size_t n, double values[]);
int am_set_real(AmInstance *inst, const unsigned int vr[], size_t n, const double values[]);
/* For the non-Real types this model has no variables: any value reference is unknown. */
int am_no_such_variables(AmInstance *inst, const unsigned int vr[], size_t n,
                         const char *function);

int am_set_time(AmInstance *inst, double t);
int am_set_states(AmInstance *inst, const double x[], size_t n);
int am_get_states(AmInstance *inst, double x[], size_t n);
int am_get_derivatives(AmInstance *inst, double dx[], size_t n);
int am_get_nominals(AmInstance *inst, double nominal[], size_t n);
int am_get_event_indicators(AmInstance *inst, double z[], size_t n);

int am_do_step(AmInstance *inst, double t, double h, double *reached);
int am_directional_derivative(AmInstance *inst, const unsigned int unknowns[], size_t nu,
                              const unsigned int knowns[], size_t nk, const double seed[],
                              double sensitivity[]);

int am_get_state(AmInstance *inst, void **state);
int am_set_state(AmInstance *inst, const void *state);
int am_free_state(AmInstance *inst, void **state);
size_t am_serialized_size(const AmInstance *inst);
int am_serialize(AmInstance *inst, const void *state, unsigned char *buffer, size_t size);
int am_deserialize(AmInstance *inst, const unsigned char *buffer, size_t size, void **state);

double am_time(const AmInstance *inst);

#endif
