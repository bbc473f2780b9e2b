/* fmi3_host: an FMI 3.0 co-simulation and Model Exchange host written in C, a process with
 * no Python in it. Used by `auvtrack check` (check "C host" of an FMI 3.0 FMU) and by the
 * tests; docs/compliance.md.
 *
 *   fmi3_host [--model-exchange] [--steps N] [--step-size H] [--logging-off]
 *             [--real VR[,VR...]] FMU_DIR
 *
 * FMU_DIR is an extracted FMU. The host reads modelIdentifier (of <CoSimulation>, or of
 * <ModelExchange> with --model-exchange) and instantiationToken from its
 * modelDescription.xml, dlopens FMU_DIR/binaries/x86_64-linux/<modelIdentifier>.so
 * (RTLD_NOW | RTLD_LOCAL) and creates one instance named <modelIdentifier>_1, resource path
 * <absolute FMU_DIR>/resources/, logging on unless --logging-off; co-simulation without
 * event mode and without early return. fmi3EnterInitializationMode (no tolerance, start
 * time 0, no stop time), fmi3ExitInitializationMode, then N steps of H (defaults 10 and
 * 0.1): fmi3DoStep, or with --model-exchange forward Euler as fmi2_host does (the event
 * iteration with fmi3UpdateDiscreteStates, fmi3EnterContinuousTimeMode; per step
 * fmi3GetContinuousStateDerivatives, x += dt x', fmi3SetTime, fmi3SetContinuousStates, cut
 * at a time event, fmi3GetEventIndicators, fmi3CompletedIntegratorStep; a time, state or
 * step event enters event mode for the event iteration), the numbers of states and event
 * indicators from fmi3GetNumberOfContinuousStates and fmi3GetNumberOfEventIndicators.
 * terminateSimulation ends the steps. Then "<instance> t=<time>" and, per --real VR (a
 * scalar Float64), "<instance> vr<VR>=<value>" (17 significant digits) on stdout;
 * fmi3Terminate, fmi3FreeInstance, dlclose; main returns 0.
 *
 * A status other than fmi3OK or fmi3Warning prints "FAIL <instance> <function> status <n>"
 * and main returns 2 (also "FAIL <instance> <function> returned NULL", "FAIL <FMU_DIR>
 * dlopen: <reason>", "FAIL <FMU_DIR> dlsym <function>: <reason>", and an event iteration
 * that does not end); usage errors and an unreadable modelDescription.xml return 64. Log
 * messages go to stderr as "[instance] status N category: message". The process ends by
 * returning from main, so exit handlers and library destructors run.
 *
 * The few FMI 3.0 types are declared here (the ABI of the standard's fmi3PlatformTypes.h:
 * fmi3Boolean is C99's bool).
 */
#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#include <limits.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_common.h"

typedef void *Instance3;
typedef int Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal */
#define NO_STATUS INT_MIN /* a failure that is no call's status (an FMU may return any int) */
typedef unsigned int ValueReference;
typedef void (*LogMessage)(void *env, Status status, const char *category, const char *message);

typedef struct {
    void *lib;
    char identifier[256], token[256], resources[PATH_MAX + 16];
    Instance3 (*instantiate_cs)(const char *, const char *, const char *, bool, bool, bool, bool,
                                const ValueReference *, size_t, void *, LogMessage, void *);
    Instance3 (*instantiate_me)(const char *, const char *, const char *, bool, bool, void *,
                                LogMessage);
    Status (*enter_init)(Instance3, bool, double, double, bool, double);
    Status (*exit_init)(Instance3);
    Status (*do_step)(Instance3, double, double, bool, bool *, bool *, bool *, double *);
    Status (*get_float64)(Instance3, const ValueReference *, size_t, double *, size_t);
    Status (*terminate)(Instance3);
    void (*free_instance)(Instance3);
    /* Model Exchange */
    Status (*enter_event_mode)(Instance3);
    Status (*update_discrete_states)(Instance3, bool *, bool *, bool *, bool *, bool *, double *);
    Status (*enter_continuous_mode)(Instance3);
    Status (*completed_step)(Instance3, bool, bool *, bool *);
    Status (*set_time)(Instance3, double);
    Status (*set_states)(Instance3, const double *, size_t);
    Status (*get_states)(Instance3, double *, size_t);
    Status (*get_derivatives)(Instance3, double *, size_t);
    Status (*get_indicators)(Instance3, double *, size_t);
    Status (*number_of_states)(Instance3, size_t *);
    Status (*number_of_indicators)(Instance3, size_t *);
} Fmu;

typedef struct {
    Fmu *fmu;
    char name[300];
    Instance3 c;
    double t;
    const char *failed; /* the function that failed, NULL if none */
    Status status;      /* its status, NO_STATUS when `failed` says what went wrong */
    size_t nx, nz;
    double *x, *dx, *z, *prez, next_event;
    bool terminated;
} Run;

static long steps = 10;
static double step_size = 0.1;
static int model_exchange = 0;

static void log_message(void *env, Status status, const char *category, const char *message)
{
    fprintf(stderr, "[%s] status %d %s: %s\n", env ? ((Run *)env)->name : "?", status,
            category ? category : "", message ? message : "");
}

static int failed(Run *in, const char *function, Status status)
{
    if (status == 0 || status == 1) /* OK, Warning; anything else fails, a value that is
                                        no status at all included */
        return 0;
    in->failed = function;
    in->status = status;
    return 1;
}

static int report(const Run *in)
{
    if (in->status == NO_STATUS)
        printf("FAIL %s %s\n", in->name, in->failed);
    else
        printf("FAIL %s %s status %d\n", in->name, in->failed, in->status);
    return 2;
}

/* 0, 64 (not an FMU folder) or 2 (the library or a function is missing). */
static int load(Fmu *fmu, const char *dir)
{
    char root[PATH_MAX], path[PATH_MAX + 600];
    char *xml, *element;
    int ok;
    if (realpath(dir, root) == NULL) {
        fprintf(stderr, "fmi3_host: %s: no such folder\n", dir);
        return 64;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", root);
    if ((xml = read_file(path)) == NULL) {
        fprintf(stderr, "fmi3_host: %s: cannot be read\n", path);
        return 64;
    }
    element = strstr(xml, model_exchange ? "<ModelExchange" : "<CoSimulation");
    ok = element != NULL && attribute(xml, element, "modelIdentifier", fmu->identifier,
                                      sizeof fmu->identifier)
         && attribute(xml, xml, "instantiationToken", fmu->token, sizeof fmu->token);
    free(xml);
    if (!ok) {
        fprintf(stderr, "fmi3_host: %s: no <%s modelIdentifier> or no instantiationToken\n",
                path, model_exchange ? "ModelExchange" : "CoSimulation");
        return 64;
    }
    snprintf(fmu->resources, sizeof fmu->resources, "%s/resources/", root);
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", root, fmu->identifier);
    if ((fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
        printf("FAIL %s dlopen: %s\n", dir, dlerror());
        return 2;
    }
    struct { const char *name; void **slot; int me; } functions[] = {
        /* me: 0 both interfaces, 1 Model Exchange only, -1 co-simulation only */
        {"fmi3InstantiateCoSimulation", (void **)&fmu->instantiate_cs, -1},
        {"fmi3InstantiateModelExchange", (void **)&fmu->instantiate_me, 1},
        {"fmi3EnterInitializationMode", (void **)&fmu->enter_init, 0},
        {"fmi3ExitInitializationMode", (void **)&fmu->exit_init, 0},
        {"fmi3DoStep", (void **)&fmu->do_step, -1},
        {"fmi3GetFloat64", (void **)&fmu->get_float64, 0},
        {"fmi3Terminate", (void **)&fmu->terminate, 0},
        {"fmi3FreeInstance", (void **)&fmu->free_instance, 0},
        {"fmi3EnterEventMode", (void **)&fmu->enter_event_mode, 1},
        {"fmi3UpdateDiscreteStates", (void **)&fmu->update_discrete_states, 1},
        {"fmi3EnterContinuousTimeMode", (void **)&fmu->enter_continuous_mode, 1},
        {"fmi3CompletedIntegratorStep", (void **)&fmu->completed_step, 1},
        {"fmi3SetTime", (void **)&fmu->set_time, 1},
        {"fmi3SetContinuousStates", (void **)&fmu->set_states, 1},
        {"fmi3GetContinuousStates", (void **)&fmu->get_states, 1},
        {"fmi3GetContinuousStateDerivatives", (void **)&fmu->get_derivatives, 1},
        {"fmi3GetEventIndicators", (void **)&fmu->get_indicators, 1},
        {"fmi3GetNumberOfContinuousStates", (void **)&fmu->number_of_states, 1},
        {"fmi3GetNumberOfEventIndicators", (void **)&fmu->number_of_indicators, 1},
    };
    for (size_t i = 0; i < sizeof functions / sizeof functions[0]; ++i) {
        if (functions[i].me == (model_exchange ? -1 : 1))
            continue;
        *functions[i].slot = dlsym(fmu->lib, functions[i].name);
        if (*functions[i].slot == NULL) {
            printf("FAIL %s dlsym %s: %s\n", dir, functions[i].name, dlerror());
            return 2;
        }
    }
    return 0;
}

static int cs_step(Run *in, long k)
{
    bool event = false, stop = false, early = false;
    double last = in->t;
    if (failed(in, "fmi3DoStep", in->fmu->do_step(in->c, in->t, step_size, true, &event,
                                                  &stop, &early, &last)))
        return 1;
    in->t = stop ? last : (double)(k + 1) * step_size;
    in->terminated = stop;
    return 0;
}

#define EVENT_ITERATIONS 100
#define EVENTS_PER_STEP 1000

/* fmi3UpdateDiscreteStates until no update is needed (in event mode), then continuous-time
 * mode, the states and event indicators read again. */
static int me_event_iteration(Run *in)
{
    const Fmu *f = in->fmu;
    bool needed, stop, nominals, values, defined;
    double next = 0.0;
    int n = 0;
    do {
        if (++n > EVENT_ITERATIONS) {
            in->failed = "event iteration: discreteStatesNeedUpdate stays true";
            in->status = NO_STATUS;
            return 1;
        }
        if (failed(in, "fmi3UpdateDiscreteStates",
                   f->update_discrete_states(in->c, &needed, &stop, &nominals, &values,
                                             &defined, &next)))
            return 1;
        if (stop) {
            in->terminated = true;
            return 0;
        }
    } while (needed);
    in->next_event = defined ? next : -1.0;
    return failed(in, "fmi3EnterContinuousTimeMode", f->enter_continuous_mode(in->c))
           || failed(in, "fmi3GetContinuousStates", f->get_states(in->c, in->x, in->nx))
           || failed(in, "fmi3GetEventIndicators", f->get_indicators(in->c, in->z, in->nz));
}

/* The step from t to (k + 1) H, forward Euler cut at time events. */
static int me_step(Run *in, long k)
{
    const Fmu *f = in->fmu;
    double target = (double)(k + 1) * step_size, close = 1e-9 * step_size;
    for (int events = 0; !in->terminated && target - in->t > close;) {
        double goal = in->next_event >= 0.0 && in->next_event < target - close
                      ? in->next_event : target;
        bool enter = false, stop = false;
        int state_event = 0, time_event;
        if (goal < in->t)
            goal = in->t;
        if (failed(in, "fmi3GetContinuousStateDerivatives",
                   f->get_derivatives(in->c, in->dx, in->nx)))
            return 1;
        for (size_t i = 0; i < in->nx; ++i)
            in->x[i] += (goal - in->t) * in->dx[i];
        in->t = goal;
        memcpy(in->prez, in->z, in->nz * sizeof *in->z);
        if (failed(in, "fmi3SetTime", f->set_time(in->c, in->t))
            || failed(in, "fmi3SetContinuousStates", f->set_states(in->c, in->x, in->nx))
            || failed(in, "fmi3GetEventIndicators", f->get_indicators(in->c, in->z, in->nz))
            || failed(in, "fmi3CompletedIntegratorStep",
                      f->completed_step(in->c, true, &enter, &stop)))
            return 1;
        if (stop) {
            in->terminated = true;
            break;
        }
        for (size_t i = 0; i < in->nz; ++i)
            state_event |= (in->prez[i] < 0.0) != (in->z[i] < 0.0);
        time_event = in->next_event >= 0.0 && in->next_event - in->t <= close;
        if (!(state_event || time_event || enter))
            continue;
        if (++events > EVENTS_PER_STEP) {
            in->failed = "more than 1000 events in one step";
            in->status = NO_STATUS;
            return 1;
        }
        if (failed(in, "fmi3EnterEventMode", f->enter_event_mode(in->c))
            || me_event_iteration(in))
            return 1;
    }
    return 0;
}

/* After initialization: the sizes, the arrays, the first event iteration. */
static int me_start(Run *in)
{
    if (failed(in, "fmi3GetNumberOfContinuousStates", in->fmu->number_of_states(in->c, &in->nx))
        || failed(in, "fmi3GetNumberOfEventIndicators",
                  in->fmu->number_of_indicators(in->c, &in->nz)))
        return 1;
    in->x = calloc(in->nx + 1, sizeof *in->x);
    in->dx = calloc(in->nx + 1, sizeof *in->dx);
    in->z = calloc(in->nz + 1, sizeof *in->z);
    in->prez = calloc(in->nz + 1, sizeof *in->prez);
    if (!in->x || !in->dx || !in->z || !in->prez) {
        in->failed = "out of memory";
        in->status = NO_STATUS;
        return 1;
    }
    return me_event_iteration(in);
}

static int usage(void)
{
    fprintf(stderr, "usage: fmi3_host [--model-exchange] [--steps N] [--step-size H] "
            "[--logging-off] [--real VR[,VR...]] FMU_DIR\n");
    return 64;
}

static int run(int argc, char **argv)
{
    int code;
    Fmu fmu = {0};
    Run in = {0};
    Options o;
    int i = parse_options(argc, argv, 0, &o);
    if (i < 0)
        return usage();
    int logging = o.logging, nvr = o.nvr;
    ValueReference *vr = o.vr;
    steps = o.steps, step_size = o.step_size, model_exchange = o.model_exchange;
    if (i + 1 != argc)
        return usage();
    if ((code = load(&fmu, argv[i])) != 0)
        return code;
    in.fmu = &fmu;
    snprintf(in.name, sizeof in.name, "%s_1", fmu.identifier);
    in.c = model_exchange
           ? fmu.instantiate_me(in.name, fmu.token, fmu.resources, false, logging, &in,
                                log_message)
           : fmu.instantiate_cs(in.name, fmu.token, fmu.resources, false, logging, false, false,
                                NULL, 0, &in, log_message, NULL);
    if (in.c == NULL) {
        printf("FAIL %s %s returned NULL\n", in.name, model_exchange
               ? "fmi3InstantiateModelExchange" : "fmi3InstantiateCoSimulation");
        return 2;
    }
    if (failed(&in, "fmi3EnterInitializationMode",
               fmu.enter_init(in.c, false, 0.0, 0.0, false, 0.0))
        || failed(&in, "fmi3ExitInitializationMode", fmu.exit_init(in.c))
        || (model_exchange && me_start(&in)))
        return report(&in);
    for (long k = 0; k < steps && !in.terminated; ++k)
        if (model_exchange ? me_step(&in, k) : cs_step(&in, k))
            return report(&in);
    printf("%s t=%.17g\n", in.name, in.t);
    for (int v = 0; v < nvr; ++v) {
        double value = 0.0;
        if (failed(&in, "fmi3GetFloat64", fmu.get_float64(in.c, &vr[v], 1, &value, 1)))
            return report(&in);
        printf("%s vr%u=%.17g\n", in.name, vr[v], value);
    }
    fflush(stdout); /* the results are out even if the FMU crashes from here on */
    if (failed(&in, "fmi3Terminate", fmu.terminate(in.c)))
        return report(&in);
    fmu.free_instance(in.c);
    free(in.x);
    free(in.dx);
    free(in.z);
    free(in.prez);
    if (dlclose(fmu.lib) != 0) {
        printf("FAIL %s dlclose: %s\n", argv[i], dlerror());
        return 2;
    }
    return 0;
}

int main(int argc, char **argv)
{
    int code = run(argc, argv);
    fflush(stdout);
    fflush(stderr);
    return code;
}
