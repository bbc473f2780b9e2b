/* A test FMU for FMI 1.0 co-simulation (stand-alone), written from the FMI 1.0 for
 * Co-Simulation standard; compiled by tests/fmu_kit.py (build_ramp1) against fmpy's copy of
 * the FMI 1.0 header (fmpy/c-code/fmi1Functions.h: the standard's types and, per function,
 * its <Name>TYPE; every function below is declared with that type, so a wrong signature
 * does not compile).
 *
 * The model: x' = k + u, x(tStart) = x0, integrated exactly over each step with the input u
 * held (so with a constant u, x(t) = x0 + (k + u) (t - tStart)); steps counts the steps
 * taken, positive is x > 0. FMI 1.0 names every function <modelIdentifier>_fmi<Name>.
 * Value references (one numbering for all types, as the model description lists them):
 *   Real 0 x (output), 1 u (input), 2 k, 3 x0 (parameters); Integer 4 steps (output);
 *   Boolean 5 positive (output).
 * Errors (fmiError, with a message to the logger): a wrong GUID (no instance), an unknown
 * value reference or one of another type, setting an output, a parameter after
 * fmiInitializeSlave, a non-finite Real, a step that does not start where the last ended.
 * -DX_START (with a model description giving x start="1" fixed="true", tests/fmu_kit.py
 * build_ramp1(variant="x_start")): x, an output with a start value, may be set before
 * fmiInitializeSlave, as FMI 1.0 allows for a variable with a start value: the value is x's
 * start, i.e. x0 (as Vico's BouncingBall SSP binds the ball's output h); after
 * fmiInitializeSlave setting x is an error.
 * Broken variants, for the tests of auvtrack check (each breaks the one rule a check tests):
 *   -DNAN_AFTER=T            x is NaN after t = T
 *   -DRESET_KEEPS_COUNT      fmiResetSlave leaves steps as it is
 *   -DSHARED_STATE           every instantiation returns the same one instance
 *   -DFAIL_WITHOUT_LOGGING   fmiInitializeSlave fails with loggingOn = false
 *   -DONCE_PER_PROCESS       a second fmiInstantiateSlave in the process returns NULL
 *                            (logged), as canBeInstantiatedOnlyOncePerProcess="true" allows
 *   -DFIXED_STEP             fmiDoStep with another step size than the first returns
 *                            fmiError (canHandleVariableCommunicationStepSize="false")
 *   -DABORT_AT_EXIT          a destructor raises SIGABRT (link with -Wl,-z,nodelete: at exit)
 */
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi1Functions.h"

#define ID Ramp1
#define GUID "{5b0f7a52-3c2e-4f0b-9d3e-1a2b3c4d5e01}"
#define PASTE(a, b) a##_##b
#define NAME(a, b) PASTE(a, b)
#define FN(name) NAME(ID, name)
#define EXPORT __attribute__((visibility("default")))
/* declare FN(name) with the standard's type, then define it */
#define DECLARE(name) EXPORT fmi1##name##TYPE FN(fmi##name);

enum { VR_X, VR_U, VR_K, VR_X0, VR_STEPS, VR_POSITIVE, NVR };

typedef struct {
    double x, u, k, x0, time;
    int steps, initialized;
    fmi1CallbackFunctions cb;
    char name[64];
    int logging;
} Model;

#ifdef ABORT_AT_EXIT
__attribute__((destructor)) static void crash(void) { raise(SIGABRT); }
#endif
#ifdef SHARED_STATE
static Model the_one;
#endif

static void fail(Model *m, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void fail(Model *m, const char *fmt, ...)
{
    char text[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (m->cb.logger)
        m->cb.logger(m, m->name, fmi1Error, "error", "%s", text);
}

static void defaults(Model *m)
{
    m->u = 0.0;
    m->k = 0.5;
    m->x0 = 1.0;
    m->x = m->x0;
    m->time = 0.0;
    m->steps = 0;
    m->initialized = 0;
}

DECLARE(GetTypesPlatform)
const char *FN(fmiGetTypesPlatform)(void) { return "standard32"; }
DECLARE(GetVersion)
const char *FN(fmiGetVersion)(void) { return "1.0"; }

DECLARE(InstantiateSlave)
fmi1Component FN(fmiInstantiateSlave)(fmi1String instanceName, fmi1String fmuGUID,
                                      fmi1String fmuLocation, fmi1String mimeType,
                                      fmi1Real timeout, fmi1Boolean visible,
                                      fmi1Boolean interactive, fmi1CallbackFunctions functions,
                                      fmi1Boolean loggingOn)
{
    Model *m;
    (void)fmuLocation; (void)mimeType; (void)timeout; (void)visible; (void)interactive;
    (void)loggingOn;
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        if (functions.logger)
            functions.logger(NULL, instanceName, fmi1Error, "error",
                             "wrong GUID %s (this FMU is " GUID ")", fmuGUID ? fmuGUID : "(null)");
        return NULL;
    }
#ifdef ONCE_PER_PROCESS
    static int instantiated; /* instances made in this process */
    if (instantiated++) {
        if (functions.logger)
            functions.logger(NULL, instanceName, fmi1Error, "error",
                             "canBeInstantiatedOnlyOncePerProcess: this process made an "
                             "instance before");
        return NULL;
    }
#endif
#ifdef SHARED_STATE
    m = &the_one;
#else
    m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
#endif
    m->cb = functions;
    m->logging = loggingOn;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    defaults(m);
    return m;
}

DECLARE(FreeSlaveInstance)
void FN(fmiFreeSlaveInstance)(fmi1Component c)
{
#ifndef SHARED_STATE
    free(c);
#else
    (void)c;
#endif
}

DECLARE(SetDebugLogging)
fmi1Status FN(fmiSetDebugLogging)(fmi1Component c, fmi1Boolean loggingOn)
{
    (void)c; (void)loggingOn;
    return fmi1OK;
}

DECLARE(InitializeSlave)
fmi1Status FN(fmiInitializeSlave)(fmi1Component c, fmi1Real tStart, fmi1Boolean stopTimeDefined,
                                  fmi1Real tStop)
{
    Model *m = c;
    (void)stopTimeDefined; (void)tStop;
    if (m->initialized) {
        fail(m, "fmiInitializeSlave: already initialized (fmiResetSlave first)");
        return fmi1Error;
    }
#ifdef FAIL_WITHOUT_LOGGING
    if (!m->logging) {
        fail(m, "fmiInitializeSlave: this FMU needs loggingOn=true");
        return fmi1Error;
    }
#endif
    m->time = tStart;
    m->x = m->x0;
    m->initialized = 1;
    return fmi1OK;
}

DECLARE(TerminateSlave)
fmi1Status FN(fmiTerminateSlave)(fmi1Component c) { (void)c; return fmi1OK; }

DECLARE(ResetSlave)
fmi1Status FN(fmiResetSlave)(fmi1Component c)
{
    Model *m = c;
    int steps = m->steps;
    defaults(m);
#ifdef RESET_KEEPS_COUNT
    m->steps = steps;
#endif
    (void)steps;
    return fmi1OK;
}

static int known(Model *m, const char *function, fmi1ValueReference vr, int first, int last)
{
    if ((int)vr < first || (int)vr > last) {
        fail(m, "%s: no variable of this type has value reference %u", function, vr);
        return 0;
    }
    return 1;
}

/* A get of the variables FIRST..LAST of one type; VALUE is that of vr[i]. */
#define GETTER(NAME, T, FIRST, LAST, VALUE)                                                  \
    DECLARE(NAME)                                                                            \
    fmi1Status FN(fmi##NAME)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,     \
                             T value[])                                                      \
    {                                                                                        \
        Model *m = c;                                                                        \
        for (size_t i = 0; i < nvr; ++i) {                                                   \
            if (!known(m, "fmi" #NAME, vr[i], FIRST, LAST))                                  \
                return fmi1Error;                                                            \
            value[i] = (VALUE);                                                              \
        }                                                                                    \
        return fmi1OK;                                                                       \
    }
GETTER(GetReal, fmi1Real, VR_X, VR_X0,
       vr[i] == VR_X ? m->x : vr[i] == VR_U ? m->u : vr[i] == VR_K ? m->k : m->x0)
GETTER(GetInteger, fmi1Integer, VR_STEPS, VR_STEPS, m->steps)
GETTER(GetBoolean, fmi1Boolean, VR_POSITIVE, VR_POSITIVE, m->x > 0.0 ? fmi1True : fmi1False)

DECLARE(SetReal)
fmi1Status FN(fmiSetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                          const fmi1Real value[])
{
    Model *m = c;
    for (size_t i = 0; i < nvr; ++i) {
        if (!known(m, "fmiSetReal", vr[i], VR_X, VR_X0))
            return fmi1Error;
        if (vr[i] == VR_X) {
#ifdef X_START
            if (m->initialized) {
                fail(m, "fmiSetReal: x can be set only before fmiInitializeSlave (its start)");
                return fmi1Error;
            }
#else
            fail(m, "fmiSetReal: x is an output and cannot be set");
            return fmi1Error;
#endif
        }
        if (vr[i] != VR_U && m->initialized) {
            fail(m, "fmiSetReal: parameter %s cannot be set after fmiInitializeSlave",
                 vr[i] == VR_K ? "k" : "x0");
            return fmi1Error;
        }
        if (!isfinite(value[i])) {
            fail(m, "fmiSetReal: value reference %u must be finite (got %g)", vr[i], value[i]);
            return fmi1Error;
        }
    }
    for (size_t i = 0; i < nvr; ++i)
        *(vr[i] == VR_U ? &m->u : vr[i] == VR_K ? &m->k : &m->x0) = value[i];  /* x: x0 */
    return fmi1OK;
}

/* The sets this FMU has no variable for, and the String gets: any reference is an error. */
#define NO_VARIABLES(NAME, T, WHAT)                                                          \
    DECLARE(NAME)                                                                            \
    fmi1Status FN(fmi##NAME)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,     \
                             T value[])                                                      \
    {                                                                                        \
        (void)value;                                                                         \
        if (nvr > 0) {                                                                       \
            fail(c, "fmi" #NAME ": value reference %u is not " WHAT, vr[0]);                 \
            return fmi1Error;                                                                \
        }                                                                                    \
        return fmi1OK;                                                                       \
    }
NO_VARIABLES(SetInteger, const fmi1Integer, "a settable Integer")
NO_VARIABLES(SetBoolean, const fmi1Boolean, "a settable Boolean")
NO_VARIABLES(GetString, fmi1String, "a String (this FMU has none)")
NO_VARIABLES(SetString, const fmi1String, "a String (this FMU has none)")

DECLARE(DoStep)
fmi1Status FN(fmiDoStep)(fmi1Component c, fmi1Real currentCommunicationPoint,
                         fmi1Real communicationStepSize, fmi1Boolean newStep)
{
    Model *m = c;
    double t = currentCommunicationPoint, h = communicationStepSize;
    (void)newStep;
    if (!m->initialized) {
        fail(m, "fmiDoStep: call fmiInitializeSlave first");
        return fmi1Error;
    }
    if (!(h > 0.0) || !isfinite(h) || fabs(t - m->time) > 1e-9 * fmax(1.0, fabs(m->time))) {
        fail(m, "fmiDoStep(%.17g, %.17g): the step must start at %.17g and have a finite "
             "size > 0", t, h, m->time);
        return fmi1Error;
    }
#ifdef FIXED_STEP
    static double first_step; /* the step size of the process's first fmiDoStep */
    if (first_step == 0)
        first_step = h;
    if (h != first_step) {
        fail(m, "canHandleVariableCommunicationStepSize=false: step size %g, not %g", h,
             first_step);
        return fmi1Error;
    }
#endif
    m->x += (m->k + m->u) * h;
    m->time = t + h;
    m->steps += 1;
#ifdef NAN_AFTER
    if (m->time > NAN_AFTER)
        m->x = NAN;
#endif
    return fmi1OK;
}

DECLARE(CancelStep)
fmi1Status FN(fmiCancelStep)(fmi1Component c)
{
    fail(c, "fmiCancelStep: steps are not asynchronous (canRunAsynchronuously=false)");
    return fmi1Error;
}

DECLARE(SetRealInputDerivatives)
fmi1Status FN(fmiSetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                          size_t nvr, const fmi1Integer order[],
                                          const fmi1Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    fail(c, "fmiSetRealInputDerivatives: not supported (canInterpolateInputs=false)");
    return fmi1Error;
}

DECLARE(GetRealOutputDerivatives)
fmi1Status FN(fmiGetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[],
                                           size_t nvr, const fmi1Integer order[],
                                           fmi1Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    fail(c, "fmiGetRealOutputDerivatives: not supported (maxOutputDerivativeOrder=0)");
    return fmi1Error;
}

DECLARE(GetRealStatus)
fmi1Status FN(fmiGetRealStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Real *value)
{
    Model *m = c;
    if (s != fmi1LastSuccessfulTime) {
        fail(m, "fmiGetRealStatus: only fmiLastSuccessfulTime is a Real status");
        return fmi1Discard;
    }
    *value = m->time;
    return fmi1OK;
}

/* The statuses there are none of: fmiDiscard, as for a status that is not available. */
#define NO_STATUS(NAME, T, WHY)                                                              \
    DECLARE(NAME)                                                                            \
    fmi1Status FN(fmi##NAME)(fmi1Component c, const fmi1StatusKind s, T *value)              \
    {                                                                                        \
        (void)s; (void)value;                                                                \
        fail(c, "fmi" #NAME ": " WHY);                                                       \
        return fmi1Discard;                                                                  \
    }
NO_STATUS(GetStatus, fmi1Status, "no step is pending (steps are not asynchronous)")
NO_STATUS(GetIntegerStatus, fmi1Integer, "there is no Integer status")
NO_STATUS(GetBooleanStatus, fmi1Boolean, "there is no Boolean status")
NO_STATUS(GetStringStatus, fmi1String, "no step is pending")
