/* FMI 3.0 interface (Model Exchange and Co-Simulation) over the acausal runtime core.
 *
 * The FMI 3.0 types are declared here, written for this project to be ABI-compatible
 * with the FMI 3.0 standard headers (fmi3PlatformTypes.h, fmi3FunctionTypes.h). */
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "acausal_fmu.h"

#define FMI3_EXPORT __attribute__((visibility("default")))

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef bool fmi3Clock;

typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum {
    fmi3Independent, fmi3Constant, fmi3Fixed, fmi3Tunable, fmi3Discrete, fmi3Dependent
} fmi3DependencyKind;
typedef enum {
    fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged
} fmi3IntervalQualifier;

typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status,
                                       fmi3String category, fmi3String message);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean *, fmi3Float64 *);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} Env3;

static void log_fmi3(AmInstance *inst, int status, const char *category, const char *message) {
    Env3 *e = am_environment(inst);
    if (e && e->logger) e->logger(e->env, (fmi3Status)status, category, message);
}

#define I ((AmInstance *)instance)
#define CHECK(modes, fn)                                                               \
    do {                                                                               \
        if (!instance) return fmi3Error;                                               \
        if (am_check_mode(I, (modes), fn) != AM_OK) return fmi3Error;                  \
    } while (0)
#define CHECK_ME(modes, fn)                                                            \
    do {                                                                               \
        CHECK(modes, fn);                                                              \
        if (am_is_co_simulation(I)) {                                                  \
            am_log(I, AM_ERROR, "%s is a Model Exchange function; this instance was "  \
                                "instantiated for Co-Simulation", fn);                 \
            return fmi3Error;                                                          \
        }                                                                              \
    } while (0)
#define CHECK_CS(modes, fn)                                                            \
    do {                                                                               \
        CHECK(modes, fn);                                                              \
        if (!am_is_co_simulation(I)) {                                                 \
            am_log(I, AM_ERROR, "%s is a Co-Simulation function; this instance was "   \
                                "instantiated for Model Exchange", fn);                \
            return fmi3Error;                                                          \
        }                                                                              \
    } while (0)

static fmi3Status unsupported(fmi3Instance instance, const char *fn, const char *why) {
    if (!instance) return fmi3Error;
    am_log(I, AM_ERROR, "%s: %s", fn, why);
    return fmi3Error;
}

/* ---------------------------------------------------------------- common */

FMI3_EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

FMI3_EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    CHECK(AM_ANY_MODE, "fmi3SetDebugLogging");
    am_set_logging(I, loggingOn);
    return fmi3OK;
}

static fmi3Instance instantiate(fmi3String name, fmi3String token, int co_simulation,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
                                fmi3LogMessageCallback logMessage) {
    Env3 *env;
    AmInstance *inst;
    if (!token || strcmp(token, am_token) != 0) {
        if (logMessage)
            logMessage(environment, fmi3Error, "logStatusError",
                       "fmi3Instantiate: the instantiation token does not match this "
                       "FMU's modelDescription.xml");
        return NULL;
    }
    env = calloc(1, sizeof(Env3));
    if (!env) return NULL;
    env->logger = logMessage;
    env->env = environment;
    inst = am_instantiate(name, co_simulation, loggingOn, env, log_fmi3, calloc, free);
    if (!inst) free(env);
    return inst;
}

FMI3_EXPORT fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, 0, loggingOn, instanceEnvironment,
                       logMessage);
}

FMI3_EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)eventModeUsed; /* hasEventMode="false": the FMU handles its time events inside doStep */
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, 1, loggingOn, instanceEnvironment,
                       logMessage);
}

FMI3_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "this FMU does not support Scheduled Execution");
    return NULL;
}

FMI3_EXPORT void fmi3FreeInstance(fmi3Instance instance) {
    Env3 *env;
    if (!instance) return;
    env = am_environment(I);
    am_free_instance(I);
    free(env);
}

FMI3_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance instance,
                                                   fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance,
                                                   fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined,
                                                   fmi3Float64 stopTime) {
    fmi3Status status;
    CHECK(AM_INSTANTIATED, "fmi3EnterInitializationMode");
    status = (fmi3Status)am_setup_experiment(I, toleranceDefined, tolerance, startTime,
                                             stopTimeDefined, stopTime);
    if (status != fmi3OK) return status;
    return (fmi3Status)am_enter_initialization(I);
}

FMI3_EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK(AM_INIT, "fmi3ExitInitializationMode");
    return (fmi3Status)am_exit_initialization(I);
}

FMI3_EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK_ME(AM_EVENT | AM_CONT, "fmi3EnterEventMode");
    return (fmi3Status)am_enter_event_mode(I);
}

FMI3_EXPORT fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK(AM_EVENT | AM_CONT | AM_STEP | AM_FAILED, "fmi3Terminate");
    return (fmi3Status)am_terminate(I);
}

FMI3_EXPORT fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK(AM_ANY_MODE, "fmi3Reset");
    return (fmi3Status)am_reset(I);
}

/* ---------------------------------------------------------------- get / set */

static int count_ok(fmi3Instance instance, size_t nvr, size_t nValues, const char *fn) {
    if (nvr != nValues) {
        am_log(I, AM_ERROR, "%s: %lu value references but %lu values (this FMU has scalar "
                            "variables only)", fn, (unsigned long)nvr, (unsigned long)nValues);
        return 0;
    }
    return 1;
}

FMI3_EXPORT fmi3Status fmi3GetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[],
                                      size_t nValues) {
    CHECK(AM_INIT | AM_AFTER_INIT, "fmi3GetFloat64");
    if (!count_ok(instance, nValueReferences, nValues, "fmi3GetFloat64")) return fmi3Error;
    return (fmi3Status)am_get_real(I, valueReferences, nValueReferences, values);
}

FMI3_EXPORT fmi3Status fmi3SetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[],
                                      size_t nValues) {
    CHECK(AM_INSTANTIATED | AM_INIT | AM_EVENT | AM_CONT | AM_STEP, "fmi3SetFloat64");
    if (!count_ok(instance, nValueReferences, nValues, "fmi3SetFloat64")) return fmi3Error;
    return (fmi3Status)am_set_real(I, valueReferences, nValueReferences, values);
}

/* This model has Float64 variables only: every other type has no value references. */
#define NO_VARIABLES(Name, Type)                                                       \
    FMI3_EXPORT fmi3Status fmi3Get##Name(fmi3Instance instance,                        \
                                         const fmi3ValueReference vr[], size_t nvr,    \
                                         Type values[], size_t nValues) {              \
        (void)values;                                                                  \
        (void)nValues;                                                                 \
        CHECK(AM_ANY_MODE, "fmi3Get" #Name);                                           \
        return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3Get" #Name);          \
    }                                                                                  \
    FMI3_EXPORT fmi3Status fmi3Set##Name(fmi3Instance instance,                        \
                                         const fmi3ValueReference vr[], size_t nvr,    \
                                         const Type values[], size_t nValues) {        \
        (void)values;                                                                  \
        (void)nValues;                                                                 \
        CHECK(AM_ANY_MODE, "fmi3Set" #Name);                                           \
        return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3Set" #Name);          \
    }
NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(Int32, fmi3Int32)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(Boolean, fmi3Boolean)
NO_VARIABLES(String, fmi3String)

FMI3_EXPORT fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK(AM_ANY_MODE, "fmi3GetBinary");
    return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3GetBinary");
}

FMI3_EXPORT fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const size_t valueSizes[],
                                     const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK(AM_ANY_MODE, "fmi3SetBinary");
    return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3SetBinary");
}

FMI3_EXPORT fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, fmi3Clock values[]) {
    (void)values;
    CHECK(AM_ANY_MODE, "fmi3GetClock");
    return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3GetClock");
}

FMI3_EXPORT fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Clock values[]) {
    (void)values;
    CHECK(AM_ANY_MODE, "fmi3SetClock");
    return (fmi3Status)am_no_such_variables(I, vr, nvr, "fmi3SetClock");
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                                           fmi3ValueReference valueReference,
                                                           size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "dependencies are given in modelDescription.xml only");
}

FMI3_EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance instance,
                                                   fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[],
                                                   size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "dependencies are given in modelDescription.xml only");
}

/* ---------------------------------------------------------------- FMU state */

FMI3_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK(AM_ANY_MODE, "fmi3GetFMUState");
    if (!FMUState) return fmi3Error;
    return (fmi3Status)am_get_state(I, FMUState);
}

FMI3_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK(AM_ANY_MODE, "fmi3SetFMUState");
    return (fmi3Status)am_set_state(I, FMUState);
}

FMI3_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK(AM_ANY_MODE, "fmi3FreeFMUState");
    return (fmi3Status)am_free_state(I, FMUState);
}

FMI3_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance,
                                                  fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    CHECK(AM_ANY_MODE, "fmi3SerializedFMUStateSize");
    if (!size) return fmi3Error;
    *size = am_serialized_size(I);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                             fmi3Byte serializedState[], size_t size) {
    CHECK(AM_ANY_MODE, "fmi3SerializeFMUState");
    return (fmi3Status)am_serialize(I, FMUState, serializedState, size);
}

FMI3_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance instance,
                                               const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState) {
    CHECK(AM_ANY_MODE, "fmi3DeserializeFMUState");
    if (!FMUState) return fmi3Error;
    return (fmi3Status)am_deserialize(I, serializedState, size, FMUState);
}

/* ---------------------------------------------------------------- derivatives */

FMI3_EXPORT fmi3Status fmi3GetDirectionalDerivative(
    fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK(AM_INIT | AM_AFTER_INIT, "fmi3GetDirectionalDerivative");
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        am_log(I, AM_ERROR, "fmi3GetDirectionalDerivative: nSeed must equal nKnowns and "
                            "nSensitivity nUnknowns (scalar variables only)");
        return fmi3Error;
    }
    return (fmi3Status)am_directional_derivative(I, unknowns, nUnknowns, knowns, nKnowns,
                                                 seed, sensitivity);
}

FMI3_EXPORT fmi3Status fmi3GetAdjointDerivative(
    fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative",
                       "adjoint derivatives are not provided (providesAdjointDerivatives="
                       "false)");
}

/* ---------------------------------------------------------------- configuration, clocks */

FMI3_EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode",
                       "this FMU has no structural parameters");
}

FMI3_EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode",
                       "this FMU has no structural parameters");
}

#define NO_CLOCKS(fn) return unsupported(instance, fn, "this FMU has no clocks")

FMI3_EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                              const fmi3ValueReference vr[], size_t nvr,
                                              fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalDecimal");
}

FMI3_EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                               const fmi3ValueReference vr[], size_t nvr,
                                               fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalFraction");
}

FMI3_EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    NO_CLOCKS("fmi3GetShiftDecimal");
}

FMI3_EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                            const fmi3ValueReference vr[], size_t nvr,
                                            fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3GetShiftFraction");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                              const fmi3ValueReference vr[], size_t nvr,
                                              const fmi3Float64 intervals[]) {
    (void)vr; (void)nvr; (void)intervals;
    NO_CLOCKS("fmi3SetIntervalDecimal");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                               const fmi3ValueReference vr[], size_t nvr,
                                               const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetIntervalFraction");
}

FMI3_EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    NO_CLOCKS("fmi3SetShiftDecimal");
}

FMI3_EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                            const fmi3ValueReference vr[], size_t nvr,
                                            const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetShiftFraction");
}

FMI3_EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    CHECK(AM_EVENT | AM_STEP, "fmi3EvaluateDiscreteStates");
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
                                                fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined,
                                                fmi3Float64 *nextEventTime) {
    int defined, changed;
    double next;
    fmi3Status status;
    CHECK(AM_EVENT, "fmi3UpdateDiscreteStates");
    if (!discreteStatesNeedUpdate || !terminateSimulation ||
        !nominalsOfContinuousStatesChanged || !valuesOfContinuousStatesChanged ||
        !nextEventTimeDefined || !nextEventTime)
        return fmi3Error;
    /* The whole event iteration runs in this one call. */
    status = (fmi3Status)am_event_update(I, &defined, &next, &changed);
    *discreteStatesNeedUpdate = false;
    *terminateSimulation = false;
    *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = changed != 0;
    *nextEventTimeDefined = defined != 0;
    *nextEventTime = next;
    return status;
}

/* ---------------------------------------------------------------- Model Exchange */

FMI3_EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    CHECK_ME(AM_EVENT, "fmi3EnterContinuousTimeMode");
    return (fmi3Status)am_enter_continuous_time_mode(I);
}

FMI3_EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                                   fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode,
                                                   fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_ME(AM_CONT, "fmi3CompletedIntegratorStep");
    if (!enterEventMode || !terminateSimulation) return fmi3Error;
    *enterEventMode = false;
    *terminateSimulation = false;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    CHECK_ME(AM_EVENT | AM_CONT, "fmi3SetTime");
    return (fmi3Status)am_set_time(I, time);
}

FMI3_EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance instance,
                                               const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    CHECK_ME(AM_CONT, "fmi3SetContinuousStates");
    return (fmi3Status)am_set_states(I, continuousStates, nContinuousStates);
}

FMI3_EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance,
                                                         fmi3Float64 derivatives[],
                                                         size_t nContinuousStates) {
    CHECK_ME(AM_INIT | AM_AFTER_INIT, "fmi3GetContinuousStateDerivatives");
    return (fmi3Status)am_get_derivatives(I, derivatives, nContinuousStates);
}

FMI3_EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance instance,
                                              fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators) {
    CHECK_ME(AM_INIT | AM_AFTER_INIT, "fmi3GetEventIndicators");
    return (fmi3Status)am_get_event_indicators(I, eventIndicators, nEventIndicators);
}

FMI3_EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance instance,
                                               fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    CHECK_ME(AM_INIT | AM_AFTER_INIT, "fmi3GetContinuousStates");
    return (fmi3Status)am_get_states(I, continuousStates, nContinuousStates);
}

FMI3_EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance,
                                                         fmi3Float64 nominals[],
                                                         size_t nContinuousStates) {
    CHECK_ME(AM_ANY_MODE, "fmi3GetNominalsOfContinuousStates");
    return (fmi3Status)am_get_nominals(I, nominals, nContinuousStates);
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance,
                                                      size_t *nEventIndicators) {
    CHECK(AM_ANY_MODE, "fmi3GetNumberOfEventIndicators");
    if (!nEventIndicators) return fmi3Error;
    *nEventIndicators = (size_t)am_nc;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance,
                                                       size_t *nContinuousStates) {
    CHECK(AM_ANY_MODE, "fmi3GetNumberOfContinuousStates");
    if (!nContinuousStates) return fmi3Error;
    *nContinuousStates = (size_t)am_nx;
    return fmi3OK;
}

/* ---------------------------------------------------------------- Co-Simulation */

FMI3_EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK_CS(AM_EVENT | AM_STEP, "fmi3EnterStepMode");
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                                const fmi3ValueReference vr[], size_t nvr,
                                                const fmi3Int32 orders[], fmi3Float64 values[],
                                                size_t nValues) {
    (void)vr;
    (void)orders;
    (void)values;
    (void)nValues;
    CHECK_CS(AM_ANY_MODE, "fmi3GetOutputDerivatives");
    if (nvr == 0) return fmi3OK;
    am_log(I, AM_ERROR, "fmi3GetOutputDerivatives: this FMU provides no output derivatives "
                        "(maxOutputDerivativeOrder=0)");
    return fmi3Error;
}

FMI3_EXPORT fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded,
                                  fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                                  fmi3Float64 *lastSuccessfulTime) {
    double reached;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_CS(AM_STEP, "fmi3DoStep");
    status = (fmi3Status)am_do_step(I, currentCommunicationPoint, communicationStepSize,
                                    &reached);
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    if (lastSuccessfulTime) *lastSuccessfulTime = reached;
    return status;
}

FMI3_EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance instance,
                                                  fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition",
                       "this FMU does not support Scheduled Execution");
}
