/* A test FMU for FMI 3.0 co-simulation, written from the FMI 3.0 standard; compiled by
 * tests/fmu_kit.py (build_types3) against fmpy's copy of the standard's headers
 * (fmpy/c-code/fmi3Functions.h declares every function below, so a wrong signature does
 * not compile). Its purpose is the type mapping: Float64, Float32, Int32, UInt64, Boolean
 * and a Float64 array.
 *
 * The model, over each step with the inputs held:
 *   x' = k * enable + u,  x(startTime) = x0                       Float64 output
 *   count += increment per step                                   Int32 output
 *   v = (x, 2 x, 3 x)                                             Float64[3] output
 *   y = gain * x  (single precision, direct feedthrough of gain)  Float32 output
 *   ticks = count * tick                                          UInt64 output
 * Value references: 0 time, 1 x0, 2 k (parameters), 3 u (input), 4 x, 5 enable (Boolean
 * input), 6 increment (Int32 input), 7 count, 8 v, 9 gain (Float32 input), 10 y, 11 tick
 * (UInt64 parameter), 12 ticks.
 * The FMU state can be got, set and serialized (the variables' values). No event mode,
 * early return, clocks, configuration mode or directional derivatives: those functions
 * return fmi3Error with a message. Errors (fmi3Error and a message): a wrong
 * instantiation token (no instance), an unknown value reference or one of another type,
 * nValues not the number of values the references hold, setting an output or the time, a
 * parameter after initialization, a non-finite Float, a step that does not start where
 * the last ended.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{9a1d3c5e-7b2f-4e60-8c4d-2f3e4a5b6c03}"

enum { VR_TIME, VR_X0, VR_K, VR_U, VR_X, VR_ENABLE, VR_INCREMENT, VR_COUNT, VR_V, VR_GAIN,
       VR_Y, VR_TICK, VR_TICKS, NVR };
enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED };

typedef struct {            /* everything an FMU state holds */
    double time, x0, k, u, x;
    bool enable;
    int32_t increment, count;
    float gain;
    uint64_t tick;
    int mode;
} Values;

typedef struct {
    Values s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[64];
} Instance;

#define STATE_MAGIC 0x54797033u  /* "Typ3" */
typedef struct {
    unsigned magic;
    Values s;
} Serialized;

static void fail(Instance *m, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void fail(Instance *m, const char *fmt, ...)
{
    char text[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (m->log)
        m->log(m->env, fmi3Error, "logStatusError", text);
}

static void defaults(Values *s)
{
    memset(s, 0, sizeof *s);
    s->x0 = 1.0;
    s->k = 2.0;
    s->enable = true;
    s->increment = 1;
    s->gain = 0.5f;
    s->tick = 4294967297u;  /* 2^32 + 1: ticks needs all 64 bits after one step */
    s->x = s->x0;
    s->mode = INSTANTIATED;
}

/* ---- variable access ------------------------------------------------------------------- */

/* The number of values of the references VR, or 0 and an error if one is not of TYPE
 * (a letter per value reference: d Float64, f Float32, i Int32, u UInt64, b Boolean). */
static const char TYPES[NVR + 1] = "dddddbiidffuu";

static int count_values(Instance *m, const char *fn, char type, const fmi3ValueReference vr[],
                        size_t n, size_t nValues)
{
    size_t total = 0;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NVR || TYPES[vr[i]] != type) {
            fail(m, "%s: no variable of this type has value reference %u", fn, vr[i]);
            return 0;
        }
        total += vr[i] == VR_V ? 3 : 1;
    }
    if (total != nValues) {
        fail(m, "%s: the value references hold %zu values, not nValues = %zu", fn, total,
             nValues);
        return 0;
    }
    return 1;
}

/* May VR be set now (FINITE: the value is not NaN or infinite)? */
static int settable(Instance *m, const char *fn, fmi3ValueReference vr, int finite)
{
    static const char *const names[NVR] = {"time", "x0", "k", "u", "x", "enable", "increment",
                                           "count", "v", "gain", "y", "tick", "ticks"};
    int parameter = vr == VR_X0 || vr == VR_K || vr == VR_TICK;
    int input = vr == VR_U || vr == VR_ENABLE || vr == VR_INCREMENT || vr == VR_GAIN;
    if (!parameter && !input) {
        fail(m, "%s: %s cannot be set (it is %s)", fn, names[vr],
             vr == VR_TIME ? "the independent variable" : "an output");
        return 0;
    }
    if (parameter && m->s.mode != INSTANTIATED && m->s.mode != INITIALIZATION) {
        fail(m, "%s: parameter %s is fixed and cannot be set after initialization", fn,
             names[vr]);
        return 0;
    }
    if (m->s.mode == TERMINATED) {
        fail(m, "%s: the instance is terminated", fn);
        return 0;
    }
    if (!finite) {
        fail(m, "%s: %s must be finite", fn, names[vr]);
        return 0;
    }
    return 1;
}

static double current_x(const Instance *m)
{
    return m->s.mode == INSTANTIATED || m->s.mode == INITIALIZATION ? m->s.x0 : m->s.x;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues)
{
    Instance *m = c;
    size_t k = 0;
    if (!count_values(m, "fmi3GetFloat64", 'd', vr, n, nValues))
        return fmi3Error;
    for (size_t i = 0; i < n; ++i) {
        double x = current_x(m);
        switch (vr[i]) {
        case VR_TIME: values[k++] = m->s.time; break;
        case VR_X0: values[k++] = m->s.x0; break;
        case VR_K: values[k++] = m->s.k; break;
        case VR_U: values[k++] = m->s.u; break;
        case VR_X: values[k++] = x; break;
        default: /* VR_V */
            for (int j = 1; j <= 3; ++j)
                values[k++] = j * x;
        }
    }
    return fmi3OK;
}

/* The getters and setters of one type: VALUE is the value of vr[i] (of the type, LETTER
 * in TYPES), TARGET where a set value of vr[i] goes, FINITE(v) whether v may be set. */
#define GETTER(NAME, T, LETTER, VALUE)                                                       \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, T values[],     \
                    size_t nValues)                                                          \
    {                                                                                        \
        Instance *m = c;                                                                     \
        if (!count_values(m, #NAME, LETTER, vr, n, nValues))                                 \
            return fmi3Error;                                                                \
        for (size_t i = 0; i < n; ++i)                                                       \
            values[i] = (VALUE);                                                             \
        return fmi3OK;                                                                       \
    }
#define SETTER(NAME, T, LETTER, FINITE, TARGET)                                              \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n,                 \
                    const T values[], size_t nValues)                                        \
    {                                                                                        \
        Instance *m = c;                                                                     \
        if (!count_values(m, #NAME, LETTER, vr, n, nValues))                                 \
            return fmi3Error;                                                                \
        for (size_t i = 0; i < n; ++i)                                                       \
            if (!settable(m, #NAME, vr[i], FINITE(values[i])))                               \
                return fmi3Error;                                                            \
        for (size_t i = 0; i < n; ++i)                                                       \
            *(TARGET) = values[i];                                                           \
        return fmi3OK;                                                                       \
    }
#define ANY(v) 1
SETTER(fmi3SetFloat64, fmi3Float64, 'd', isfinite,
       vr[i] == VR_X0 ? &m->s.x0 : vr[i] == VR_K ? &m->s.k : &m->s.u)
GETTER(fmi3GetFloat32, fmi3Float32, 'f',
       vr[i] == VR_GAIN ? m->s.gain : m->s.gain * (float)current_x(m))
SETTER(fmi3SetFloat32, fmi3Float32, 'f', isfinite, &m->s.gain)
GETTER(fmi3GetInt32, fmi3Int32, 'i', vr[i] == VR_INCREMENT ? m->s.increment : m->s.count)
SETTER(fmi3SetInt32, fmi3Int32, 'i', ANY, &m->s.increment)
GETTER(fmi3GetUInt64, fmi3UInt64, 'u',
       vr[i] == VR_TICK ? m->s.tick : (uint64_t)m->s.count * m->s.tick)
SETTER(fmi3SetUInt64, fmi3UInt64, 'u', ANY, &m->s.tick)
GETTER(fmi3GetBoolean, fmi3Boolean, 'b', m->s.enable)
SETTER(fmi3SetBoolean, fmi3Boolean, 'b', ANY, &m->s.enable)

/* The types this FMU has no variable of: any reference is an error. */
#define NO_VARIABLES(NAME, TYPE, ...)                                                        \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, __VA_ARGS__)   \
    {                                                                                        \
        if (n == 0)                                                                          \
            return fmi3OK;                                                                   \
        fail(c, #NAME ": this FMU has no " TYPE " variables (value reference %u)", vr[0]);   \
        return fmi3Error;                                                                    \
    }
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
NO_VARIABLES(fmi3GetInt8, "Int8", fmi3Int8 values[], size_t nValues)
NO_VARIABLES(fmi3GetUInt8, "UInt8", fmi3UInt8 values[], size_t nValues)
NO_VARIABLES(fmi3GetInt16, "Int16", fmi3Int16 values[], size_t nValues)
NO_VARIABLES(fmi3GetUInt16, "UInt16", fmi3UInt16 values[], size_t nValues)
NO_VARIABLES(fmi3GetUInt32, "UInt32", fmi3UInt32 values[], size_t nValues)
NO_VARIABLES(fmi3GetInt64, "Int64", fmi3Int64 values[], size_t nValues)
NO_VARIABLES(fmi3GetString, "String", fmi3String values[], size_t nValues)
NO_VARIABLES(fmi3GetBinary, "Binary", size_t sizes[], fmi3Binary values[], size_t nValues)
NO_VARIABLES(fmi3GetClock, "Clock", fmi3Clock values[])
NO_VARIABLES(fmi3SetInt8, "Int8", const fmi3Int8 values[], size_t nValues)
NO_VARIABLES(fmi3SetUInt8, "UInt8", const fmi3UInt8 values[], size_t nValues)
NO_VARIABLES(fmi3SetInt16, "Int16", const fmi3Int16 values[], size_t nValues)
NO_VARIABLES(fmi3SetUInt16, "UInt16", const fmi3UInt16 values[], size_t nValues)
NO_VARIABLES(fmi3SetUInt32, "UInt32", const fmi3UInt32 values[], size_t nValues)
NO_VARIABLES(fmi3SetInt64, "Int64", const fmi3Int64 values[], size_t nValues)
NO_VARIABLES(fmi3SetString, "String", const fmi3String values[], size_t nValues)
NO_VARIABLES(fmi3SetBinary, "Binary", const size_t sizes[], const fmi3Binary values[],
             size_t nValues)
NO_VARIABLES(fmi3SetClock, "Clock", const fmi3Clock values[])
NO_VARIABLES(fmi3GetIntervalDecimal, "Clock", fmi3Float64 intervals[],
             fmi3IntervalQualifier qualifiers[])
NO_VARIABLES(fmi3GetIntervalFraction, "Clock", fmi3UInt64 counters[], fmi3UInt64 resolutions[],
             fmi3IntervalQualifier qualifiers[])
NO_VARIABLES(fmi3GetShiftDecimal, "Clock", fmi3Float64 shifts[])
NO_VARIABLES(fmi3GetShiftFraction, "Clock", fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NO_VARIABLES(fmi3SetIntervalDecimal, "Clock", const fmi3Float64 intervals[])
NO_VARIABLES(fmi3SetIntervalFraction, "Clock", const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[])
NO_VARIABLES(fmi3SetShiftDecimal, "Clock", const fmi3Float64 shifts[])
NO_VARIABLES(fmi3SetShiftFraction, "Clock", const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[])
#pragma GCC diagnostic pop

/* ---- life cycle ------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String token,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Instance probe = {.env = env, .log = logMessage}, *m;
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)required; (void)intermediateUpdate;
    if (!token || strcmp(token, TOKEN) != 0) {
        fail(&probe, "wrong instantiation token %s (this FMU is " TOKEN ")",
             token ? token : "(null)");
        return NULL;
    }
    if (eventModeUsed) {
        fail(&probe, "event mode is not supported (hasEventMode=false)");
        return NULL;
    }
    if (nRequired > 0) {
        fail(&probe, "no intermediate variables (providesIntermediateUpdate=false)");
        return NULL;
    }
    m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    *m = probe;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    defaults(&m->s);
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage)
{
    Instance probe = {.env = env, .log = logMessage};
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    fail(&probe, "Types3 is a co-simulation FMU only (no ModelExchange element)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String token,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    Instance probe = {.env = env, .log = logMessage};
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lock; (void)unlock;
    fail(&probe, "Types3 is a co-simulation FMU only (no ScheduledExecution element)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *m = c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (m->s.mode != INSTANTIATED) {
        fail(m, "fmi3EnterInitializationMode: only after instantiation or fmi3Reset");
        return fmi3Error;
    }
    if (!isfinite(startTime)) {
        fail(m, "fmi3EnterInitializationMode: startTime must be finite (got %g)", startTime);
        return fmi3Error;
    }
    m->s.time = startTime;
    m->s.mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    Instance *m = c;
    if (m->s.mode != INITIALIZATION) {
        fail(m, "fmi3ExitInitializationMode: not in initialization mode");
        return fmi3Error;
    }
    m->s.x = m->s.x0;
    m->s.mode = STEP;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *m = c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = false;
    *lastSuccessfulTime = m->s.time;
    if (m->s.mode != STEP) {
        fail(m, "fmi3DoStep: not in step mode (initialize first)");
        return fmi3Error;
    }
    if (!(h > 0.0) || !isfinite(h) || fabs(t - m->s.time) > 1e-9 * fmax(1.0, fabs(m->s.time))) {
        fail(m, "fmi3DoStep(%.17g, %.17g): the step must start at %.17g and have a finite "
             "size > 0", t, h, m->s.time);
        return fmi3Error;
    }
    m->s.x += (m->s.k * (m->s.enable ? 1.0 : 0.0) + m->s.u) * h;
    m->s.count += m->s.increment;
    m->s.time = t + h;
    *lastSuccessfulTime = m->s.time;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    ((Instance *)c)->s.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    defaults(&((Instance *)c)->s);
    return fmi3OK;
}

/* ---- FMU state ------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    Values *copy = *state ? *state : malloc(sizeof *copy);
    if (!copy)
        return fmi3Error;
    *copy = ((Instance *)c)->s;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    if (!state) {
        fail(c, "fmi3SetFMUState: no FMU state (NULL)");
        return fmi3Error;
    }
    ((Instance *)c)->s = *(Values *)state;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    (void)c;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    (void)c; (void)state;
    *size = sizeof(Serialized);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size)
{
    Serialized out = {STATE_MAGIC, *(Values *)state};
    if (size != sizeof out) {
        fail(c, "fmi3SerializeFMUState: size must be %zu (got %zu)", sizeof out, size);
        return fmi3Error;
    }
    memcpy(bytes, &out, sizeof out);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state)
{
    Serialized in;
    if (size != sizeof in || (memcpy(&in, bytes, sizeof in), in.magic != STATE_MAGIC)) {
        fail(c, "fmi3DeserializeFMUState: not a serialized state of this FMU (%zu bytes)", size);
        return fmi3Error;
    }
    if (!*state && !(*state = malloc(sizeof(Values))))
        return fmi3Error;
    *(Values *)*state = in.s;
    return fmi3OK;
}

/* ---- what this FMU does not do --------------------------------------------------------- */

#define REFUSE(NAME, WHY, ...)                                                               \
    fmi3Status NAME(fmi3Instance c, __VA_ARGS__)                                             \
    {                                                                                        \
        fail(c, #NAME ": " WHY);                                                             \
        return fmi3Error;                                                                    \
    }
#define REFUSE0(NAME, WHY)                                                                   \
    fmi3Status NAME(fmi3Instance c)                                                          \
    {                                                                                        \
        fail(c, #NAME ": " WHY);                                                             \
        return fmi3Error;                                                                    \
    }
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
REFUSE0(fmi3EnterEventMode, "no event mode (hasEventMode=false)")
REFUSE0(fmi3EnterStepMode, "no event mode to leave (hasEventMode=false)")
REFUSE0(fmi3EnterConfigurationMode, "no structural parameters")
REFUSE0(fmi3ExitConfigurationMode, "no structural parameters")
REFUSE0(fmi3EvaluateDiscreteStates, "no event mode (hasEventMode=false)")
REFUSE0(fmi3EnterContinuousTimeMode, "co-simulation only")
REFUSE(fmi3UpdateDiscreteStates, "no event mode (hasEventMode=false)", fmi3Boolean *a,
       fmi3Boolean *b, fmi3Boolean *d, fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g)
REFUSE(fmi3GetNumberOfVariableDependencies, "not provided", fmi3ValueReference vr, size_t *n)
REFUSE(fmi3GetVariableDependencies, "not provided", fmi3ValueReference vr, size_t a[],
       fmi3ValueReference b[], size_t d[], fmi3DependencyKind e[], size_t n)
REFUSE(fmi3GetDirectionalDerivative, "not provided (providesDirectionalDerivatives=false)",
       const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
       const fmi3Float64 s[], size_t ns, fmi3Float64 d[], size_t nd)
REFUSE(fmi3GetAdjointDerivative, "not provided (providesAdjointDerivatives=false)",
       const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
       const fmi3Float64 s[], size_t ns, fmi3Float64 d[], size_t nd)
REFUSE(fmi3CompletedIntegratorStep, "co-simulation only", fmi3Boolean no, fmi3Boolean *e,
       fmi3Boolean *t)
REFUSE(fmi3SetTime, "co-simulation only", fmi3Float64 t)
REFUSE(fmi3SetContinuousStates, "co-simulation only", const fmi3Float64 x[], size_t n)
REFUSE(fmi3GetContinuousStateDerivatives, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetEventIndicators, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetContinuousStates, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetNominalsOfContinuousStates, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetNumberOfEventIndicators, "co-simulation only", size_t *n)
REFUSE(fmi3GetNumberOfContinuousStates, "co-simulation only", size_t *n)
REFUSE(fmi3GetOutputDerivatives, "not provided (maxOutputDerivativeOrder=0)",
       const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
REFUSE(fmi3ActivateModelPartition, "co-simulation only", fmi3ValueReference clock,
       fmi3Float64 t)
#pragma GCC diagnostic pop
