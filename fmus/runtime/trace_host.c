/* trace_host: run one unzipped FMU of ours in a process with no Python of its own and write
 * what its interpreter then holds, as JSON: sys.modules (name -> __file__) and the files
 * mapped (/proc/self/maps). fmus/runtime/trace.py compiles and runs it.
 *
 *   trace_host FMU_DIR OUT.json STEPS
 *
 * The instance goes through what a master asks of it: instantiate, set up, initialise,
 * STEPS steps of 0.1 s, get, serialise, deserialise and set its FMU state, reset,
 * terminate; then the dump runs in the FMU's interpreter (libpython's global symbols).
 * Exit 0 done, 2 the FMU failed (the logger printed why on stderr), 64 bad arguments.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*alloc)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *category,
                   const char *message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %d %s: ", name, status, category);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

/* The value of KEY="..." in TEXT; 0 found. */
static int attribute(const char *text, const char *key, char *out, size_t size)
{
    char pattern[64];
    const char *p, *q;
    snprintf(pattern, sizeof pattern, "%s=\"", key);
    if (!(p = strstr(text, pattern)))
        return -1;
    p += strlen(pattern);
    if (!(q = strchr(p, '"')) || (size_t)(q - p) >= size)
        return -1;
    memcpy(out, p, q - p);
    out[q - p] = '\0';
    return 0;
}

static const char DUMP[] =
    "import json, sys\n"
    "modules = {k: getattr(v, '__file__', None) for k, v in list(sys.modules.items())}\n"
    "maps = sorted({f.split(None, 5)[5].strip() for f in open('/proc/self/maps')\n"
    "               if len(f.split(None, 5)) == 6 and f.split(None, 5)[5].startswith('/')})\n"
    "with open(sys.argv_trace, 'w') as out:\n"
    "    json.dump({'modules': modules, 'maps': maps}, out, indent=1)\n";

int main(int argc, char **argv)
{
    char root[PATH_MAX], file[PATH_MAX + 512], uri[PATH_MAX + 32], id[256], guid[128];
    char script[PATH_MAX + 128], md[1 << 16];
    size_t n;
    FILE *f;
    void *lib, *c, *state = NULL;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    long steps;
    if (argc != 4 || !realpath(argv[1], root) || (steps = atol(argv[3])) < 0)
        return 64;
    snprintf(file, sizeof file, "%s/modelDescription.xml", root);
    if (!(f = fopen(file, "r")))
        return 64;
    n = fread(md, 1, sizeof md - 1, f);
    fclose(f);
    md[n] = '\0';
    const char *cs = strstr(md, "<CoSimulation");
    if (!cs || attribute(cs, "modelIdentifier", id, sizeof id)
        || attribute(md, "guid", guid, sizeof guid))
        return 64;
    snprintf(file, sizeof file, "%s/binaries/linux64/%s.so", root, id);
    if (!(lib = dlopen(file, RTLD_NOW | RTLD_LOCAL))) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    snprintf(uri, sizeof uri, "file://%s/resources", root);
    void *(*instantiate)(const char *, int, const char *, const char *, const Callbacks *,
                         int, int) = dlsym(lib, "fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = dlsym(lib, "fmi2SetupExperiment");
    int (*enter)(void *) = dlsym(lib, "fmi2EnterInitializationMode");
    int (*exit_init)(void *) = dlsym(lib, "fmi2ExitInitializationMode");
    int (*step)(void *, double, double, int) = dlsym(lib, "fmi2DoStep");
    int (*get_state)(void *, void **) = dlsym(lib, "fmi2GetFMUstate");
    int (*set_state)(void *, void *) = dlsym(lib, "fmi2SetFMUstate");
    int (*state_size)(void *, void *, size_t *) = dlsym(lib, "fmi2SerializedFMUstateSize");
    int (*serialize)(void *, void *, char *, size_t) = dlsym(lib, "fmi2SerializeFMUstate");
    int (*deserialize)(void *, const char *, size_t, void **) =
        dlsym(lib, "fmi2DeSerializeFMUstate");
    int (*reset)(void *) = dlsym(lib, "fmi2Reset");
    int (*terminate)(void *) = dlsym(lib, "fmi2Terminate");
    if (!(c = instantiate(id, 1, guid, uri, &cb, 0, 0)) || setup(c, 0, 0, 0, 0, 0) > 1
        || enter(c) > 1 || exit_init(c) > 1)
        return 2;
    for (long k = 0; k < steps; ++k)
        if (step(c, k * 0.1, 0.1, 1) > 1)
            return 2;
    if (get_state(c, &state) > 1 || state_size(c, state, &n) > 1)
        return 2;
    {
        char *bytes = malloc(n ? n : 1);
        if (!bytes || serialize(c, state, bytes, n) > 1 || deserialize(c, bytes, n, &state) > 1
            || set_state(c, state) > 1 || reset(c) > 1 || terminate(c) > 1)
            return 2;
        free(bytes);
    }
    int (*ensure)(void) = dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    void (*release)(int) = dlsym(RTLD_DEFAULT, "PyGILState_Release");
    int (*run)(const char *) = dlsym(RTLD_DEFAULT, "PyRun_SimpleString");
    if (!ensure || !release || !run)
        return 2;
    int gil = ensure();
    snprintf(script, sizeof script, "import sys; sys.argv_trace = %s%s%s", "'", argv[2], "'");
    int failed = run(script) || run(DUMP);
    release(gil);
    return failed ? 2 : 0;
}
