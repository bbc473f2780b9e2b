/* A minimal FMI 2.0 co-simulation host, to prove that an FMU's binary runs in a process that
 * is not Python, with no LD_PRELOAD and no environment variables.
 *
 *   fmi2_host BINARY.so RESOURCE_URI GUID STEPS STEP_SIZE VR [VR ...]
 *
 * dlopens BINARY.so, instantiates it as co-simulation (logging on), sets up the experiment at
 * t = 0, enters and exits initialization mode, takes STEPS steps of STEP_SIZE, then prints
 * "t=<time>" and one line "vr=<value>" per requested Real, with 17 significant digits;
 * terminates and frees the instance. Every FMI status other than fmi2OK ends the run with
 * exit status 2 and a line "FAIL <function> status <n>". Log messages go to stderr.
 *
 * The output is flushed and the process ends with _exit(0): pythonfmu 0.7.0's binaries can
 * abort a process in their unload-time finalizer (docs/known-issues.md).
 *
 * The few FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

typedef void *Component;
typedef void *ComponentEnvironment;
typedef int Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending */
typedef int Boolean;
typedef unsigned int ValueReference;

typedef struct {
    void (*logger)(ComponentEnvironment, const char *, Status, const char *, const char *, ...);
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(ComponentEnvironment, Status);
    ComponentEnvironment environment;
} Callbacks;

typedef Component (*InstantiateFn)(const char *, int, const char *, const char *,
                                   const Callbacks *, Boolean, Boolean);
typedef Status (*SetupExperimentFn)(Component, Boolean, double, double, Boolean, double);
typedef Status (*ComponentFn)(Component);
typedef Status (*DoStepFn)(Component, double, double, Boolean);
typedef Status (*GetRealFn)(Component, const ValueReference *, size_t, double *);
typedef void (*FreeInstanceFn)(Component);

static void log_message(ComponentEnvironment env, const char *instance, Status status,
                        const char *category, const char *message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] status %d %s: ", instance ? instance : "?", status,
            category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (f == NULL) {
        printf("FAIL dlsym %s: %s\n", name, dlerror());
        fflush(stdout);
        _exit(2);
    }
    return f;
}

static void check(const char *what, Status status)
{
    if (status != 0) {
        printf("FAIL %s status %d\n", what, status);
        fflush(stdout);
        _exit(2);
    }
}

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: %s BINARY.so RESOURCE_URI GUID STEPS STEP_SIZE VR...\n", argv[0]);
        return 64;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        printf("FAIL dlopen: %s\n", dlerror());
        fflush(stdout);
        _exit(2);
    }
    InstantiateFn instantiate = (InstantiateFn)symbol(lib, "fmi2Instantiate");
    SetupExperimentFn setup = (SetupExperimentFn)symbol(lib, "fmi2SetupExperiment");
    ComponentFn enter_init = (ComponentFn)symbol(lib, "fmi2EnterInitializationMode");
    ComponentFn exit_init = (ComponentFn)symbol(lib, "fmi2ExitInitializationMode");
    DoStepFn do_step = (DoStepFn)symbol(lib, "fmi2DoStep");
    GetRealFn get_real = (GetRealFn)symbol(lib, "fmi2GetReal");
    ComponentFn terminate = (ComponentFn)symbol(lib, "fmi2Terminate");
    FreeInstanceFn free_instance = (FreeInstanceFn)symbol(lib, "fmi2FreeInstance");

    Callbacks callbacks = {log_message, calloc, free, NULL, NULL};
    Component c = instantiate("host", 1 /* co-simulation */, argv[3], argv[2], &callbacks,
                              0, 1);
    if (c == NULL) {
        printf("FAIL fmi2Instantiate returned NULL\n");
        fflush(stdout);
        _exit(2);
    }
    long steps = strtol(argv[4], NULL, 10);
    double h = strtod(argv[5], NULL);
    check("fmi2SetupExperiment", setup(c, 0, 0.0, 0.0, 0, 0.0));
    check("fmi2EnterInitializationMode", enter_init(c));
    check("fmi2ExitInitializationMode", exit_init(c));
    double t = 0.0;
    for (long k = 0; k < steps; ++k) {
        check("fmi2DoStep", do_step(c, t, h, 1));
        t = (double)(k + 1) * h;
    }
    printf("t=%.17g\n", t);
    for (int i = 6; i < argc; ++i) {
        ValueReference vr = (ValueReference)strtoul(argv[i], NULL, 10);
        double value = 0.0;
        check("fmi2GetReal", get_real(c, &vr, 1, &value));
        printf("%u=%.17g\n", vr, value);
    }
    check("fmi2Terminate", terminate(c));
    free_instance(c);
    printf("done\n");
    fflush(stdout);
    fflush(stderr);
    _exit(0);
}
