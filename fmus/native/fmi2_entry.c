/* binaries/linux64/<model>.so: the FMI 2.0 co-simulation functions a host calls.
 *
 * This library uses no Python symbols, so any host loads it (dlopen, RTLD_LOCAL or not, any
 * working directory, any environment). The first fmi2Instantiate in the process
 * (pthread_once) prepares the Python runtime, and every fmi2* function then calls the same
 * function of auvtrack_python.so (fmi2_python.c), which runs the FMU's pythonfmu slave:
 *
 * 1. reads the Python to use: resources/auvtrack_python.cfg (the build's), each key replaced
 *    by the file that AUVTRACK_FMU_PYTHON names, if set; a value "@fmu/..." is relative to
 *    the unzipped FMU's folder (a self-contained FMU carries its Python there, and states
 *    the oldest glibc it needs, checked here);
 * 2. if the process already runs Python (a Python host: Py_GetVersion is in the global
 *    scope), uses that one when its major.minor is the one this binary was compiled for
 *    (AUVTRACK_PY_VERSION), else refuses, naming both; otherwise loads the configured
 *    libpython with RTLD_GLOBAL, so that the extension modules the FMU imports (numpy)
 *    find Python's symbols (first the bundled GCC runtime, "preload", when the process has
 *    none);
 * 3. loads auvtrack_python.so beside this file and starts it (it initialises the
 *    interpreter, or joins the host's, and adds the configured site-packages).
 *
 * Where the host runs a Python this binary cannot join (step 2: another major.minor), or
 * one it joined finds a clash in step 3 (another runtime of ours, other versions of the
 * packages the FMU imports), every instance runs in a worker process instead
 * (fmi2_worker_client.c); AUVTRACK_FMU_ISOLATE forces either way (isolation(): "worker" or
 * "process" always, "never" refuses, naming the clash, unset or "auto" only on a clash).
 *
 * Nothing is ever unloaded: this library, libpython and the runtime are pinned
 * (RTLD_NODELETE), because Python keeps pointers into them (a host's dlclose is then
 * harmless), and the interpreter is never finalised, so process exit runs no code of ours.
 * A failure in any step makes every fmi2Instantiate return NULL after logging one fmi2Error
 * that says what is missing and how to point the FMU at another Python.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <link.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_binary.h"
#include "fmi2_worker.h"

#ifndef AUVTRACK_PY_VERSION
#error "compile with -DAUVTRACK_PY_VERSION=\"3.x\" (the Python.h the runtime is compiled with)"
#endif
#define CONFIG_FILE "auvtrack_python.cfg"
#define CONFIG_ENV "AUVTRACK_FMU_PYTHON"
#define HINT "; set " CONFIG_ENV " to a file like resources/" CONFIG_FILE " describing a " \
             "Python " AUVTRACK_PY_VERSION " (python -m fmus.python_config writes one), " \
             "or rebuild the FMU on this machine"

#define EXPORT __attribute__((visibility("default")))

static const AuvtrackRuntime *runtime;
static AuvtrackConfig config;
static char load_error[2 * PATH_MAX + 512];
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

/* ---- the configuration ------------------------------------------------------------------ */

static void copy(char *dest, size_t size, const char *value)
{
    snprintf(dest, size, "%s", value);
}

/* A path value: "@fmu/REST" is REST in the unzipped FMU (config.fmu_root). */
static void copy_path(char *dest, size_t size, const char *value)
{
    if (strncmp(value, "@fmu/", 5) == 0) {
        if (snprintf(dest, size, "%s/%s", config.fmu_root, value + 5) >= (int)size)
            dest[0] = '\0';  /* too long: reported as missing */
        config.self_contained = 1;
    } else
        copy(dest, size, value);
}

/* Append VALUE to a repeated key's list (emptied at the key's first line in a file). */
static void repeated(char list[][PATH_MAX], int *n, int *seen, const char *value)
{
    if (!(*seen)++)
        *n = 0;
    if (*n < AUVTRACK_MAX_PATHS)
        copy_path(list[(*n)++], PATH_MAX, value);
}

/* Read KEY=VALUE lines of FILE into CONFIG ('#' comments); a key present in the file
 * replaces the configured one (the "path" lines all paths, likewise "site"). 0 done, -1
 * unreadable. */
static int read_config(const char *file, AuvtrackConfig *cfg)
{
    char line[PATH_MAX + 64];
    int paths_seen = 0, site_seen = 0, preload_seen = 0, package_seen = 0;
    FILE *f = fopen(file, "r");
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f)) {
        char *eq, *value, *end;
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0] == '#' || !(eq = strchr(line, '=')))
            continue;
        *eq = '\0';
        value = eq + 1;
        for (end = eq; end > line && (end[-1] == ' ' || end[-1] == '\t'); --end)
            end[-1] = '\0';
        while (*value == ' ' || *value == '\t')
            ++value;
        if (strcmp(line, "version") == 0)
            copy(cfg->version, sizeof cfg->version, value);
        else if (strcmp(line, "libpython") == 0)
            copy_path(cfg->libpython, sizeof cfg->libpython, value);
        else if (strcmp(line, "home") == 0)
            copy_path(cfg->home, sizeof cfg->home, value);
        else if (strcmp(line, "executable") == 0)
            copy_path(cfg->executable, sizeof cfg->executable, value);
        else if (strcmp(line, "runtime") == 0)
            copy(cfg->runtime, sizeof cfg->runtime, value);
        else if (strcmp(line, "glibc") == 0)
            copy(cfg->glibc, sizeof cfg->glibc, value);
        else if (strcmp(line, "guid") == 0)
            copy(cfg->guid, sizeof cfg->guid, value);
        else if (strcmp(line, "path") == 0)
            repeated(cfg->path, &cfg->n_paths, &paths_seen, value);
        else if (strcmp(line, "site") == 0)
            repeated(cfg->site, &cfg->n_site, &site_seen, value);
        else if (strcmp(line, "preload") == 0)
            repeated(cfg->preload, &cfg->n_preload, &preload_seen, value);
        else if (strcmp(line, "package") == 0)
            repeated(cfg->package, &cfg->n_package, &package_seen, value);
    }
    fclose(f);
    return 0;
}

/* ---- loading ---------------------------------------------------------------------------- */

#define ISOLATE_ENV "AUVTRACK_FMU_ISOLATE"
enum { ISOLATE_AUTO, ISOLATE_WORKER, ISOLATE_NEVER };

static int fail(const char *format, const char *a, const char *b)
{
    snprintf(load_error, sizeof load_error, format, a, b);
    return -1;
}

/* dl_iterate_phdr callback: a library of this file name (a SONAME) is in the process.
 * (dlopen(name, RTLD_NOLOAD) would open the system's file of that name to compare.) */
static int named_loaded(struct dl_phdr_info *info, size_t size, void *name)
{
    const char *slash = info->dlpi_name ? strrchr(info->dlpi_name, '/') : NULL;
    (void)size;
    return slash && strcmp(slash + 1, (const char *)name) == 0;
}

/* "2.36" older than "2.35"? Compared as major, minor numbers. */
static int older(const char *have, const char *need)
{
    int a = 0, b = 0, c = 0, d = 0;
    sscanf(have, "%d.%d", &a, &b);
    sscanf(need, "%d.%d", &c, &d);
    return a < c || (a == c && b < d);
}

/* 1 the process runs a Python of this binary's major.minor, 0 none, -1 another (refused) */
static int host_python(void)
{
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT,
                                                                     "Py_GetVersion");
    const char *version;
    size_t n = strlen(AUVTRACK_PY_VERSION);
    if (!get_version)
        return 0;
    version = get_version();
    if (strncmp(version, AUVTRACK_PY_VERSION, n) == 0 && (version[n] < '0' || version[n] > '9'))
        return 1;
    fail("this process already runs Python %.20s, but this FMU's binary is compiled for "
         "Python " AUVTRACK_PY_VERSION ": run the host with Python " AUVTRACK_PY_VERSION
         ", or rebuild the FMU with the host's Python%s", version,
         " (two Pythons cannot share one process)");
    return -1;
}

/* AUVTRACK_FMU_ISOLATE: where instances run (docs/design.md, "The worker process"); -1 an
 * unknown value (refused, naming the accepted ones) */
static int isolation(void)
{
    const char *value = getenv(ISOLATE_ENV);
    if (!value || !*value || strcmp(value, "auto") == 0)
        return ISOLATE_AUTO;
    if (strcmp(value, "worker") == 0 || strcmp(value, "process") == 0)
        return ISOLATE_WORKER;
    if (strcmp(value, "never") == 0)
        return ISOLATE_NEVER;
    return fail(ISOLATE_ENV " is %.64s; it may be auto (or unset: a worker process only when "
                "the host runs a Python this FMU cannot join), worker (or process: always) or "
                "never (in the host's process, else refused)%s", value, "");
}

/* Every instance in a worker process of its own: the runtime of fmi2_worker_client.c. */
static int start_worker(const char *self)
{
    runtime = auvtrack_worker_runtime(self, load_error, sizeof load_error);
    return runtime ? 0 : -1;
}

/* The clash in load_error, with AUVTRACK_FMU_ISOLATE=never: refused. */
static int refuse_clash(void)
{
    size_t n = strlen(load_error);
    snprintf(load_error + n, sizeof load_error - n, "; " ISOLATE_ENV " is never, else the FMU "
             "would run in a worker process");
    return -1;
}

static int prepare(void)
{
    Dl_info info;
    char self[PATH_MAX], dir[PATH_MAX], file[PATH_MAX + 64], *dot, *slash;
    const char *override = getenv(CONFIG_ENV);
    AuvtrackRuntimeFn entry;
    void *lib;
    int host, isolate = isolation();

    if (!dladdr((void *)&prepare, &info) || !info.dli_fname
        || !realpath(info.dli_fname, self))
        return fail("cannot locate the FMU's binary%s%s", "", "");
    dlopen(self, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE); /* pinned: see above */
    copy(dir, sizeof dir, self);
    slash = strrchr(dir, '/');
    *slash = '\0';
    copy(config.model, sizeof config.model, slash + 1);
    if ((dot = strrchr(config.model, '.')))
        *dot = '\0';
    snprintf(file, sizeof file, "%s/../..", dir);
    if (!realpath(file, config.fmu_root))
        config.fmu_root[0] = '\0';

    snprintf(file, sizeof file, "%s/../../resources/%s", dir, CONFIG_FILE);
    if (read_config(file, &config) != 0)
        return fail("cannot read %s (is this FMU extracted whole?)%s", file, HINT);
    copy(config.source, sizeof config.source, file);
    if (override && *override) {
        if (read_config(override, &config) != 0)
            return fail("cannot read %s, which " CONFIG_ENV " names%s", override, HINT);
        snprintf(config.source, sizeof config.source, "%s (" CONFIG_ENV ")", override);
    }
    if (strcmp(config.version, AUVTRACK_PY_VERSION) != 0)
        return fail("%s describes Python %s, but this FMU's binary is compiled for Python "
                    AUVTRACK_PY_VERSION "; rebuild the FMU with that Python", config.source,
                    config.version[0] ? config.version : "(no version)");
    if (config.glibc[0] && older(gnu_get_libc_version(), config.glibc))
        return fail("this FMU's Python needs glibc %s or newer; this system has glibc %s "
                    "(use a tool-coupled FMU built on this system: auvtrack build "
                    "--tool-coupled)", config.glibc, gnu_get_libc_version());

    if (isolate < 0)
        return -1;
    host = host_python();
    if (isolate == ISOLATE_WORKER || (host < 0 && isolate == ISOLATE_AUTO))
        return start_worker(self);
    if (host < 0)
        return refuse_clash();
    if (host == 0) {
        if (!config.libpython[0])
            return fail("%s names no libpython (the build's Python has no shared "
                        "library)%s", config.source, HINT);
        for (int i = 0; i < config.n_preload; ++i) {
            const char *name = strrchr(config.preload[i], '/');
            name = name ? name + 1 : config.preload[i];
            if (!dl_iterate_phdr(named_loaded, (void *)name))
                dlopen(config.preload[i], RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
        }
        if (!dlopen(config.libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE))
            return fail("cannot load Python " AUVTRACK_PY_VERSION " (%s)%s", dlerror(), HINT);
    }
    snprintf(file, sizeof file, "%s/%s", dir, AUVTRACK_RUNTIME_LIBRARY);
    lib = dlopen(file, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!lib)
        return fail("cannot load the FMU's Python runtime: %s%s", dlerror(), "");
    entry = (AuvtrackRuntimeFn)dlsym(lib, AUVTRACK_RUNTIME_SYMBOL);
    if (!entry || !entry() || entry()->abi != AUVTRACK_RUNTIME_ABI)
        return fail("%s is not the runtime of this binary (another build?)%s", file, "");
    switch (entry()->start(&config, load_error, sizeof load_error)) {
    case 0:
        break;
    case AUVTRACK_CLASH:   /* nothing was changed in the host's interpreter */
        return isolate == ISOLATE_AUTO ? start_worker(self) : refuse_clash();
    default:
        return -1;
    }
    runtime = entry();
    return 0;
}

static void load(void)
{
    if (prepare() != 0)
        runtime = NULL;
}

/* ---- the FMI functions ------------------------------------------------------------------ */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources,
                                     const fmi2CallbackFunctions *callbacks,
                                     fmi2Boolean visible, fmi2Boolean logging_on)
{
    pthread_once(&load_once, load);
    if (!runtime) {
        if (callbacks && callbacks->logger)
            callbacks->logger(callbacks->componentEnvironment, name ? name : "", fmi2Error,
                              "logStatusError", "%s", load_error);
        return NULL;
    }
    return runtime->instantiate(name, type, guid, resources, callbacks, visible, logging_on);
}

/* An instance exists only once the runtime is loaded; NULL is refused by the runtime. */
#define CALL(NAME, FIELD, PARAMS, ARGS)                                                     \
    EXPORT fmi2Status NAME PARAMS                                                         \
    {                                                                                     \
        return runtime ? runtime->FIELD ARGS : fmi2Error;                                 \
    }

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (runtime)
        runtime->free_instance(c);
}

CALL(fmi2SetDebugLogging, set_debug_logging,
     (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]),
     (c, on, n, categories))
CALL(fmi2SetupExperiment, setup_experiment,
     (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
      fmi2Boolean stop_defined, fmi2Real stop),
     (c, tol_defined, tol, start, stop_defined, stop))
CALL(fmi2EnterInitializationMode, enter_initialization_mode, (fmi2Component c), (c))
CALL(fmi2ExitInitializationMode, exit_initialization_mode, (fmi2Component c), (c))
CALL(fmi2Terminate, terminate, (fmi2Component c), (c))
CALL(fmi2Reset, reset, (fmi2Component c), (c))

#define GET_SET(TYPE, NAME, FIELD)                                                          \
    CALL(fmi2Get##NAME, get_##FIELD,                                                      \
         (fmi2Component c, const fmi2ValueReference vr[], size_t n, TYPE value[]),        \
         (c, vr, n, value))                                                               \
    CALL(fmi2Set##NAME, set_##FIELD,                                                      \
         (fmi2Component c, const fmi2ValueReference vr[], size_t n, const TYPE value[]),  \
         (c, vr, n, value))
GET_SET(fmi2Real, Real, real)
GET_SET(fmi2Integer, Integer, integer)
GET_SET(fmi2Boolean, Boolean, boolean)
GET_SET(fmi2String, String, string)

CALL(fmi2GetFMUstate, get_fmu_state, (fmi2Component c, fmi2FMUstate *s), (c, s))
CALL(fmi2SetFMUstate, set_fmu_state, (fmi2Component c, fmi2FMUstate s), (c, s))
CALL(fmi2FreeFMUstate, free_fmu_state, (fmi2Component c, fmi2FMUstate *s), (c, s))
CALL(fmi2SerializedFMUstateSize, serialized_fmu_state_size,
     (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
CALL(fmi2SerializeFMUstate, serialize_fmu_state,
     (fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size), (c, s, bytes, size))
CALL(fmi2DeSerializeFMUstate, deserialize_fmu_state,
     (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s),
     (c, bytes, size, s))

CALL(fmi2GetDirectionalDerivative, unsupported,
     (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
      size_t nz, const fmi2Real dv[], fmi2Real dz[]),
     (c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false"))
CALL(fmi2SetRealInputDerivatives, unsupported,
     (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
      const fmi2Real value[]),
     (c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false"))
CALL(fmi2GetRealOutputDerivatives, unsupported,
     (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
      fmi2Real value[]),
     (c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0"))
CALL(fmi2CancelStep, unsupported, (fmi2Component c),
     (c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending"))

CALL(fmi2DoStep, do_step, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior),
     (c, t, h, no_prior))

CALL(fmi2GetStatus, get_status, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v),
     (c, k, STATUS_STATUS, v))
CALL(fmi2GetRealStatus, get_status, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v),
     (c, k, STATUS_REAL, v))
CALL(fmi2GetIntegerStatus, get_status,
     (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, STATUS_INTEGER, v))
CALL(fmi2GetBooleanStatus, get_status,
     (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, STATUS_BOOLEAN, v))
CALL(fmi2GetStringStatus, get_status,
     (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, STATUS_STRING, v))
