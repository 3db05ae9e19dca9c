/* A bouncing ball as an FMI 2.0 Model Exchange FMU in C: cosim check's FMI 2.0 Model
 * Exchange rows on an FMU none of whose code is pythonfmu's (bouncing_ball.xml).
 *
 * States h (height, an output) and v; der(h) = v, der(v) = -g; one event indicator, h: where
 * it reaches 0 falling, fmi2NewDiscreteStates sets v = -e v and h = 0.  The FMU keeps FMI
 * 2.0's Model Exchange state machine and refuses, with fmi2Error and a message through the
 * logger, a call its state does not allow, an array size other than the model's, a NULL
 * array, a time that is not finite, an unknown value reference and a set of a derivative.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{5e1c9a5e-1b0c-4a56-9d53-0b5a1d2a3c01}"

enum { INSTANTIATED = 1, INITIALIZATION = 2, EVENT = 4, CONTINUOUS = 8, TERMINATED = 16,
       ANY = 31 };
enum { H, DER_H, V, DER_V, G, E, VARIABLES };
#define STATES 2
#define INDICATORS 1

static const fmi2Real START[VARIABLES] = {1.0, 0.0, 0.0, -9.81, 9.81, 0.7};

typedef struct {
    fmi2Real time, values[VARIABLES];
    int mode;
    fmi2CallbackFunctions functions;
    char name[64];
} Ball;

static fmi2Status refuse(Ball *ball, const char *message)
{
    if (ball->functions.logger != NULL)
        ball->functions.logger(ball->functions.componentEnvironment, ball->name, fmi2Error,
                               "logError", "%s", message);
    return fmi2Error;
}

static int allowed(Ball *ball, int mask, const char *function)
{
    if (ball->mode & mask) return 1;
    char message[128];
    snprintf(message, sizeof message, "%s is not allowed in state %d", function, ball->mode);
    refuse(ball, message);
    return 0;
}

/* The first statements of a function of instance c allowed in the states of mask. */
#define ALLOWED(mask) \
    Ball *ball = (Ball *)c; \
    if (ball == NULL || !allowed(ball, mask, __func__)) return fmi2Error

static int sized(Ball *ball, size_t given, size_t expected, const void *array,
                 const char *function)
{
    char message[128];
    if (given != expected)
        snprintf(message, sizeof message, "%s: %zu values for %zu", function, given, expected);
    else if (given > 0 && array == NULL)
        snprintf(message, sizeof message, "%s: a NULL array", function);
    else
        return 1;
    refuse(ball, message);
    return 0;
}

static void derive(Ball *ball)
{
    ball->values[DER_H] = ball->values[V];
    ball->values[DER_V] = -ball->values[G];
}

static void start(Ball *ball)
{
    memcpy(ball->values, START, sizeof START);
    ball->time = 0.0;
    ball->mode = INSTANTIATED;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[])
{
    ALLOWED(ANY);
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (type != fmi2ModelExchange || guid == NULL || strcmp(guid, GUID) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logError",
                          "not this FMU's GUID, or not Model Exchange");
        return NULL;
    }
    Ball *ball = calloc(1, sizeof *ball);
    if (ball == NULL) return NULL;
    ball->functions = *functions;
    snprintf(ball->name, sizeof ball->name, "%s", name ? name : "");
    start(ball);
    return ball;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopDefined, fmi2Real stop)
{
    ALLOWED(INSTANTIATED);
    if (!isfinite(startTime)) return refuse(ball, "fmi2SetupExperiment: the start time is not finite");
    ball->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ALLOWED(INSTANTIATED);
    ball->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ALLOWED(INITIALIZATION);
    ball->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ALLOWED(EVENT | CONTINUOUS);
    ball->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ALLOWED(ANY);
    start(ball);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    ALLOWED(INITIALIZATION | EVENT | CONTINUOUS | TERMINATED);
    derive(ball);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= VARIABLES) return refuse(ball, "fmi2GetReal: unknown value reference");
        value[i] = ball->values[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    ALLOWED(INSTANTIATED | INITIALIZATION | EVENT | CONTINUOUS);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= VARIABLES) return refuse(ball, "fmi2SetReal: unknown value reference");
        if (vr[i] == DER_H || vr[i] == DER_V)
            return refuse(ball, "fmi2SetReal: a derivative is calculated, not set");
        if (vr[i] == G && !(ball->mode & (INSTANTIATED | INITIALIZATION)))
            return refuse(ball, "fmi2SetReal: g is fixed after initialisation");
    }
    for (size_t i = 0; i < n; i++) ball->values[vr[i]] = value[i];
    return fmi2OK;
}

/* The ball has no variable of the other types. */
#define NONE_OF(Type, type, constness) \
fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n, type value[]) \
{ \
    ALLOWED(ANY); \
    return n == 0 ? fmi2OK : refuse(ball, "fmi2Get" #Type ": the ball has no such variable"); \
} \
fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n, \
                         constness type value[]) \
{ \
    ALLOWED(ANY); \
    return n == 0 ? fmi2OK : refuse(ball, "fmi2Set" #Type ": the ball has no such variable"); \
}
NONE_OF(Integer, fmi2Integer, const)
NONE_OF(Boolean, fmi2Boolean, const)
NONE_OF(String, fmi2String, const)

/* What the model description does not declare. */
#define REFUSED(call, ...) \
fmi2Status call(fmi2Component c, __VA_ARGS__) \
{ \
    ALLOWED(ANY); \
    return refuse(ball, #call ": not supported"); \
}
REFUSED(fmi2GetFMUstate, fmi2FMUstate *s)
REFUSED(fmi2SetFMUstate, fmi2FMUstate s)
REFUSED(fmi2FreeFMUstate, fmi2FMUstate *s)
REFUSED(fmi2SerializedFMUstateSize, fmi2FMUstate s, size_t *n)
REFUSED(fmi2SerializeFMUstate, fmi2FMUstate s, fmi2Byte b[], size_t n)
REFUSED(fmi2DeSerializeFMUstate, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
REFUSED(fmi2GetDirectionalDerivative, const fmi2ValueReference u[], size_t nu,
        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    ALLOWED(EVENT | CONTINUOUS);
    ball->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    ALLOWED(EVENT);
    if (info == NULL) return refuse(ball, "fmi2NewDiscreteStates: a NULL event info");
    memset(info, 0, sizeof *info);
    if (ball->values[H] <= 0.0 && ball->values[V] < 0.0) {
        ball->values[H] = 0.0;
        ball->values[V] = -ball->values[E] * ball->values[V];
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    ALLOWED(EVENT);
    ball->mode = CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    ALLOWED(CONTINUOUS);
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return refuse(ball, "fmi2CompletedIntegratorStep: a NULL argument");
    *enterEventMode = *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    ALLOWED(EVENT | CONTINUOUS);
    if (!isfinite(time)) return refuse(ball, "fmi2SetTime: the time is not finite");
    ball->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    ALLOWED(CONTINUOUS);
    if (!sized(ball, nx, STATES, x, __func__)) return fmi2Error;
    ball->values[H] = x[0];
    ball->values[V] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    ALLOWED(INITIALIZATION | EVENT | CONTINUOUS | TERMINATED);
    if (!sized(ball, nx, STATES, derivatives, __func__)) return fmi2Error;
    derive(ball);
    derivatives[0] = ball->values[DER_H];
    derivatives[1] = ball->values[DER_V];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t ni)
{
    ALLOWED(INITIALIZATION | EVENT | CONTINUOUS | TERMINATED);
    if (!sized(ball, ni, INDICATORS, indicators, __func__)) return fmi2Error;
    indicators[0] = ball->values[H];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    ALLOWED(INITIALIZATION | EVENT | CONTINUOUS | TERMINATED);
    if (!sized(ball, nx, STATES, x, __func__)) return fmi2Error;
    x[0] = ball->values[H];
    x[1] = ball->values[V];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t nx)
{
    ALLOWED(INSTANTIATED | EVENT | CONTINUOUS | TERMINATED);
    if (!sized(ball, nx, STATES, nominals, __func__)) return fmi2Error;
    nominals[0] = nominals[1] = 1.0;
    return fmi2OK;
}
