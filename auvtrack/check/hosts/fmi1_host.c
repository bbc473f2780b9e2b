/* fmi1_host: an FMI 1.0 co-simulation and Model Exchange host written in C, a process with
 * no Python in it. Used by `auvtrack check` (check "C host" of an FMI 1.0 FMU) and by the
 * tests; docs/compliance.md.
 *
 *   fmi1_host [--model-exchange] [--steps N] [--step-size H] [--logging-off]
 *             [--real VR[,VR...]] FMU_DIR
 *
 * FMU_DIR is an extracted FMU. The host reads modelIdentifier and guid (and, for Model
 * Exchange, numberOfContinuousStates and numberOfEventIndicators) from its
 * modelDescription.xml, dlopens FMU_DIR/binaries/linux64/<modelIdentifier>.so
 * (RTLD_NOW | RTLD_LOCAL) and looks up its functions as FMI 1.0 names them,
 * <modelIdentifier>_fmi<Name>. One instance, <modelIdentifier>_1, logging on unless
 * --logging-off; callbacks: a logger, calloc, free, no stepFinished.
 *
 * Co-simulation (an FMU with <Implementation>): fmiInstantiateSlave (fmuLocation the file
 * URI of FMU_DIR, mimeType application/x-fmu-sharedlibrary, not visible, not interactive),
 * fmiInitializeSlave(0, no stop time), N steps of H (defaults 10 and 0.1) with fmiDoStep,
 * fmiTerminateSlave, fmiFreeSlaveInstance. Model Exchange (--model-exchange): fmiInstantiateModel,
 * fmiSetTime(0), fmiInitialize (no tolerance control), the event iteration (fmiEventUpdate
 * until iterationConverged), then steps of forward Euler as fmi2_host does (fmiGetDerivatives,
 * x += dt x', fmiSetTime, fmiSetContinuousStates, cut at a time event, fmiGetEventIndicators,
 * fmiCompletedIntegratorStep; a time event, a state event or callEventUpdate runs the event
 * iteration), fmiTerminate, fmiFreeModelInstance. terminateSimulation ends the steps.
 * No call sets zero values (FMI 1.0's fmiSetReal(c, NULL, 0, NULL) question: see
 * docs/compliance.md). Then "<instance> t=<time>" and, per --real VR, "<instance>
 * vr<VR>=<value>" (17 significant digits) on stdout; dlclose; main returns 0.
 *
 * A status other than fmiOK or fmiWarning prints "FAIL <instance> <function> status <n>"
 * and main returns 2 (also "FAIL <instance> <function> returned NULL", "FAIL <FMU_DIR>
 * dlopen: <reason>", "FAIL <FMU_DIR> dlsym <function>: <reason>"); usage errors and an
 * unreadable modelDescription.xml return 64. Log messages go to stderr as "[instance]
 * status N category: message", formatted with vfprintf. The process ends by returning from
 * main, so exit handlers and library destructors run.
 *
 * The few FMI 1.0 types are declared here (the ABI of the standard's header: fmiBoolean is
 * a char, the structs packed to 8).
 */
#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_common.h"

typedef void *Component;
typedef int Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal */
#define NO_STATUS INT_MIN /* a failure that is no call's status (an FMU may return any int) */
typedef char Boolean;
typedef unsigned int ValueReference;

#pragma pack(push, 8)
typedef struct {
    void (*logger)(Component, const char *, Status, const char *, const char *, ...);
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(Component, Status);
} Callbacks;

typedef struct {
    Boolean iteration_converged, state_value_references_changed, state_values_changed,
        terminate_simulation, upcoming_time_event;
    double next_event_time;
} EventInfo;
#pragma pack(pop)

typedef struct {
    void *lib;
    char identifier[256], guid[256], location[3 * PATH_MAX + 16];
    size_t nx, nz;
    Component (*instantiate_slave)(const char *, const char *, const char *, const char *,
                                   double, Boolean, Boolean, Callbacks, Boolean);
    Status (*initialize_slave)(Component, double, Boolean, double);
    Status (*do_step)(Component, double, double, Boolean);
    Status (*terminate_slave)(Component);
    void (*free_slave)(Component);
    Status (*get_real)(Component, const ValueReference *, size_t, double *);
    /* Model Exchange */
    Component (*instantiate_model)(const char *, const char *, Callbacks, Boolean);
    Status (*initialize)(Component, Boolean, double, EventInfo *);
    Status (*event_update)(Component, Boolean, EventInfo *);
    Status (*completed_step)(Component, Boolean *);
    Status (*set_time)(Component, double);
    Status (*set_states)(Component, const double *, size_t);
    Status (*get_states)(Component, double *, size_t);
    Status (*get_derivatives)(Component, double *, size_t);
    Status (*get_indicators)(Component, double *, size_t);
    Status (*terminate)(Component);
    void (*free_model)(Component);
} Fmu;

typedef struct {
    Fmu *fmu;
    char name[300];
    Component c;
    double t;
    const char *failed; /* the function that failed, NULL if none */
    Status status;      /* its status, NO_STATUS when `failed` says what went wrong */
    double *x, *dx, *z, *prez, next_event;
    int terminated;
} Run;

static long steps = 10;
static double step_size = 0.1;
static int model_exchange = 0;

static void log_message(Component c, const char *instance, Status status, const char *category,
                        const char *message, ...)
{
    va_list args;
    (void)c;
    fprintf(stderr, "[%s] status %d %s: ", instance ? instance : "?", status,
            category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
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

static size_t count_attribute(const char *xml, const char *name)
{
    char number[32];
    return attribute(xml, xml, name, number, sizeof number) ? strtoul(number, NULL, 10) : 0;
}

/* 0, 64 (not an FMU folder, or not of the interface asked for) or 2 (the library or a
 * function is missing). */
static int load(Fmu *fmu, const char *dir)
{
    char root[PATH_MAX], path[PATH_MAX + 600], name[400];
    char *xml;
    int ok, cosimulation;
    if (realpath(dir, root) == NULL) {
        fprintf(stderr, "fmi1_host: %s: no such folder\n", dir);
        return 64;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", root);
    if ((xml = read_file(path)) == NULL) {
        fprintf(stderr, "fmi1_host: %s: cannot be read\n", path);
        return 64;
    }
    cosimulation = strstr(xml, "<Implementation") != NULL;
    ok = attribute(xml, xml, "modelIdentifier", fmu->identifier, sizeof fmu->identifier)
         && attribute(xml, xml, "guid", fmu->guid, sizeof fmu->guid);
    fmu->nx = count_attribute(xml, "numberOfContinuousStates");
    fmu->nz = count_attribute(xml, "numberOfEventIndicators");
    free(xml);
    if (!ok || cosimulation == model_exchange) {
        fprintf(stderr, "fmi1_host: %s: no modelIdentifier or guid, or not %s\n", path,
                model_exchange ? "Model Exchange (--model-exchange)"
                               : "co-simulation (no <Implementation>)");
        return 64;
    }
    /* fmuLocation: file:// URI of <root>, characters outside [A-Za-z0-9/._~-] encoded */
    char *u = fmu->location + sprintf(fmu->location, "file://");
    for (const unsigned char *p = (const unsigned char *)root; *p; ++p) {
        int plain = (*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z')
                    || (*p >= '0' && *p <= '9') || strchr("/._~-", *p);
        u += plain ? sprintf(u, "%c", *p) : sprintf(u, "%%%02X", *p);
    }
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", root, fmu->identifier);
    if ((fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
        printf("FAIL %s dlopen: %s\n", dir, dlerror());
        return 2;
    }
    struct { const char *name; void **slot; int me; } functions[] = {
        /* me: 0 both interfaces, 1 Model Exchange only, -1 co-simulation only */
        {"InstantiateSlave", (void **)&fmu->instantiate_slave, -1},
        {"InitializeSlave", (void **)&fmu->initialize_slave, -1},
        {"DoStep", (void **)&fmu->do_step, -1},
        {"TerminateSlave", (void **)&fmu->terminate_slave, -1},
        {"FreeSlaveInstance", (void **)&fmu->free_slave, -1},
        {"GetReal", (void **)&fmu->get_real, 0},
        {"InstantiateModel", (void **)&fmu->instantiate_model, 1},
        {"Initialize", (void **)&fmu->initialize, 1},
        {"EventUpdate", (void **)&fmu->event_update, 1},
        {"CompletedIntegratorStep", (void **)&fmu->completed_step, 1},
        {"SetTime", (void **)&fmu->set_time, 1},
        {"SetContinuousStates", (void **)&fmu->set_states, 1},
        {"GetContinuousStates", (void **)&fmu->get_states, 1},
        {"GetDerivatives", (void **)&fmu->get_derivatives, 1},
        {"GetEventIndicators", (void **)&fmu->get_indicators, 1},
        {"Terminate", (void **)&fmu->terminate, 1},
        {"FreeModelInstance", (void **)&fmu->free_model, 1},
    };
    for (size_t i = 0; i < sizeof functions / sizeof functions[0]; ++i) {
        if (functions[i].me == (model_exchange ? -1 : 1))
            continue;
        snprintf(name, sizeof name, "%s_fmi%s", fmu->identifier, functions[i].name);
        *functions[i].slot = dlsym(fmu->lib, name);
        if (*functions[i].slot == NULL) {
            printf("FAIL %s dlsym %s: %s\n", dir, name, dlerror());
            return 2;
        }
    }
    return 0;
}

#define EVENT_ITERATIONS 100
#define EVENTS_PER_STEP 1000

/* fmiEventUpdate until the iteration converged (`info`: fmiInitialize's to start with); the
 * states and event indicators read again. */
static int me_event_iteration(Run *in, EventInfo info)
{
    const Fmu *f = in->fmu;
    for (int n = 0; !info.iteration_converged; ++n) {
        if (n == EVENT_ITERATIONS) {
            in->failed = "event iteration: iterationConverged stays false";
            in->status = NO_STATUS;
            return 1;
        }
        if (failed(in, "fmiEventUpdate", f->event_update(in->c, 0, &info)))
            return 1;
    }
    if (info.terminate_simulation) {
        in->terminated = 1;
        return 0;
    }
    in->next_event = info.upcoming_time_event ? info.next_event_time : -1.0;
    return failed(in, "fmiGetContinuousStates", f->get_states(in->c, in->x, f->nx))
           || failed(in, "fmiGetEventIndicators", f->get_indicators(in->c, in->z, f->nz));
}

/* The step from t to (k + 1) H, forward Euler cut at time events. */
static int me_step(Run *in, long k)
{
    const Fmu *f = in->fmu;
    double target = (double)(k + 1) * step_size, close = 1e-9 * step_size;
    for (int events = 0; !in->terminated && target - in->t > close;) {
        double goal = in->next_event >= 0.0 && in->next_event < target - close
                      ? in->next_event : target;
        Boolean update = 0;
        int state_event = 0, time_event;
        EventInfo start = {0};
        if (goal < in->t)
            goal = in->t;
        if (failed(in, "fmiGetDerivatives", f->get_derivatives(in->c, in->dx, f->nx)))
            return 1;
        for (size_t i = 0; i < f->nx; ++i)
            in->x[i] += (goal - in->t) * in->dx[i];
        in->t = goal;
        memcpy(in->prez, in->z, f->nz * sizeof *in->z);
        if (failed(in, "fmiSetTime", f->set_time(in->c, in->t))
            || failed(in, "fmiSetContinuousStates", f->set_states(in->c, in->x, f->nx))
            || failed(in, "fmiGetEventIndicators", f->get_indicators(in->c, in->z, f->nz))
            || failed(in, "fmiCompletedIntegratorStep", f->completed_step(in->c, &update)))
            return 1;
        for (size_t i = 0; i < f->nz; ++i)
            state_event |= (in->prez[i] < 0.0) != (in->z[i] < 0.0);
        time_event = in->next_event >= 0.0 && in->next_event - in->t <= close;
        if (!(state_event || time_event || update))
            continue;
        if (++events > EVENTS_PER_STEP) {
            in->failed = "more than 1000 events in one step";
            in->status = NO_STATUS;
            return 1;
        }
        if (me_event_iteration(in, start)) /* iterationConverged false: update at least once */
            return 1;
    }
    return 0;
}

static int me_start(Run *in)
{
    size_t nx = in->fmu->nx + 1, nz = in->fmu->nz + 1;
    EventInfo info = {0};
    in->x = calloc(nx, sizeof *in->x);
    in->dx = calloc(nx, sizeof *in->dx);
    in->z = calloc(nz, sizeof *in->z);
    in->prez = calloc(nz, sizeof *in->prez);
    if (!in->x || !in->dx || !in->z || !in->prez) {
        in->failed = "out of memory";
        in->status = NO_STATUS;
        return 1;
    }
    if (failed(in, "fmiSetTime", in->fmu->set_time(in->c, 0.0))
        || failed(in, "fmiInitialize", in->fmu->initialize(in->c, 0, 0.0, &info)))
        return 1;
    return me_event_iteration(in, info);
}

static int usage(void)
{
    fprintf(stderr, "usage: fmi1_host [--model-exchange] [--steps N] [--step-size H] "
            "[--logging-off] [--real VR[,VR...]] FMU_DIR\n");
    return 64;
}

static int run(int argc, char **argv)
{
    int code;
    Callbacks callbacks = {log_message, calloc, free, NULL};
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
           ? fmu.instantiate_model(in.name, fmu.guid, callbacks, (Boolean)logging)
           : fmu.instantiate_slave(in.name, fmu.guid, fmu.location,
                                   "application/x-fmu-sharedlibrary", 0.0, 0, 0, callbacks,
                                   (Boolean)logging);
    if (in.c == NULL) {
        printf("FAIL %s %s returned NULL\n", in.name,
               model_exchange ? "fmiInstantiateModel" : "fmiInstantiateSlave");
        return 2;
    }
    if (model_exchange ? me_start(&in)
                       : failed(&in, "fmiInitializeSlave",
                                fmu.initialize_slave(in.c, 0.0, 0, 0.0)))
        return report(&in);
    for (long k = 0; k < steps && !in.terminated; ++k) {
        if (model_exchange ? me_step(&in, k)
                           : failed(&in, "fmiDoStep", fmu.do_step(in.c, in.t, step_size, 1)))
            return report(&in);
        if (!model_exchange)
            in.t = (double)(k + 1) * step_size;
    }
    printf("%s t=%.17g\n", in.name, in.t);
    for (int v = 0; v < nvr; ++v) {
        double value = 0.0;
        if (failed(&in, "fmiGetReal", fmu.get_real(in.c, &vr[v], 1, &value)))
            return report(&in);
        printf("%s vr%u=%.17g\n", in.name, vr[v], value);
    }
    fflush(stdout); /* the results are out even if the FMU crashes from here on */
    if (model_exchange) {
        if (failed(&in, "fmiTerminate", fmu.terminate(in.c)))
            return report(&in);
        fmu.free_model(in.c);
    } else {
        if (failed(&in, "fmiTerminateSlave", fmu.terminate_slave(in.c)))
            return report(&in);
        fmu.free_slave(in.c);
    }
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
