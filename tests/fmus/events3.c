/* Hand-written FMI 3.0 Model Exchange FMUs with events, for the import tests: the FMI 3.0
 * layer over the models of events_model.h (see there; -DBALL or -DSTEP, -DGUID sets the
 * compiled-in instantiation token).  The ball's event indicator is the variable z.
 */
#include <stdbool.h>
#include <stdint.h>

#include "events_model.h"

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef bool fmi3Boolean;
typedef double fmi3Float64;
typedef uint32_t fmi3ValueReference;
typedef const char *fmi3String;
typedef int fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String,
                                       fmi3String);

static void log_fmi3(Instance *I, int status, const char *msg) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)(uintptr_t)I->callbacks;
    if (log) log(I->environment, status, "logAll", msg);
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                                      const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return STATUS_OK;
}

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                                 fmi3String resources, fmi3Boolean visible,
                                                 fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment environment,
                                                 fmi3LogMessageCallback log) {
    (void)resources; (void)visible; (void)loggingOn;
    if (!token || strcmp(token, GUID) != 0) return NULL;
    Instance *I = new_instance(name);
    if (!I) return NULL;
    I->environment = environment;
    I->callbacks = (const void *)(uintptr_t)log;
    I->log = log_fmi3;
    return I;
}

EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef,
                                              fmi3Float64 tol, fmi3Float64 t0,
                                              fmi3Boolean stopDef, fmi3Float64 tf) {
    Instance *I = c;
    (void)tolDef; (void)tol; (void)stopDef; (void)tf;
    REQUIRE(INSTANTIATED);
    I->time = t0;
    I->mode = INIT;
    return STATUS_OK;
}
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Instance *I = c;
    REQUIRE(INIT);
    initial_values(I);
    I->mode = EVENT;
    return STATUS_OK;
}
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) {
    ((Instance *)c)->mode = TERMINATED;
    return STATUS_OK;
}
EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    Instance *I = c;
    defaults(I);
    I->mode = INSTANTIATED;
    return STATUS_OK;
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                 fmi3Float64 value[], size_t nValues) {
    if (nValues != n) return STATUS_ERROR;
    return get_values(c, vr, n, value);
}
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                 const fmi3Float64 value[], size_t nValues) {
    if (nValues != n) return STATUS_ERROR;
    return set_values(c, vr, n, value);
}

EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance c) { return enter_event_mode(c); }
EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needed,
                                           fmi3Boolean *terminate,
                                           fmi3Boolean *nominalsChanged,
                                           fmi3Boolean *valuesChanged,
                                           fmi3Boolean *timeDefined, fmi3Float64 *next) {
    Instance *I = c;
    Update u;
    REQUIRE(EVENT);
    event_update(I, &u);
    *needed = false;
    *terminate = u.terminate;
    *nominalsChanged = false;
    *valuesChanged = u.states_changed;
    *timeDefined = u.time_defined;
    *next = u.next_time;
    return STATUS_OK;
}
EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    return enter_continuous_time_mode(c);
}
EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet,
                                              fmi3Boolean *enter, fmi3Boolean *terminate) {
    Instance *I = c;
    (void)noSet;
    REQUIRE(CONT);
    *enter = step_event(I);
    *terminate = false;
    return STATUS_OK;
}
EXPORT fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { return set_time(c, t); }
EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    return set_states(c, x, n);
}
EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[],
                                                    size_t n) {
    return get_derivatives(c, dx, n);
}
EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    return get_indicators(c, z, n);
}
EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    return get_states(c, x, n);
}
EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[],
                                                    size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return STATUS_OK;
}
EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c; *n = NZ; return STATUS_OK;
}
EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c; *n = NX; return STATUS_OK;
}

/* The rest of the API (fmpy binds every function): not provided, never called here. */
#define UNSUPPORTED(f) EXPORT fmi3Status f() { return STATUS_ERROR; }
#define NO_INSTANCE(f) EXPORT fmi3Instance f() { return NULL; }
NO_INSTANCE(fmi3InstantiateCoSimulation)
NO_INSTANCE(fmi3InstantiateScheduledExecution)
UNSUPPORTED(fmi3ActivateModelPartition)
UNSUPPORTED(fmi3DoStep)
UNSUPPORTED(fmi3EnterConfigurationMode)
UNSUPPORTED(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3EnterStepMode)
UNSUPPORTED(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3GetFMUState)
UNSUPPORTED(fmi3SetFMUState)
UNSUPPORTED(fmi3FreeFMUState)
UNSUPPORTED(fmi3SerializedFMUStateSize)
UNSUPPORTED(fmi3SerializeFMUState)
UNSUPPORTED(fmi3DeserializeFMUState)
UNSUPPORTED(fmi3GetDirectionalDerivative)
UNSUPPORTED(fmi3GetAdjointDerivative)
UNSUPPORTED(fmi3GetOutputDerivatives)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies)
UNSUPPORTED(fmi3GetVariableDependencies)
UNSUPPORTED(fmi3GetClock)
UNSUPPORTED(fmi3SetClock)
UNSUPPORTED(fmi3GetIntervalDecimal)
UNSUPPORTED(fmi3GetIntervalFraction)
UNSUPPORTED(fmi3SetIntervalDecimal)
UNSUPPORTED(fmi3SetIntervalFraction)
UNSUPPORTED(fmi3GetShiftDecimal)
UNSUPPORTED(fmi3GetShiftFraction)
UNSUPPORTED(fmi3SetShiftDecimal)
UNSUPPORTED(fmi3SetShiftFraction)
UNSUPPORTED(fmi3GetFloat32)
UNSUPPORTED(fmi3SetFloat32)
UNSUPPORTED(fmi3GetInt8)
UNSUPPORTED(fmi3SetInt8)
UNSUPPORTED(fmi3GetUInt8)
UNSUPPORTED(fmi3SetUInt8)
UNSUPPORTED(fmi3GetInt16)
UNSUPPORTED(fmi3SetInt16)
UNSUPPORTED(fmi3GetUInt16)
UNSUPPORTED(fmi3SetUInt16)
UNSUPPORTED(fmi3GetInt32)
UNSUPPORTED(fmi3SetInt32)
UNSUPPORTED(fmi3GetUInt32)
UNSUPPORTED(fmi3SetUInt32)
UNSUPPORTED(fmi3GetInt64)
UNSUPPORTED(fmi3SetInt64)
UNSUPPORTED(fmi3GetUInt64)
UNSUPPORTED(fmi3SetUInt64)
UNSUPPORTED(fmi3GetBoolean)
UNSUPPORTED(fmi3SetBoolean)
UNSUPPORTED(fmi3GetString)
UNSUPPORTED(fmi3SetString)
UNSUPPORTED(fmi3GetBinary)
UNSUPPORTED(fmi3SetBinary)
