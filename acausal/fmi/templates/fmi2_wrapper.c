/* FMI 2.0 interface (Model Exchange and Co-Simulation) over the acausal runtime core.
 *
 * The FMI 2.0 types are declared here, written for this project to be ABI-compatible
 * with the FMI 2.0 standard headers (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
#include <stdlib.h>
#include <string.h>

#include "acausal_fmu.h"

#define FMI2_EXPORT __attribute__((visibility("default")))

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
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String instanceName,
                                   fmi2Status, fmi2String category, fmi2String message, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t nobj, size_t size);
typedef void (*fmi2CallbackFreeMemory)(void *obj);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

/* The instance environment the core hands back to the logger. */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} Env2;

static void log_fmi2(AmInstance *inst, int status, const char *category, const char *message) {
    Env2 *e = am_environment(inst);
    /* The message is passed as an argument: FMI 2.0 loggers treat it as a format string. */
    if (e && e->logger)
        e->logger(e->env, am_instance_name(inst), (fmi2Status)status, category, "%s", message);
}

#define I ((AmInstance *)c)
#define CHECK(c, modes, fn)                                                            \
    do {                                                                               \
        if (!(c)) return fmi2Error;                                                    \
        if (am_check_mode(I, (modes), fn) != AM_OK) return fmi2Error;                  \
    } while (0)
#define CHECK_ME(c, modes, fn)                                                         \
    do {                                                                               \
        CHECK(c, modes, fn);                                                           \
        if (am_is_co_simulation(I)) {                                                  \
            am_log(I, AM_ERROR, "%s is a Model Exchange function; this instance was "  \
                                "instantiated for Co-Simulation", fn);                 \
            return fmi2Error;                                                          \
        }                                                                              \
    } while (0)
#define CHECK_CS(c, modes, fn)                                                         \
    do {                                                                               \
        CHECK(c, modes, fn);                                                           \
        if (!am_is_co_simulation(I)) {                                                 \
            am_log(I, AM_ERROR, "%s is a Co-Simulation function; this instance was "   \
                                "instantiated for Model Exchange", fn);                \
            return fmi2Error;                                                          \
        }                                                                              \
    } while (0)

/* ---------------------------------------------------------------- common */

FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
FMI2_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    CHECK(c, AM_ANY_MODE, "fmi2SetDebugLogging");
    am_set_logging(I, loggingOn);
    return fmi2OK;
}

FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    AmInstance *inst;
    Env2 *env;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, am_token) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "%s", "fmi2Instantiate: the GUID does not match "
                          "this FMU's modelDescription.xml");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "%s", "fmi2Instantiate: unknown fmuType");
        return NULL;
    }
    /* Memory comes from calloc/free rather than the callbacks: FMI 2.0.4 makes
     * allocateMemory/freeMemory optional for importers. */
    env = calloc(1, sizeof(Env2));
    if (!env) return NULL;
    env->logger = functions->logger;
    env->env = functions->componentEnvironment;
    inst = am_instantiate(instanceName, fmuType == fmi2CoSimulation, loggingOn, env, log_fmi2,
                          calloc, free);
    if (!inst) free(env);
    return inst;
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c) {
    Env2 *env;
    if (!c) return;
    env = am_environment(I);
    am_free_instance(I);
    free(env);
}

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK(c, AM_INSTANTIATED, "fmi2SetupExperiment");
    return (fmi2Status)am_setup_experiment(I, toleranceDefined, tolerance, startTime,
                                           stopTimeDefined, stopTime);
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK(c, AM_INSTANTIATED, "fmi2EnterInitializationMode");
    return (fmi2Status)am_enter_initialization(I);
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK(c, AM_INIT, "fmi2ExitInitializationMode");
    return (fmi2Status)am_exit_initialization(I);
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK(c, AM_EVENT | AM_CONT | AM_STEP | AM_FAILED, "fmi2Terminate");
    return (fmi2Status)am_terminate(I);
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    CHECK(c, AM_ANY_MODE, "fmi2Reset");
    return (fmi2Status)am_reset(I);
}

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    CHECK(c, AM_INIT | AM_AFTER_INIT, "fmi2GetReal");
    return (fmi2Status)am_get_real(I, vr, nvr, value);
}

FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2GetInteger");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2GetInteger");
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2GetBoolean");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2GetBoolean");
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2GetString");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2GetString");
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    CHECK(c, AM_INSTANTIATED | AM_INIT | AM_EVENT | AM_CONT | AM_STEP, "fmi2SetReal");
    return (fmi2Status)am_set_real(I, vr, nvr, value);
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2SetInteger");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2SetInteger");
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2SetBoolean");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2SetBoolean");
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    (void)value;
    CHECK(c, AM_ANY_MODE, "fmi2SetString");
    return (fmi2Status)am_no_such_variables(I, vr, nvr, "fmi2SetString");
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK(c, AM_ANY_MODE, "fmi2GetFMUstate");
    if (!FMUstate) return fmi2Error;
    return (fmi2Status)am_get_state(I, FMUstate);
}

FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CHECK(c, AM_ANY_MODE, "fmi2SetFMUstate");
    return (fmi2Status)am_set_state(I, FMUstate);
}

FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK(c, AM_ANY_MODE, "fmi2FreeFMUstate");
    return (fmi2Status)am_free_state(I, FMUstate);
}

FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    (void)FMUstate;
    CHECK(c, AM_ANY_MODE, "fmi2SerializedFMUstateSize");
    if (!size) return fmi2Error;
    *size = am_serialized_size(I);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    CHECK(c, AM_ANY_MODE, "fmi2SerializeFMUstate");
    return (fmi2Status)am_serialize(I, FMUstate, (unsigned char *)serializedState, size);
}

FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c,
                                               const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    CHECK(c, AM_ANY_MODE, "fmi2DeSerializeFMUstate");
    if (!FMUstate) return fmi2Error;
    return (fmi2Status)am_deserialize(I, (const unsigned char *)serializedState, size,
                                      FMUstate);
}

FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    CHECK(c, AM_INIT | AM_AFTER_INIT, "fmi2GetDirectionalDerivative");
    return (fmi2Status)am_directional_derivative(I, vUnknown_ref, nUnknown, vKnown_ref,
                                                 nKnown, dvKnown, dvUnknown);
}

/* ---------------------------------------------------------------- Model Exchange */

FMI2_EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) {
    CHECK_ME(c, AM_EVENT | AM_CONT, "fmi2EnterEventMode");
    return (fmi2Status)am_enter_event_mode(I);
}

FMI2_EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    int defined, changed;
    double next;
    fmi2Status status;
    CHECK_ME(c, AM_EVENT, "fmi2NewDiscreteStates");
    if (!info) return fmi2Error;
    /* The whole event iteration runs in this one call. */
    status = (fmi2Status)am_event_update(I, &defined, &next, &changed);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = defined ? fmi2True : fmi2False;
    info->nextEventTime = next;
    return status;
}

FMI2_EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    CHECK_ME(c, AM_EVENT, "fmi2EnterContinuousTimeMode");
    return (fmi2Status)am_enter_continuous_time_mode(I);
}

FMI2_EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_ME(c, AM_CONT, "fmi2CompletedIntegratorStep");
    if (!enterEventMode || !terminateSimulation) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    CHECK_ME(c, AM_EVENT | AM_CONT, "fmi2SetTime");
    return (fmi2Status)am_set_time(I, time);
}

FMI2_EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[],
                                               size_t nx) {
    CHECK_ME(c, AM_CONT, "fmi2SetContinuousStates");
    return (fmi2Status)am_set_states(I, x, nx);
}

FMI2_EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    CHECK_ME(c, AM_INIT | AM_AFTER_INIT, "fmi2GetDerivatives");
    return (fmi2Status)am_get_derivatives(I, derivatives, nx);
}

FMI2_EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[],
                                              size_t ni) {
    CHECK_ME(c, AM_INIT | AM_AFTER_INIT, "fmi2GetEventIndicators");
    return (fmi2Status)am_get_event_indicators(I, eventIndicators, ni);
}

FMI2_EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    CHECK_ME(c, AM_INIT | AM_AFTER_INIT, "fmi2GetContinuousStates");
    return (fmi2Status)am_get_states(I, x, nx);
}

FMI2_EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c,
                                                         fmi2Real x_nominal[], size_t nx) {
    CHECK_ME(c, AM_ANY_MODE, "fmi2GetNominalsOfContinuousStates");
    return (fmi2Status)am_get_nominals(I, x_nominal, nx);
}

/* ---------------------------------------------------------------- Co-Simulation */

FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                   const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    CHECK_CS(c, AM_ANY_MODE, "fmi2SetRealInputDerivatives");
    if (nvr == 0) return fmi2OK;
    am_log(I, AM_ERROR, "fmi2SetRealInputDerivatives: this FMU does not interpolate inputs "
                        "(canInterpolateInputs=false)");
    return fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[],
                                                    fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetRealOutputDerivatives");
    if (nvr == 0) return fmi2OK;
    am_log(I, AM_ERROR, "fmi2GetRealOutputDerivatives: this FMU provides no output "
                        "derivatives (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    double reached;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    CHECK_CS(c, AM_STEP, "fmi2DoStep");
    return (fmi2Status)am_do_step(I, currentCommunicationPoint, communicationStepSize,
                                  &reached);
}

FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    CHECK_CS(c, AM_ANY_MODE, "fmi2CancelStep");
    am_log(I, AM_ERROR, "fmi2CancelStep: doStep never returns fmi2Pending in this FMU");
    return fmi2Error;
}

static fmi2Status no_status(fmi2Component c, fmi2StatusKind s, const char *fn) {
    (void)s;
    am_log(I, AM_ERROR, "%s: status kind %d is not available (doStep is synchronous)", fn,
           (int)s);
    return fmi2Discard;
}

FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s,
                                     fmi2Status *value) {
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetStatus");
    if (s == fmi2DoStepStatus && value) {
        *value = am_mode(I) == AM_FAILED ? fmi2Error : fmi2OK;
        return fmi2OK;
    }
    return no_status(c, s, "fmi2GetStatus");
}

FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s,
                                         fmi2Real *value) {
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime && value) {
        *value = am_time(I);
        return fmi2OK;
    }
    return no_status(c, s, "fmi2GetRealStatus");
}

FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value) {
    (void)value;
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetIntegerStatus");
    return no_status(c, s, "fmi2GetIntegerStatus");
}

FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value) {
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetBooleanStatus");
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return no_status(c, s, "fmi2GetBooleanStatus");
}

FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value) {
    (void)value;
    CHECK_CS(c, AM_ANY_MODE, "fmi2GetStringStatus");
    return no_status(c, s, "fmi2GetStringStatus");
}
