/* A test FMU for FMI 3.0 Model Exchange (no co-simulation), written from the FMI 3.0
 * standard; compiled by tests/fmu_kit.py (build_bounce3) against fmpy's copy of the
 * standard's headers (fmpy/c-code/fmi3Functions.h declares every function below, so a wrong
 * signature does not compile). Its purpose: an array state, state and time events, a
 * discrete input set in Event Mode, the FMU state, and the FMI 3.0 types Float32, Int8,
 * UInt16, Boolean and String.
 *
 * A bouncing ball; the continuous state is the Float64 array s = (h, v) [m, m/s]:
 *   der(s) = (v, -g)                     while in the air; (0, 0) at rest
 *   state events, event indicators s:    h falls to 0: v := -e v, h := 0, bounces += 1 (an
 *                                        Int8, it stops at 127); a ball slower than
 *                                        REST_SPEED (0.1 m/s) after a bounce stays at
 *                                        h = 0, v = 0;
 *                                        v falls to 0 (the apex): phase := "falling"
 *   time events at start + i period      ticks += 1 (a UInt16: modulo 2^16)
 *   kick (a Boolean input) turns true    v += kick_speed (Float32) at that event (set in
 *                                        Event Mode; its value when initialization ends is
 *                                        no edge)
 *   phase (String)                       "rising" (v > 0), "falling", "resting"
 * Between events h(t) = h_n + v_n (t - t_n) - g (t - t_n)^2 / 2, v(t) = v_n - g (t - t_n); the
 * n-th bounce sends the ball up with e^n times the speed of the first impact.
 * Value references: 0 time; Float64 1 s[2] (output, the state), 2 der(s)[2]; parameters
 * (fixed): Float64 3 g, 4 e, 5 h0, 6 v0 (s at the start time), 7 period, Float32 8
 * kick_speed; 9 kick (Boolean input, discrete); outputs: 10 bounces (Int8), 11 ticks
 * (UInt16), 12 phase (String). nValues counts the elements of arrays.
 * The FMU state can be got and set (not serialized). Errors (fmi3Error and a message): a
 * wrong instantiation token, co-simulation or scheduled execution (no instance), an
 * unknown value reference or one of another type, nValues not the number of elements the
 * references hold, setting a variable in a mode the standard does not allow it in (kick:
 * not in Continuous-Time Mode; s: only there; parameters: before initialization ends; the
 * others: never), a non-finite Float, parameters with g <= 0, e outside [0, 1], h0 < 0 or
 * period <= 0, a wrong number of states or event indicators, time going back before the
 * last event, any call in a mode the standard does not allow it in.
 */
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{c41f0d2e-8a3b-4c5d-9e6f-7a8b9c0d1e05}"
#define REST_SPEED 0.1   /* m/s */

enum { VR_TIME, VR_S, VR_DER_S, VR_G, VR_E, VR_H0, VR_V0, VR_PERIOD, VR_KICK_SPEED, VR_KICK,
       VR_BOUNCES, VR_TICKS, VR_PHASE, NVR };
enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS, TERMINATED };
#define BIT(mode) (1u << (mode))
#define BEFORE_RUN (BIT(INSTANTIATED) | BIT(INITIALIZATION))
#define AFTER_START (BIT(INITIALIZATION) | BIT(EVENT) | BIT(CONTINUOUS) | BIT(TERMINATED))
static const char *const MODE[] = {"Instantiated", "Initialization Mode", "Event Mode",
                                   "Continuous-Time Mode", "Terminated"};
enum { RISING, FALLING, RESTING };
static const char *const PHASE[] = {"rising", "falling", "resting"};

/* The variables: type, number of elements and the modes they may be set in (none:
 * calculated). NONE is the type of the fmi3Get/Set functions of types Bounce3 has none of. */
typedef enum { FLOAT64, FLOAT32, INT8, UINT16, BOOLEAN, STRING, NONE } Type;
static const struct {
    const char *name;
    Type type;
    unsigned size, set_in;
} VAR[NVR] = {
    [VR_TIME] = {"time", FLOAT64, 1, 0},
    [VR_S] = {"s", FLOAT64, 2, BIT(CONTINUOUS)},
    [VR_DER_S] = {"der(s)", FLOAT64, 2, 0},
    [VR_G] = {"g", FLOAT64, 1, BEFORE_RUN},
    [VR_E] = {"e", FLOAT64, 1, BEFORE_RUN},
    [VR_H0] = {"h0", FLOAT64, 1, BEFORE_RUN},
    [VR_V0] = {"v0", FLOAT64, 1, BEFORE_RUN},
    [VR_PERIOD] = {"period", FLOAT64, 1, BEFORE_RUN},
    [VR_KICK_SPEED] = {"kick_speed", FLOAT32, 1, BEFORE_RUN},
    [VR_KICK] = {"kick", BOOLEAN, 1, BEFORE_RUN | BIT(EVENT)},
    [VR_BOUNCES] = {"bounces", INT8, 1, 0},
    [VR_TICKS] = {"ticks", UINT16, 1, 0},
    [VR_PHASE] = {"phase", STRING, 1, 0},
};

typedef struct {            /* everything an FMU state holds */
    int mode, phase;
    double time, start, event_time;
    double s[2];            /* h, v */
    double g, e, h0, v0, period;
    float kick_speed;
    bool kick, pre_kick;    /* pre_kick: kick at the last event */
    int8_t bounces;
    uint64_t ticks;
} Model;

typedef struct {
    Model m;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char text[320];         /* the last error message */
    bool logging;
} Instance;

/* Broken variants, for the tests of auvtrack check (each breaks the one rule a check tests):
 *   -DNAN_AFTER=T            the derivative of v is NaN after t = T
 *   -DSET_STATE_KEEPS_COUNT  fmi3SetFMUState leaves bounces as it is
 *   -DRESET_KEEPS_COUNT      fmi3Reset leaves bounces as it is
 *   -DSHARED_STATE           every instantiation returns the same one instance
 *   -DFAIL_WITHOUT_LOGGING   fmi3ExitInitializationMode fails with loggingOn = false
 *   -DABORT_AT_EXIT          a destructor raises SIGABRT (link with -Wl,-z,nodelete: at exit)
 *   -DONCE_PER_PROCESS       a second instantiation in the process returns NULL (logged), as
 *                            canBeInstantiatedOnlyOncePerProcess="true" allows */
#ifdef ABORT_AT_EXIT
__attribute__((destructor)) static void crash(void) { raise(SIGABRT); }
#endif
#ifdef SHARED_STATE
static Instance the_one;
#endif

/* ---- errors ---------------------------------------------------------------------------- */

static fmi3Status report(Instance *ins)
{
    if (ins->log)
        ins->log(ins->env, fmi3Error, "logStatusError", ins->text);
    return fmi3Error;
}
/* Log an error (printf arguments) and give fmi3Error. */
#define FAIL(ins, ...) (snprintf((ins)->text, sizeof (ins)->text, __VA_ARGS__), report(ins))
/* Return the status of CALL unless it is fmi3OK. */
#define ENSURE(call)                                                                         \
    do {                                                                                     \
        fmi3Status status_ = (call);                                                         \
        if (status_ != fmi3OK)                                                               \
            return status_;                                                                  \
    } while (0)

static fmi3Status in_mode(Instance *ins, const char *fn, unsigned modes)
{
    if (modes & BIT(ins->m.mode))
        return fmi3OK;
    return FAIL(ins, "%s: not allowed in %s", fn, MODE[ins->m.mode]);
}

static fmi3Status unsupported(fmi3Instance c, const char *fn, const char *why)
{
    return FAIL((Instance *)c, "%s: %s", fn, why);
}

/* ---- the model ------------------------------------------------------------------------- */

/* s and phase as the parameters give them (until initialization ends) */
static void start_values(Model *m)
{
    m->s[0] = m->h0;
    m->s[1] = m->v0;
    m->phase = m->v0 > 0.0 ? RISING : FALLING;
}

static void defaults(Model *m)
{
    memset(m, 0, sizeof *m);
    m->g = 9.81;
    m->e = 0.7;
    m->h0 = 1.0;
    m->period = 0.25;
    m->kick_speed = 3.0f;
    m->mode = INSTANTIATED;
    start_values(m);
}

static double derivative(const Model *m, unsigned i)
{
    if (m->phase == RESTING)
        return 0.0;
    return i == 0 ? m->s[1] : -m->g;
}

static double next_tick(const Model *m)
{
    return m->start + (double)(m->ticks + 1) * m->period;
}

/* ---- variables ------------------------------------------------------------------------- */

static double value_of(const Model *m, fmi3ValueReference vr, unsigned j)
{
    switch (vr) {
    case VR_TIME: return m->time;
    case VR_S: return m->s[j];
    case VR_DER_S: return derivative(m, j);
    case VR_G: return m->g;
    case VR_E: return m->e;
    case VR_H0: return m->h0;
    case VR_V0: return m->v0;
    case VR_PERIOD: return m->period;
    case VR_KICK_SPEED: return m->kick_speed;
    case VR_KICK: return m->kick;
    case VR_BOUNCES: return m->bounces;
    default: return (double)(uint16_t)m->ticks;      /* VR_TICKS */
    }
}

static void assign(Model *m, fmi3ValueReference vr, unsigned j, double x)
{
    switch (vr) {
    case VR_S: m->s[j] = x; break;
    case VR_G: m->g = x; break;
    case VR_E: m->e = x; break;
    case VR_H0: m->h0 = x; break;
    case VR_V0: m->v0 = x; break;
    case VR_PERIOD: m->period = x; break;
    case VR_KICK_SPEED: m->kick_speed = (float)x; break;
    default: m->kick = x != 0.0;                       /* VR_KICK */
    }
}

/* Element k of an array of TYPE, as a double, and the other way round. */
static double element(Type type, const void *array, size_t k)
{
    switch (type) {
    case FLOAT64: return ((const fmi3Float64 *)array)[k];
    case FLOAT32: return ((const fmi3Float32 *)array)[k];
    case BOOLEAN: return ((const fmi3Boolean *)array)[k];
    default: return 0.0;                               /* none of the others can be set */
    }
}

static void put(Type type, void *array, size_t k, double x)
{
    switch (type) {
    case FLOAT64: ((fmi3Float64 *)array)[k] = x; break;
    case FLOAT32: ((fmi3Float32 *)array)[k] = (fmi3Float32)x; break;
    case INT8: ((fmi3Int8 *)array)[k] = (fmi3Int8)x; break;
    case UINT16: ((fmi3UInt16 *)array)[k] = (fmi3UInt16)x; break;
    default: ((fmi3Boolean *)array)[k] = x != 0.0;     /* BOOLEAN */
    }
}

/* Every fmi3Get/Set<Type>: the variables vr[0..n-1] of TYPE, nValues elements in all, got
 * into VALUES or (SET) set from them; all are checked before any is set. */
static fmi3Status access(Instance *ins, const char *fn, Type type, const fmi3ValueReference vr[],
                         size_t n, void *values, size_t nValues, int set)
{
    Model *m = &ins->m;
    size_t total = 0, k = 0;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NVR || VAR[vr[i]].type != type)
            return FAIL(ins, "%s: value reference %u is not a variable of this type", fn, vr[i]);
        if (set && !(VAR[vr[i]].set_in & BIT(m->mode)))
            return FAIL(ins, "%s: %s cannot be set in %s", fn, VAR[vr[i]].name, MODE[m->mode]);
        total += VAR[vr[i]].size;
    }
    if (total != nValues)
        return FAIL(ins, "%s: the value references hold %zu values, not nValues = %zu", fn,
                    total, nValues);
    for (k = 0; set && k < nValues; ++k)
        if (!isfinite(element(type, values, k)))
            return FAIL(ins, "%s: value %zu is not finite", fn, k);
    k = 0;
    for (size_t i = 0; i < n; ++i)
        for (unsigned j = 0; j < VAR[vr[i]].size; ++j, ++k) {
            if (set)
                assign(m, vr[i], j, element(type, values, k));
            else if (type == STRING)
                ((fmi3String *)values)[k] = PHASE[m->phase];
            else
                put(type, values, k, value_of(m, vr[i], j));
        }
    if (set && (BIT(m->mode) & BEFORE_RUN))
        start_values(m);
    return fmi3OK;
}

#define ACCESSORS(NAME, TYPE)                                                                \
    fmi3Status fmi3Get##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n,        \
                             fmi3##NAME values[], size_t nValues)                            \
    {                                                                                        \
        return access(c, "fmi3Get" #NAME, TYPE, vr, n, values, nValues, 0);                  \
    }                                                                                        \
    fmi3Status fmi3Set##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n,        \
                             const fmi3##NAME values[], size_t nValues)                      \
    {                                                                                        \
        return access(c, "fmi3Set" #NAME, TYPE, vr, n, (void *)values, nValues, 1);          \
    }
ACCESSORS(Float64, FLOAT64)
ACCESSORS(Float32, FLOAT32)
ACCESSORS(Int8, INT8)
ACCESSORS(UInt16, UINT16)
ACCESSORS(Boolean, BOOLEAN)
ACCESSORS(String, STRING)
ACCESSORS(UInt8, NONE)
ACCESSORS(Int16, NONE)
ACCESSORS(Int32, NONE)
ACCESSORS(UInt32, NONE)
ACCESSORS(Int64, NONE)
ACCESSORS(UInt64, NONE)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         size_t sizes[], fmi3Binary values[], size_t nValues)
{
    (void)sizes;
    return access(c, __func__, NONE, vr, n, values, nValues, 0);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues)
{
    (void)sizes;
    return access(c, __func__, NONE, vr, n, (void *)values, nValues, 1);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        fmi3Clock values[])
{
    return access(c, __func__, NONE, vr, n, values, n, 0);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock values[])
{
    return access(c, __func__, NONE, vr, n, (void *)values, n, 1);
}

/* ---- life cycle ------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi3OK;                  /* errors are always logged, nothing else is */
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    Instance probe = {.env = instanceEnvironment, .log = logMessage}, *ins;
    const char *token = instantiationToken;
    (void)instanceName; (void)resourcePath; (void)visible; (void)loggingOn;
    if (!token || strcmp(token, TOKEN) != 0) {
        FAIL(&probe, "fmi3InstantiateModelExchange: wrong instantiation token %s (Bounce3's "
             "is " TOKEN ")", token ? token : "(null)");
        return NULL;
    }
#ifdef ONCE_PER_PROCESS
    static int instantiated; /* instances made in this process */
    if (instantiated++) {
        FAIL(&probe, "canBeInstantiatedOnlyOncePerProcess: this process made an instance "
             "before");
        return NULL;
    }
#endif
#ifdef SHARED_STATE
    ins = &the_one;
#else
    if (!(ins = malloc(sizeof *ins)))
        return NULL;
#endif
    probe.logging = loggingOn;
    *ins = probe;
    defaults(&ins->m);
    return ins;
}

/* The interface types Bounce3 does not have: a message, no instance. */
static fmi3Instance no_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                const char *fn, const char *element)
{
    Instance probe = {.env = env, .log = log};
    FAIL(&probe, "%s: Bounce3 is Model Exchange only (no %s element)", fn, element);
    return NULL;
}

/* (the parameters as the standard's header names them) */
fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    return no_instance(instanceEnvironment, logMessage, __func__, "CoSimulation");
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    return no_instance(instanceEnvironment, logMessage, __func__, "ScheduledExecution");
}

void fmi3FreeInstance(fmi3Instance c)
{
#ifndef SHARED_STATE
    free(c);
#else
    (void)c;
#endif
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *ins = c;
    ENSURE(in_mode(ins, __func__, BIT(INSTANTIATED)));
    if (!isfinite(startTime))
        return FAIL(ins, "%s: startTime must be finite (got %g)", __func__, startTime);
    ins->m.time = ins->m.start = ins->m.event_time = startTime;
    ins->m.mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    Instance *ins = c;
    Model *m = &ins->m;
    ENSURE(in_mode(ins, __func__, BIT(INITIALIZATION)));
#ifdef FAIL_WITHOUT_LOGGING
    if (!ins->logging)
        return FAIL(ins, "%s: this FMU needs loggingOn=true", __func__);
#endif
    if (!(m->g > 0.0) || !(m->e >= 0.0 && m->e <= 1.0) || !(m->h0 >= 0.0) || !(m->period > 0.0))
        return FAIL(ins, "%s: need g > 0, 0 <= e <= 1, h0 >= 0 and period > 0 (got g = %g, "
                    "e = %g, h0 = %g, period = %g)", __func__, m->g, m->e, m->h0, m->period);
    start_values(m);
    m->pre_kick = m->kick;
    m->mode = EVENT;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    Instance *ins = c;
    ENSURE(in_mode(ins, __func__, BIT(CONTINUOUS)));
    ins->m.event_time = ins->m.time;
    ins->m.mode = EVENT;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    Instance *ins = c;
    Model *m = &ins->m;
    double *h = &m->s[0], *v = &m->s[1];
    int resting = m->phase == RESTING, moved = 0;
    ENSURE(in_mode(ins, __func__, BIT(EVENT)));
    if (m->kick && !m->pre_kick) {
        *v += m->kick_speed;
        resting = 0;
        moved = 1;
    }
    m->pre_kick = m->kick;
    if (!resting && *h <= 0.0 && *v <= 0.0) {          /* on the ground and not rising */
        if (*v < 0.0 && m->bounces < INT8_MAX)
            m->bounces += 1;
        *h = 0.0;
        *v *= -m->e;
        resting = *v < REST_SPEED;
        if (resting)
            *v = 0.0;
        moved = 1;
    }
    while (m->time >= next_tick(m) - 1e-9 * m->period)  /* and any the importer stepped over */
        m->ticks += 1;
    m->phase = resting ? RESTING : *v > 0.0 ? RISING : FALLING;
    *discreteStatesNeedUpdate = *terminateSimulation = false;
    *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = moved;
    *nextEventTimeDefined = true;
    *nextEventTime = next_tick(m);
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    Instance *ins = c;
    ENSURE(in_mode(ins, __func__, BIT(EVENT)));
    ins->m.mode = CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENSURE(in_mode(c, __func__, BIT(CONTINUOUS)));
    *enterEventMode = *terminateSimulation = false;     /* no step events */
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    Instance *ins = c;
    ENSURE(in_mode(ins, __func__, BIT(EVENT) | BIT(CONTINUOUS)));
    ins->m.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    Model *m = &((Instance *)c)->m;
    int8_t bounces = m->bounces;
    defaults(m);
#ifdef RESET_KEEPS_COUNT
    m->bounces = bounces;
#endif
    (void)bounces;
    return fmi3OK;
}

/* ---- the continuous part --------------------------------------------------------------- */

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    Instance *ins = c;
    ENSURE(in_mode(ins, __func__, BIT(CONTINUOUS)));
    if (!(time >= ins->m.event_time) || !isfinite(time))
        return FAIL(ins, "%s(%.17g): time must be finite and not before the last event (%.17g)",
                    __func__, time, ins->m.event_time);
    ins->m.time = time;
    return fmi3OK;
}

/* May FN run in MODES with a vector of n elements (the states, their derivatives or
 * nominals, or the event indicators: 2 each)? */
static fmi3Status two(Instance *ins, const char *fn, unsigned modes, size_t n)
{
    ENSURE(in_mode(ins, fn, modes));
    if (n != 2)
        return FAIL(ins, "%s: Bounce3 has 2 continuous states and 2 event indicators, not %zu",
                    fn, n);
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{
    Instance *ins = c;
    ENSURE(two(ins, __func__, BIT(CONTINUOUS), n));
    if (!isfinite(x[0]) || !isfinite(x[1]))
        return FAIL(ins, "%s: the states must be finite (got %g, %g)", __func__, x[0], x[1]);
    memcpy(ins->m.s, x, sizeof ins->m.s);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{
    Instance *ins = c;
    ENSURE(two(ins, __func__, AFTER_START, n));
    memcpy(x, ins->m.s, sizeof ins->m.s);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n)
{
    Instance *ins = c;
    ENSURE(two(ins, __func__, AFTER_START, n));
    dx[0] = derivative(&ins->m, 0);
    dx[1] = derivative(&ins->m, 1);
#ifdef NAN_AFTER
    if (ins->m.time > NAN_AFTER)
        dx[1] = NAN;
#endif
    return fmi3OK;
}

/* The event indicators are the states: h (the ground) and v (the apex). */
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n)
{
    return fmi3GetContinuousStates(c, z, n);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t n)
{
    ENSURE(two(c, __func__, BIT(INSTANTIATED) | AFTER_START, n));
    nominals[0] = nominals[1] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{
    (void)c;
    *n = 2;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{
    (void)c;
    *n = 2;
    return fmi3OK;
}

/* ---- FMU state ------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    Model *copy = *state;           /* one got before is overwritten */
    if (!copy && !(copy = malloc(sizeof *copy)))
        return FAIL((Instance *)c, "fmi3GetFMUState: out of memory");
    memcpy(copy, &((Instance *)c)->m, sizeof *copy);
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    Instance *ins = c;
    if (!state)
        return FAIL(ins, "fmi3SetFMUState: no FMU state (NULL)");
    int8_t bounces = ins->m.bounces;
    memcpy(&ins->m, state, sizeof ins->m);
#ifdef SET_STATE_KEEPS_COUNT
    ins->m.bounces = bounces;
#endif
    (void)bounces;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    (void)c;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

/* ---- what Bounce3 does not do: FUNCTION(...) logs why and returns fmi3Error ------------ */

#define NOT_DONE(function, why, ...)                                                         \
    fmi3Status function(__VA_ARGS__) { return unsupported(instance, #function, why); }
#define NO_SERIALIZING "canSerializeFMUState=false"
#define NO_CLOCKS "Bounce3 has no clocks"
#define ME_ONLY "Bounce3 is Model Exchange only"
#define NO_DERIVATIVES "no partial derivatives (providesDirectionalDerivatives=false)"
NOT_DONE(fmi3SerializedFMUStateSize, NO_SERIALIZING, fmi3Instance instance, fmi3FMUState state,
         size_t *size)
NOT_DONE(fmi3SerializeFMUState, NO_SERIALIZING, fmi3Instance instance, fmi3FMUState state,
         fmi3Byte serializedState[], size_t size)
NOT_DONE(fmi3DeserializeFMUState, NO_SERIALIZING, fmi3Instance instance,
         const fmi3Byte serializedState[], size_t size, fmi3FMUState *state)
NOT_DONE(fmi3GetDirectionalDerivative, NO_DERIVATIVES, fmi3Instance instance,
         const fmi3ValueReference unknowns[], size_t nUnknowns,
         const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
         size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
NOT_DONE(fmi3GetAdjointDerivative, NO_DERIVATIVES, fmi3Instance instance,
         const fmi3ValueReference unknowns[], size_t nUnknowns,
         const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
         size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
NOT_DONE(fmi3GetNumberOfVariableDependencies, "no dependency information", fmi3Instance instance,
         fmi3ValueReference valueReference, size_t *nDependencies)
NOT_DONE(fmi3GetVariableDependencies, "no dependency information", fmi3Instance instance,
         fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
         fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
         fmi3DependencyKind dependencyKinds[], size_t nDependencies)
NOT_DONE(fmi3EnterConfigurationMode, "no structural parameters", fmi3Instance instance)
NOT_DONE(fmi3ExitConfigurationMode, "no structural parameters", fmi3Instance instance)
NOT_DONE(fmi3EvaluateDiscreteStates, "providesEvaluateDiscreteStates=false",
         fmi3Instance instance)
NOT_DONE(fmi3GetIntervalDecimal, NO_CLOCKS, fmi3Instance instance,
         const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
         fmi3IntervalQualifier qualifiers[])
NOT_DONE(fmi3GetIntervalFraction, NO_CLOCKS, fmi3Instance instance,
         const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
         fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
NOT_DONE(fmi3GetShiftDecimal, NO_CLOCKS, fmi3Instance instance, const fmi3ValueReference vr[],
         size_t n, fmi3Float64 shifts[])
NOT_DONE(fmi3GetShiftFraction, NO_CLOCKS, fmi3Instance instance, const fmi3ValueReference vr[],
         size_t n, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NOT_DONE(fmi3SetIntervalDecimal, NO_CLOCKS, fmi3Instance instance,
         const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[])
NOT_DONE(fmi3SetIntervalFraction, NO_CLOCKS, fmi3Instance instance,
         const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
         const fmi3UInt64 resolutions[])
NOT_DONE(fmi3SetShiftDecimal, NO_CLOCKS, fmi3Instance instance, const fmi3ValueReference vr[],
         size_t n, const fmi3Float64 shifts[])
NOT_DONE(fmi3SetShiftFraction, NO_CLOCKS, fmi3Instance instance, const fmi3ValueReference vr[],
         size_t n, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
NOT_DONE(fmi3EnterStepMode, ME_ONLY, fmi3Instance instance)
NOT_DONE(fmi3GetOutputDerivatives, ME_ONLY, fmi3Instance instance,
         const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
         fmi3Float64 values[], size_t nValues)
NOT_DONE(fmi3DoStep, ME_ONLY, fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
         fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
         fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
         fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
NOT_DONE(fmi3ActivateModelPartition, ME_ONLY, fmi3Instance instance,
         fmi3ValueReference clockReference, fmi3Float64 activationTime)
