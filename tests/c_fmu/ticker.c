/* A stranger's FMU for the compliance check tests: FMI 2.0 co-simulation, written by hand,
 * with no units and an Enumeration (as FMI 2.0 allows; cf. the Reference FMU Feedthrough).
 *
 * Value references: Real 0 x = k t (output), 3 k (parameter, 2); Integer 1 n, the steps
 * taken (output); Enumeration 2 parity, 1 even / 2 odd n (output, read with fmi2GetInteger).
 * With logging on, fmi2Instantiate logs "resources at <URI>" and each step "step <n> to
 * t = <t>" (fmi2OK, category logAll).
 *
 * Broken variants for the checks, one compile flag each:
 *   -DSHARED_STATE          every instance steps one global state (two instances interfere)
 *   -DLOG_WHEN_OFF          logs each step even with logging off
 *   -DFAIL_WITHOUT_LOGGING  fmi2Instantiate with loggingOn=false returns NULL
 *   -DABORT_AT_EXIT         a destructor raises SIGABRT (link with -Wl,-z,nodelete: at exit)
 *   -DSEGV_AT_UNLOAD        a destructor writes through a null pointer (at dlclose)
 *   -DNEEDS_HOME            fmi2ExitInitializationMode fails without $HOME (empty environment)
 *   -DREADS_OUTSIDE=PATH    fmi2ExitInitializationMode reads the file PATH (outside its folder)
 *   -DSTOP_AT=T             the step past t = T returns fmi2Discard and sets fmi2Terminated,
 *                           as the Reference FMU Stair does at t = 9 (not a defect)
 *   -DFATAL_AT=T            the step past t = T fails fatally (logged, fmi2Fatal): for the
 *                           master's tests of what follows an fmi2Fatal
 *   -DEND_AT=T              the step that reaches t = T (or passes it) ends at T: it takes that
 *                           step as far as T, then returns fmi2Discard and sets fmi2Terminated,
 *                           its fmi2LastSuccessfulTime T, as the Reference FMU Stair does at
 *                           t = 9 (its counter's tenth event; not a defect)
 *   -DNO_BOOLEAN_STATUS     fmi2GetBooleanStatus is not implemented: it logs "FMI function not
 *                           supported: fmi2GetBooleanStatus" (fmi2Error) and returns fmi2Error,
 *                           as an FMU that leaves it out may (with -DEND_AT or -DSTOP_AT:
 *                           a discard whose reason the master cannot ask)
 *   -DSTRAY_LOG             with -DNO_BOOLEAN_STATUS: that message is logged with a NULL
 *                           componentEnvironment, so that a host's default logger prints it
 *   -DBAD_STATUS=V          fmi2DoStep returns V from the third step on, a value that is no
 *                           fmi2Status (7, -1) and takes no step
 * Variants that hold a host to the capability flags their model description declares (each
 * fails or crashes on what its flags rule out; a host that keeps to the flags never sees it):
 *   -DONCE_PER_PROCESS      a second fmi2Instantiate in the process returns NULL (logged), as
 *                           canBeInstantiatedOnlyOncePerProcess="true" allows
 *   -DFIXED_STEP            fmi2DoStep with another step size than the first returns
 *                           fmi2Error, as canHandleVariableCommunicationStepSize="false" allows
 *   -DUNPROMISED            the FMU state, serialization, directional, input and output
 *                           derivative functions and fmi2CancelStep raise SIGSEGV (none of
 *                           them is declared: canGetAndSetFMUstate, canSerializeFMUstate,
 *                           providesDirectionalDerivative, canInterpolateInputs,
 *                           maxOutputDerivativeOrder and canRunAsynchronuously stay false)
 * The FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *C;
typedef int S;
typedef unsigned int VR;
enum { OK, WARNING, DISCARD, ERROR, FATAL };
typedef void (*Logger)(void *, const char *, S, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *allocate, *free, *step_finished, *environment;
} Callbacks;

typedef struct {
    double t, x, k;
    int n, terminated;
} State;

typedef struct {
    State own;
    Logger logger;
    void *environment;
    char name[64];
    int logging;
} Model;

#ifdef SHARED_STATE
static State shared;
#define STATE(m) (&shared)
#else
#define STATE(m) (&(m)->own)
#endif

#define LOG(m, status, category, ...) \
    ((m)->logger((m)->environment, (m)->name, status, category, __VA_ARGS__))

#if defined(ABORT_AT_EXIT)
__attribute__((destructor)) static void crash(void) { raise(SIGABRT); }
#elif defined(SEGV_AT_UNLOAD)
static int *volatile nowhere; /* NULL, unknown to the compiler */
__attribute__((destructor)) static void crash(void) { *nowhere = 1; }
#endif

static void defaults(State *s)
{
    memset(s, 0, sizeof *s);
    s->k = 2.0;
}

#define FMU_HAS_INTEGER
#define FMU_HAS_BOOLEAN_STATUS
#define FMU_HAS_REAL_STATUS
#ifdef UNPROMISED
#define FMU_HAS_FMU_STATE
#define FMU_HAS_SERIALIZATION
#define FMU_HAS_DERIVATIVES
#endif
#include "fmi2_common.h"

#ifdef UNPROMISED
static int *volatile unpromised; /* NULL, unknown to the compiler */
#define CRASHES(NAME, ...) \
    EXPORT S NAME(C c, __VA_ARGS__) { (void)c; *unpromised = 1; return ERROR; }
CRASHES(fmi2GetFMUstate, void **s)
CRASHES(fmi2SetFMUstate, void *s)
CRASHES(fmi2FreeFMUstate, void **s)
CRASHES(fmi2SerializedFMUstateSize, void *s, size_t *n)
CRASHES(fmi2SerializeFMUstate, void *s, char *b, size_t n)
CRASHES(fmi2DeSerializeFMUstate, const char *b, size_t n, void **s)
CRASHES(fmi2GetDirectionalDerivative, const VR *u, size_t nu, const VR *z, size_t nz,
        const double *dv, double *dz)
CRASHES(fmi2SetRealInputDerivatives, const VR *vr, size_t n, const int *o, const double *v)
CRASHES(fmi2GetRealOutputDerivatives, const VR *vr, size_t n, const int *o, double *v)
#endif
#ifdef ONCE_PER_PROCESS
static int instantiated; /* instances made in this process */
#endif
#ifdef FIXED_STEP
static double first_step; /* the step size of the process's first fmi2DoStep */
#endif

EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const Callbacks *cb, int visible, int logging)
{
    Model *m;
    (void)visible;
    if (type != 1 || strcmp(guid, "{3f9a6c1e-2b7d-4c8e-9f10-a1b2c3d4e5f6}") != 0 || !cb
        || !cb->logger)
        return NULL;
#ifdef FAIL_WITHOUT_LOGGING
    if (!logging) {
        cb->logger(cb->environment, name, ERROR, "logStatusError",
                   "this FMU needs loggingOn=true");
        return NULL;
    }
#endif
#ifdef ONCE_PER_PROCESS
    if (instantiated++) {
        cb->logger(cb->environment, name, ERROR, "logStatusError",
                   "canBeInstantiatedOnlyOncePerProcess: this process made an instance before");
        return NULL;
    }
#endif
    if ((m = calloc(1, sizeof *m)) == NULL)
        return NULL;
    m->logger = cb->logger;
    m->environment = cb->environment;
    m->logging = logging;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    defaults(STATE(m));
    if (logging)
        LOG(m, OK, "logAll", "resources at %s", res ? res : "(none)");
    return m;
}
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double start, int sd, double stop)
{
    (void)td; (void)tol; (void)sd; (void)stop;
    STATE((Model *)c)->t = start;
    return OK;
}
EXPORT S fmi2EnterInitializationMode(C c) { (void)c; return OK; }
EXPORT S fmi2ExitInitializationMode(C c)
{
#ifdef NEEDS_HOME
    if (getenv("HOME") == NULL) {
        LOG((Model *)c, ERROR, "logStatusError", "HOME is not set");
        return ERROR;
    }
#endif
#ifdef READS_OUTSIDE
    FILE *outside = fopen(READS_OUTSIDE, "r");
    if (outside)
        fclose(outside);
#endif
    (void)c;
    return OK;
}
EXPORT S fmi2Terminate(C c) { (void)c; return OK; }
EXPORT S fmi2Reset(C c) { defaults(STATE((Model *)c)); return OK; }
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double value[])
{
    State *s = STATE((Model *)c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 0 && vr[i] != 3)
            return ERROR;
        value[i] = vr[i] == 0 ? s->x : s->k;
    }
    return OK;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double value[])
{
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 3)
            return ERROR;
        STATE((Model *)c)->k = value[i];
    }
    return OK;
}
EXPORT S fmi2GetInteger(C c, const VR vr[], size_t n, int value[])
{
    State *s = STATE((Model *)c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 1 && vr[i] != 2)
            return ERROR;
        value[i] = vr[i] == 1 ? s->n : 1 + s->n % 2;
    }
    return OK;
}
EXPORT S fmi2SetInteger(C c, const VR vr[], size_t n, const int value[])
{
    (void)c; (void)vr; (void)value;
    return n == 0 ? OK : ERROR;
}
EXPORT S fmi2GetBooleanStatus(C c, int kind, int *value)
{
#ifdef NO_BOOLEAN_STATUS
    (void)kind; (void)value;
#ifdef STRAY_LOG
    ((Model *)c)->logger(NULL, ((Model *)c)->name, ERROR, "logStatusError",
                         "FMI function not supported: fmi2GetBooleanStatus");
#else
    LOG((Model *)c, ERROR, "logStatusError", "FMI function not supported: fmi2GetBooleanStatus");
#endif
    return ERROR;
#else
    if (kind != 3 /* fmi2Terminated */)
        return ERROR;
    *value = STATE((Model *)c)->terminated;
    return OK;
#endif
}
EXPORT S fmi2GetRealStatus(C c, int kind, double *value)
{
    if (kind != 2 /* fmi2LastSuccessfulTime */)
        return ERROR;
    *value = STATE((Model *)c)->t;
    return OK;
}
#ifdef UNPROMISED
EXPORT S fmi2CancelStep(C c) { (void)c; *unpromised = 1; return ERROR; }
#else
EXPORT S fmi2CancelStep(C c) { (void)c; return ERROR; }
#endif
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior)
{
    Model *m = (Model *)c;
    State *s = STATE(m);
    (void)no_prior;
#ifdef FIXED_STEP
    if (first_step == 0)
        first_step = h;
    if (h != first_step) {
        LOG(m, ERROR, "logStatusError", "canHandleVariableCommunicationStepSize=false: step "
            "size %g, not %g", h, first_step);
        return ERROR;
    }
#endif
#ifdef STOP_AT
    if (t + h > STOP_AT + 1e-9) {
        s->terminated = 1;
        return DISCARD;
    }
#endif
#ifdef END_AT
    if (t + h >= END_AT - 1e-9) {
        s->x += s->k * (END_AT - t);
        s->t = END_AT;
        s->n += 1;
        s->terminated = 1;
        LOG(m, DISCARD, "logStatusDiscard", "the ticker ends the simulation at t = %g", s->t);
        return DISCARD;
    }
#endif
#ifdef FATAL_AT
    if (t + h > FATAL_AT + 1e-9) {
        LOG(m, FATAL, "logStatusFatal", "the ticker fails fatally at t = %g", t + h);
        return FATAL;
    }
#endif
#ifdef BAD_STATUS
    if (s->n >= 2)
        return BAD_STATUS;
#endif
    s->t = t + h;
    s->x += s->k * h;
    s->n += 1;
#ifndef LOG_WHEN_OFF
    if (m->logging)
#endif
        LOG(m, OK, "logAll", "step %d to t = %g", s->n, s->t);
    return OK;
}
