/* Someone else's Target, hand-written in C (FMI 2.0 co-simulation): a straight line at
 * constant speed, with the outputs of the target role (docs/interface.md):
 *   x = x0 + V cos(course) (t - t0), y = y0 + V sin(course) (t - t0)   [m]
 *   vx, vy [m/s], heading = course [rad], speed = V [m/s].
 * Value references: 0 x, 1 y, 2 vx, 3 vy, 4 heading, 5 speed (outputs),
 * 6 x0, 7 y0, 8 course, 9 ground_speed (parameters). Outputs are computed on every get,
 * so a master that reads them during initialization sees the start point.
 * The FMI 2.0 types are declared here (same ABI as the standard's headers). */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *C;
typedef int S;
typedef unsigned int VR;
enum { OK, WARNING, DISCARD, ERROR, FATAL };
#define NV 10
#define NOUT 6

typedef struct {
    double v[NV], t0, t;
} Model;

static void defaults(Model *m)
{
    static const double d[NV] = {0, 0, 0, 0, 0, 0, 300.0, 300.0, 0.0, 0.4363323129985824};
    memcpy(m->v, d, sizeof d);
    m->t0 = m->t = 0.0;
}

static void outputs(Model *m)
{
    double c = m->v[8], V = m->v[9], dt = m->t - m->t0;
    m->v[2] = V * cos(c);
    m->v[3] = V * sin(c);
    m->v[0] = m->v[6] + m->v[2] * dt;
    m->v[1] = m->v[7] + m->v[3] * dt;
    m->v[4] = c;
    m->v[5] = V;
}

#include "fmi2_common.h"
EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const void *cb, int visible, int logging)
{
    Model *m;
    (void)name; (void)res; (void)cb; (void)visible; (void)logging;
    if (type != 1 || strcmp(guid, "{3f2b8c1e-5a6d-4e7f-8b9c-0a1b2c3d4e5f}") != 0)
        return NULL;
    m = calloc(1, sizeof *m);
    if (m)
        defaults(m);
    return m;
}
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double start, int sd, double stop)
{
    (void)td; (void)tol; (void)sd; (void)stop;
    ((Model *)c)->t0 = ((Model *)c)->t = start;
    return OK;
}
EXPORT S fmi2EnterInitializationMode(C c) { (void)c; return OK; }
EXPORT S fmi2ExitInitializationMode(C c) { (void)c; return OK; }
EXPORT S fmi2Terminate(C c) { (void)c; return OK; }
EXPORT S fmi2Reset(C c) { defaults((Model *)c); return OK; }
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double value[])
{
    Model *m = (Model *)c;
    outputs(m);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NV)
            return ERROR;
        value[i] = m->v[vr[i]];
    }
    return OK;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double value[])
{
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] < NOUT || vr[i] >= NV || !isfinite(value[i]))
            return ERROR;
        ((Model *)c)->v[vr[i]] = value[i];
    }
    return OK;
}
EXPORT S fmi2CancelStep(C c) { (void)c; return ERROR; }
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior)
{
    (void)no_prior;
    if (!(h > 0))
        return ERROR;
    ((Model *)c)->t = t + h;
    return OK;
}
