/* A worker process's macro steps in C (master.workers.native; the Python loop they
 * replace is master.workers.remote's _Worker.step and serve).
 *
 * The worker steps one FMI 2.0 co-simulation FMU for the master through shared memory:
 * the master posts `go` with command STEP, the worker sets the input groups marked
 * pending, calls fmi2DoStep(t, h), gets every output group into its buffer, writes the
 * outcome into the control words and posts `done`. stepper_run does that for the step
 * the Python loop has just taken `go` for, then for every further STEP, until the master
 * posts anything else (a request: returns 1, its `go` taken) or the master's process is
 * gone (returns 0). The same FMI calls in the same order with the same values as the
 * Python loop; only the interpreter between them is gone (the paper's Estimator: ~10 us
 * per macro step, docs/performance.md).
 *
 * Waiting for `go` follows the Python loop's policy in time instead of tries: spin
 * (sem_trywait) for the current budget, then block (sem_timedwait) in slices of poll_s,
 * ending when the parent is gone; a wait that spinning caught keeps the whole budget, a
 * blocking wait that ended within soon_s doubles it, any other halves it.
 */
#include <semaphore.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>
#include <unistd.h>

#define EXPORT __attribute__((visibility("default")))

enum { STEP = 1 };                                  /* control[0]: the command */
enum { STAGE_SET = 1, STAGE_STEP = 2, STAGE_GET = 3 };  /* control[2]: the call made */
enum { WARNING = 1 };                               /* fmi2Warning: worse is a failure */

/* fmi2Set/GetReal/Integer/Boolean: (component, vrs, n, values) -> fmi2Status */
typedef int (*exchange_fn)(void *component, const unsigned int *vrs, size_t n, void *values);
/* fmi2DoStep: (component, t, h, noSetFMUStatePriorToCurrentPoint) -> fmi2Status */
typedef int (*do_step_fn)(void *component, double t, double h, int no_set_prior);

typedef struct {
    exchange_fn function;
    void *component;
    const unsigned int *vrs;
    size_t n;
    void *buffer;
} Group;

typedef struct {
    /* the shared memory's words (master.workers.remote's layout) */
    volatile double *time;      /* [2]: t, h of the posted step */
    volatile int32_t *control;  /* [4]: command, status, stage, group */
    volatile int8_t *pending;   /* [n_sets]: set group g has new values */
    volatile double *busy;      /* seconds spent in steps */
    sem_t *go, *done;
    /* the FMU */
    do_step_fn do_step;
    void *component;
    const Group *sets;
    int32_t n_sets;
    const Group *gets;
    int32_t n_gets;
    /* waiting */
    int32_t spin;               /* spin before blocking */
    int32_t parent;             /* the master's process id */
    double spin_s, soon_s, poll_s;
    double budget_s;            /* the current spin budget */
} Stepper;

static double clock_s(clockid_t clock)
{
    struct timespec t;
    clock_gettime(clock, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* 1 once `go` is taken, 0 when the master's process is gone */
static int await_go(Stepper *s)
{
    if (s->spin) {
        double began = clock_s(CLOCK_MONOTONIC);
        do {
            if (sem_trywait(s->go) == 0) {
                s->budget_s = s->spin_s;
                return 1;
            }
        } while (clock_s(CLOCK_MONOTONIC) - began < s->budget_s);
    }
    double began = clock_s(CLOCK_MONOTONIC);
    for (;;) {
        double deadline = clock_s(CLOCK_REALTIME) + s->poll_s;
        struct timespec until;
        until.tv_sec = (time_t)deadline;
        until.tv_nsec = (long)((deadline - (double)until.tv_sec) * 1e9);
        if (until.tv_nsec > 999999999L)
            until.tv_nsec = 999999999L;
        if (sem_timedwait(s->go, &until) == 0) {
            if (s->spin) {
                double budget = s->budget_s;
                s->budget_s = clock_s(CLOCK_MONOTONIC) - began < s->soon_s
                    ? (2 * budget + 2e-6 < s->spin_s ? 2 * budget + 2e-6 : s->spin_s)
                    : budget / 2;
            }
            return 1;
        }
        if (getppid() != s->parent)
            return 0;
    }
}

/* group g's set or get, noted first in the control words (for a worker that dies in it) */
static int call(volatile int32_t *control, int stage, int32_t g, const Group *group)
{
    control[2] = stage;
    control[3] = g;
    return group->function(group->component, group->vrs, group->n, group->buffer);
}

/* one macro step: the pending sets, fmi2DoStep, the gets; the outcome in the control words */
static void step(Stepper *s)
{
    volatile int32_t *control = s->control;
    int status = 0, stage = STAGE_SET, group = -1;
    for (int32_t g = 0; g < s->n_sets && status <= WARNING; ++g) {
        if (s->pending[g]) {
            s->pending[g] = 0;
            int st = call(control, STAGE_SET, g, &s->sets[g]);
            if (st > WARNING)
                status = st, group = g;
        }
    }
    if (status <= WARNING) {
        double t = s->time[0], h = s->time[1];
        stage = STAGE_STEP;
        group = 0;
        control[2] = stage;
        control[3] = group;
        status = s->do_step(s->component, t, h, 1);
        for (int32_t g = 0; g < s->n_gets && status <= WARNING; ++g) {
            int st = call(control, STAGE_GET, g, &s->gets[g]);
            if (st > WARNING)
                status = st, stage = STAGE_GET, group = g;
        }
    }
    control[1] = status;
    control[2] = stage;
    control[3] = group;
}

/* the posted step (its `go` taken), then every further STEP: 1 when the master posted
 * something else (its `go` taken), 0 when the master's process is gone */
EXPORT int32_t stepper_run(Stepper *s)
{
    for (;;) {
        double began = clock_s(CLOCK_MONOTONIC);
        step(s);
        *s->busy += clock_s(CLOCK_MONOTONIC) - began;
        sem_post(s->done);
        if (!await_go(s))
            return 0;
        if (s->control[0] != STEP)
            return 1;
    }
}

/* sizeof(Stepper) and sizeof(Group), for the Python side's check of its layout */
EXPORT int32_t stepper_sizes(int32_t which)
{
    return which == 0 ? (int32_t)sizeof(Stepper) : (int32_t)sizeof(Group);
}
