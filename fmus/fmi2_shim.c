/* The FMI 2.0 co-simulation binary of our FMUs: a thin layer over pythonfmu 0.7.0's binary.
 *
 * fmus/build.py compiles this file once per build into binaries/linux64/<model>.so and puts
 * pythonfmu's own binary beside it as PYTHONFMU_BINARY. Every fmi2 function is forwarded to
 * pythonfmu's; this layer adds what pythonfmu lacks:
 *
 * 1. Loads libpython (AUVTRACK_LIBPYTHON, the build's) with RTLD_GLOBAL before pythonfmu's
 *    binary, which leaves Python's symbols unresolved: a host that is not Python can load
 *    the FMU with no LD_PRELOAD, and the extension modules the FMU imports (numpy) find
 *    Python's symbols. In a Python host the library is already loaded and this is a no-op.
 * 2. Error statuses: pythonfmu returns fmi2Fatal for any Python exception and fmi2OK
 *    otherwise (fmi2Discard for a False from do_step), so Python cannot report fmi2Error.
 *    Our slaves log an fmi2Error message instead of raising; this layer returns the worst
 *    status logged during a call when it is worse than pythonfmu's own.
 * 3. After fmi2Fatal, pythonfmu has already released its Python objects and would release
 *    them again in fmi2FreeInstance (a crash); this layer then refuses further calls with
 *    fmi2Fatal and leaks the instance instead of freeing it twice.
 * 4. Logging: pythonfmu runs with logging on; messages with status fmi2Error or fmi2Fatal
 *    always reach the host's logger, others only as the host asked (fmi2Instantiate's
 *    loggingOn, fmi2SetDebugLogging's categories). Messages are passed on verbatim ("%s").
 * 5. Speed: the slave keeps its inputs and outputs in C arrays (fmus/store.py) and hands
 *    them to this layer while pythonfmu constructs it (auvtrack_attach_store, accepted
 *    only during fmi2Instantiate and fmi2Reset, which makes a new slave). While the slave
 *    marks the store ready (Step mode, no error), fmi2Get* of inputs and outputs and
 *    fmi2Set* of inputs (finite Reals) are answered from the arrays without entering
 *    Python; a call naming any other variable, or any value the slave must check, goes to
 *    pythonfmu whole, as before. fmi2DoStep then calls the slave's step function (the
 *    store's `step`) directly through the Python C API (resolved with dlsym once Python is
 *    loaded): 0 means it succeeded and logged nothing; otherwise the outcome is held by
 *    the slave and pythonfmu's fmi2DoStep, called next, delivers it with its messages;
 *    after a Ctrl-C (KeyboardInterrupt) inside the step, this layer then raises the
 *    interrupt again (PyErr_SetInterrupt) for the host's Python code, which pythonfmu's
 *    call would otherwise swallow.
 *
 * The FMI 2.0 types are declared here; they have the ABI of the standard's headers.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef AUVTRACK_LIBPYTHON
#define AUVTRACK_LIBPYTHON ""
#endif
#define PYTHONFMU_BINARY "pythonfmu-export.so"

#define EXPORT __attribute__((visibility("default")))

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status; /* OK, Warning, Discard, Error, Fatal, Pending */
typedef int fmi2StatusKind;
typedef int fmi2Type;
enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending };

typedef void (*fmi2Logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                           fmi2String, ...);
typedef struct {
    fmi2Logger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* The slave's input and output values (fmus/store.py has the layout). */
typedef struct {
    int ready;                      /* 1: answer from the arrays (set by the slave) */
    unsigned int n_vr;              /* code and slot have n_vr entries */
    const unsigned char *code;      /* per value reference: type, | STORE_SETTABLE */
    const unsigned int *slot;       /* per value reference: index in its type's array */
    fmi2Real *real;
    fmi2Integer *integer;
    fmi2Boolean *boolean;
    void *step;                     /* PyObject *: step(t, h) -> 0 done, 1 ask pythonfmu */
} AuvtrackStore;
enum { STORE_REAL = 1, STORE_INTEGER = 2, STORE_BOOLEAN = 3, STORE_TYPE = 3,
       STORE_SETTABLE = 4 };

typedef struct {
    fmi2Component inner;            /* pythonfmu's instance */
    AuvtrackStore *store;           /* the slave's values, NULL: none (owned by Python) */
    fmi2CallbackFunctions host;     /* the host's callbacks */
    fmi2CallbackFunctions mine;     /* given to pythonfmu (it keeps the pointer) */
    int logging_on;                 /* as the host asked */
    char **categories;              /* NULL: all categories */
    size_t n_categories;
    fmi2Status worst;               /* worst status logged during the current call */
    int dead;                       /* pythonfmu returned fmi2Fatal */
    char *name;
} Instance;

/* ---- loading pythonfmu's binary --------------------------------------------------------- */

static void *pythonfmu;
static char load_error[PATH_MAX + 256];
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

static void load(void)
{
    Dl_info info;
    char self[PATH_MAX], path[PATH_MAX + 64];
    if (AUVTRACK_LIBPYTHON[0] != '\0' && !dlopen(AUVTRACK_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", AUVTRACK_LIBPYTHON,
                 dlerror());
        return;
    }
    if (!dladdr((void *)&load, &info) || !info.dli_fname) {
        snprintf(load_error, sizeof load_error, "cannot locate the FMU binary");
        return;
    }
    snprintf(self, sizeof self, "%s", info.dli_fname);
    snprintf(path, sizeof path, "%s/%s", dirname(self), PYTHONFMU_BINARY);
    pythonfmu = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!pythonfmu)
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
}

static void *inner_function(const char *name)
{
    void *f = pythonfmu ? dlsym(pythonfmu, name) : NULL;
    if (!f && pythonfmu)
        snprintf(load_error, sizeof load_error, "%s has no %s", PYTHONFMU_BINARY, name);
    return f;
}

/* ---- logging ---------------------------------------------------------------------------- */

static int category_enabled(const Instance *in, fmi2String category)
{
    if (!in->categories)
        return 1;
    for (size_t i = 0; i < in->n_categories; ++i)
        if (category && strcmp(in->categories[i], category) == 0)
            return 1;
    return 0;
}

static void forward_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    Instance *in = (Instance *)env; /* pythonfmu passes the message without arguments */
    if (status > in->worst)
        in->worst = status;
    if (in->host.logger && (status >= fmi2Error
                            || (in->logging_on && category_enabled(in, category))))
        in->host.logger(in->host.componentEnvironment, name, status, category, "%s",
                        message ? message : "");
}

static void host_log(const fmi2CallbackFunctions *cb, fmi2String name, fmi2Status status,
                     const char *message)
{
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, name ? name : "", status,
                   status == fmi2Fatal ? "logStatusFatal" : "logStatusError", "%s", message);
}

static void free_categories(Instance *in)
{
    for (size_t i = 0; i < in->n_categories; ++i)
        free(in->categories[i]);
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
}

/* ---- forwarding ------------------------------------------------------------------------- */

static fmi2Status finish(Instance *in, fmi2Status status)
{
    if (status == fmi2Fatal)
        in->dead = 1;
    return in->worst > status && in->worst != fmi2Pending ? in->worst : status;
}

/* Define NAME, forwarding to pythonfmu's INNER(inner, ARGS...) with the signature TYPES;
 * the status rules above. */
#define FORWARD_AS(QUALIFIER, NAME, INNER, PARAMS, TYPES, ARGS)                             \
    QUALIFIER fmi2Status NAME PARAMS                                                      \
    {                                                                                     \
        typedef fmi2Status(*fn_t) TYPES;                                                  \
        static fn_t fn;                                                                   \
        Instance *in = (Instance *)c;                                                     \
        if (!in)                                                                          \
            return fmi2Error;                                                             \
        if (in->dead) {                                                                   \
            host_log(&in->host, in->name, fmi2Fatal,                                      \
                     #NAME ": the instance failed fatally before; only "                  \
                     "fmi2FreeInstance may be called");                                   \
            return fmi2Fatal;                                                             \
        }                                                                                 \
        if (!fn && !(fn = (fn_t)inner_function(#INNER)))                                  \
            return fmi2Error;                                                             \
        in->worst = fmi2OK;                                                               \
        return finish(in, fn ARGS);                                                       \
    }
#define FORWARD(NAME, PARAMS, TYPES, ARGS) FORWARD_AS(EXPORT, NAME, NAME, PARAMS, TYPES, ARGS)

/* ---- the store ------------------------------------------------------------------------ */

static __thread Instance *instantiating; /* whose slave pythonfmu is constructing now */

/* Called by the slave (fmus/store.py) from its constructor; 1: accepted. */
EXPORT int auvtrack_attach_store(AuvtrackStore *store)
{
    if (!instantiating)
        return 0;
    instantiating->store = store;
    return 1;
}

/* The ready store of IN when it holds every vr[i] as TYPE (and settable, if asked). */
static const AuvtrackStore *store_for(const Instance *in, const fmi2ValueReference vr[],
                                      size_t n, int type, int settable)
{
    const AuvtrackStore *s = in ? in->store : NULL;
    if (!s || !s->ready || in->dead)
        return NULL;
    for (size_t i = 0; i < n; ++i) {
        unsigned int code = vr[i] < s->n_vr ? s->code[vr[i]] : 0;
        if ((code & STORE_TYPE) != (unsigned int)type || (settable && !(code & STORE_SETTABLE)))
            return NULL;
    }
    return s;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources,
                                     const fmi2CallbackFunctions *callbacks,
                                     fmi2Boolean visible, fmi2Boolean logging_on)
{
    typedef fmi2Component (*fn_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                  const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    fn_t fn;
    Instance *in;
    pthread_once(&load_once, load);
    if (!pythonfmu || !(fn = (fn_t)inner_function("fmi2Instantiate"))) {
        host_log(callbacks, name, fmi2Fatal, load_error);
        return NULL;
    }
    in = calloc(1, sizeof *in);
    if (!in)
        return NULL;
    if (callbacks)
        in->host = *callbacks;
    in->mine = in->host;
    in->mine.logger = forward_log;
    in->mine.componentEnvironment = in;
    in->logging_on = logging_on;
    in->name = strdup(name ? name : "");
    instantiating = in;
    in->inner = fn(name, type, guid, resources, &in->mine, visible, 1);
    instantiating = NULL;
    if (!in->inner) { /* pythonfmu has logged why */
        free(in->name);
        free(in);
        return NULL;
    }
    return in;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    typedef void (*fn_t)(fmi2Component);
    Instance *in = (Instance *)c;
    fn_t fn;
    if (!in)
        return;
    if (in->dead)
        return; /* pythonfmu would release its Python objects a second time */
    in->store = NULL; /* freed with the slave */
    if ((fn = (fn_t)inner_function("fmi2FreeInstance")))
        fn(in->inner);
    free_categories(in);
    free(in->name);
    free(in);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean logging_on,
                                      size_t n_categories, const fmi2String categories[])
{
    Instance *in = (Instance *)c;
    if (!in)
        return fmi2Error;
    free_categories(in);
    in->logging_on = logging_on;
    if (logging_on && n_categories > 0) {
        in->categories = calloc(n_categories, sizeof *in->categories);
        if (!in->categories)
            return fmi2Error;
        for (size_t i = 0; i < n_categories; ++i)
            in->categories[i] = strdup(categories[i] ? categories[i] : "");
        in->n_categories = n_categories;
    }
    return fmi2OK; /* pythonfmu keeps logging everything to this layer */
}

FORWARD(fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
         fmi2Boolean stop_defined, fmi2Real stop),
        (fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real),
        (in->inner, tol_defined, tol, start, stop_defined, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (fmi2Component), (in->inner))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (fmi2Component), (in->inner))
FORWARD(fmi2Terminate, (fmi2Component c), (fmi2Component), (in->inner))
FORWARD_AS(static, forward_reset, fmi2Reset, (fmi2Component c), (fmi2Component), (in->inner))

/* pythonfmu's fmi2Reset replaces the slave by a new one, which attaches its own store. */
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = (Instance *)c;
    fmi2Status status;
    if (in && !in->dead)
        in->store = NULL;
    instantiating = in;
    status = forward_reset(c);
    instantiating = NULL;
    return status;
}

static int is_finite(fmi2Real v) { return isfinite(v); }
static int any_value(fmi2Integer v) { (void)v; return 1; }

/* fmi2Get/SetNAME: from and to the store when it holds every variable (and every value is
 * acceptable: ACCEPT), else pythonfmu's; Booleans are stored as 0/1. */
#define GET_SET(TYPE, NAME, CODE, ARRAY, ACCEPT, STORED)                                    \
    FORWARD_AS(static, forward_get_##NAME, fmi2Get##NAME,                                 \
               (fmi2Component c, const fmi2ValueReference vr[], size_t n, TYPE value[]),  \
               (fmi2Component, const fmi2ValueReference *, size_t, TYPE *),               \
               (in->inner, vr, n, value))                                                 \
    FORWARD_AS(static, forward_set_##NAME, fmi2Set##NAME,                                 \
               (fmi2Component c, const fmi2ValueReference vr[], size_t n,                 \
                const TYPE value[]),                                                      \
               (fmi2Component, const fmi2ValueReference *, size_t, const TYPE *),         \
               (in->inner, vr, n, value))                                                 \
    EXPORT fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[],       \
                                    size_t n, TYPE value[])                               \
    {                                                                                     \
        const AuvtrackStore *s = store_for((Instance *)c, vr, n, CODE, 0);                \
        if (!s)                                                                           \
            return forward_get_##NAME(c, vr, n, value);                                   \
        for (size_t i = 0; i < n; ++i)                                                    \
            value[i] = s->ARRAY[s->slot[vr[i]]];                                          \
        return fmi2OK;                                                                    \
    }                                                                                     \
    EXPORT fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[],       \
                                    size_t n, const TYPE value[])                         \
    {                                                                                     \
        const AuvtrackStore *s = store_for((Instance *)c, vr, n, CODE, 1);                \
        for (size_t i = 0; s && i < n; ++i)                                               \
            if (!ACCEPT(value[i]))                                                        \
                s = NULL;                                                                 \
        if (!s)                                                                           \
            return forward_set_##NAME(c, vr, n, value);                                   \
        for (size_t i = 0; i < n; ++i)                                                    \
            s->ARRAY[s->slot[vr[i]]] = STORED(value[i]);                                  \
        return fmi2OK;                                                                    \
    }
#define AS_IS(v) (v)
#define AS_BIT(v) ((v) != 0)
GET_SET(fmi2Real, Real, STORE_REAL, real, is_finite, AS_IS)
GET_SET(fmi2Integer, Integer, STORE_INTEGER, integer, any_value, AS_IS)
GET_SET(fmi2Boolean, Boolean, STORE_BOOLEAN, boolean, any_value, AS_BIT)
FORWARD(fmi2GetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]),
        (fmi2Component, const fmi2ValueReference *, size_t, fmi2String *),
        (in->inner, vr, n, value))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]),
        (fmi2Component, const fmi2ValueReference *, size_t, const fmi2String *),
        (in->inner, vr, n, value))

FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (fmi2Component, fmi2FMUstate *),
        (in->inner, s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (fmi2Component, fmi2FMUstate),
        (in->inner, s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (fmi2Component, fmi2FMUstate *),
        (in->inner, s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size),
        (fmi2Component, fmi2FMUstate, size_t *), (in->inner, s, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size),
        (fmi2Component, fmi2FMUstate, fmi2Byte *, size_t), (in->inner, s, bytes, size))
FORWARD(fmi2DeSerializeFMUstate,
        (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s),
        (fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *), (in->inner, bytes, size, s))

FORWARD(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
         size_t nz, const fmi2Real dv[], fmi2Real dz[]),
        (fmi2Component, const fmi2ValueReference *, size_t, const fmi2ValueReference *, size_t,
         const fmi2Real *, fmi2Real *),
        (in->inner, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         const fmi2Real value[]),
        (fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *,
         const fmi2Real *),
        (in->inner, vr, n, order, value))
FORWARD(fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         fmi2Real value[]),
        (fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *, fmi2Real *),
        (in->inner, vr, n, order, value))
FORWARD_AS(static, forward_do_step, fmi2DoStep,
           (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior),
           (fmi2Component, fmi2Real, fmi2Real, fmi2Boolean), (in->inner, t, h, no_set_prior))

/* The few Python C API functions the direct step needs (PyObject * as void *). */
static struct {
    int (*gil_ensure)(void);
    void (*gil_release)(int);
    void *(*call)(void *callable, const char *format, ...);
    long (*as_long)(void *);
    void (*dec_ref)(void *);
    void (*err_clear)(void);
    void (*set_interrupt)(void);
    int (*exception_matches)(void *);
    void **keyboard_interrupt; /* &PyExc_KeyboardInterrupt */
    int resolved; /* 1 all found, -1 not */
} py;

static void resolve_python(void)
{
    py.gil_ensure = (int (*)(void))dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    py.gil_release = (void (*)(int))dlsym(RTLD_DEFAULT, "PyGILState_Release");
    py.call = (void *(*)(void *, const char *, ...))dlsym(RTLD_DEFAULT,
                                                          "PyObject_CallFunction");
    py.as_long = (long (*)(void *))dlsym(RTLD_DEFAULT, "PyLong_AsLong");
    py.dec_ref = (void (*)(void *))dlsym(RTLD_DEFAULT, "Py_DecRef");
    py.err_clear = (void (*)(void))dlsym(RTLD_DEFAULT, "PyErr_Clear");
    py.set_interrupt = (void (*)(void))dlsym(RTLD_DEFAULT, "PyErr_SetInterrupt");
    py.exception_matches = (int (*)(void *))dlsym(RTLD_DEFAULT, "PyErr_ExceptionMatches");
    py.keyboard_interrupt = (void **)dlsym(RTLD_DEFAULT, "PyExc_KeyboardInterrupt");
    py.resolved = py.gil_ensure && py.gil_release && py.call && py.as_long && py.dec_ref
                  && py.err_clear && py.set_interrupt && py.exception_matches
                  && py.keyboard_interrupt ? 1 : -1;
}

static pthread_once_t python_once = PTHREAD_ONCE_INIT;

/* The slave's direct step: 0 it stepped and logged nothing; 1 let pythonfmu's doStep
 * finish (Python not found, or the slave holds the outcome and its messages); 2 as 1, then
 * raise the Ctrl-C that interrupted the step again; -1 the call raised (the slave catches
 * its own exceptions, so only e.g. MemoryError); -2 a Ctrl-C came while Python entered or
 * left the slave's step, outside the slave's own handling. */
static long direct_step(const AuvtrackStore *s, fmi2Real t, fmi2Real h)
{
    int gil;
    void *result;
    long code;
    pthread_once(&python_once, resolve_python);
    if (py.resolved != 1)
        return 1;
    gil = py.gil_ensure();
    result = py.call(s->step, "dd", t, h);
    code = result ? py.as_long(result) : -1;
    if (result)
        py.dec_ref(result);
    if (code == -1) {
        if (py.exception_matches(*py.keyboard_interrupt))
            code = -2;
        py.err_clear();
    }
    py.gil_release(gil);
    return code;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *in = (Instance *)c;
    const AuvtrackStore *s = store_for(in, NULL, 0, 0, 0);
    long code = s && s->step ? direct_step(s, t, h) : 1;
    if (code == 0)
        return fmi2OK;
    if (code == -1) {
        host_log(&in->host, in->name, fmi2Error, "fmi2DoStep: the slave's step raised");
        return fmi2Error;
    }
    if (code == -2) { /* hand the Ctrl-C back to the host's Python, as for code 2 */
        host_log(&in->host, in->name, fmi2Error, "fmi2DoStep interrupted (Ctrl-C)");
        py.set_interrupt();
        return fmi2Error;
    }
    if (code == 2) {
        fmi2Status status = forward_do_step(c, t, h, no_set_prior);
        py.set_interrupt(); /* after pythonfmu's Python calls, which would catch it */
        return status;
    }
    return forward_do_step(c, t, h, no_set_prior);
}
FORWARD(fmi2CancelStep, (fmi2Component c), (fmi2Component), (in->inner))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v),
        (fmi2Component, fmi2StatusKind, fmi2Status *), (in->inner, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v),
        (fmi2Component, fmi2StatusKind, fmi2Real *), (in->inner, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v),
        (fmi2Component, fmi2StatusKind, fmi2Integer *), (in->inner, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v),
        (fmi2Component, fmi2StatusKind, fmi2Boolean *), (in->inner, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v),
        (fmi2Component, fmi2StatusKind, fmi2String *), (in->inner, k, v))
