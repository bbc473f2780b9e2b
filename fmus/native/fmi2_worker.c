/* binaries/linux64/auvtrack_fmu_worker: one instance of an FMU of ours in a process of its
 * own, for a host whose process cannot run the FMU (it runs another Python:
 * fmi2_worker_client.c starts this, docs/design.md "The worker process").
 *
 *   auvtrack_fmu_worker MODEL_SO [PARENT_PID]
 *
 * Started by the FMU's binary in the host (posix_spawn) with its end of a socketpair as file
 * descriptor 3 (AUVTRACK_WORKER_FD), stdin /dev/null, stdout the host's stderr, and
 * AUVTRACK_FMU_ISOLATE=never. It loads MODEL_SO, the FMU's own binaries/linux64/<model>.so,
 * as any C host does (there is no Python in this process, so that binary loads the
 * configured libpython and runs the FMU in-process), then serves the requests of
 * fmi2_worker.h, each by calling the same fmi2* function of MODEL_SO, and forwards what the
 * FMU logs during a call as FRAME_LOG frames before the reply. It ends (_exit, so no code of
 * the FMU runs at exit, as in any of our hosts) after fmi2FreeInstance, or when the host's
 * end of the socket closes (the host exited or died). With PARENT_PID (the host spawned it
 * from its main thread) it also asks the kernel for SIGKILL when the host dies
 * (PR_SET_PDEATHSIG: it fires when the spawning *thread* ends, hence only then).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "fmi2_binary.h"
#include "fmi2_worker.h"

static const int fd = AUVTRACK_WORKER_FD;
static Wire rx, tx, logw;
static fmi2Component component;

/* the fmi2* functions of MODEL_SO */
static struct {
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*free_instance)(fmi2Component);
    fmi2Status (*set_debug_logging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*setup_experiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                   fmi2Boolean, fmi2Real);
    fmi2Status (*life[4])(fmi2Component); /* enter, exit initialization, terminate, reset */
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*get_integer)(fmi2Component, const fmi2ValueReference[], size_t,
                              fmi2Integer[]);
    fmi2Status (*get_boolean)(fmi2Component, const fmi2ValueReference[], size_t,
                              fmi2Boolean[]);
    fmi2Status (*get_string)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference[], size_t,
                           const fmi2Real[]);
    fmi2Status (*set_integer)(fmi2Component, const fmi2ValueReference[], size_t,
                              const fmi2Integer[]);
    fmi2Status (*set_boolean)(fmi2Component, const fmi2ValueReference[], size_t,
                              const fmi2Boolean[]);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2String[]);
    fmi2Status (*get_fmu_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*set_fmu_state)(fmi2Component, fmi2FMUstate);
    fmi2Status (*free_fmu_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*serialized_fmu_state_size)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serialize_fmu_state)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*deserialize_fmu_state)(fmi2Component, const fmi2Byte[], size_t,
                                        fmi2FMUstate *);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*get_status)(fmi2Component, fmi2StatusKind, fmi2Status *);
    fmi2Status (*get_real_status)(fmi2Component, fmi2StatusKind, fmi2Real *);
    fmi2Status (*get_integer_status)(fmi2Component, fmi2StatusKind, fmi2Integer *);
    fmi2Status (*get_boolean_status)(fmi2Component, fmi2StatusKind, fmi2Boolean *);
    fmi2Status (*get_string_status)(fmi2Component, fmi2StatusKind, fmi2String *);
} fmu;

static const char *const NAMES[] = {
    "fmi2Instantiate", "fmi2FreeInstance", "fmi2SetDebugLogging", "fmi2SetupExperiment",
    "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
    "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2DoStep", "fmi2GetStatus", "fmi2GetRealStatus",
    "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
};

static char load_error[PATH_MAX + 512];

static int load(const char *binary)
{
    void **slot = (void **)&fmu;
    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(load_error, sizeof load_error, "the FMU's worker process cannot load %s: %s",
                 binary, dlerror());
        return -1;
    }
    for (size_t i = 0; i < sizeof NAMES / sizeof *NAMES; ++i)
        if (!(slot[i] = dlsym(lib, NAMES[i]))) {
            snprintf(load_error, sizeof load_error, "the FMU's worker process finds no %s in "
                     "%s", NAMES[i], binary);
            return -1;
        }
    return 0;
}

/* ---- log messages: forwarded at once, as FRAME_LOG ------------------------------------------ */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String format, ...)
{
    char small[1024], *text = small;
    va_list args;
    int n;
    (void)env;
    (void)name;
    va_start(args, format);
    n = vsnprintf(small, sizeof small, format ? format : "", args);
    va_end(args);
    if (n >= (int)sizeof small && (text = malloc((size_t)n + 1))) {
        va_start(args, format);
        vsnprintf(text, (size_t)n + 1, format, args);
        va_end(args);
    } else if (n < 0) {
        small[0] = '\0';
    }
    if (!text)
        text = small;
    wire_begin(&logw, FRAME_LOG);
    put_i32(&logw, status);
    put_str(&logw, category);
    put_str(&logw, text);
    wire_end(&logw);
    if (text != small)
        free(text);
    if (wire_send(fd, &logw) != 0)
        _exit(0); /* the host is gone */
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

/* ---- requests --------------------------------------------------------------------------------- */

/* scratch arrays of a request, grown as needed */
static void *scratch(size_t size)
{
    static void *buffer;
    static size_t cap;
    if (size > cap) {
        void *grown = realloc(buffer, size);
        if (!grown)
            return NULL;
        buffer = grown;
        cap = size;
    }
    return buffer;
}

/* An array argument (fmi2_worker.h: u32 present, then u64 n values); NULL if absent. */
static const void *array(Wire *w, size_t n, size_t size)
{
    if (!get_u32(w))
        return NULL;
    return get(w, n * size);
}

static void reply_status(fmi2Status status)
{
    wire_begin(&tx, FRAME_REPLY);
    put_i32(&tx, status);
}

typedef fmi2Status (*GetFn)(fmi2Component, const fmi2ValueReference[], size_t, void *);
typedef fmi2Status (*SetFn)(fmi2Component, const fmi2ValueReference[], size_t, const void *);

static void get_values(Wire *w, GetFn fn, size_t size)
{
    size_t n = (size_t)get_u64(w);
    const fmi2ValueReference *vr = array(w, n, sizeof *vr);
    int want = (int)get_u32(w);
    void *values = want ? scratch(n * size + 1) : NULL;
    fmi2Status status;
    if (w->bad || (want && !values)) {
        reply_status(fmi2Error);
        return;
    }
    if (values)
        memset(values, 0, n * size);
    status = fn(component, vr, n, values);
    reply_status(status);
    if (values)
        put(&tx, values, n * size);
}

static void set_values(Wire *w, SetFn fn, size_t size)
{
    size_t n = (size_t)get_u64(w);
    const fmi2ValueReference *vr = array(w, n, sizeof *vr);
    const void *values = array(w, n, size);
    if (w->bad) {
        reply_status(fmi2Error);
        return;
    }
    reply_status(fn(component, vr, n, values));
}

static void get_strings(Wire *w)
{
    size_t n = (size_t)get_u64(w);
    const fmi2ValueReference *vr = array(w, n, sizeof *vr);
    int want = (int)get_u32(w);
    fmi2String *values = want ? scratch(n * sizeof *values + 1) : NULL;
    fmi2Status status;
    if (w->bad || (want && !values)) {
        reply_status(fmi2Error);
        return;
    }
    for (size_t i = 0; values && i < n; ++i)
        values[i] = NULL;
    status = fmu.get_string(component, vr, n, values);
    reply_status(status);
    for (size_t i = 0; values && i < n; ++i)
        put_str(&tx, values[i]);
}

static void set_strings(Wire *w)
{
    size_t n = (size_t)get_u64(w);
    const fmi2ValueReference *vr = array(w, n, sizeof *vr);
    int present = (int)get_u32(w);
    fmi2String *values = present ? scratch(n * sizeof *values + 1) : NULL;
    if (w->bad || (present && !values)) {
        reply_status(fmi2Error);
        return;
    }
    for (size_t i = 0; values && i < n; ++i)
        values[i] = get_str(w);
    reply_status(w->bad ? fmi2Error : fmu.set_string(component, vr, n, values));
}

/* FMU states travel as the worker's pointer values (opaque to the host) */
static uint64_t foreign[8]; /* zeros: no FMU state of ours */

static fmi2FMUstate state_from(Wire *w)
{
    uint64_t v = get_u64(w);
    return v == WIRE_FOREIGN_STATE ? (fmi2FMUstate)foreign : (fmi2FMUstate)(uintptr_t)v;
}

static uint64_t state_to(fmi2FMUstate state)
{
    return state == (fmi2FMUstate)foreign ? WIRE_FOREIGN_STATE : (uint64_t)(uintptr_t)state;
}

static void get_status(Wire *w)
{
    int kind = get_i32(w), type = get_i32(w);
    fmi2Status status = fmi2Error, s = 0;
    fmi2Real r = 0;
    fmi2Integer i = 0;
    fmi2Boolean b = 0;
    fmi2String str = NULL;
    switch (type) {
    case STATUS_STATUS: status = fmu.get_status(component, kind, &s); break;
    case STATUS_REAL: status = fmu.get_real_status(component, kind, &r); break;
    case STATUS_INTEGER: status = fmu.get_integer_status(component, kind, &i); break;
    case STATUS_BOOLEAN: status = fmu.get_boolean_status(component, kind, &b); break;
    case STATUS_STRING: status = fmu.get_string_status(component, kind, &str); break;
    }
    reply_status(status);
    put_i32(&tx, s);
    put_f64(&tx, r);
    put_i32(&tx, i);
    put_i32(&tx, b);
    put_str(&tx, str);
}

static void instantiate(Wire *w)
{
    const char *name = get_str(w), *guid, *resources;
    int type, visible, logging_on;
    type = get_i32(w);
    guid = get_str(w);
    resources = get_str(w);
    visible = get_i32(w);
    logging_on = get_i32(w);
    if (w->bad) {
        reply_status(fmi2Error);
        return;
    }
    if (load_error[0]) {
        logger(NULL, name, fmi2Error, "logStatusError", "%s", load_error);
        reply_status(fmi2Error);
        return;
    }
    component = fmu.instantiate(name, type, guid, resources, &callbacks, visible, logging_on);
    reply_status(component ? fmi2OK : fmi2Error);
}

static void serve(uint32_t op, Wire *w)
{
    size_t size, n;
    fmi2FMUstate state;
    fmi2Status status;
    switch (op) {
    case OP_INSTANTIATE: instantiate(w); break;
    case OP_SET_DEBUG_LOGGING: {
        int on = get_i32(w), present;
        n = (size_t)get_u64(w);
        present = (int)get_u32(w);
        fmi2String *categories = present ? scratch(n * sizeof *categories + 1) : NULL;
        for (size_t i = 0; categories && i < n; ++i)
            categories[i] = get_str(w);
        reply_status(w->bad || (present && !categories) ? fmi2Error
                     : fmu.set_debug_logging(component, on, n, categories));
        break;
    }
    case OP_SETUP_EXPERIMENT: {
        int tol_defined = get_i32(w);
        double tol = get_f64(w), start = get_f64(w);
        int stop_defined = get_i32(w);
        double stop = get_f64(w);
        reply_status(fmu.setup_experiment(component, tol_defined, tol, start, stop_defined,
                                          stop));
        break;
    }
    case OP_ENTER_INITIALIZATION_MODE: case OP_EXIT_INITIALIZATION_MODE: case OP_TERMINATE:
    case OP_RESET:
        reply_status(fmu.life[op - OP_ENTER_INITIALIZATION_MODE](component));
        break;
    case OP_GET_REAL: get_values(w, (GetFn)fmu.get_real, sizeof(fmi2Real)); break;
    case OP_GET_INTEGER: get_values(w, (GetFn)fmu.get_integer, sizeof(fmi2Integer)); break;
    case OP_GET_BOOLEAN: get_values(w, (GetFn)fmu.get_boolean, sizeof(fmi2Boolean)); break;
    case OP_GET_STRING: get_strings(w); break;
    case OP_SET_REAL: set_values(w, (SetFn)fmu.set_real, sizeof(fmi2Real)); break;
    case OP_SET_INTEGER: set_values(w, (SetFn)fmu.set_integer, sizeof(fmi2Integer)); break;
    case OP_SET_BOOLEAN: set_values(w, (SetFn)fmu.set_boolean, sizeof(fmi2Boolean)); break;
    case OP_SET_STRING: set_strings(w); break;
    case OP_GET_FMU_STATE: /* u32 non-NULL argument, u64 *state (the worker's, or 0) */
        if (!get_u32(w)) {
            reply_status(fmu.get_fmu_state(component, NULL));
            put_u64(&tx, 0);
            break;
        }
        state = state_from(w);
        status = fmu.get_fmu_state(component, &state);
        reply_status(status);
        put_u64(&tx, state_to(state));
        break;
    case OP_SET_FMU_STATE:
        state = state_from(w);
        reply_status(fmu.set_fmu_state(component, state));
        break;
    case OP_FREE_FMU_STATE:
        if (!get_u32(w)) {
            reply_status(fmu.free_fmu_state(component, NULL));
            break;
        }
        state = state_from(w);
        status = fmu.free_fmu_state(component, &state);
        reply_status(status);
        put_u64(&tx, state_to(state));
        break;
    case OP_SERIALIZED_FMU_STATE_SIZE:
        state = state_from(w);
        size = 0;
        status = fmu.serialized_fmu_state_size(component, state, get_u32(w) ? &size : NULL);
        reply_status(status);
        put_u64(&tx, size);
        break;
    case OP_SERIALIZE_FMU_STATE: { /* u64 state, u32 buffer present, u64 size */
        fmi2Byte *bytes;
        state = state_from(w);
        int present = (int)get_u32(w);
        size = (size_t)get_u64(w);
        bytes = present ? scratch(size + 1) : NULL;
        if (present && !bytes) {
            reply_status(fmi2Error);
            break;
        }
        if (bytes)
            memset(bytes, 0, size);
        status = fmu.serialize_fmu_state(component, state, bytes, size);
        reply_status(status);
        put_u32(&tx, bytes != NULL);
        if (bytes)
            put(&tx, bytes, size);
        break;
    }
    case OP_DESERIALIZE_FMU_STATE: { /* u64 size, u32 bytes present, bytes, u32 state wanted */
        const fmi2Byte *bytes;
        size = (size_t)get_u64(w);
        bytes = array(w, size, 1);
        int want = (int)get_u32(w);
        state = NULL;
        if (w->bad) {
            reply_status(fmi2Error);
            break;
        }
        status = fmu.deserialize_fmu_state(component, bytes, size, want ? &state : NULL);
        reply_status(status);
        put_u64(&tx, state_to(state));
        break;
    }
    case OP_DO_STEP: {
        double t = get_f64(w), h = get_f64(w);
        int no_prior = get_i32(w);
        reply_status(fmu.do_step(component, t, h, no_prior));
        break;
    }
    case OP_GET_STATUS: get_status(w); break;
    default: reply_status(fmi2Error); break;
    }
}

int main(int argc, char **argv)
{
    uint32_t op;
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: " AUVTRACK_WORKER_EXECUTABLE " MODEL_SO [PARENT_PID] "
                "(started by the FMU's binary, with a socket as file descriptor %d)\n", fd);
        return 64;
    }
    if (argc == 3) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != (pid_t)strtol(argv[2], NULL, 10))
            _exit(0); /* the host died before the line above */
    }
    signal(SIGPIPE, SIG_IGN);
    load(argv[1]);
    while ((op = wire_recv(fd, &rx)) != 0) {
        if (op == OP_FREE_INSTANCE) {
            if (component)
                fmu.free_instance(component);
            component = NULL;
            reply_status(fmi2OK);
            wire_end(&tx);
            wire_send(fd, &tx);
            _exit(0);
        }
        serve(op, &rx);
        wire_end(&tx);
        if (wire_send(fd, &tx) != 0)
            break;
    }
    _exit(0); /* the host closed its end: it exited, died or freed the instance */
}
