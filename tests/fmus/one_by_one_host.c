/* one_by_one_host DIR [DIR ...]: a C host (no Python in it) that runs extracted FMUs one
 * after another in this one process, as a host does that extracts each FMU to a temporary
 * folder and removes it when done: for each DIR, dlopen DIR/binaries/linux64/<model>.so,
 * one instance (the model identifier and GUID from DIR's modelDescription.xml), 10 steps
 * of 0.1 s, fmi2Terminate, fmi2FreeInstance, dlclose, `rm -rf DIR`; then the next. Prints "<model> ok" per FMU; a failure prints "FAIL ..."
 * and returns 2. Log messages go to stderr. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(void *, int);
    void *environment;
} Callbacks;
typedef Component (*Instantiate)(const char *, int, const char *, const char *,
                                 const Callbacks *, int, int);
typedef int (*Setup)(Component, int, double, double, int, double);
typedef int (*Call)(Component);
typedef int (*Step)(Component, double, double, int);
typedef void (*Free)(Component);

static void logger(void *env, const char *name, int status, const char *category,
                   const char *message, ...)
{
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s] status %d %s: ", name, status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* the value of the first ATTRIBUTE="..." in FILE into OUT */
static int attribute(const char *file, const char *attr, char *out, size_t size)
{
    static char text[1 << 16];
    char key[64];
    FILE *f = fopen(file, "r");
    size_t n = f ? fread(text, 1, sizeof text - 1, f) : 0;
    if (f)
        fclose(f);
    text[n] = '\0';
    snprintf(key, sizeof key, " %s=\"", attr);
    const char *p = strstr(text, key), *end;
    if (!p || !(end = strchr(p += strlen(key), '"')) || (size_t)(end - p) >= size)
        return -1;
    memcpy(out, p, (size_t)(end - p));
    out[end - p] = '\0';
    return 0;
}

static int remove_folder(const char *dir)
{
    char command[8192];
    snprintf(command, sizeof command, "rm -rf '%s'", dir);
    return system(command);
}

int main(int argc, char **argv)
{
    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    for (int a = 1; a < argc; ++a) {
        const char *dir = argv[a];
        char file[4096], model[256], guid[256], uri[4200];
        snprintf(file, sizeof file, "%s/modelDescription.xml", dir);
        if (attribute(file, "modelIdentifier", model, sizeof model) != 0
            || attribute(file, "guid", guid, sizeof guid) != 0) {
            printf("FAIL %s: no modelIdentifier or guid\n", file);
            return 2;
        }
        snprintf(file, sizeof file, "%s/binaries/linux64/%s.so", dir, model);
        snprintf(uri, sizeof uri, "file://%s/resources", dir);
        void *lib = dlopen(file, RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            printf("FAIL dlopen %s\n", dlerror());
            return 2;
        }
        Instantiate instantiate = (Instantiate)dlsym(lib, "fmi2Instantiate");
        Setup setup = (Setup)dlsym(lib, "fmi2SetupExperiment");
        Call enter = (Call)dlsym(lib, "fmi2EnterInitializationMode");
        Call leave = (Call)dlsym(lib, "fmi2ExitInitializationMode");
        Call terminate = (Call)dlsym(lib, "fmi2Terminate");
        Step step = (Step)dlsym(lib, "fmi2DoStep");
        Free free_instance = (Free)dlsym(lib, "fmi2FreeInstance");
        Component c = instantiate(model, 1, guid, uri, &callbacks, 0, 0);
        if (!c) {
            printf("FAIL %s fmi2Instantiate returned NULL\n", model);
            return 2;
        }
        int bad = setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1 || leave(c) > 1;
        for (int k = 0; k < 10 && !bad; ++k)
            bad = step(c, k * 0.1, 0.1, 1) > 1;
        bad = bad || terminate(c) > 1;
        free_instance(c);
        if (bad) {
            printf("FAIL %s a call failed\n", model);
            return 2;
        }
        printf("%s ok\n", model);
        fflush(stdout);
        dlclose(lib);
        if (remove_folder(dir) != 0)
            return 2;
    }
    return 0;
}
