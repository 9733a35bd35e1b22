/* The FMI 2.0 Co-Simulation API of a native unit: a thin layer over fmi_core.c.
 *
 * Only the fmi2* functions are exported (compiled with -fvisibility=hidden; the FMI
 * header marks them visible). Nothing is global: every call works on its instance.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi_core.h"
#include "fmi2Functions.h"

typedef struct {
    vr_instance *core;
    fmi2CallbackFunctions functions;
} fmi2_layer;

/* The logger takes a printf format: the message is handed over as the format itself with
 * every '%' doubled (hosts that do not format, e.g. through a Python callback, cannot read
 * variadic arguments and would see only a "%s") */
static void emit2(void *layer, int status, const char *category, const char *message)
{
    fmi2_layer *l = (fmi2_layer *)layer;
    char text[2 * VR_LOG_SIZE + 320];
    size_t i = 0;
    if (l->functions.logger == NULL) return;
    for (; *message && i + 2 < sizeof text; ++message) {
        if (*message == '%') text[i++] = '%';
        text[i++] = *message;
    }
    text[i] = '\0';
    l->functions.logger(l->functions.componentEnvironment, l->core->name, (fmi2Status)status,
                        category, text);
}

#define CORE(c) (((fmi2_layer *)(c))->core)
#define CHECK(c) do { if ((c) == NULL) return fmi2Error; } while (0)

/* ------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    CHECK(c);
    return (fmi2Status)vr_core_set_debug_logging(CORE(c), loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    fmi2_layer *layer;
    char why[200];
    (void)fmuResourceLocation;
    (void)visible;
    why[0] = '\0';
    if (fmuType != fmi2CoSimulation)
        snprintf(why, sizeof why, "[%s] fmi2Instantiate: this FMU supports Co-Simulation only",
                 vr_unit.owner);
    else if (fmuGUID == NULL || strcmp(fmuGUID, vr_token) != 0)
        snprintf(why, sizeof why,
                 "[%s] fmi2Instantiate: the GUID does not match this FMU's (%s)",
                 vr_unit.owner, vr_token);
    if (why[0] != '\0') {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", why);
        return NULL;
    }
    layer = (fmi2_layer *)calloc(1, sizeof(fmi2_layer));
    if (layer == NULL) return NULL;
    if (functions != NULL) layer->functions = *functions;
    layer->core = vr_core_new(instanceName, 2, loggingOn, emit2, layer);
    if (layer->core == NULL) {
        free(layer);
        return NULL;
    }
    return layer;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    vr_core_free(CORE(c));
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK(c);
    return (fmi2Status)vr_core_setup_experiment(CORE(c), startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)vr_core_enter_init(CORE(c));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)vr_core_exit_init(CORE(c));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)vr_core_terminate(CORE(c));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c);
    return (fmi2Status)vr_core_reset(CORE(c));
}

/* ------------------------------------------------------------ get/set */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_get_real(CORE(c), VR_CALL_GET_REAL, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_get_int(CORE(c), VR_CALL_GET_INTEGER, VR_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_get_int(CORE(c), VR_CALL_GET_BOOLEAN, VR_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_get_string(CORE(c), VR_CALL_GET_STRING, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_set_real(CORE(c), VR_CALL_SET_REAL, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_set_int(CORE(c), VR_CALL_SET_INTEGER, VR_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_set_int(CORE(c), VR_CALL_SET_BOOLEAN, VR_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    CHECK(c);
    return (fmi2Status)vr_core_set_string(CORE(c), VR_CALL_SET_STRING, vr, nvr, value);
}

/* ------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK(c);
    return (fmi2Status)vr_core_get_state(CORE(c), (vr_state **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    CHECK(c);
    return (fmi2Status)vr_core_set_state(CORE(c), (const vr_state *)FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK(c);
    return (fmi2Status)vr_core_free_state(CORE(c), (vr_state **)FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    CHECK(c);
    return (fmi2Status)vr_core_state_size(CORE(c), (const vr_state *)FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    CHECK(c);
    return (fmi2Status)vr_core_serialize(CORE(c), (const vr_state *)FMUstate,
                                         (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    CHECK(c);
    return (fmi2Status)vr_core_deserialize(CORE(c), (const unsigned char *)serializedState, size,
                                           (vr_state **)FMUstate);
}

/* ------------------------------------------------------------ unsupported */
static fmi2Status unsupported(fmi2Component c, const char *what)
{
    CHECK(c);
    vr_core_log(CORE(c), VR_ERROR, "%s is not supported by this FMU", what);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative (providesDirectionalDerivative is false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    return (fmi2Status)vr_core_do_step(CORE(c), currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return unsupported(c, "fmi2CancelStep (doStep never returns fmi2Pending)");
}

static fmi2Status status_query(fmi2Component c, const char *what)
{
    CHECK(c);
    if (vr_core_allowed(CORE(c), VR_CALL_GET_STATUS) != VR_OK) return fmi2Error;
    vr_core_log(CORE(c), VR_ERROR, "%s: no such status (doStep never returns fmi2Pending)", what);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return status_query(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(c);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        if (vr_core_allowed(CORE(c), VR_CALL_GET_STATUS) != VR_OK) return fmi2Error;
        *value = CORE(c)->time;
        return fmi2OK;
    }
    return status_query(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return status_query(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK(c);
    if (s == fmi2Terminated && value != NULL) {
        if (vr_core_allowed(CORE(c), VR_CALL_GET_STATUS) != VR_OK) return fmi2Error;
        *value = fmi2False;
        return fmi2OK;
    }
    return status_query(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return status_query(c, "fmi2GetStringStatus");
}
