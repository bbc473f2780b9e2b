/* A stranger's FMU for the compliance check tests: FMI 2.0 co-simulation, written by hand.
 *
 * The target circle of eq. (21): x = cx + R sin(w t), y = cy + R cos(w t) [m], and the
 * direction of motion `heading` -- in degrees. No FMU state, no inputs. Value references:
 * 0 x, 1 y, 2 heading (outputs), 3 cx, 4 cy, 5 R, 6 w (parameters).
 * Compiled with -DCRASH_IN_DO_STEP, fmi2DoStep dereferences a null pointer instead.
 * The FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *C;
typedef int S;
typedef unsigned int VR;
enum { OK, WARNING, DISCARD, ERROR, FATAL };
#define NV 7

typedef struct {
    double v[NV], t;
} Model;

static void defaults(Model *m)
{
    static const double d[NV] = {0, 0, 0, 300.0, 200.0, 100.0, 3.14159265358979323846 / 720.0};
    memcpy(m->v, d, sizeof d);
    m->t = 0.0;
}

static void outputs(Model *m)
{
    double th = m->v[6] * m->t, vx = m->v[5] * m->v[6] * cos(th), vy = -m->v[5] * m->v[6] * sin(th);
    m->v[0] = m->v[3] + m->v[5] * sin(th);
    m->v[1] = m->v[4] + m->v[5] * cos(th);
    m->v[2] = atan2(vy, vx) * 180.0 / 3.14159265358979323846;
}

#include "fmi2_common.h"
EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const void *cb, int visible, int logging)
{
    Model *m;
    (void)name; (void)res; (void)cb; (void)visible; (void)logging;
    if (type != 1 || strcmp(guid, "{7c3e1b2a-0c1d-4e5f-9a8b-1234567890ab}") != 0)
        return NULL;
    m = calloc(1, sizeof *m);
    if (m)
        defaults(m);
    return m;
}
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double start, int sd, double stop)
{
    (void)td; (void)tol; (void)sd; (void)stop;
    ((Model *)c)->t = start;
    return OK;
}
EXPORT S fmi2EnterInitializationMode(C c) { (void)c; return OK; }
EXPORT S fmi2ExitInitializationMode(C c) { outputs((Model *)c); return OK; }
EXPORT S fmi2Terminate(C c) { (void)c; return OK; }
EXPORT S fmi2Reset(C c) { defaults((Model *)c); return OK; }
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double value[])
{
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NV)
            return ERROR;
        value[i] = ((Model *)c)->v[vr[i]];
    }
    return OK;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double value[])
{
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] < 3 || vr[i] >= NV)
            return ERROR;
        ((Model *)c)->v[vr[i]] = value[i];
    }
    return OK;
}
EXPORT S fmi2CancelStep(C c) { (void)c; return ERROR; }
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior)
{
    Model *m = (Model *)c;
    (void)no_prior;
#ifdef CRASH_IN_DO_STEP
    m = *(Model *volatile *)0;
#endif
    m->t = t + h;
    outputs(m);
    return OK;
}
