/* FMI 2.0 co-simulation plumbing of the H-infinity controller FMU.
 *
 * The model (hinfctrl_model.c) knows nothing of FMI; this file maps value references to the
 * model's fields, enforces the FMI 2.0 calling sequence, logs through the host's logger and
 * saves, restores and serialises the complete state.  Value references, start values, the GUID
 * and the controller matrices come from the generated hinfctrl_config.h.
 *
 * Bad values: a non-finite input is refused (the old value is kept, an error is logged, the call
 * returns fmi2Warning) and the next fmi2DoStep returns fmi2Discard until a finite value is set;
 * invalid parameters make fmi2ExitInitializationMode return fmi2Error with a message naming them.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hinfctrl_model.h"

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR } Mode;

/* everything fmi2GetFMUstate saves */
typedef struct {
    int mode;
    unsigned bad_inputs; /* bit 0: Fz_4c, bit 1: Fz_4s */
    double start_time;
    HinfModel m;
} State;

typedef struct {
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    State s;
} Instance;

#define STATE_MAGIC 0x4f424348u /* "OBCH" */
#define STATE_VERSION 1u
#define HINF_RAD2DEG (180.0 / 3.14159265358979323846)

static const char *MODE_NAMES[] = {"instantiated", "initialization mode", "step mode",
                                   "terminated", "error"};

/* ------------------------------------------------------------------ logging */
static void log_msg(Instance *in, fmi2Status status, const char *category, const char *fmt, ...)
{
    if (!in || !in->logger)
        return;
    if (status == fmi2OK && !in->logging_on)
        return;
    char text[1024], escaped[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof(text), fmt, ap);
    va_end(ap);
    /* the logger's message is a format string: escape '%' */
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof(escaped); i++) {
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = 0;
    in->logger(in->env, in->name, status, category, escaped);
}

#define LOG_ERROR(in, ...) log_msg(in, fmi2Error, "logStatusError", __VA_ARGS__)
#define LOG_WARNING(in, ...) log_msg(in, fmi2Warning, "logStatusWarning", __VA_ARGS__)
#define LOG_EVENT(in, ...) log_msg(in, fmi2OK, "logEvents", __VA_ARGS__)

static int allowed(Instance *in, const char *fn, int modes)
{
    if (!in)
        return 0;
    if (modes & (1 << in->s.mode))
        return 1;
    LOG_ERROR(in, "%s: not allowed in %s", fn, MODE_NAMES[in->s.mode]);
    return 0;
}

#define M_INST (1 << MODE_INSTANTIATED)
#define M_INIT (1 << MODE_INIT)
#define M_STEP (1 << MODE_STEP)
#define M_TERM (1 << MODE_TERMINATED)
#define M_ERR (1 << MODE_ERROR)
#define M_ANY (M_INST | M_INIT | M_STEP | M_TERM | M_ERR)

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *in = (Instance *)c;
    if (!in)
        return fmi2Error;
    static const char *known[] = {"logEvents", "logStatusWarning", "logStatusError", "logAll"};
    for (size_t i = 0; i < nCategories; i++) {
        int ok = 0;
        for (size_t k = 0; k < sizeof(known) / sizeof(known[0]); k++)
            ok |= categories[i] && strcmp(categories[i], known[k]) == 0;
        if (!ok) {
            LOG_ERROR(in, "fmi2SetDebugLogging: unknown log category '%s'",
                      categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    in->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    Instance tmp = {(char *)(instanceName ? instanceName : "?"),
                    functions ? functions->logger : NULL,
                    functions ? functions->componentEnvironment : NULL, 1, {0}};
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(&tmp, "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, HINF_GUID) != 0) {
        LOG_ERROR(&tmp, "fmi2Instantiate: GUID %s does not match this FMU's %s",
                  fmuGUID ? fmuGUID : "(null)", HINF_GUID);
        return NULL;
    }
    Instance *in = (Instance *)calloc(1, sizeof(Instance));
    if (!in)
        return NULL;
    const char *name = instanceName ? instanceName : "HinfController";
    in->name = (char *)malloc(strlen(name) + 1);
    if (!in->name) {
        free(in);
        return NULL;
    }
    strcpy(in->name, name);
    in->logger = tmp.logger;
    in->env = tmp.env;
    in->logging_on = loggingOn ? 1 : 0;
    in->s.mode = MODE_INSTANTIATED;
    hinf_defaults(&in->s.m);
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in)
        return;
    free(in->name);
    free(in);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SetupExperiment", M_INST))
        return fmi2Error;
    if (!isfinite(startTime)) {
        LOG_ERROR(in, "fmi2SetupExperiment: start time must be finite");
        return fmi2Error;
    }
    in->s.start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2EnterInitializationMode", M_INST))
        return fmi2Error;
    in->s.mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2ExitInitializationMode", M_INIT))
        return fmi2Error;
    const char *why = hinf_check_parameters(&in->s.m);
    if (why) {
        LOG_ERROR(in, "fmi2ExitInitializationMode: %s (flap_limit = %g, engage_time = %g)", why,
                  in->s.m.flap_limit, in->s.m.engage_time);
        in->s.mode = MODE_ERROR;
        return fmi2Error;
    }
    hinf_initialize(&in->s.m, in->s.start_time);
    in->s.mode = MODE_STEP;
    LOG_EVENT(in, "initialised: %d states, gamma %.4f, engage_time %.4f s, flap_limit %.4f deg",
              HINF_NX, HINF_GAMMA, in->s.m.engage_time, in->s.m.flap_limit * HINF_RAD2DEG);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2Terminate", M_STEP | M_INIT | M_ERR))
        return fmi2Error;
    in->s.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2Reset", M_ANY))
        return fmi2Error;
    memset(&in->s, 0, sizeof(in->s));
    in->s.mode = MODE_INSTANTIATED;
    hinf_defaults(&in->s.m);
    return fmi2OK;
}

/* ------------------------------------------------------------------ values */
static const char *INPUT_NAMES[] = {"Fz_4c", "Fz_4s"};

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2GetReal", M_INST | M_INIT | M_STEP | M_TERM | M_ERR))
        return fmi2Error;
    const HinfModel *m = &in->s.m;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case HINF_VR_FZ_4C: value[i] = m->y[0]; break;
        case HINF_VR_FZ_4S: value[i] = m->y[1]; break;
        case HINF_VR_ENGAGE_TIME: value[i] = m->engage_time; break;
        case HINF_VR_FLAP_LIMIT: value[i] = m->flap_limit; break;
        case HINF_VR_ETA_4C: value[i] = m->u[0]; break;
        case HINF_VR_ETA_4S: value[i] = m->u[1]; break;
        case HINF_VR_GAMMA: value[i] = HINF_GAMMA; break;
        default:
            LOG_ERROR(in, "fmi2GetReal: no Real variable has value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2GetInteger", M_ANY))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != HINF_VR_ORDER) {
            LOG_ERROR(in, "fmi2GetInteger: no Integer variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = HINF_NX;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2GetBoolean", M_ANY))
        return fmi2Error;
    const HinfModel *m = &in->s.m;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case HINF_VR_ENABLED: value[i] = m->enabled ? fmi2True : fmi2False; break;
        case HINF_VR_SATURATED: value[i] = m->saturated ? fmi2True : fmi2False; break;
        case HINF_VR_ENGAGED: value[i] = m->engaged ? fmi2True : fmi2False; break;
        default:
            LOG_ERROR(in, "fmi2GetBoolean: no Boolean variable has value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)value;
    Instance *in = (Instance *)c;
    if (!in)
        return fmi2Error;
    if (nvr > 0) {
        LOG_ERROR(in, "fmi2GetString: no String variable has value reference %u", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status set_parameter_mode(Instance *in, const char *fn, const char *name)
{
    if (in->s.mode == MODE_INSTANTIATED || in->s.mode == MODE_INIT)
        return fmi2OK;
    LOG_ERROR(in, "%s: %s is a fixed parameter, settable only before "
              "fmi2ExitInitializationMode (now in %s)", fn, name, MODE_NAMES[in->s.mode]);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SetReal", M_INST | M_INIT | M_STEP))
        return fmi2Error;
    HinfModel *m = &in->s.m;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case HINF_VR_FZ_4C:
        case HINF_VR_FZ_4S: {
            int k = vr[i] == HINF_VR_FZ_4C ? 0 : 1;
            if (!isfinite(value[i])) {
                LOG_ERROR(in, "%s: rejected non-finite value %g; the previous value %.17g is "
                          "kept and the next step is refused", INPUT_NAMES[k], value[i], m->y[k]);
                in->s.bad_inputs |= 1u << k;
                status = fmi2Warning;
            } else {
                in->s.bad_inputs &= ~(1u << k);
                m->y[k] = value[i];
            }
            break;
        }
        case HINF_VR_ENGAGE_TIME:
            if (set_parameter_mode(in, "fmi2SetReal", "engage_time") != fmi2OK)
                return fmi2Error;
            m->engage_time = value[i];
            break;
        case HINF_VR_FLAP_LIMIT:
            if (set_parameter_mode(in, "fmi2SetReal", "flap_limit") != fmi2OK)
                return fmi2Error;
            m->flap_limit = value[i];
            break;
        case HINF_VR_ETA_4C:
        case HINF_VR_ETA_4S:
        case HINF_VR_GAMMA:
            LOG_ERROR(in, "fmi2SetReal: value reference %u is an output or calculated parameter "
                      "and cannot be set", vr[i]);
            return fmi2Error;
        default:
            LOG_ERROR(in, "fmi2SetReal: no Real variable has value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)value;
    Instance *in = (Instance *)c;
    if (!in)
        return fmi2Error;
    if (nvr > 0) {
        LOG_ERROR(in, "fmi2SetInteger: value reference %u cannot be set (order is calculated)",
                  vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SetBoolean", M_INST | M_INIT | M_STEP))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != HINF_VR_ENABLED) {
            LOG_ERROR(in, "fmi2SetBoolean: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
        if (set_parameter_mode(in, "fmi2SetBoolean", "enabled") != fmi2OK)
            return fmi2Error;
        in->s.m.enabled = value[i] ? 1 : 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)value;
    Instance *in = (Instance *)c;
    if (!in)
        return fmi2Error;
    if (nvr > 0) {
        LOG_ERROR(in, "fmi2SetString: no String variable has value reference %u", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2GetFMUstate", M_ANY) || !FMUstate)
        return fmi2Error;
    if (!*FMUstate) {
        *FMUstate = malloc(sizeof(State));
        if (!*FMUstate) {
            LOG_ERROR(in, "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
    }
    memcpy(*FMUstate, &in->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SetFMUstate", M_ANY) || !FMUstate)
        return fmi2Error;
    memcpy(&in->s, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

#define HEADER_SIZE (3 * sizeof(uint32_t))

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)c;
    (void)FMUstate;
    *size = HEADER_SIZE + sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte data[],
                                 size_t size)
{
    Instance *in = (Instance *)c;
    if (!in || !FMUstate)
        return fmi2Error;
    if (size < HEADER_SIZE + sizeof(State)) {
        LOG_ERROR(in, "fmi2SerializeFMUstate: buffer of %zu bytes is too small (%zu needed)",
                  size, HEADER_SIZE + sizeof(State));
        return fmi2Error;
    }
    uint32_t head[3] = {STATE_MAGIC, STATE_VERSION, (uint32_t)sizeof(State)};
    memcpy(data, head, HEADER_SIZE);
    memcpy(data + HEADER_SIZE, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    if (!in || !FMUstate)
        return fmi2Error;
    uint32_t head[3] = {0, 0, 0};
    if (size == HEADER_SIZE + sizeof(State))
        memcpy(head, serializedState, HEADER_SIZE);
    if (head[0] != STATE_MAGIC || head[1] != STATE_VERSION || head[2] != sizeof(State)) {
        LOG_ERROR(in, "fmi2DeSerializeFMUstate: not a state of this FMU (%zu bytes)", size);
        return fmi2Error;
    }
    if (!*FMUstate) {
        *FMUstate = malloc(sizeof(State));
        if (!*FMUstate)
            return fmi2Error;
    }
    memcpy(*FMUstate, serializedState + HEADER_SIZE, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    LOG_ERROR((Instance *)c, "fmi2GetDirectionalDerivative: not provided by this FMU");
    return fmi2Error;
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    LOG_ERROR((Instance *)c, "fmi2SetRealInputDerivatives: inputs are held (no interpolation)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    LOG_ERROR((Instance *)c, "fmi2GetRealOutputDerivatives: not provided by this FMU");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2DoStep", M_STEP))
        return fmi2Error;
    double t = currentCommunicationPoint, h = communicationStepSize;
    if (in->s.bad_inputs) {
        LOG_ERROR(in, "fmi2DoStep: refusing to step: non-finite value set for %s%s%s",
                  in->s.bad_inputs & 1u ? "Fz_4c" : "",
                  in->s.bad_inputs == 3u ? " and " : "",
                  in->s.bad_inputs & 2u ? "Fz_4s" : "");
        return fmi2Discard;
    }
    if (!(isfinite(h) && h > 0.0)) {
        LOG_ERROR(in, "fmi2DoStep: communication step must be finite and > 0, got %g", h);
        return fmi2Error;
    }
    double tol = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (!isfinite(t) || fabs(t - in->s.m.t_now) > tol) {
        LOG_ERROR(in, "fmi2DoStep: communication point %.17g s does not continue the last step, "
                  "which ended at %.17g s", t, in->s.m.t_now);
        return fmi2Error;
    }
    double amp;
    int ev = hinf_step(&in->s.m, t, h, &amp);
    in->s.m.t_now = t + h;
    if (ev & HINF_EVENT_ENGAGED)
        LOG_EVENT(in, "engaged at t = %.4f s", t);
    if (ev & HINF_EVENT_SATURATED)
        LOG_WARNING(in, "flap command %.3f deg limited to %.3f deg at t = %.4f s",
                    amp * HINF_RAD2DEG, in->s.m.flap_limit * HINF_RAD2DEG, t);
    if (ev & HINF_EVENT_UNSATURATED)
        LOG_EVENT(in, "flap command back within flap_limit at t = %.4f s", t);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    LOG_ERROR((Instance *)c, "fmi2CancelStep: fmi2DoStep is synchronous in this FMU");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard; /* no asynchronous step: nothing to report */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = (Instance *)c;
    if (in && s == fmi2LastSuccessfulTime) {
        *value = in->s.m.t_now;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)c;
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the slave never asks to end the simulation */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
