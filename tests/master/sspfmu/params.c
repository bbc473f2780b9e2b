/* A test FMU for the master's SSP tests (FMI 2.0 co-simulation, written by hand): a
 * parameter, a calculated parameter and a falling position.
 *
 * Real value references: 0 p (parameter, 1), 1 q = 3 p (calculatedParameter), 2 g
 * (parameter, 9.81), 3 u (input, 0), 4 y = g (t - t0) + u (output), 5 t (output: the
 * FMU's time). So y(t) = g t + u from t0 = 0: exact for any step.
 *
 * -DJUMP_TO_STOP: when fmi2SetupExperiment defines a stop time, the FMU starts in its
 * stop-time state (t = stop), as some OpenModelica 1.13 FMUs do: wrong numbers unless
 * the master passes no stop time.
 * -DSTOP_AT=T: the step past t = T returns fmi2Discard and sets fmi2Terminated (the
 * FMU ends the simulation, as the Reference FMU Stair does at t = 9); its last
 * successful time (fmi2GetRealStatus) is T.
 * The FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *C;
typedef int S;
typedef unsigned int VR;
enum { OK, WARNING, DISCARD, ERROR, FATAL };
typedef struct {
    void *logger, *allocate, *free, *step_finished, *environment;
} Callbacks;

enum { P, Q, G, U, Y, T, NREAL };
typedef struct {
    double r[NREAL];
    double t0;
    int terminated;
} Model;

#define FMU_HAS_BOOLEAN_STATUS
#define FMU_HAS_REAL_STATUS
#include "fmi2_common.h"

static void update(Model *m)
{
    m->r[Q] = 3.0 * m->r[P];
    m->r[Y] = m->r[G] * (m->r[T] - m->t0) + m->r[U];
}

static void defaults(Model *m)
{
    memset(m, 0, sizeof *m);
    m->r[P] = 1.0;
    m->r[G] = 9.81;
    update(m);
}

EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const Callbacks *cb, int visible, int logging)
{
    Model *m;
    (void)name; (void)res; (void)cb; (void)visible; (void)logging;
    if (type != 1 || guid == NULL || (m = calloc(1, sizeof *m)) == NULL)
        return NULL;
    defaults(m);
    return m;
}
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double start, int sd, double stop)
{
    Model *m = c;
    (void)td; (void)tol; (void)sd; (void)stop;
    m->t0 = m->r[T] = start;
#ifdef JUMP_TO_STOP
    if (sd)
        m->r[T] = stop;
#endif
    update(m);
    return OK;
}
EXPORT S fmi2EnterInitializationMode(C c) { update(c); return OK; }
EXPORT S fmi2ExitInitializationMode(C c) { update(c); return OK; }
EXPORT S fmi2Terminate(C c) { (void)c; return OK; }
EXPORT S fmi2Reset(C c) { defaults(c); return OK; }
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double value[])
{
    Model *m = c;
    update(m);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NREAL)
            return ERROR;
        value[i] = m->r[vr[i]];
    }
    return OK;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double value[])
{
    Model *m = c;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != P && vr[i] != G && vr[i] != U)
            return ERROR;
        m->r[vr[i]] = value[i];
    }
    update(m);
    return OK;
}
EXPORT S fmi2CancelStep(C c) { (void)c; return ERROR; }
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior)
{
    Model *m = c;
    (void)t; (void)no_prior;
#ifdef STOP_AT
    if (m->r[T] + h > STOP_AT + 1e-9) {
        m->terminated = 1;
        return DISCARD;
    }
#endif
    m->r[T] += h;
    update(m);
    return OK;
}
EXPORT S fmi2GetBooleanStatus(C c, int kind, int *value)
{
    if (kind != 3 /* fmi2Terminated */)
        return DISCARD;
    *value = ((Model *)c)->terminated;
    return OK;
}
EXPORT S fmi2GetRealStatus(C c, int kind, double *value)
{
    if (kind != 2 /* fmi2LastSuccessfulTime */)
        return DISCARD;
    *value = ((Model *)c)->r[T];
    return OK;
}
