/* A test FMU that fails on request at any one FMI 2.0 call (co-simulation, written by hand),
 * for the master's fault matrix (tests/master/test_master_faults.py, docs/master.md "Faults
 * at FMI calls").
 *
 * Variables (value references per type): Real 0 r_in (input), 1 r_out = the FMU's time
 * (output); Integer 0 i_in, 1 i_out = the steps taken; Boolean 0 b_in, 1 b_out = the steps
 * are odd; String 0 s_in, 1 s_out = "n=<steps>". Outputs depend on no input (they change in
 * fmi2DoStep only), so a system may connect them to the FMU's own inputs. It can get, set
 * and free its FMU state (a copy of its variables), not serialize it.
 *
 * Which call fails, and how, is read from the environment variable FAULTY_FMU when
 * fmi2Instantiate is called: entries "INSTANCE:FUNCTION:KIND[@T]" separated by ";", e.g.
 * "F:fmi2DoStep:error@0.3" or "F:fmi2DoStep:discard@0.2;F:fmi2SetFMUstate:fatal".
 * An environment variable, not parameters: fmi2Instantiate and fmi2SetupExperiment are
 * called before any variable can be set, and a NULL instance has no variables at all; the
 * instance name (INSTANCE, or "*" for any) picks one instance among several of the FMU, and
 * a worker process inherits the master's environment. FUNCTION is an FMI 2.0 name
 * (fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode,
 * fmi2ExitInitializationMode, fmi2Get/SetReal/Integer/Boolean/String, fmi2DoStep,
 * fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate, fmi2Terminate, fmi2FreeInstance).
 * KIND: error, fatal, discard (the call logs "injected KIND in FUNCTION at t = <t>" and
 * returns fmi2Error, fmi2Fatal or fmi2Discard), null (fmi2Instantiate returns NULL), crash
 * (a write through a null pointer: SIGSEGV), hang (the call never returns: it sleeps,
 * without using the CPU, through every signal but SIGKILL; it first creates the file that
 * FAULTY_FMU_HANGING names, if set, to tell a test it hangs). A fault fires once, at the
 * first call of FUNCTION made when the FMU's time is at least T (default: the first call);
 * the calls after it behave normally. Kinds a function cannot give (fmi2Error from the
 * void fmi2FreeInstance, NULL from anything but fmi2Instantiate) are ignored.
 *
 * Faults from outside the FMI statuses (docs/master.md "Faults from outside the FMI
 * statuses"): exit (exit(0)), abort, fork (a child that sleeps 60 s, its pid written to the
 * file FAULTY_FMU_CHILD names), block (SIGINT, SIGTERM and SIGHUP blocked in the calling
 * thread), ignore (the three set to SIG_IGN), catch (handlers of its own that do nothing),
 * thread (a detached thread that calls the logger every 20 ms, after fmi2FreeInstance
 * too), leak (memory taken and touched until malloc fails, never freed), closestd (fds 0-2
 * closed), closeall (every fd from 3 closed), noise (1 MB each on stdout and stderr), nan
 * (r_out is NaN from then on): the call then goes on as usual, and the faults named after it
 * for the same call fire too (e.g. "F:fmi2DoStep:ignore@0.1;F:fmi2DoStep:hang@0.1").
 * logthread (a message from another thread), logfmt (a message full of % and {}), logutf8
 * (invalid UTF-8), loghuge (a 10 MB message): logged with fmi2Error, which the call then
 * returns; logmany: 100000 messages (fmi2OK); bogus: the call returns 42, no FMI status;
 * corrupt: the heap's bookkeeping before the instance is overwritten (fmi2FreeInstance's
 * free fails).
 * The FMI 2.0 types are declared here (same ABI as the standard's headers).
 */
#define _POSIX_C_SOURCE 200809L /* strtok_r, sigaction, nanosleep */
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *C;
typedef int S;
typedef unsigned int VR;
enum { OK, WARNING, DISCARD, ERROR, FATAL };
typedef void (*Logger)(void *, const char *, S, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *allocate, *free, *step_finished, *environment;
} Callbacks;

enum { K_NONE, K_ERROR, K_FATAL, K_DISCARD, K_NULL, K_CRASH, K_HANG,
       /* faults from outside the FMI statuses (they do not change the call's status) */
       K_EXIT, K_ABORT, K_FORK, K_BLOCK, K_IGNORE, K_CATCH, K_THREAD, K_LOGTHREAD,
       K_LOGFMT, K_LOGUTF8, K_LOGHUGE, K_LOGMANY, K_LEAK, K_CLOSESTD, K_CLOSEALL, K_NOISE,
       K_NAN, K_BOGUS, K_CORRUPT, K_LAST = K_CORRUPT };
static const char *const KINDS[] = {"", "error", "fatal", "discard", "null", "crash", "hang",
    "exit", "abort", "fork", "block", "ignore", "catch", "thread", "logthread", "logfmt",
    "logutf8", "loghuge", "logmany", "leak", "closestd", "closeall", "noise", "nan", "bogus",
    "corrupt"};
#define MAX_FAULTS 8

typedef struct {
    char function[40];
    int kind;
    double at;
} Fault;

typedef struct {
    double t, r_in;
    int steps, i_in, b_in;
    char s_in[64], s_out[64];
} Vars;

typedef struct {
    Vars v;
    int nan;
    Fault faults[MAX_FAULTS];
    int count;
    Logger logger;
    void *environment;
    char name[64];
} Model;

static int *volatile nowhere; /* NULL, unknown to the compiler */

/* The faults of FAULTY_FMU meant for instance ``name``. */
static int parse(const char *name, Fault *faults)
{
    const char *spec = getenv("FAULTY_FMU");
    char text[512], *entry, *save = NULL;
    int count = 0;
    if (spec == NULL)
        return 0;
    strncpy(text, spec, sizeof text - 1);
    text[sizeof text - 1] = '\0';
    for (entry = strtok_r(text, ";", &save); entry && count < MAX_FAULTS;
         entry = strtok_r(NULL, ";", &save)) {
        char *instance = entry, *function = strchr(entry, ':'), *kind, *at;
        if (function == NULL || (kind = strchr(function + 1, ':')) == NULL)
            continue;
        *function++ = '\0';
        *kind++ = '\0';
        if (strcmp(instance, "*") != 0 && strcmp(instance, name ? name : "") != 0)
            continue;
        faults[count].at = -INFINITY;
        if ((at = strchr(kind, '@')) != NULL) {
            *at++ = '\0';
            faults[count].at = strtod(at, NULL);
        }
        faults[count].kind = K_NONE;
        for (int k = K_ERROR; k <= K_LAST; ++k)
            if (strcmp(kind, KINDS[k]) == 0)
                faults[count].kind = k;
        strncpy(faults[count].function, function, sizeof faults[count].function - 1);
        faults[count].function[sizeof faults[count].function - 1] = '\0';
        count += faults[count].kind != K_NONE;
    }
    return count;
}

typedef struct {
    Logger logger;
    void *environment;
    char name[64];
    int forever;
} Talker;

static void *talk(void *arg)
{
    Talker *t = arg;
    do {
        t->logger(t->environment, t->name, t->forever ? OK : ERROR, "logStatusError",
                  "a message from another thread");
        if (t->forever) {
            struct timespec nap = {0, 20 * 1000 * 1000};
            nanosleep(&nap, NULL);
        }
    } while (t->forever);
    return NULL;
}

static void nothing(int sig) { (void)sig; }

/* the kinds that fail the call (fmi2Error, or the status 42 of K_BOGUS) after their act */
#define FAILS(k) ((k) == K_LOGTHREAD || (k) == K_LOGFMT || (k) == K_LOGUTF8 \
                  || (k) == K_LOGHUGE || (k) == K_BOGUS)

/* The kinds that do something besides the call's status (exit, fork, threads, signals, log
 * messages, memory, file descriptors): done now; the call then goes on as usual. */
static void act(int kind, Logger logger, void *environment, const char *name, int *nan)
{
    static Talker talker; /* one per process: the thread outlives the instance */
    sigset_t set;
    struct sigaction sa;
    pthread_t thread;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGHUP);
    switch (kind) {
    case K_EXIT:
        exit(0);
    case K_ABORT:
        abort();
    case K_FORK: { /* a child that outlives the FMU (60 s at most), its pid in FAULTY_FMU_CHILD */
        pid_t pid = fork();
        if (pid == 0) {
            sleep(60);
            _exit(0);
        }
        const char *mark = getenv("FAULTY_FMU_CHILD");
        FILE *file = mark ? fopen(mark, "w") : NULL;
        if (file) {
            fprintf(file, "%d\n", (int)pid);
            fclose(file);
        }
        break;
    }
    case K_BLOCK:
        pthread_sigmask(SIG_BLOCK, &set, NULL);
        break;
    case K_IGNORE:
        signal(SIGINT, SIG_IGN);
        signal(SIGTERM, SIG_IGN);
        signal(SIGHUP, SIG_IGN);
        break;
    case K_CATCH:
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = nothing;
        sigaction(SIGINT, &sa, NULL);
        sigaction(SIGTERM, &sa, NULL);
        sigaction(SIGHUP, &sa, NULL);
        break;
    case K_THREAD: /* logs every 20 ms for ever, after fmi2FreeInstance too */
    case K_LOGTHREAD: /* logs once from another thread, joined before the call returns */
        if (logger == NULL)
            break;
        talker.logger = logger;
        talker.environment = environment;
        strncpy(talker.name, name ? name : "", sizeof talker.name - 1);
        talker.forever = kind == K_THREAD;
        if (pthread_create(&thread, NULL, talk, &talker) == 0) {
            if (kind == K_THREAD)
                pthread_detach(thread);
            else
                pthread_join(thread, NULL);
        }
        break;
    case K_LOGFMT: /* % in the message itself (given as an argument of "%s") */
        if (logger)
            logger(environment, name, ERROR, "logStatusError", "%s",
                   "100%s done %d %n %(x)s {0} {} %%");
        break;
    case K_LOGUTF8:
        if (logger)
            logger(environment, name, ERROR, "logStatusError", "bad \xff\xfe\xc3( bytes");
        break;
    case K_LOGHUGE: { /* a 10 MB message */
        size_t n = 10 * 1024 * 1024;
        char *text = malloc(n + 1);
        if (text && logger) {
            memset(text, 'x', n);
            text[n] = '\0';
            logger(environment, name, ERROR, "logStatusError", "%s", text);
        }
        free(text);
        break;
    }
    case K_LOGMANY: /* 100000 messages in one call */
        for (int i = 0; logger && i < 100000; ++i)
            logger(environment, name, OK, "logStatusError", "message %d", i);
        break;
    case K_LEAK: { /* takes memory, touched, until malloc fails (or 64 GB), never freed */
        for (int i = 0; i < 1024; ++i) {
            char *block = malloc(64u << 20);
            if (block == NULL)
                break;
            memset(block, 1, 64u << 20);
        }
        break;
    }
    case K_CLOSESTD:
        close(0);
        close(1);
        close(2);
        break;
    case K_CLOSEALL:
        for (int fd = 3; fd < 4096; ++fd)
            close(fd);
        break;
    case K_NOISE: /* 1 MB on stdout and on stderr, unbuffered and through stdio */
        for (int i = 0; i < 16384; ++i) {
            fputs("noise on stdout from the FMU, 64 bytes a line ................\n", stdout);
            fputs("noise on stderr from the FMU, 64 bytes a line ................\n", stderr);
        }
        fflush(stdout);
        break;
    case K_NAN:
        if (nan)
            *nan = 1;
        break;
    }
}

/* Crash or hang now when that is the fault; else its kind (once), K_NONE when none is due. */
static int strike_with(Fault *faults, int count, const char *function, double t, Logger logger,
                       void *environment, const char *name, int *nan)
{
    int due = K_NONE;
    for (int i = 0; i < count; ++i) {
        Fault *f = &faults[i];
        if (f->kind == K_NONE || strcmp(f->function, function) != 0 || t < f->at - 1e-9)
            continue;
        int kind = f->kind;
        f->kind = K_NONE;
        if (kind == K_CRASH)
            *nowhere = 1;
        if (kind == K_HANG) {
            const char *mark = getenv("FAULTY_FMU_HANGING");
            FILE *file = mark ? fopen(mark, "w") : NULL;
            if (file)
                fclose(file);
            for (;;)
                sleep(1000);
        }
        act(kind, logger, environment, name, nan);
        if (kind < K_EXIT || FAILS(kind))
            return kind;
        due = kind; /* the faults after it at this call fire too */
    }
    return due;
}

#define strike(faults, count, function, t) \
    strike_with(faults, count, function, t, NULL, NULL, NULL, NULL)

/* The status a function returns: ``status``, or the injected failure (logged). */
static S fault(Model *m, const char *function, S status)
{
    int kind = strike_with(m->faults, m->count, function, m->v.t, m->logger, m->environment,
                           m->name, &m->nan);
    if (kind == K_ERROR || kind == K_FATAL || kind == K_DISCARD) {
        S injected = kind == K_ERROR ? ERROR : kind == K_FATAL ? FATAL : DISCARD;
        m->logger(m->environment, m->name, injected, "logStatusError",
                  "injected %s in %s at t = %g", KINDS[kind], function, m->v.t);
        return injected;
    }
    if (kind == K_BOGUS) /* a status FMI 2.0 does not have */
        return 42;
    if (FAILS(kind)) /* after its own log message */
        return ERROR;
    if (kind == K_CORRUPT) /* writes over the heap's bookkeeping before the instance */
        memset((char *)m - 16, 0xa5, 16);
    return status;
}
#define FAULT(c) do { S s_ = fault((Model *)(c), __func__, OK); if (s_ != OK) return s_; } while (0)

#define FMU_HAS_INTEGER
#define FMU_HAS_BOOLEAN
#define FMU_HAS_STRING
#define FMU_HAS_FMU_STATE
#define FMU_HAS_FREE_INSTANCE
#include "fmi2_common.h"

EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                         const Callbacks *cb, int visible, int logging)
{
    Fault faults[MAX_FAULTS];
    int count = parse(name, faults);
    Model *m;
    (void)res; (void)visible; (void)logging;
    if (strike_with(faults, count, "fmi2Instantiate", -INFINITY, cb ? cb->logger : NULL,
                    cb ? cb->environment : NULL, name, NULL) == K_NULL) {
        if (cb && cb->logger)
            cb->logger(cb->environment, name, ERROR, "logStatusError",
                       "injected null in fmi2Instantiate");
        return NULL;
    }
    if (type != 1 || strcmp(guid, "{5d0f3a52-8c1e-4f7b-a9d2-6e4b1c0f9a37}") != 0 || !cb
        || !cb->logger || (m = calloc(1, sizeof *m)) == NULL)
        return NULL;
    memcpy(m->faults, faults, sizeof faults);
    m->count = count;
    m->logger = cb->logger;
    m->environment = cb->environment;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    strcpy(m->v.s_out, "n=0");
    return m;
}
EXPORT void fmi2FreeInstance(C c)
{
    Model *m = (Model *)c;
    int kind = strike_with(m->faults, m->count, __func__, m->v.t, m->logger, m->environment,
                           m->name, &m->nan);
    if (kind == K_CORRUPT)
        memset((char *)m - 16, 0xa5, 16);
    free(c);
}
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double start, int sd, double stop)
{
    (void)td; (void)tol; (void)sd; (void)stop;
    ((Model *)c)->v.t = start;
    FAULT(c);
    return OK;
}
EXPORT S fmi2EnterInitializationMode(C c) { FAULT(c); return OK; }
EXPORT S fmi2ExitInitializationMode(C c) { FAULT(c); return OK; }
EXPORT S fmi2Terminate(C c) { FAULT(c); return OK; }
EXPORT S fmi2Reset(C c)
{
    Model *m = (Model *)c;
    memset(&m->v, 0, sizeof m->v);
    strcpy(m->v.s_out, "n=0");
    return OK;
}
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double value[])
{
    Vars *v = &((Model *)c)->v;
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] > 1)
            return ERROR;
        value[i] = vr[i] == 0 ? v->r_in : ((Model *)c)->nan ? NAN : v->t;
    }
    return OK;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double value[])
{
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 0)
            return ERROR;
        ((Model *)c)->v.r_in = value[i];
    }
    return OK;
}
EXPORT S fmi2GetInteger(C c, const VR vr[], size_t n, int value[])
{
    Vars *v = &((Model *)c)->v;
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] > 1)
            return ERROR;
        value[i] = vr[i] == 0 ? v->i_in : v->steps;
    }
    return OK;
}
EXPORT S fmi2SetInteger(C c, const VR vr[], size_t n, const int value[])
{
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 0)
            return ERROR;
        ((Model *)c)->v.i_in = value[i];
    }
    return OK;
}
EXPORT S fmi2GetBoolean(C c, const VR vr[], size_t n, int value[])
{
    Vars *v = &((Model *)c)->v;
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] > 1)
            return ERROR;
        value[i] = vr[i] == 0 ? v->b_in : v->steps % 2;
    }
    return OK;
}
EXPORT S fmi2SetBoolean(C c, const VR vr[], size_t n, const int value[])
{
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 0)
            return ERROR;
        ((Model *)c)->v.b_in = value[i] != 0;
    }
    return OK;
}
EXPORT S fmi2GetString(C c, const VR vr[], size_t n, const char *value[])
{
    Vars *v = &((Model *)c)->v;
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] > 1)
            return ERROR;
        value[i] = vr[i] == 0 ? v->s_in : v->s_out;
    }
    return OK;
}
EXPORT S fmi2SetString(C c, const VR vr[], size_t n, const char *const value[])
{
    Vars *v = &((Model *)c)->v;
    FAULT(c);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != 0)
            return ERROR;
        strncpy(v->s_in, value[i] ? value[i] : "", sizeof v->s_in - 1);
    }
    return OK;
}
EXPORT S fmi2GetFMUstate(C c, void **state)
{
    FAULT(c);
    if ((*state = malloc(sizeof(Vars))) == NULL)
        return ERROR;
    memcpy(*state, &((Model *)c)->v, sizeof(Vars));
    return OK;
}
EXPORT S fmi2SetFMUstate(C c, void *state)
{
    FAULT(c);
    memcpy(&((Model *)c)->v, state, sizeof(Vars));
    return OK;
}
EXPORT S fmi2FreeFMUstate(C c, void **state)
{
    FAULT(c);
    free(*state);
    *state = NULL;
    return OK;
}
EXPORT S fmi2CancelStep(C c) { (void)c; return ERROR; }
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior)
{
    Model *m = (Model *)c;
    (void)no_prior;
    m->v.t = t;
    FAULT(c);
    m->v.t = t + h;
    m->v.steps += 1;
    snprintf(m->v.s_out, sizeof m->v.s_out, "n=%d", m->v.steps);
    return OK;
}
