/* One macro step of a serial Jacobi run in C (master.run.native_exchange; the Python it
 * replaces is master.run.execution's step_all, read and write).
 *
 * exchange_step makes the calls Execution makes, in its order and with its values:
 * fmi2DoStep(t, h) of every FMU in turn, then every get group into its buffer, then every
 * set group: each input is its source (an element of a get group's buffer), converted as
 * factor * value + offset where the link converts a Real, written into the group's buffer
 * and set. A call whose status is worse than fmi2Warning ends the step there; the caller
 * learns which call (stage, index) and its status, and reports it as the Python path does.
 * Compiled without contraction (-ffp-contract=off, master.native): factor * value + offset
 * is two IEEE operations, as in Python.
 */
#include <stddef.h>
#include <stdint.h>

#define EXPORT __attribute__((visibility("default")))

enum { WARNING = 1 };                                   /* fmi2Warning: worse is a failure */
enum { DONE = 0, FAILED_STEP = 1, FAILED_GET = 2, FAILED_SET = 3 };

/* fmi2Get/SetReal/Integer/Boolean: (component, vrs, n, values) -> fmi2Status */
typedef int (*exchange_fn)(void *component, const unsigned int *vrs, size_t n, void *values);
/* fmi2DoStep: (component, t, h, noSetFMUStatePriorToCurrentPoint) -> fmi2Status */
typedef int (*do_step_fn)(void *component, double t, double h, int no_set_prior);

typedef struct {
    do_step_fn do_step;
    void *component;
} Step;

typedef struct {
    exchange_fn function;
    void *component;
    const unsigned int *vrs;
    size_t n;
    void *buffer;               /* n doubles (real) or n ints (fmi2Integer, fmi2Boolean) */
    int32_t real;
    /* set groups only: per input its source in a get group's buffer, and for Reals
     * whether it converts (factor, offset) */
    const void *const *sources;
    const int8_t *converts;
    const double *factors;
    const double *offsets;
} Call;

typedef struct {
    const Step *steps;
    int32_t n_steps;
    const Call *gets;
    int32_t n_gets;
    const Call *sets;
    int32_t n_sets;
    int32_t failed;             /* out: index of the failed step, get or set group */
    int32_t status;             /* out: its fmi2Status */
} Exchange;

static void gather(const Call *set)
{
    if (set->real) {
        double *out = set->buffer;
        for (size_t j = 0; j < set->n; ++j) {
            double v = *(const double *)set->sources[j];
            out[j] = set->converts != NULL && set->converts[j]
                ? set->factors[j] * v + set->offsets[j] : v;
        }
    } else {
        int *out = set->buffer;
        for (size_t j = 0; j < set->n; ++j)
            out[j] = *(const int *)set->sources[j];
    }
}

static int32_t failed(Exchange *x, int32_t stage, int32_t index, int status)
{
    x->failed = index;
    x->status = status;
    return stage;
}

/* one macro step from t over h: DONE, or the stage that failed (x->failed, x->status) */
EXPORT int32_t exchange_step(Exchange *x, double t, double h)
{
    for (int32_t i = 0; i < x->n_steps; ++i) {
        int status = x->steps[i].do_step(x->steps[i].component, t, h, 1);
        if (status > WARNING)
            return failed(x, FAILED_STEP, i, status);
    }
    for (int32_t g = 0; g < x->n_gets; ++g) {
        const Call *get = &x->gets[g];
        int status = get->function(get->component, get->vrs, get->n, get->buffer);
        if (status > WARNING)
            return failed(x, FAILED_GET, g, status);
    }
    for (int32_t g = 0; g < x->n_sets; ++g) {
        const Call *set = &x->sets[g];
        gather(set);
        int status = set->function(set->component, set->vrs, set->n, set->buffer);
        if (status > WARNING)
            return failed(x, FAILED_SET, g, status);
    }
    return DONE;
}

/* sizeof(Exchange), sizeof(Call), sizeof(Step): for the Python side's check of its layout */
EXPORT int32_t exchange_sizes(int32_t which)
{
    return which == 0 ? (int32_t)sizeof(Exchange)
        : which == 1 ? (int32_t)sizeof(Call) : (int32_t)sizeof(Step);
}
