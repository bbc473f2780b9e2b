/* A test FMU for FMI 1.0 Model Exchange, written from the FMI 1.0 for Model Exchange
 * standard; compiled by tests/fmu_kit.py (build_tank1) against fmpy's copy of the FMI 1.0
 * header (fmpy/c-code/fmi1Functions.h: the standard's types and, per function, its
 * fmi1<Name>TYPE; every function below is declared with that type first, so a wrong
 * signature does not compile). FMI 1.0 names every function <modelIdentifier>_fmi<Name>.
 *
 * A tank that overflows:
 *   x' = q_in - c x                      the level x, the one continuous state
 *   state event: x rises to high         x := drain_to, overflows += 1 (event indicator
 *                                        x - high)
 *   time events at tStart + i period     sample := x (after any overflow at that instant),
 *                                        held in between (eventInfo.upcomingTimeEvent and
 *                                        nextEventTime, from fmiInitialize on)
 * With a constant q_in and c > 0, between events x(t) = q_in/c + (x_n - q_in/c) e^(-c (t - t_n)):
 * x rises from drain_to to high in ln((q_in/c - drain_to) / (q_in/c - high)) / c when
 * q_in/c > high, and never overflows otherwise.
 * Value references (one numbering for all types): Real 0 x (state, output; its start value
 * is x at tStart), 1 der(x), 2 q_in (input), 3 c, 4 high, 5 drain_to, 6 period
 * (parameters), 7 sample (output); Integer 8 overflows (output). No Booleans or Strings.
 * Errors (fmiError, with a message to the logger): a wrong GUID (no instance), an unknown
 * value reference or one of another type, setting der(x), sample or overflows, x or a
 * parameter after fmiInitialize, a non-finite Real, parameters with c < 0, period <= 0 or
 * drain_to >= high or a start with x >= high, a wrong number of states or event indicators,
 * the continuous part or fmiEventUpdate before fmiInitialize, fmiInitialize twice, any call
 * but the gets after fmiTerminate.
 * Broken variants, for the tests of auvtrack check (each breaks the one rule a check tests):
 *   -DNAN_AFTER=T            the derivative is NaN after t = T
 *   -DSHARED_STATE           every instantiation returns the same one instance
 *   -DFAIL_WITHOUT_LOGGING   fmiInitialize fails with loggingOn = false
 *   -DABORT_AT_EXIT          a destructor raises SIGABRT (link with -Wl,-z,nodelete: at exit)
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "fmi1Functions.h"

#define GUID "{7d2e9f40-1b3c-4a5d-8e6f-0a1b2c3d4e06}"

/* Opens the definition of Tank1_fmi<Name>, declared first with the standard's type. */
#define STANDARD(Name)                                                                       \
    __attribute__((visibility("default"))) fmi1##Name##TYPE Tank1_fmi##Name;                 \
    __attribute__((visibility("default")))

enum { VR_X, VR_DER_X, VR_Q_IN, VR_C, VR_HIGH, VR_DRAIN_TO, VR_PERIOD, VR_SAMPLE, VR_OVERFLOWS };
static const char *const NAMES[] = {"x", "der(x)", "q_in", "c", "high", "drain_to", "period",
                                    "sample", "overflows"};
enum { CREATED, RUNNING, DONE };  /* instantiated, initialized, terminated */

typedef struct {
    double x, q_in, c, high, drain_to, period, sample;
    double time, start;
    long samples;                 /* time events so far */
    int overflows, stage;
    fmi1CallbackFunctions cb;
    char name[64], text[320];
    int logging;
} Tank;

#ifdef ABORT_AT_EXIT
__attribute__((destructor)) static void crash(void) { raise(SIGABRT); }
#endif
#ifdef SHARED_STATE
static Tank the_one;
#endif

/* ---- errors ---------------------------------------------------------------------------- */

static fmi1Status tell(Tank *t)
{
    if (t->cb.logger)
        t->cb.logger(t, t->name, fmi1Error, "error", "%s", t->text);
    return fmi1Error;
}
/* Log an error (printf arguments) and give fmiError. */
#define COMPLAIN(t, ...) (snprintf((t)->text, sizeof (t)->text, __VA_ARGS__), tell(t))

/* Is FN allowed at this stage (RUNNING: after fmiInitialize, before fmiTerminate)? */
static int at(Tank *t, const char *fn, int stage)
{
    static const char *const WHEN[] = {"before fmiInitialize", "after fmiInitialize",
                                       "after fmiTerminate"};
    if (t->stage == stage)
        return 1;
    COMPLAIN(t, "%s: not allowed %s", fn, WHEN[t->stage]);
    return 0;
}

/* FN works on nx states (or ni event indicators): one, after fmiInitialize. */
static int one(Tank *t, const char *fn, size_t n)
{
    if (!at(t, fn, RUNNING))
        return 0;
    if (n != 1) {
        COMPLAIN(t, "%s: Tank1 has 1 continuous state and 1 event indicator, not %zu", fn, n);
        return 0;
    }
    return 1;
}

/* ---- the model ------------------------------------------------------------------------- */

static void defaults(Tank *t)
{
    t->x = 0.0;
    t->q_in = 2.0;
    t->c = 1.0;
    t->high = 1.5;
    t->drain_to = 0.5;
    t->period = 0.3;
    t->sample = t->x;
    t->time = t->start = 0.0;
    t->samples = 0;
    t->overflows = 0;
    t->stage = CREATED;
}

static double next_sample(const Tank *t)
{
    return t->start + (double)(t->samples + 1) * t->period;
}

static void fill(fmi1EventInfo *info, const Tank *t, int moved)
{
    info->iterationConverged = fmi1True;     /* the events are handled in one pass */
    info->stateValueReferencesChanged = fmi1False;
    info->stateValuesChanged = moved ? fmi1True : fmi1False;
    info->terminateSimulation = fmi1False;
    info->upcomingTimeEvent = fmi1True;
    info->nextEventTime = next_sample(t);
}

STANDARD(GetModelTypesPlatform)
const char *Tank1_fmiGetModelTypesPlatform(void) { return "standard32"; }
STANDARD(GetVersion)
const char *Tank1_fmiGetVersion(void) { return "1.0"; }

STANDARD(InstantiateModel)
fmi1Component Tank1_fmiInstantiateModel(fmi1String instanceName, fmi1String GUID_,
                                        fmi1CallbackFunctions functions, fmi1Boolean loggingOn)
{
    Tank *t;
    (void)loggingOn;
    if (!GUID_ || strcmp(GUID_, GUID) != 0) {
        if (functions.logger)
            functions.logger(NULL, instanceName, fmi1Error, "error", "fmiInstantiateModel: "
                             "wrong GUID %s (Tank1's is %s)", GUID_ ? GUID_ : "(null)", GUID);
        return NULL;
    }
#ifdef SHARED_STATE
    t = &the_one;
    memset(t, 0, sizeof *t);
#else
    t = functions.allocateMemory ? functions.allocateMemory(1, sizeof *t) : NULL;
#endif
    if (t) {                         /* zeroed, as calloc's */
        t->cb = functions;
        t->logging = loggingOn;
        strncpy(t->name, instanceName ? instanceName : "Tank1", sizeof t->name - 1);
        defaults(t);
    }
    return t;
}

STANDARD(FreeModelInstance)
void Tank1_fmiFreeModelInstance(fmi1Component c)
{
    Tank *t = c;
#ifndef SHARED_STATE
    if (t)
        t->cb.freeMemory(t);         /* with the importer's functions, as it was allocated */
#else
    (void)t;
#endif
}

STANDARD(SetDebugLogging)
fmi1Status Tank1_fmiSetDebugLogging(fmi1Component c, fmi1Boolean loggingOn)
{
    (void)c; (void)loggingOn;
    return fmi1OK;                   /* errors are always logged, nothing else is */
}

STANDARD(Initialize)
fmi1Status Tank1_fmiInitialize(fmi1Component c, fmi1Boolean toleranceControlled,
                               fmi1Real relativeTolerance, fmi1EventInfo *eventInfo)
{
    Tank *t = c;
    (void)toleranceControlled; (void)relativeTolerance;
    if (!at(t, "fmiInitialize", CREATED))
        return fmi1Error;
#ifdef FAIL_WITHOUT_LOGGING
    if (!t->logging)
        return COMPLAIN(t, "fmiInitialize: this FMU needs loggingOn=true");
#endif
    if (!(t->c >= 0.0) || !(t->period > 0.0) || !(t->drain_to < t->high) || !(t->x < t->high))
        return COMPLAIN(t, "fmiInitialize: need c >= 0, period > 0, drain_to < high and x < "
                        "high (got c = %g, period = %g, drain_to = %g, high = %g, x = %g)",
                        t->c, t->period, t->drain_to, t->high, t->x);
    t->start = t->time;
    t->samples = 0;
    t->sample = t->x;
    t->stage = RUNNING;
    fill(eventInfo, t, 0);
    return fmi1OK;
}

STANDARD(EventUpdate)
fmi1Status Tank1_fmiEventUpdate(fmi1Component c, fmi1Boolean intermediateResults,
                                fmi1EventInfo *eventInfo)
{
    Tank *t = c;
    int overflow;
    (void)intermediateResults;
    if (!at(t, "fmiEventUpdate", RUNNING))
        return fmi1Error;
    overflow = t->x >= t->high;
    if (overflow) {
        t->x = t->drain_to;
        t->overflows += 1;
    }
    if (t->time >= next_sample(t) - 1e-9 * t->period) {
        t->sample = t->x;
        while (t->time >= next_sample(t) - 1e-9 * t->period)  /* and any stepped over */
            t->samples += 1;
    }
    fill(eventInfo, t, overflow);
    return fmi1OK;
}

STANDARD(CompletedIntegratorStep)
fmi1Status Tank1_fmiCompletedIntegratorStep(fmi1Component c, fmi1Boolean *callEventUpdate)
{
    if (!at(c, "fmiCompletedIntegratorStep", RUNNING))
        return fmi1Error;
    *callEventUpdate = fmi1False;    /* no step events */
    return fmi1OK;
}

STANDARD(Terminate)
fmi1Status Tank1_fmiTerminate(fmi1Component c)
{
    Tank *t = c;
    if (!at(t, "fmiTerminate", RUNNING))
        return fmi1Error;
    t->stage = DONE;
    return fmi1OK;
}

/* ---- the continuous part --------------------------------------------------------------- */

STANDARD(SetTime)
fmi1Status Tank1_fmiSetTime(fmi1Component c, fmi1Real time)
{
    Tank *t = c;
    if (t->stage == DONE || !isfinite(time))
        return COMPLAIN(t, "fmiSetTime(%g): the time must be finite and the model not "
                        "terminated", time);
    t->time = time;
    return fmi1OK;
}

STANDARD(SetContinuousStates)
fmi1Status Tank1_fmiSetContinuousStates(fmi1Component c, const fmi1Real x[], size_t nx)
{
    Tank *t = c;
    if (!one(t, "fmiSetContinuousStates", nx))
        return fmi1Error;
    if (!isfinite(x[0]))
        return COMPLAIN(t, "fmiSetContinuousStates: x must be finite (got %g)", x[0]);
    t->x = x[0];
    return fmi1OK;
}

static double derivative(const Tank *t)
{
#ifdef NAN_AFTER
    if (t->time > NAN_AFTER)
        return NAN;
#endif
    return t->q_in - t->c * t->x;
}

/* The getters of the continuous part, of one element. */
#define ONE_VALUE(Name, args, n, target, value)                                              \
    STANDARD(Name)                                                                           \
    fmi1Status Tank1_fmi##Name args                                                          \
    {                                                                                        \
        if (!one(c, "fmi" #Name, n))                                                         \
            return fmi1Error;                                                                \
        target[0] = (value);                                                                 \
        return fmi1OK;                                                                       \
    }
ONE_VALUE(GetContinuousStates, (fmi1Component c, fmi1Real x[], size_t nx), nx, x,
          ((Tank *)c)->x)
ONE_VALUE(GetDerivatives, (fmi1Component c, fmi1Real derivatives[], size_t nx), nx,
          derivatives, derivative(c))
ONE_VALUE(GetEventIndicators, (fmi1Component c, fmi1Real z[], size_t ni), ni, z,
          ((Tank *)c)->x - ((Tank *)c)->high)

STANDARD(GetNominalContinuousStates)
fmi1Status Tank1_fmiGetNominalContinuousStates(fmi1Component c, fmi1Real x_nominal[], size_t nx)
{
    if (nx != 1)
        return COMPLAIN((Tank *)c, "fmiGetNominalContinuousStates: 1 state, not %zu", nx);
    x_nominal[0] = 1.0;
    return fmi1OK;
}

STANDARD(GetStateValueReferences)
fmi1Status Tank1_fmiGetStateValueReferences(fmi1Component c, fmi1ValueReference vrx[], size_t nx)
{
    if (nx != 1)
        return COMPLAIN((Tank *)c, "fmiGetStateValueReferences: 1 state, not %zu", nx);
    vrx[0] = VR_X;
    return fmi1OK;
}

/* ---- variables ------------------------------------------------------------------------- */

STANDARD(GetReal)
fmi1Status Tank1_fmiGetReal(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                            fmi1Real value[])
{
    Tank *t = c;
    const double reals[] = {t->x, derivative(t), t->q_in, t->c, t->high, t->drain_to,
                            t->period, t->stage == CREATED ? t->x : t->sample};
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] > VR_SAMPLE)
            return COMPLAIN(t, "fmiGetReal: no Real has value reference %u", vr[i]);
        value[i] = reals[vr[i]];
    }
    return fmi1OK;
}

STANDARD(SetReal)
fmi1Status Tank1_fmiSetReal(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                            const fmi1Real value[])
{
    Tank *t = c;
    double *const targets[] = {&t->x, NULL, &t->q_in, &t->c, &t->high, &t->drain_to,
                               &t->period, NULL};
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] > VR_SAMPLE)
            return COMPLAIN(t, "fmiSetReal: no Real has value reference %u", vr[i]);
        if (!targets[vr[i]])
            return COMPLAIN(t, "fmiSetReal: %s is calculated and cannot be set", NAMES[vr[i]]);
        if (t->stage != CREATED && (vr[i] != VR_Q_IN || t->stage == DONE))
            return COMPLAIN(t, "fmiSetReal: %s cannot be set after fmi%s", NAMES[vr[i]],
                            t->stage == DONE ? "Terminate" : "Initialize");
        if (!isfinite(value[i]))
            return COMPLAIN(t, "fmiSetReal: %s must be finite (got %g)", NAMES[vr[i]], value[i]);
    }
    for (size_t i = 0; i < nvr; ++i)
        *targets[vr[i]] = value[i];
    return fmi1OK;
}

STANDARD(GetInteger)
fmi1Status Tank1_fmiGetInteger(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                               fmi1Integer value[])
{
    Tank *t = c;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] != VR_OVERFLOWS)
            return COMPLAIN(t, "fmiGetInteger: no Integer has value reference %u", vr[i]);
        value[i] = t->overflows;
    }
    return fmi1OK;
}

/* The sets and gets with nothing to set or get: any value reference is an error. */
#define NOTHING(Name, T, what)                                                               \
    STANDARD(Name)                                                                           \
    fmi1Status Tank1_fmi##Name(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,   \
                               T value[])                                                    \
    {                                                                                        \
        (void)value;                                                                         \
        return nvr == 0 ? fmi1OK : COMPLAIN((Tank *)c, "fmi" #Name ": " what " (value "      \
                                            "reference %u)", vr[0]);                         \
    }
NOTHING(SetInteger, const fmi1Integer, "overflows is an output, Tank1 has no other Integer")
NOTHING(SetBoolean, const fmi1Boolean, "Tank1 has no Booleans")
NOTHING(GetBoolean, fmi1Boolean, "Tank1 has no Booleans")
NOTHING(SetString, const fmi1String, "Tank1 has no Strings")
NOTHING(GetString, fmi1String, "Tank1 has no Strings")
