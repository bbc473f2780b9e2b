/* The FMU's binary in a host that cannot run it in its own process (it runs another
 * Python): every instance runs in a worker process of its own, and each fmi2* call of the
 * instance is forwarded to it (docs/design.md, "The worker process"). Part of
 * binaries/linux64/<model>.so (fmi2_entry.c chooses this runtime in place of
 * auvtrack_python.so's); the worker is binaries/linux64/auvtrack_fmu_worker (fmi2_worker.c),
 * the protocol fmi2_worker.h.
 *
 * fmi2Instantiate starts the worker with posix_spawn (no fork of the host, which may run
 * Python threads): its own process group (a Ctrl-C in the host's terminal reaches the host
 * only), default signal dispositions and an empty signal mask, stdin /dev/null, stdout the
 * host's stderr, no other file of the host, and an environment of only what the FMU reads
 * (WORKER_ENVIRONMENT) plus AUVTRACK_FMU_ISOLATE=never. Log messages of the FMU arrive during the call that logged
 * them and go to the host's logger with their status and category, as "%s"; strings that
 * fmi2GetString/fmi2GetStringStatus return are copies owned by the instance until its next
 * call; FMU states are the worker's, behind a handle of ours; serialized states are copied.
 *
 * The worker's end: fmi2FreeInstance frees the instance there, closes the socket and reaps
 * the worker. If the host exits or dies, the worker reads end of file and exits (and, when
 * spawned from the host's main thread, the kernel kills it: PR_SET_PDEATHSIG). If the
 * worker dies during a call, the call returns fmi2Fatal with one fmi2Fatal message naming
 * how it ended (the signal), and every later call but fmi2FreeInstance returns fmi2Fatal.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/auxv.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fmi2_worker.h"

extern char **environ;

#define REMOTE_MAGIC 0x574b5231u
#define REMOTE_STATE_MAGIC 0x574b5331u

typedef struct {
    unsigned int magic;
    int fd;                     /* our end of the socketpair, -1 once closed */
    pid_t pid;                  /* the worker, 0 once reaped */
    int fatal;                  /* the worker died */
    char *name;
    fmi2CallbackFunctions host;
    Wire tx, rx;
    char *strings;              /* what the last fmi2GetString(Status) returned */
    size_t strings_cap;
} Remote;

typedef struct {
    unsigned int magic;
    Remote *owner;
    uint64_t handle;            /* the worker's state */
} RemoteState;

static char worker_path[PATH_MAX + 64], binary_path[PATH_MAX];
static char loader_path[PATH_MAX]; /* "" or the dynamic loader that runs the worker */

/* What the worker's environment carries over from the host's: the FMU's configuration
 * (AUVTRACK_FMU_PYTHON), what the dynamic linker and the C library read, and the thread
 * counts of the numerical libraries the FMU's numpy and scipy use. */
static const char *const WORKER_ENVIRONMENT[] = {
    "AUVTRACK_FMU_PYTHON=", "LD_LIBRARY_PATH=", "HOME=", "TMPDIR=", "TZ=", "LANG=", "LC_",
    "OPENBLAS_", "OMP_", "MKL_", "GOTO_NUM_THREADS=",
};

/* ---- the worker's life ------------------------------------------------------------------ */

static void log_text(const Remote *r, fmi2Status status, const char *category,
                     const char *text)
{
    if (r->host.logger)
        r->host.logger(r->host.componentEnvironment, r->name, status, category, "%s", text);
}

static char **worker_environment(void)
{
    size_t n = 0, k = 0;
    char **env;
    for (char **e = environ; e && *e; ++e)
        ++n;
    if (!(env = calloc(n + 2, sizeof *env)))
        return NULL;
    env[k++] = "AUVTRACK_FMU_ISOLATE=never";
    for (char **e = environ; e && *e; ++e)
        for (size_t i = 0; i < sizeof WORKER_ENVIRONMENT / sizeof *WORKER_ENVIRONMENT; ++i)
            if (strncmp(*e, WORKER_ENVIRONMENT[i], strlen(WORKER_ENVIRONMENT[i])) == 0) {
                env[k++] = *e;
                break;
            }
    env[k] = NULL;
    return env;
}

/* Start the worker of R (R->fd, R->pid); 0 done, else errno's value. */
static int spawn(Remote *r)
{
    int sv[2], child, rc;
    char parent[32];
    char *argv[] = {loader_path, worker_path, binary_path, NULL, NULL};
    char **args = loader_path[0] ? argv : argv + 1;
    char **env;
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attr;
    sigset_t none, all;

    if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
        return errno;
    child = sv[1];
    if (child == AUVTRACK_WORKER_FD) { /* dup2 onto itself would keep FD_CLOEXEC */
        child = fcntl(sv[1], F_DUPFD_CLOEXEC, AUVTRACK_WORKER_FD + 1);
        close(sv[1]);
        if (child < 0) {
            rc = errno;
            close(sv[0]);
            return rc;
        }
    }
    if (syscall(SYS_gettid) == getpid()) { /* the main thread: PR_SET_PDEATHSIG is safe */
        snprintf(parent, sizeof parent, "%ld", (long)getpid());
        argv[3] = parent;
    }
    if (!(env = worker_environment())) {
        close(sv[0]);
        close(child);
        return ENOMEM;
    }
    sigemptyset(&none);
    sigfillset(&all);
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    if (fcntl(2, F_GETFD) != -1) {
        posix_spawn_file_actions_adddup2(&actions, 2, 1);
    } else { /* the host has no stderr */
        posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
        posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    }
    posix_spawn_file_actions_adddup2(&actions, child, AUVTRACK_WORKER_FD);
#ifdef __GLIBC__
#if __GLIBC_PREREQ(2, 34)
    /* no other file of the host (a C host's pipes need not be close-on-exec): else the
     * worker would hold them open, and whoever reads them would wait for it */
    posix_spawn_file_actions_addclosefrom_np(&actions, AUVTRACK_WORKER_FD + 1);
#endif
#endif
    posix_spawnattr_init(&attr);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF
                             | POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &all);
    posix_spawnattr_setpgroup(&attr, 0);
    rc = posix_spawn(&r->pid, args[0], &actions, &attr, args, env);
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&actions);
    free(env);
    close(child);
    if (rc != 0) {
        close(sv[0]);
        r->pid = 0;
        return rc;
    }
    r->fd = sv[0];
    return 0;
}

/* Close our end and wait for the worker to end; how it ended, as text, into HOW. */
static void reap(Remote *r, char *how, size_t size)
{
    int status;
    pid_t done;
    if (r->fd >= 0)
        close(r->fd);
    r->fd = -1;
    if (!r->pid) {
        snprintf(how, size, "ended before");
        return;
    }
    do
        done = waitpid(r->pid, &status, 0);
    while (done < 0 && errno == EINTR);
    if (done < 0)
        snprintf(how, size, "ended (its exit status is unknown: %s)", strerror(errno));
    else if (WIFSIGNALED(status))
        snprintf(how, size, "was killed by signal %d (%s)", WTERMSIG(status),
                 strsignal(WTERMSIG(status)));
    else
        snprintf(how, size, "exited with status %d", WEXITSTATUS(status));
    r->pid = 0;
}

/* The worker is gone (the socket failed): one fmi2Fatal message, fmi2Fatal. */
static fmi2Status died(Remote *r, const char *function)
{
    char how[256], text[512];
    pid_t pid = r->pid;
    reap(r, how, sizeof how);
    r->fatal = 1;
    snprintf(text, sizeof text, "%s: the FMU's worker process (pid %ld) %s; the instance is "
             "unusable, only fmi2FreeInstance may be called", function, (long)pid, how);
    log_text(r, fmi2Fatal, "logStatusFatal", text);
    return fmi2Fatal;
}

/* ---- one call ------------------------------------------------------------------------------ */

static Remote *remote_of(fmi2Component c)
{
    Remote *r = (Remote *)c;
    return r && r->magic == REMOTE_MAGIC ? r : NULL;
}

/* fmi2OK: R may call FUNCTION (its request then begins in R->tx); else the status. */
static fmi2Status begin(Remote *r, uint32_t op, const char *function)
{
    if (!r)
        return fmi2Error; /* not an instance of this FMU: nothing to log through */
    if (r->fatal) {
        char text[256];
        snprintf(text, sizeof text, "%s: the instance failed fatally before; only "
                 "fmi2FreeInstance may be called", function);
        log_text(r, fmi2Fatal, "logStatusFatal", text);
        return fmi2Fatal;
    }
    wire_begin(&r->tx, op);
    return fmi2OK;
}

/* Send R->tx, hand the log messages that come back to the host's logger, and return the
 * reply's status (R->rx is then at the reply's results). */
static fmi2Status call(Remote *r, const char *function)
{
    wire_end(&r->tx);
    if (wire_send(r->fd, &r->tx) != 0)
        return died(r, function);
    for (;;) {
        uint32_t kind = wire_recv(r->fd, &r->rx);
        if (kind == FRAME_LOG) {
            fmi2Status status = get_i32(&r->rx);
            const char *category = get_str(&r->rx), *text = get_str(&r->rx);
            log_text(r, status, category ? category : "", text ? text : "");
        } else if (kind == FRAME_REPLY) {
            fmi2Status status = get_i32(&r->rx);
            return r->rx.bad ? fmi2Error : status;
        } else {
            return died(r, function);
        }
    }
}

#define BEGIN(r, op, function)                                                              \
    do {                                                                                  \
        fmi2Status refused_ = begin(r, op, function);                                     \
        if (refused_ != fmi2OK)                                                           \
            return refused_;                                                              \
    } while (0)

/* An array argument: u32 present, then its bytes. */
static void put_array(Wire *w, const void *values, size_t n, size_t size)
{
    put_u32(w, values != NULL);
    if (values)
        put(w, values, n * size);
}

/* Keep N bytes at P as the instance's strings (until its next call); NULL if out of memory. */
static char *keep(Remote *r, size_t n)
{
    if (n > r->strings_cap) {
        char *grown = realloc(r->strings, n);
        if (!grown)
            return NULL;
        r->strings = grown;
        r->strings_cap = n;
    }
    return r->strings;
}

/* ---- the FMI functions --------------------------------------------------------------------- */

static int start(const AuvtrackConfig *config, char *error, size_t size)
{
    (void)config;
    (void)error;
    (void)size;
    return 0;
}

static void destroy(Remote *r)
{
    free(r->tx.data);
    free(r->rx.data);
    free(r->strings);
    free(r->name);
    r->magic = 0;
    free(r);
}

static fmi2Component instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                 fmi2String resources, const fmi2CallbackFunctions *cb,
                                 fmi2Boolean visible, fmi2Boolean logging_on)
{
    char text[PATH_MAX + 256], how[256];
    Remote *r;
    int rc;
    if (!cb)
        return NULL; /* FMI 2.0 requires the callbacks; nothing to log through */
    if (!(r = calloc(1, sizeof *r)) || !(r->name = strdup(name ? name : ""))) {
        free(r);
        if (cb->logger)
            cb->logger(cb->componentEnvironment, name ? name : "", fmi2Error,
                       "logStatusError", "%s", "fmi2Instantiate: out of memory");
        return NULL;
    }
    r->magic = REMOTE_MAGIC;
    r->host = *cb;
    r->fd = -1;
    if ((rc = spawn(r)) != 0) {
        snprintf(text, sizeof text, "fmi2Instantiate: cannot start the FMU's worker process "
                 "%s: %s", worker_path, strerror(rc));
        log_text(r, fmi2Error, "logStatusError", text);
        destroy(r);
        return NULL;
    }
    wire_begin(&r->tx, OP_INSTANTIATE);
    put_str(&r->tx, name);
    put_i32(&r->tx, type);
    put_str(&r->tx, guid);
    put_str(&r->tx, resources);
    put_i32(&r->tx, visible);
    put_i32(&r->tx, logging_on);
    if (call(r, "fmi2Instantiate") != fmi2OK) {
        reap(r, how, sizeof how);
        destroy(r);
        return NULL;
    }
    return r;
}

static void free_instance(fmi2Component c)
{
    Remote *r = remote_of(c);
    char how[256];
    if (!r)
        return;
    if (!r->fatal) {
        wire_begin(&r->tx, OP_FREE_INSTANCE);
        call(r, "fmi2FreeInstance");
    }
    reap(r, how, sizeof how);
    destroy(r);
}

static fmi2Status set_debug_logging(fmi2Component c, fmi2Boolean on, size_t n,
                                    const fmi2String categories[])
{
    Remote *r = remote_of(c);
    BEGIN(r, OP_SET_DEBUG_LOGGING, "fmi2SetDebugLogging");
    put_i32(&r->tx, on);
    put_u64(&r->tx, n);
    put_u32(&r->tx, categories != NULL);
    for (size_t i = 0; categories && i < n; ++i)
        put_str(&r->tx, categories[i]);
    return call(r, "fmi2SetDebugLogging");
}

static fmi2Status setup_experiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                   fmi2Real start_time, fmi2Boolean stop_defined,
                                   fmi2Real stop)
{
    Remote *r = remote_of(c);
    BEGIN(r, OP_SETUP_EXPERIMENT, "fmi2SetupExperiment");
    put_i32(&r->tx, tol_defined);
    put_f64(&r->tx, tol);
    put_f64(&r->tx, start_time);
    put_i32(&r->tx, stop_defined);
    put_f64(&r->tx, stop);
    return call(r, "fmi2SetupExperiment");
}

#define LIFE_CYCLE(NAME, OP, FUNCTION)                                                      \
    static fmi2Status NAME(fmi2Component c)                                               \
    {                                                                                     \
        Remote *r = remote_of(c);                                                         \
        BEGIN(r, OP, FUNCTION);                                                           \
        return call(r, FUNCTION);                                                         \
    }
LIFE_CYCLE(enter_initialization_mode, OP_ENTER_INITIALIZATION_MODE,
           "fmi2EnterInitializationMode")
LIFE_CYCLE(exit_initialization_mode, OP_EXIT_INITIALIZATION_MODE, "fmi2ExitInitializationMode")
LIFE_CYCLE(terminate, OP_TERMINATE, "fmi2Terminate")
LIFE_CYCLE(reset, OP_RESET, "fmi2Reset")

#define GET_SET(TYPE, NAME, METHOD, OP_GET, OP_SET)                                        \
    static fmi2Status get_##METHOD(fmi2Component c, const fmi2ValueReference vr[],       \
                                   size_t n, TYPE value[])                                \
    {                                                                                     \
        Remote *r = remote_of(c);                                                         \
        fmi2Status status;                                                                \
        const void *got;                                                                  \
        BEGIN(r, OP_GET, "fmi2Get" #NAME);                                                \
        put_u64(&r->tx, n);                                                               \
        put_array(&r->tx, vr, n, sizeof *vr);                                             \
        put_u32(&r->tx, value != NULL);                                                   \
        status = call(r, "fmi2Get" #NAME);                                                \
        if (value && status < fmi2Error && (got = get(&r->rx, n * sizeof(TYPE))))        \
            memcpy(value, got, n * sizeof(TYPE));                                         \
        return status;                                                                    \
    }                                                                                     \
    static fmi2Status set_##METHOD(fmi2Component c, const fmi2ValueReference vr[],       \
                                   size_t n, const TYPE value[])                          \
    {                                                                                     \
        Remote *r = remote_of(c);                                                         \
        BEGIN(r, OP_SET, "fmi2Set" #NAME);                                                \
        put_u64(&r->tx, n);                                                               \
        put_array(&r->tx, vr, n, sizeof *vr);                                             \
        put_array(&r->tx, value, n, sizeof(TYPE));                                        \
        return call(r, "fmi2Set" #NAME);                                                  \
    }
GET_SET(fmi2Real, Real, real, OP_GET_REAL, OP_SET_REAL)
GET_SET(fmi2Integer, Integer, integer, OP_GET_INTEGER, OP_SET_INTEGER)
GET_SET(fmi2Boolean, Boolean, boolean, OP_GET_BOOLEAN, OP_SET_BOOLEAN)

/* The strings of the reply (N str), copied into R's strings; VALUE[i] point there. */
static void take_strings(Remote *r, size_t n, fmi2String value[])
{
    size_t at = r->rx.pos, total = 0;
    char *to;
    for (size_t i = 0; i < n && !r->rx.bad; ++i) {
        const char *s = get_str(&r->rx);
        total += s ? strlen(s) + 1 : 0;
    }
    if (r->rx.bad || !(to = keep(r, total + 1)))
        return;
    r->rx.pos = at;
    for (size_t i = 0; i < n; ++i) {
        const char *s = get_str(&r->rx);
        value[i] = s ? strcpy(to, s) : NULL;
        to += s ? strlen(s) + 1 : 0;
    }
}

static fmi2Status get_string(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             fmi2String value[])
{
    Remote *r = remote_of(c);
    fmi2Status status;
    BEGIN(r, OP_GET_STRING, "fmi2GetString");
    put_u64(&r->tx, n);
    put_array(&r->tx, vr, n, sizeof *vr);
    put_u32(&r->tx, value != NULL);
    status = call(r, "fmi2GetString");
    if (value && status < fmi2Error)
        take_strings(r, n, value);
    return status;
}

static fmi2Status set_string(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             const fmi2String value[])
{
    Remote *r = remote_of(c);
    BEGIN(r, OP_SET_STRING, "fmi2SetString");
    put_u64(&r->tx, n);
    put_array(&r->tx, vr, n, sizeof *vr);
    put_u32(&r->tx, value != NULL);
    for (size_t i = 0; value && i < n; ++i)
        put_str(&r->tx, value[i]);
    return call(r, "fmi2SetString");
}

/* ---- FMU state: a RemoteState around the worker's pointer ------------------------------------ */

static RemoteState *remote_state(Remote *r, fmi2FMUstate s)
{
    RemoteState *state = (RemoteState *)s;
    return state && state->magic == REMOTE_STATE_MAGIC && state->owner == r ? state : NULL;
}

/* S as the worker knows it: its pointer, 0 for NULL, WIRE_FOREIGN_STATE for not ours */
static uint64_t state_handle(Remote *r, fmi2FMUstate s)
{
    RemoteState *state = remote_state(r, s);
    return !s ? 0 : state ? state->handle : WIRE_FOREIGN_STATE;
}

static int is_state(uint64_t handle) { return handle != 0 && handle != WIRE_FOREIGN_STATE; }

/* *S becomes (or stays) a handle of the worker's state HANDLE; 0 done, -1 out of memory */
static int hold_state(Remote *r, fmi2FMUstate *s, uint64_t handle)
{
    RemoteState *state = remote_state(r, *s);
    if (!state) {
        if (!(state = calloc(1, sizeof *state)))
            return -1;
        state->magic = REMOTE_STATE_MAGIC;
        state->owner = r;
        *s = state;
    }
    state->handle = handle;
    return 0;
}

static fmi2Status out_of_memory(Remote *r, const char *function)
{
    char text[256];
    snprintf(text, sizeof text, "%s: out of memory", function);
    log_text(r, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

static fmi2Status get_fmu_state(fmi2Component c, fmi2FMUstate *s)
{
    Remote *r = remote_of(c);
    fmi2Status status;
    uint64_t handle;
    BEGIN(r, OP_GET_FMU_STATE, "fmi2GetFMUstate");
    put_u32(&r->tx, s != NULL);
    if (s)
        put_u64(&r->tx, state_handle(r, *s));
    status = call(r, "fmi2GetFMUstate");
    handle = r->fatal ? 0 : get_u64(&r->rx);
    if (s && is_state(handle) && status <= fmi2Warning && hold_state(r, s, handle) != 0)
        return out_of_memory(r, "fmi2GetFMUstate");
    return status;
}

static fmi2Status set_fmu_state(fmi2Component c, fmi2FMUstate s)
{
    Remote *r = remote_of(c);
    BEGIN(r, OP_SET_FMU_STATE, "fmi2SetFMUstate");
    put_u64(&r->tx, state_handle(r, s));
    return call(r, "fmi2SetFMUstate");
}

static fmi2Status free_fmu_state(fmi2Component c, fmi2FMUstate *s)
{
    Remote *r = remote_of(c);
    fmi2Status status;
    BEGIN(r, OP_FREE_FMU_STATE, "fmi2FreeFMUstate");
    put_u32(&r->tx, s != NULL);
    if (s)
        put_u64(&r->tx, state_handle(r, *s));
    status = call(r, "fmi2FreeFMUstate");
    if (s && !r->fatal && get_u64(&r->rx) == 0 && remote_state(r, *s)) {
        RemoteState *state = remote_state(r, *s);
        state->magic = 0;
        free(state);
        *s = NULL;
    }
    return status;
}

static fmi2Status serialized_fmu_state_size(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    Remote *r = remote_of(c);
    fmi2Status status;
    uint64_t got;
    BEGIN(r, OP_SERIALIZED_FMU_STATE_SIZE, "fmi2SerializedFMUstateSize");
    put_u64(&r->tx, state_handle(r, s));
    put_u32(&r->tx, size != NULL);
    status = call(r, "fmi2SerializedFMUstateSize");
    got = r->fatal ? 0 : get_u64(&r->rx);
    if (size && !r->fatal && status <= fmi2Warning)
        *size = (size_t)got;
    return status;
}

static fmi2Status serialize_fmu_state(fmi2Component c, fmi2FMUstate s, fmi2Byte out[],
                                      size_t size)
{
    Remote *r = remote_of(c);
    fmi2Status status;
    const void *bytes;
    BEGIN(r, OP_SERIALIZE_FMU_STATE, "fmi2SerializeFMUstate");
    put_u64(&r->tx, state_handle(r, s));
    put_u32(&r->tx, out != NULL);
    put_u64(&r->tx, size);
    status = call(r, "fmi2SerializeFMUstate");
    if (out && status < fmi2Error && get_u32(&r->rx) && (bytes = get(&r->rx, size)))
        memcpy(out, bytes, size);
    return status;
}

static fmi2Status deserialize_fmu_state(fmi2Component c, const fmi2Byte data[], size_t size,
                                        fmi2FMUstate *s)
{
    Remote *r = remote_of(c);
    fmi2Status status;
    uint64_t handle;
    fmi2FMUstate fresh = NULL;
    BEGIN(r, OP_DESERIALIZE_FMU_STATE, "fmi2DeSerializeFMUstate");
    put_u64(&r->tx, size);
    put_array(&r->tx, data, size, 1);
    put_u32(&r->tx, s != NULL);
    status = call(r, "fmi2DeSerializeFMUstate");
    handle = r->fatal ? 0 : get_u64(&r->rx);
    if (s && is_state(handle) && status <= fmi2Warning) {
        if (hold_state(r, &fresh, handle) != 0) /* a new state, as in-process */
            return out_of_memory(r, "fmi2DeSerializeFMUstate");
        *s = fresh;
    }
    return status;
}

/* ---- stepping and statuses ------------------------------------------------------------------ */

static fmi2Status do_step(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Remote *r = remote_of(c);
    BEGIN(r, OP_DO_STEP, "fmi2DoStep");
    put_f64(&r->tx, t);
    put_f64(&r->tx, h);
    put_i32(&r->tx, no_prior);
    return call(r, "fmi2DoStep");
}

static fmi2Status get_status(fmi2Component c, fmi2StatusKind kind, int type, void *value)
{
    static const char *const names[] = {"fmi2GetStatus", "fmi2GetRealStatus",
        "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus"};
    Remote *r = remote_of(c);
    const char *function = type >= 0 && type <= STATUS_STRING ? names[type] : names[0];
    fmi2Status status, s;
    fmi2Real real;
    fmi2Integer integer;
    fmi2Boolean boolean;
    const char *text;
    BEGIN(r, OP_GET_STATUS, function);
    put_i32(&r->tx, kind);
    put_i32(&r->tx, type);
    status = call(r, function);
    if (r->fatal || !value)
        return status;
    s = get_i32(&r->rx);
    real = get_f64(&r->rx);
    integer = get_i32(&r->rx);
    boolean = get_i32(&r->rx);
    text = get_str(&r->rx);
    if (r->rx.bad || status > fmi2Warning)
        return status;
    switch (type) {
    case STATUS_STATUS: *(fmi2Status *)value = s; break;
    case STATUS_REAL: *(fmi2Real *)value = real; break;
    case STATUS_INTEGER: *(fmi2Integer *)value = integer; break;
    case STATUS_BOOLEAN: *(fmi2Boolean *)value = boolean; break;
    case STATUS_STRING: {
        char *copy = text ? keep(r, strlen(text) + 1) : NULL;
        *(fmi2String *)value = copy ? strcpy(copy, text) : NULL;
        break;
    }
    }
    return status;
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *why)
{
    Remote *r = remote_of(c);
    char text[256];
    if (!r)
        return fmi2Error;
    snprintf(text, sizeof text, "%s is not supported (%s)", function, why);
    log_text(r, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

static const AuvtrackRuntime RUNTIME = {
    AUVTRACK_RUNTIME_ABI, start, instantiate, free_instance, set_debug_logging,
    setup_experiment, enter_initialization_mode, exit_initialization_mode, terminate, reset,
    get_real, get_integer, get_boolean, get_string, set_real, set_integer, set_boolean,
    set_string, get_fmu_state, set_fmu_state, free_fmu_state, serialized_fmu_state_size,
    serialize_fmu_state, deserialize_fmu_state, unsupported, do_step, get_status,
};

/* The dynamic loader of this process (it runs a program that is not executable: Python's
 * zipfile, and so fmpy, extracts an FMU without the files' modes), "" if not found. */
static void find_loader(void)
{
    Dl_info info;
    void *base = (void *)getauxval(AT_BASE);
    loader_path[0] = '\0';
    if (base && dladdr(base, &info) && info.dli_fname && info.dli_fname[0] == '/')
        snprintf(loader_path, sizeof loader_path, "%s", info.dli_fname);
}

const AuvtrackRuntime *auvtrack_worker_runtime(const char *binary, char *error, size_t size)
{
    const char *slash = strrchr(binary, '/');
    snprintf(binary_path, sizeof binary_path, "%s", binary);
    snprintf(worker_path, sizeof worker_path, "%.*s/" AUVTRACK_WORKER_EXECUTABLE,
             slash ? (int)(slash - binary) : 1, slash ? binary : ".");
    loader_path[0] = '\0';
    if (access(worker_path, X_OK) == 0)
        return &RUNTIME;
    if (access(worker_path, R_OK) != 0) {
        snprintf(error, size, "this process runs a Python the FMU cannot join, and the FMU's "
                 "worker process %s is missing (%s): is this FMU extracted whole?",
                 worker_path, strerror(errno));
        return NULL;
    }
    find_loader();
    if (!loader_path[0]) {
        snprintf(error, size, "this process runs a Python the FMU cannot join, and the FMU's "
                 "worker process %s is not executable (extracted without its mode?) and "
                 "this process's dynamic loader is not found to run it", worker_path);
        return NULL;
    }
    return &RUNTIME;
}
