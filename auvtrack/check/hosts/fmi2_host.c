/* fmi2_host: an FMI 2.0 co-simulation and Model Exchange host written in C, a process with
 * no Python in it. Used by `auvtrack check` (check "C host") and by the tests;
 * docs/compliance.md.
 *
 *   fmi2_host [--model-exchange] [--steps N] [--step-size H] [--instances K] [--threads]
 *             [--leave-alive] [--logging-off] [--real VR[,VR...]] FMU_DIR [FMU_DIR ...]
 *
 * FMU_DIR is an extracted FMU. The host reads modelIdentifier (of <CoSimulation>, or of
 * <ModelExchange> with --model-exchange) and guid from its modelDescription.xml, dlopens
 * FMU_DIR/binaries/linux64/<modelIdentifier>.so
 * (RTLD_NOW | RTLD_LOCAL) and creates K instances (default 1) named <modelIdentifier>_<k>,
 * k = 1..K, with the resource URI file://<absolute FMU_DIR>/resources, logging on unless
 * --logging-off. Each instance: fmi2SetupExperiment (t0 = 0, no tolerance, no stop time),
 * fmi2EnterInitializationMode, fmi2ExitInitializationMode, then N steps of H (defaults 10
 * and 0.1): with --threads each instance on its own thread, all at the same time; otherwise
 * all instances in turn, step by step, in one thread. Then, per instance, one line
 * "<instance> t=<time>" and, per --real VR, "<instance> vr<VR>=<value>" (17 significant
 * digits) on stdout. Unless --leave-alive: fmi2Terminate and fmi2FreeInstance of every
 * instance, dlclose of every library. main returns 0.
 *
 * --model-exchange: each instance, after initialization, runs the event iteration
 * (fmi2NewDiscreteStates until no new discrete states are needed) and enters
 * continuous-time mode; a step of H is forward Euler (x += dt x', fmi2SetTime,
 * fmi2SetContinuousStates), cut at a time event, then fmi2CompletedIntegratorStep; a time
 * event, a state event (an event indicator changed sign) or a step event enters event mode
 * for the event iteration. The number of states (the Unknowns of <Derivatives>) and of event
 * indicators (numberOfEventIndicators) come from modelDescription.xml. An instance whose FMU
 * asks to terminate takes no further step ("<instance> t=<time>" says where it stopped).
 *
 * A status other than fmi2OK or fmi2Warning prints "FAIL <instance> <function> status <n>"
 * (an event iteration that does not end: "FAIL <instance> <what>") and main returns 2 (a library that does not load: "FAIL <FMU_DIR> dlopen: <reason>");
 * usage errors and an unreadable modelDescription.xml return 64. Log messages go to stderr
 * as "[instance] status N category: message". The process always ends by returning from
 * main, so the exit handlers and library destructors run, as in any host.
 *
 * The few FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_common.h"

typedef void *Component;
typedef void *ComponentEnvironment;
typedef int Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending */
#define NO_STATUS INT_MIN /* a failure that is no call's status (an FMU may return any int) */
typedef int Boolean;
typedef unsigned int ValueReference;

typedef struct {
    void (*logger)(ComponentEnvironment, const char *, Status, const char *, const char *, ...);
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(ComponentEnvironment, Status);
    ComponentEnvironment environment;
} Callbacks;

typedef struct {
    Boolean new_discrete_states_needed, terminate_simulation, nominals_changed, values_changed,
        next_event_time_defined;
    double next_event_time;
} EventInfo;

typedef struct {
    void *lib;
    char identifier[256], guid[256], uri[3 * PATH_MAX + 16];
    size_t nx, nz; /* Model Exchange: continuous states, event indicators */
    Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *,
                             Boolean, Boolean);
    Status (*setup)(Component, Boolean, double, double, Boolean, double);
    Status (*enter_init)(Component);
    Status (*exit_init)(Component);
    Status (*do_step)(Component, double, double, Boolean);
    Status (*get_real)(Component, const ValueReference *, size_t, double *);
    Status (*terminate)(Component);
    void (*free_instance)(Component);
    /* Model Exchange */
    Status (*enter_event_mode)(Component);
    Status (*new_discrete_states)(Component, EventInfo *);
    Status (*enter_continuous_mode)(Component);
    Status (*completed_step)(Component, Boolean, Boolean *, Boolean *);
    Status (*set_time)(Component, double);
    Status (*set_states)(Component, const double *, size_t);
    Status (*get_states)(Component, double *, size_t);
    Status (*get_derivatives)(Component, double *, size_t);
    Status (*get_indicators)(Component, double *, size_t);
} Fmu;

typedef struct {
    Fmu *fmu;
    char name[300];
    Component c;
    double t;
    const char *failed; /* the function that failed, NULL if none */
    Status status;      /* its status, NO_STATUS when `failed` says what went wrong */
    /* Model Exchange: states, derivatives, event indicators now and before the step */
    double *x, *dx, *z, *prez, next_event;
    int terminated;
} Instance;

static long steps = 10;
static double step_size = 0.1;
static int model_exchange = 0;

static void log_message(ComponentEnvironment env, const char *instance, Status status,
                        const char *category, const char *message, ...)
{
    va_list args;
    (void)env;
    flockfile(stderr);
    fprintf(stderr, "[%s] status %d %s: ", instance ? instance : "?", status,
            category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
    funlockfile(stderr);
}

static const Callbacks callbacks = {log_message, calloc, free, NULL, NULL};

/* Records the first failing call of the instance; nonzero when the call failed. */
static int failed(Instance *in, const char *function, Status status)
{
    if (status == 0 || status == 1) /* OK, Warning; anything else fails, a value that is
                                        no status at all included */
        return 0;
    in->failed = function;
    in->status = status;
    return 1;
}

static int report(const Instance *in)
{
    if (in->status == NO_STATUS)
        printf("FAIL %s %s\n", in->name, in->failed);
    else
        printf("FAIL %s %s status %d\n", in->name, in->failed, in->status);
    return 2;
}

/* The number of <Unknown> elements of <Derivatives>: the continuous states. */
static size_t count_derivatives(const char *xml)
{
    const char *p = strstr(xml, "<Derivatives"), *end;
    size_t n = 0;
    if (p == NULL || (p = strchr(p, '>')) == NULL || p[-1] == '/'
        || (end = strstr(p, "</Derivatives")) == NULL)
        return 0;
    for (p = strstr(p, "<Unknown"); p != NULL && p < end; p = strstr(p + 1, "<Unknown"))
        ++n;
    return n;
}

/* 0, 64 (not an FMU folder) or 2 (the library or a function is missing). */
static int load(Fmu *fmu, const char *dir)
{
    char root[PATH_MAX], path[PATH_MAX + 600];
    char *xml, *element, number[32];
    int ok;
    if (realpath(dir, root) == NULL) {
        fprintf(stderr, "fmi2_host: %s: no such folder\n", dir);
        return 64;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", root);
    if ((xml = read_file(path)) == NULL) {
        fprintf(stderr, "fmi2_host: %s: cannot be read\n", path);
        return 64;
    }
    element = strstr(xml, model_exchange ? "<ModelExchange" : "<CoSimulation");
    ok = element != NULL && attribute(xml, element, "modelIdentifier", fmu->identifier,
                                      sizeof fmu->identifier)
         && attribute(xml, xml, "guid", fmu->guid, sizeof fmu->guid);
    if (ok && model_exchange) {
        fmu->nz = attribute(xml, xml, "numberOfEventIndicators", number, sizeof number)
                  ? strtoul(number, NULL, 10) : 0;
        fmu->nx = count_derivatives(xml);
    }
    free(xml);
    if (!ok) {
        fprintf(stderr, "fmi2_host: %s: no <%s modelIdentifier> or no guid\n", path,
                model_exchange ? "ModelExchange" : "CoSimulation");
        return 64;
    }
    /* file:// URI of <root>/resources, characters outside [A-Za-z0-9/._~-] percent-encoded */
    char *u = fmu->uri + sprintf(fmu->uri, "file://");
    for (const unsigned char *p = (const unsigned char *)root; *p; ++p) {
        int plain = (*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z')
                    || (*p >= '0' && *p <= '9') || strchr("/._~-", *p);
        u += plain ? sprintf(u, "%c", *p) : sprintf(u, "%%%02X", *p);
    }
    strcpy(u, "/resources");
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", root, fmu->identifier);
    if ((fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
        printf("FAIL %s dlopen: %s\n", dir, dlerror());
        return 2;
    }
    struct { const char *name; void **slot; int me; } functions[] = {
        /* me: 0 both interfaces, 1 Model Exchange only, -1 co-simulation only */
        {"fmi2Instantiate", (void **)&fmu->instantiate, 0},
        {"fmi2SetupExperiment", (void **)&fmu->setup, 0},
        {"fmi2EnterInitializationMode", (void **)&fmu->enter_init, 0},
        {"fmi2ExitInitializationMode", (void **)&fmu->exit_init, 0},
        {"fmi2DoStep", (void **)&fmu->do_step, -1},
        {"fmi2GetReal", (void **)&fmu->get_real, 0},
        {"fmi2Terminate", (void **)&fmu->terminate, 0},
        {"fmi2FreeInstance", (void **)&fmu->free_instance, 0},
        {"fmi2EnterEventMode", (void **)&fmu->enter_event_mode, 1},
        {"fmi2NewDiscreteStates", (void **)&fmu->new_discrete_states, 1},
        {"fmi2EnterContinuousTimeMode", (void **)&fmu->enter_continuous_mode, 1},
        {"fmi2CompletedIntegratorStep", (void **)&fmu->completed_step, 1},
        {"fmi2SetTime", (void **)&fmu->set_time, 1},
        {"fmi2SetContinuousStates", (void **)&fmu->set_states, 1},
        {"fmi2GetContinuousStates", (void **)&fmu->get_states, 1},
        {"fmi2GetDerivatives", (void **)&fmu->get_derivatives, 1},
        {"fmi2GetEventIndicators", (void **)&fmu->get_indicators, 1},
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

static int cs_step(Instance *in, long k)
{
    if (failed(in, "fmi2DoStep", in->fmu->do_step(in->c, in->t, step_size, 1)))
        return 1;
    in->t = (double)(k + 1) * step_size;
    return 0;
}

#define EVENT_ITERATIONS 100
#define EVENTS_PER_STEP 1000

/* Model Exchange: fmi2NewDiscreteStates until no new discrete states are needed (in event
 * mode), then continuous-time mode, the states and event indicators read again. */
static int me_event_iteration(Instance *in)
{
    const Fmu *f = in->fmu;
    EventInfo info;
    int n = 0;
    do {
        if (++n > EVENT_ITERATIONS) {
            in->failed = "event iteration: newDiscreteStatesNeeded stays true";
            in->status = NO_STATUS;
            return 1;
        }
        if (failed(in, "fmi2NewDiscreteStates", f->new_discrete_states(in->c, &info)))
            return 1;
        if (info.terminate_simulation) {
            in->terminated = 1;
            return 0;
        }
    } while (info.new_discrete_states_needed);
    in->next_event = info.next_event_time_defined ? info.next_event_time : -1.0;
    return failed(in, "fmi2EnterContinuousTimeMode", f->enter_continuous_mode(in->c))
           || failed(in, "fmi2GetContinuousStates", f->get_states(in->c, in->x, f->nx))
           || failed(in, "fmi2GetEventIndicators", f->get_indicators(in->c, in->z, f->nz));
}

/* Model Exchange: the step from t to (k + 1) H, forward Euler cut at time events. */
static int me_step(Instance *in, long k)
{
    const Fmu *f = in->fmu;
    double target = (double)(k + 1) * step_size, close = 1e-9 * step_size;
    for (int events = 0; !in->terminated && target - in->t > close;) {
        double goal = in->next_event >= 0.0 && in->next_event < target - close
                      ? in->next_event : target;
        Boolean enter = 0, stop = 0;
        int state_event = 0, time_event;
        if (goal < in->t) /* a time event in the past: handled now */
            goal = in->t;
        if (failed(in, "fmi2GetDerivatives", f->get_derivatives(in->c, in->dx, f->nx)))
            return 1;
        for (size_t i = 0; i < f->nx; ++i)
            in->x[i] += (goal - in->t) * in->dx[i];
        in->t = goal;
        memcpy(in->prez, in->z, f->nz * sizeof *in->z);
        if (failed(in, "fmi2SetTime", f->set_time(in->c, in->t))
            || failed(in, "fmi2SetContinuousStates", f->set_states(in->c, in->x, f->nx))
            || failed(in, "fmi2GetEventIndicators", f->get_indicators(in->c, in->z, f->nz))
            || failed(in, "fmi2CompletedIntegratorStep",
                      f->completed_step(in->c, 1, &enter, &stop)))
            return 1;
        if (stop) {
            in->terminated = 1;
            break;
        }
        for (size_t i = 0; i < f->nz; ++i)
            state_event |= (in->prez[i] < 0.0) != (in->z[i] < 0.0);
        time_event = in->next_event >= 0.0 && in->next_event - in->t <= close;
        if (!(state_event || time_event || enter))
            continue;
        if (++events > EVENTS_PER_STEP) {
            in->failed = "more than 1000 events in one step";
            in->status = NO_STATUS;
            return 1;
        }
        if (failed(in, "fmi2EnterEventMode", f->enter_event_mode(in->c))
            || me_event_iteration(in))
            return 1;
    }
    return 0;
}

/* Model Exchange, after initialization: the arrays, the first event iteration. */
static int me_start(Instance *in)
{
    size_t nx = in->fmu->nx + 1, nz = in->fmu->nz + 1;
    in->x = calloc(nx, sizeof *in->x);
    in->dx = calloc(nx, sizeof *in->dx);
    in->z = calloc(nz, sizeof *in->z);
    in->prez = calloc(nz, sizeof *in->prez);
    if (!in->x || !in->dx || !in->z || !in->prez) {
        in->failed = "out of memory";
        in->status = NO_STATUS;
        return 1;
    }
    return me_event_iteration(in);
}

static int do_step(Instance *in, long k)
{
    return model_exchange ? me_step(in, k) : cs_step(in, k);
}

static void *run_thread(void *arg)
{
    for (long k = 0; k < steps && !do_step(arg, k); ++k)
        ;
    return NULL;
}

static int usage(void)
{
    fprintf(stderr, "usage: fmi2_host [--model-exchange] [--steps N] [--step-size H] "
            "[--instances K] [--threads] [--leave-alive] [--logging-off] [--real VR[,VR...]] "
            "FMU_DIR [FMU_DIR ...]\n");
    return 64;
}

static int run(int argc, char **argv)
{
    int nfmus = 0, code = 0;
    Fmu *fmus;
    Instance *ins;
    Options o;
    int i = parse_options(argc, argv, 1, &o);
    if (i < 0)
        return usage();
    long count = o.count;
    int threads = o.threads, leave_alive = o.leave_alive, logging = o.logging, nvr = o.nvr;
    ValueReference *vr = o.vr;
    steps = o.steps, step_size = o.step_size, model_exchange = o.model_exchange;
    if (i == argc)
        return usage();
    nfmus = argc - i;
    fmus = calloc((size_t)nfmus, sizeof *fmus);
    ins = calloc((size_t)nfmus * (size_t)count, sizeof *ins);
    if (fmus == NULL || ins == NULL)
        return 64;
    for (int f = 0; f < nfmus; ++f)
        if ((code = load(&fmus[f], argv[i + f])) != 0)
            return code;
    size_t n = (size_t)nfmus * (size_t)count;
    for (size_t j = 0; j < n; ++j) {
        Instance *in = &ins[j];
        in->fmu = &fmus[j / (size_t)count];
        snprintf(in->name, sizeof in->name, "%s_%zu", in->fmu->identifier,
                 j % (size_t)count + 1);
        in->c = in->fmu->instantiate(in->name, !model_exchange /* 0 ME, 1 co-simulation */,
                                     in->fmu->guid,
                                     in->fmu->uri, &callbacks, 0, logging);
        if (in->c == NULL) {
            printf("FAIL %s fmi2Instantiate returned NULL\n", in->name);
            return 2;
        }
        if (failed(in, "fmi2SetupExperiment", in->fmu->setup(in->c, 0, 0.0, 0.0, 0, 0.0))
            || failed(in, "fmi2EnterInitializationMode", in->fmu->enter_init(in->c))
            || failed(in, "fmi2ExitInitializationMode", in->fmu->exit_init(in->c))
            || (model_exchange && me_start(in)))
            return report(in);
    }
    if (threads) {
        pthread_t *tid = calloc(n, sizeof *tid);
        if (tid == NULL)
            return 64;
        for (size_t j = 0; j < n; ++j)
            if (pthread_create(&tid[j], NULL, run_thread, &ins[j]) != 0) {
                printf("FAIL %s pthread_create\n", ins[j].name);
                return 2;
            }
        for (size_t j = 0; j < n; ++j)
            pthread_join(tid[j], NULL);
        free(tid);
        for (size_t j = 0; j < n; ++j)
            if (ins[j].failed)
                code = report(&ins[j]);
        if (code)
            return code;
    } else {
        for (long k = 0; k < steps; ++k)
            for (size_t j = 0; j < n; ++j)
                if (do_step(&ins[j], k))
                    return report(&ins[j]);
    }
    for (size_t j = 0; j < n; ++j) {
        Instance *in = &ins[j];
        printf("%s t=%.17g\n", in->name, in->t);
        for (int v = 0; v < nvr; ++v) {
            double value = 0.0;
            if (failed(in, "fmi2GetReal", in->fmu->get_real(in->c, &vr[v], 1, &value)))
                return report(in);
            printf("%s vr%u=%.17g\n", in->name, vr[v], value);
        }
    }
    fflush(stdout); /* the results are out even if the FMU crashes from here on */
    if (leave_alive)
        return 0;
    for (size_t j = 0; j < n; ++j) {
        if (failed(&ins[j], "fmi2Terminate", ins[j].fmu->terminate(ins[j].c)))
            return report(&ins[j]);
        ins[j].fmu->free_instance(ins[j].c);
        free(ins[j].x);
        free(ins[j].dx);
        free(ins[j].z);
        free(ins[j].prez);
    }
    for (int f = 0; f < nfmus; ++f)
        if (dlclose(fmus[f].lib) != 0) {
            printf("FAIL %s dlclose: %s\n", argv[i + f], dlerror());
            return 2;
        }
    free(ins);
    free(fmus);
    return 0;
}

int main(int argc, char **argv)
{
    int code = run(argc, argv);
    fflush(stdout);
    fflush(stderr);
    return code;
}
