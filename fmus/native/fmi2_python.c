/* auvtrack_python.so: the FMI 2.0 co-simulation functions on top of a pythonfmu slave.
 *
 * Loaded by <model>.so (fmi2_entry.c) once Python's symbols are in the process; compiled
 * against the Python.h of the build's Python and not linked to libpython.
 *
 * The interpreter: `start` initialises it once per process, explicitly (isolated from the
 * host's PATH, PYTHONHOME, PYTHONPATH and working directory; home, executable and the
 * standard library's paths from the FMU's configuration; UTF-8 mode; no signal handlers;
 * unbuffered stdio; no `site` import), then releases the GIL. If the process already runs
 * Python (a Python host, or another FMU of ours), it joins it. Either way it then adds the
 * configured site-packages folders (site.addsitedir) that sys.path lacks. A self-contained
 * FMU (its Python inside it, config.self_contained) joins only an interpreter of the same
 * runtime digest or a host whose packages are the versions it carries (RUNTIME_PY), else
 * start returns AUVTRACK_CLASH. It is never finalised: process exit runs no
 * Python and no code of ours. Python's initialisation is serialised across every FMU of
 * ours in the process (they are separate libraries that share no memory) by a lock every
 * library in a process shares: the C library's lock on `stderr` (flockfile).
 *
 * Every call takes the GIL (PyGILState_Ensure) and releases it before returning, so any
 * host thread may call, and instances may be stepped on parallel threads. Log messages
 * the slave queued are handed to the host's logger after the GIL is released, always for
 * fmi2Error and fmi2Fatal and otherwise as the host asked (loggingOn, categories), as
 * "%s" with the text. A call returns the worst status logged during it when that is worse
 * than its own; a Python exception in a slave method is fmi2Error with a message naming
 * the exception and where it was raised. fmi2Fatal only when the instance is unusable:
 * the host's Python has shut down, or fmi2Reset could not create a new slave; after it,
 * only fmi2FreeInstance is accepted.
 *
 * The slave protocol is pythonfmu 0.7.0's Fmi2Slave (resources/slavemodule.txt names the
 * module, the class is the model identifier; constructed with instance_name, resources
 * and visible; log_queue; get_/set_<type>(vrs[, values]); do_step -> bool, False being
 * fmi2Discard; _get_fmu_state/_set_fmu_state; _fmu_state_to_bytes/_from_bytes; fmi2Reset
 * constructs a new slave). Our slaves add a store (fmus/store.py): C arrays of their
 * inputs and outputs, and a direct step function, through which fmi2Get/Set* of those
 * variables and fmi2DoStep in Step mode skip the method calls.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <frameobject.h>

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "fmi2_binary.h"

#define EXPORT __attribute__((visibility("default")))

#if PY_VERSION_HEX >= 0x030D0000
#define PYTHON_FINALIZING() Py_IsFinalizing()
#else
#define PYTHON_FINALIZING() _Py_IsFinalizing()
#endif

/* ---- the slave's store (fmus/store.py has the layout) ------------------------------------ */

typedef struct {
    int ready;                      /* 1: answer from the arrays (set by the slave) */
    unsigned int n_vr;              /* code and slot have n_vr entries */
    const unsigned char *code;      /* per value reference: type, | STORE_SETTABLE */
    const unsigned int *slot;       /* per value reference: index in its type's array */
    fmi2Real *real;
    fmi2Integer *integer;
    fmi2Boolean *boolean;
    PyObject *step;                 /* step(t, h) -> STEP_DONE, STEP_PENDING, ... (below) */
} AuvtrackStore;
/* What the store's step returns: done (the binary then checks the Real outputs); the outcome
 * waits for the slave's do_step; the same after a KeyboardInterrupt; the same after a failed
 * step, whose Real outputs the binary first puts back as they were before it. */
enum { STEP_DONE = 0, STEP_PENDING = 1, STEP_INTERRUPTED = 2, STEP_FAILED = 3 };
/* At most this many Real outputs are held across a direct step (more: through do_step). */
#define HELD_MAX 64
enum { STORE_REAL = 1, STORE_INTEGER = 2, STORE_BOOLEAN = 3, STORE_TYPE = 3,
       STORE_SETTABLE = 4 };

/* ---- instances -------------------------------------------------------------------------- */

typedef struct {
    fmi2Status status;
    char *category;
    char *text;
} Message;

#define INSTANCE_MAGIC 0x46554d49u
#define STATE_MAGIC 0x54534d49u

typedef struct {
    unsigned int magic;
    PyObject *cls;                  /* the slave class */
    PyObject *slave;                /* NULL: unusable (fmi2Reset failed) */
    PyObject *strings;              /* what the last fmi2GetString returned points into */
    AuvtrackStore *store;           /* the slave's, NULL: none */
    fmi2CallbackFunctions host;
    char *name;
    char *resources;                /* the resources folder (a path) */
    int visible;
    int logging_on;
    char **categories;              /* NULL: every category */
    size_t n_categories;
    int fatal;
    int interrupted;                /* a KeyboardInterrupt was caught in this call */
    Message *messages;
    size_t n_messages, capacity;
} Instance;

typedef struct {
    unsigned int magic;
    PyObject *object;
} State;

static AuvtrackConfig config;
static int owned;                   /* this library initialised the interpreter */

/* ---- messages --------------------------------------------------------------------------- */

static void add_message(Instance *in, fmi2Status status, const char *category,
                        const char *text)
{
    if (in->n_messages == in->capacity) {
        size_t capacity = in->capacity ? 2 * in->capacity : 8;
        Message *grown = realloc(in->messages, capacity * sizeof *grown);
        if (!grown)
            return;
        in->messages = grown;
        in->capacity = capacity;
    }
    in->messages[in->n_messages].status = status;
    in->messages[in->n_messages].category = strdup(category ? category : "");
    in->messages[in->n_messages].text = strdup(text ? text : "");
    in->n_messages++;
}

static const char *status_category(fmi2Status status)
{
    static const char *names[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                  "logStatusError", "logStatusFatal", "logStatusPending"};
    return status >= 0 && status <= fmi2Pending ? names[status] : "logAll";
}

static void add_error(Instance *in, fmi2Status status, const char *format, ...)
    __attribute__((format(printf, 3, 4)));
static void add_error(Instance *in, fmi2Status status, const char *format, ...)
{
    char text[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    add_message(in, status, status_category(status), text);
}

static int category_enabled(const Instance *in, const char *category)
{
    if (!in->categories)
        return 1;
    for (size_t i = 0; i < in->n_categories; ++i)
        if (strcmp(in->categories[i], category) == 0 || strcmp(in->categories[i], "logAll") == 0)
            return 1;
    return 0;
}

/* Hand the queued messages to the host (without the GIL); the worst status among them. */
static fmi2Status emit(Instance *in)
{
    fmi2Status worst = fmi2OK;
    for (size_t i = 0; i < in->n_messages; ++i) {
        Message *m = &in->messages[i];
        if (m->status > worst && m->status != fmi2Pending)
            worst = m->status;
        if (in->host.logger && (m->status >= fmi2Error
                                || (in->logging_on && category_enabled(in, m->category))))
            in->host.logger(in->host.componentEnvironment, in->name, m->status,
                            m->category, "%s", m->text);
        free(m->category);
        free(m->text);
    }
    in->n_messages = 0;
    return worst;
}

/* Log one message now, outside any Python call. */
static void log_now(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status,
                    const char *text)
{
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, name ? name : "", status, status_category(status),
                   "%s", text);
}

/* ---- Python helpers (GIL held) ------------------------------------------------------- */

/* The pending exception as one line "WHAT: Type: text (file, line N)": where in the FMU's
 * own code (the innermost frame in its resources folder, the file relative to it) it was
 * raised, else the innermost frame's file name; clears the exception. */
static void add_exception(Instance *in, const char *what)
{
    PyObject *type, *value, *trace, *text;
    const char *name, *where_file = NULL;
    int where_line = 0, found_ours = 0;
    PyErr_Fetch(&type, &value, &trace);
    PyErr_NormalizeException(&type, &value, &trace);
    if (type && PyErr_GivenExceptionMatches(type, PyExc_KeyboardInterrupt)) {
        in->interrupted = 1; /* not the FMU's failure: the host's signal handler raised it */
        add_error(in, fmi2Error, "%s interrupted (KeyboardInterrupt)", what);
        Py_XDECREF(type);
        Py_XDECREF(value);
        Py_XDECREF(trace);
        return;
    }
    name = type ? ((PyTypeObject *)type)->tp_name : "unknown error";
    text = value ? PyObject_Str(value) : NULL;
    for (PyTracebackObject *tb = (PyTracebackObject *)trace; tb; tb = tb->tb_next) {
        PyCodeObject *code = PyFrame_GetCode(tb->tb_frame);
        const char *file = code ? PyUnicode_AsUTF8(code->co_filename) : NULL;
        size_t n = in->resources ? strlen(in->resources) : 0;
        int ours = file && n && strncmp(file, in->resources, n) == 0 && file[n] == '/';
        if (file && (ours || !found_ours)) { /* the innermost of ours, else the innermost */
            const char *slash = strrchr(file, '/');
            where_file = ours ? file + n + 1 : slash ? slash + 1 : file;
            where_line = PyFrame_GetLineNumber(tb->tb_frame);
            found_ours |= ours;
        }
        Py_XDECREF(code); /* the frame keeps the code, and so the file name, alive */
    }
    PyErr_Clear();
    {
        const char *message = text ? PyUnicode_AsUTF8(text) : NULL;
        PyErr_Clear();
        if (where_file)
            add_error(in, fmi2Error, "%s: %s: %s (%s, line %d)", what, name,
                      message ? message : "", where_file, where_line);
        else
            add_error(in, fmi2Error, "%s: %s: %s", what, name, message ? message : "");
    }
    Py_XDECREF(text);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(trace);
}

/* Move the slave's log_queue (pythonfmu LogMsg: status, category, msg) into IN. */
static void drain(Instance *in)
{
    PyObject *queue;
    Py_ssize_t n;
    if (!in->slave)
        return;
    queue = PyObject_GetAttrString(in->slave, "log_queue");
    if (!queue || !PyList_Check(queue)) {
        Py_XDECREF(queue);
        PyErr_Clear();
        return;
    }
    n = PyList_GET_SIZE(queue);
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *m = PyList_GET_ITEM(queue, i);
        PyObject *status = PyObject_GetAttrString(m, "status");
        PyObject *category = PyObject_GetAttrString(m, "category");
        PyObject *text = PyObject_GetAttrString(m, "msg");
        PyObject *text_str = text ? PyObject_Str(text) : NULL;
        long code = status ? PyLong_AsLong(status) : fmi2OK;
        const char *cat = category && PyUnicode_Check(category) ? PyUnicode_AsUTF8(category)
                                                                  : NULL;
        const char *t = text_str ? PyUnicode_AsUTF8(text_str) : NULL;
        PyErr_Clear();
        if (code < fmi2OK || code > fmi2Pending)
            code = fmi2Error;
        add_message(in, (fmi2Status)code, cat ? cat : status_category((fmi2Status)code),
                    t ? t : "(a log message that is not text)");
        Py_XDECREF(status);
        Py_XDECREF(category);
        Py_XDECREF(text);
        Py_XDECREF(text_str);
    }
    PyList_SetSlice(queue, 0, n, NULL);
    Py_DECREF(queue);
    PyErr_Clear();
}

static int python_alive(void)
{
    return Py_IsInitialized() && !PYTHON_FINALIZING();
}

/* ---- the call frame: checks, GIL, messages, status ------------------------------------- */

/* A KeyboardInterrupt caught in a call (GIL not held, the messages already handed to the
 * host): raise it again in the calling thread of the host's Python, as soon as the call has
 * returned to Python code, so the host sees the interrupt that its own signal handler
 * (Ctrl-C, or a handler that turns SIGTERM into KeyboardInterrupt) raised inside the FMU's
 * code, not an FMU failure. An asynchronous exception for this thread rather than
 * PyErr_SetInterrupt: that one runs the host's SIGINT handler, and a host started with
 * SIGINT ignored (a background job) would lose an interrupt that SIGTERM caused. Nothing
 * when this library owns the interpreter: no Python code of the host runs there. */
static void hand_back(int interrupted)
{
    PyGILState_STATE gil;
    if (!interrupted || owned || !python_alive())
        return;
    gil = PyGILState_Ensure();
    PyThreadState_SetAsyncExc(PyThread_get_thread_ident(), PyExc_KeyboardInterrupt);
    PyGILState_Release(gil);
}

static Instance *instance_of(fmi2Component c)
{
    Instance *in = (Instance *)c;
    return in && in->magic == INSTANCE_MAGIC ? in : NULL;
}

/* fmi2OK: IN may run FUNCTION; else the status to return (logged). */
static fmi2Status admit(Instance *in, const char *function)
{
    char text[256];
    if (!in)
        return fmi2Error; /* not an instance of this FMU: nothing to log through */
    if (!in->fatal && !python_alive()) {
        in->fatal = 1;
        snprintf(text, sizeof text, "%s: the host's Python has shut down; the instance is "
                 "unusable", function);
        log_now(&in->host, in->name, fmi2Fatal, text);
        return fmi2Fatal;
    }
    if (in->fatal) {
        snprintf(text, sizeof text, "%s: the instance failed fatally before; only "
                 "fmi2FreeInstance may be called", function);
        log_now(&in->host, in->name, fmi2Fatal, text);
        return fmi2Fatal;
    }
    in->interrupted = 0;
    return fmi2OK;
}

/* End a call that ran with the GIL: a pending exception becomes an fmi2Error message
 * (WHAT names the call), the slave's messages are collected, the GIL released, the
 * messages handed to the host; the worse of STATUS and the messages' statuses. */
static fmi2Status finish(Instance *in, PyGILState_STATE gil, fmi2Status status,
                         const char *what)
{
    fmi2Status logged;
    if (PyErr_Occurred()) {
        add_exception(in, what);
        if (status < fmi2Error)
            status = fmi2Error;
    }
    drain(in);
    PyGILState_Release(gil);
    logged = emit(in);
    hand_back(in->interrupted);
    return logged > status ? logged : status;
}

#define BEGIN(in, function)                                                                 \
    PyGILState_STATE gil;                                                                 \
    {                                                                                     \
        fmi2Status refused = admit(in, function);                                         \
        if (refused != fmi2OK)                                                            \
            return refused;                                                               \
    }                                                                                     \
    gil = PyGILState_Ensure()

/* Call the slave's METHOD(FORMAT, ...); an exception stays pending for finish. */
#define CALL_METHOD(in, method, ...)                                                        \
    do {                                                                                  \
        PyObject *result_ = PyObject_CallMethod((in)->slave, method, __VA_ARGS__);        \
        Py_XDECREF(result_);                                                              \
    } while (0)

/* ---- starting the interpreter ----------------------------------------------------------- */

static int status_error(PyStatus status, char *error, size_t size, const char *what)
{
    snprintf(error, size, "cannot start Python %s (home %s, from %s): %s%s%s", config.version,
             config.home, config.source, what, status.func ? ": " : "",
             status.err_msg ? status.err_msg : (status.func ? status.func : ""));
    return -1;
}

static int has_stdlib(void)
{
    char file[PATH_MAX + 16];
    for (int i = 0; i < config.n_paths; ++i) {
        size_t n = strlen(config.path[i]);
        snprintf(file, sizeof file, "%s/os.py", config.path[i]);
        if (access(file, R_OK) == 0 || (n > 4 && strcmp(config.path[i] + n - 4, ".zip") == 0
                                        && access(config.path[i], R_OK) == 0))
            return 1;
    }
    return 0;
}

static int initialize(char *error, size_t size)
{
    PyPreConfig pre;
    PyConfig pc;
    PyStatus status;

    if (!has_stdlib()) {
        snprintf(error, size, "the standard library of Python %s is not where %s says (%s%s); "
                 "set AUVTRACK_FMU_PYTHON to a file describing an installed Python %s "
                 "(python -m fmus.python_config writes one)", config.version, config.source,
                 config.n_paths ? config.path[0] : "no path given",
                 config.n_paths > 1 ? ", ..." : "", config.version);
        return -1;
    }
    PyPreConfig_InitIsolatedConfig(&pre);
    pre.utf8_mode = 1;
    status = Py_PreInitialize(&pre);
    if (PyStatus_Exception(status))
        return status_error(status, error, size, "pre-initialization");

    PyConfig_InitIsolatedConfig(&pc);
    pc.install_signal_handlers = 0;
    pc.buffered_stdio = 0;
    pc.site_import = 0;
    pc.module_search_paths_set = 1;
    pc.safe_path = 1;               /* no script folder or working folder on sys.path */
    pc.user_site_directory = 0;
    if (config.self_contained)      /* its .pyc are built in; its folder may be read-only */
        pc.write_bytecode = 0;
    status = PyConfig_SetBytesString(&pc, &pc.home, config.home);
    if (!PyStatus_Exception(status) && config.executable[0])
        status = PyConfig_SetBytesString(&pc, &pc.executable, config.executable);
    for (int i = 0; i < config.n_paths && !PyStatus_Exception(status); ++i) {
        wchar_t *path = Py_DecodeLocale(config.path[i], NULL);
        if (!path) {
            snprintf(error, size, "%s: cannot decode path %s", config.source, config.path[i]);
            PyConfig_Clear(&pc);
            return -1;
        }
        status = PyWideStringList_Append(&pc.module_search_paths, path);
        PyMem_RawFree(path);
    }
    if (!PyStatus_Exception(status))
        status = Py_InitializeFromConfig(&pc);
    PyConfig_Clear(&pc);
    if (PyStatus_Exception(status))
        return status_error(status, error, size, "initialization");
    PyEval_SaveThread(); /* release the GIL; every call takes it */
    return 0;
}

#define INTERRUPTED (-2) /* a KeyboardInterrupt of the host's came while starting */

/* A pending KeyboardInterrupt (GIL held): cleared, and 1. */
static int took_interrupt(void)
{
    if (!PyErr_Occurred() || !PyErr_ExceptionMatches(PyExc_KeyboardInterrupt))
        return 0;
    PyErr_Clear();
    return 1;
}

/* site.addsitedir of each configured site folder not yet on sys.path (GIL held): the
 * FMU's packages (numpy, filterpy), appended, so that a Python host keeps its own first. */
static int add_site_folders(char *error, size_t size)
{
    PyObject *site = config.n_site ? PyImport_ImportModule("site") : NULL;
    PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
    int result = 0;
    if (config.n_site && !site && took_interrupt()) {
        result = INTERRUPTED;
    } else if (config.n_site && (!site || !sys_path)) {
        snprintf(error, size, "cannot import site of Python %s (%s)", config.version,
                 config.source);
        result = -1;
    }
    for (int i = 0; result == 0 && i < config.n_site; ++i) {
        PyObject *folder = PyUnicode_DecodeFSDefault(config.site[i]), *done;
        if (!folder || access(config.site[i], R_OK) != 0
            || PySequence_Contains(sys_path, folder) != 0) {
            Py_XDECREF(folder);
            continue;
        }
        done = PyObject_CallMethod(site, "addsitedir", "O", folder);
        Py_DECREF(folder);
        if (!done && took_interrupt()) {
            result = INTERRUPTED;
        } else if (!done) {
            snprintf(error, size, "site.addsitedir(%s) failed (%s)", config.site[i],
                     config.source);
            result = -1;
        }
        Py_XDECREF(done);
    }
    PyErr_Clear();
    Py_XDECREF(site);
    return result;
}

/* A self-contained FMU's interpreter and the ones it may join (docs/design.md,
 * "Self-contained FMUs"). announce: this FMU started it: sys._auvtrack_runtime names its
 * runtime (digest, home), and sysconfig is imported with the user base inside the runtime,
 * so that it never looks up the user's home (getpwuid reads /etc/passwd when HOME is
 * unset); sys._auvtrack_homes lists the runtime folders of the FMUs that ran in it. join:
 * "" if this FMU may run in the process's interpreter (the same runtime: paths under an
 * earlier FMU's runtime folder that is gone, because the host removed that FMU's extraction
 * folder, are moved to this FMU's runtime (rehome), and its own stdlib folders are
 * appended; a Python host: every bundled package it already provides has the bundled
 * version), else why not. */
static const char RUNTIME_PY[] =
    "def announce(digest, home):\n"
    "    import os.path, sys\n"
    "    sys._auvtrack_runtime = (digest, home)\n"
    "    sys._auvtrack_homes = [home]\n"
    "    expand = os.path.expanduser\n"
    "    os.path.expanduser = lambda p: home + '/userbase' + p[1:] if p[:1] == '~' else p\n"
    "    try:\n"
    "        import sysconfig\n"
    "        sysconfig.get_config_vars()\n"
    "    finally:\n"
    "        os.path.expanduser = expand\n"
    "    return ''\n"
    "def _alive(p):\n"
    "    import os.path\n"
    "    i = p.find('.zip')\n"
    "    if i >= 0 and p[i + 4:i + 5] in ('', '/'):\n"
    "        p = p[:i + 4]\n"
    "    return os.path.exists(p)\n"
    "def rehome(home):\n"
    "    import sys, zipimport\n"
    "    homes = getattr(sys, '_auvtrack_homes', None) or [sys._auvtrack_runtime[1]]\n"
    "    dead = [h for h in homes if h != home and not _alive(h)]\n"
    "    def under(p):\n"
    "        return next((h for h in dead if isinstance(p, str)\n"
    "                     and (p == h or p.startswith(h + '/'))), None)\n"
    "    def moved(p):\n"
    "        old = under(p)\n"
    "        new = home + p[len(old):] if old else p\n"
    "        return new if old and _alive(new) else p\n"
    "    if dead:\n"
    "        sys.path[:] = [moved(p) for p in sys.path]\n"
    "        for module in list(sys.modules.values()):\n"
    "            path = getattr(module, '__path__', None)\n"
    "            if isinstance(path, list):\n"
    "                path[:] = [moved(p) for p in path]\n"
    "            spec = getattr(module, '__spec__', None)\n"
    "            found = getattr(spec, 'submodule_search_locations', None)\n"
    "            if isinstance(found, list) and found is not path:\n"
    "                found[:] = [moved(p) for p in found]\n"
    "        for cache in (sys.path_importer_cache, zipimport._zip_directory_cache):\n"
    "            for p in [p for p in cache if under(p)]:\n"
    "                del cache[p]\n"
    "        if sys._auvtrack_runtime[1] in dead:\n"
    "            sys._auvtrack_runtime = (sys._auvtrack_runtime[0], home)\n"
    "    sys._auvtrack_homes = homes + [home] if home not in homes else homes\n"
    "def join(digest, home, paths, packages):\n"
    "    import sys\n"
    "    running = getattr(sys, '_auvtrack_runtime', None)\n"
    "    if running:\n"
    "        if running[0] != digest:\n"
    "            return (f'this process already runs the auvtrack Python runtime {running[0]} '\n"
    "                    f'({running[1]}); this FMU carries runtime {digest} ({home}): FMUs '\n"
    "                    'of builds with different runtimes cannot share a process')\n"
    "        rehome(home)\n"
    "        sys.path.extend(p for p in paths if p not in sys.path)\n"
    "        return ''\n"
    "    import importlib.metadata, importlib.util\n"
    "    for item in packages:\n"
    "        name, version = item.split(' ', 1)\n"
    "        module = sys.modules.get(name)\n"
    "        if module is not None:\n"
    "            have, where = getattr(module, '__version__', None), 'imported'\n"
    "        elif importlib.util.find_spec(name) is not None:\n"
    "            try:\n"
    "                have, where = importlib.metadata.version(name), 'installed'\n"
    "            except importlib.metadata.PackageNotFoundError:\n"
    "                continue\n"
    "        else:\n"
    "            continue\n"
    "        if have != version:\n"
    "            return (f'this process\\'s Python has {name} {have} {where}, but this FMU '\n"
    "                    f'was built with {name} {version} (its results would differ)')\n"
    "    return ''\n";

/* RUNTIME_PY's FUNCTION for this FMU (GIL held): 0 done, AUVTRACK_CLASH with error,
 * INTERRUPTED. Compiled and evaluated, not PyRun_String: that one notes a KeyboardInterrupt
 * it let through as the process's own, and the host's Python then ends with SIGINT
 * whatever its exit status. */
static int runtime_check(const char *function, char *error, size_t size)
{
    PyObject *globals = PyDict_New(), *done = NULL, *paths = PyList_New(0);
    PyObject *packages = PyList_New(0), *fn, *result = NULL, *code = NULL;
    int status = -1;
    for (int i = 0; paths && i < config.n_paths; ++i) {
        PyObject *item = PyUnicode_DecodeFSDefault(config.path[i]);
        if (!item || PyList_Append(paths, item) != 0)
            Py_CLEAR(paths);
        Py_XDECREF(item);
    }
    for (int i = 0; packages && i < config.n_package; ++i) {
        PyObject *item = PyUnicode_FromString(config.package[i]);
        if (!item || PyList_Append(packages, item) != 0)
            Py_CLEAR(packages);
        Py_XDECREF(item);
    }
    if (globals && paths && packages
        && PyDict_SetItemString(globals, "__builtins__", PyEval_GetBuiltins()) == 0)
        code = Py_CompileString(RUNTIME_PY, "<auvtrack runtime check>", Py_file_input);
    if (code)
        done = PyEval_EvalCode(code, globals, globals);
    fn = done ? PyDict_GetItemString(globals, function) : NULL; /* borrowed */
    if (fn && strcmp(function, "announce") == 0)
        result = PyObject_CallFunction(fn, "ss", config.runtime, config.home);
    else if (fn)
        result = PyObject_CallFunction(fn, "ssOO", config.runtime, config.home, paths,
                                       packages);
    if (result && PyUnicode_Check(result)) {
        const char *why = PyUnicode_AsUTF8(result);
        status = why && *why ? AUVTRACK_CLASH : 0;
        if (status)
            snprintf(error, size, "%s", why);
    } else if (took_interrupt())
        status = INTERRUPTED;
    else
        snprintf(error, size, "the runtime check of Python %s failed (%s)", config.version,
                 config.source);
    PyErr_Clear();
    Py_XDECREF(code);
    Py_XDECREF(result);
    Py_XDECREF(done);
    Py_XDECREF(paths);
    Py_XDECREF(packages);
    Py_XDECREF(globals);
    return status;
}

static int start(const AuvtrackConfig *cfg, char *error, size_t size)
{
    int result = 0;
    config = *cfg;
    flockfile(stderr); /* a lock shared by every library of the process (see top) */
    if (!Py_IsInitialized()) {
        result = initialize(error, size);
        owned = result == 0;
    }
    funlockfile(stderr);
    if (result == 0) {
        /* both steps may be repeated: a host's Ctrl-C or stop signal whose handler raised
         * in them is handed back once they are done, and this FMU still starts */
        PyGILState_STATE gil = PyGILState_Ensure();
        int interrupted = 0;
        for (int tries = 0; tries < 5; ++tries) {
            result = config.self_contained
                     ? runtime_check(owned ? "announce" : "join", error, size) : 0;
            if (result == 0)
                result = add_site_folders(error, size);
            if (result != INTERRUPTED)
                break;
            interrupted = 1;
        }
        if (result == INTERRUPTED) {
            snprintf(error, size, "starting Python %s was interrupted (KeyboardInterrupt)",
                     config.version);
            result = -1;
        }
        PyGILState_Release(gil);
        hand_back(interrupted);
    }
    return result;
}

/* ---- instantiation ---------------------------------------------------------------------- */

static int hex_value(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
           : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* The folder a resource location names: a file URI (file:///p, file://localhost/p,
 * file:/p, percent-encoded; the scheme and the host in any case, RFC 3986 3.1 and 3.2.2)
 * or, as some hosts pass it, an absolute path; NULL otherwise. */
static char *resource_folder(const char *location)
{
    const char *p = location;
    char *path, *out;
    size_t n;
    if (!p)
        return NULL;
    if (strncasecmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//", 2) == 0) {
            p += 2;
            if (strncasecmp(p, "localhost", 9) == 0)
                p += 9;
        }
    }
    if (*p != '/')
        return NULL;
    path = out = malloc(strlen(p) + 1);
    if (!path)
        return NULL;
    for (; *p; ++p) {
        if (p[0] == '%' && hex_value(p[1]) >= 0 && hex_value(p[2]) >= 0) {
            *out++ = (char)(hex_value(p[1]) * 16 + hex_value(p[2]));
            p += 2;
        } else {
            *out++ = *p;
        }
    }
    *out = '\0';
    for (n = strlen(path); n > 1 && path[n - 1] == '/'; --n)
        path[n - 1] = '\0';
    return path;
}

static int read_first_line(const char *file, char *line, size_t size)
{
    FILE *f = fopen(file, "r");
    int ok = f && fgets(line, (int)size, f) != NULL;
    if (f)
        fclose(f);
    if (ok)
        line[strcspn(line, "\r\n")] = '\0';
    return ok && line[0];
}

/* The one class MODULE defines that has Fmi2Slave's _get_log_queue, or NULL (GIL held):
 * for a slave whose model name is not its class name. */
static PyObject *defined_slave_class(PyObject *module)
{
    PyObject *items = PyDict_Items(PyModule_GetDict(module)), *found = NULL;
    PyObject *name = PyObject_GetAttrString(module, "__name__");
    Py_ssize_t n = items ? PyList_GET_SIZE(items) : 0, count = 0;
    for (Py_ssize_t i = 0; name && i < n; ++i) {
        PyObject *value = PyTuple_GET_ITEM(PyList_GET_ITEM(items, i), 1);
        PyObject *owner = PyType_Check(value) ? PyObject_GetAttrString(value, "__module__")
                                              : NULL;
        if (owner && PyObject_RichCompareBool(owner, name, Py_EQ) == 1
            && PyObject_HasAttrString(value, "_get_log_queue")) {
            found = value;
            count++;
        }
        Py_XDECREF(owner);
        PyErr_Clear();
    }
    found = count == 1 ? Py_NewRef(found) : NULL;
    Py_XDECREF(items);
    Py_XDECREF(name);
    PyErr_Clear();
    return found;
}

/* Import the slave module and find the class (GIL held); 0 done, else a message queued. */
static int find_class(Instance *in)
{
    char file[PATH_MAX + 32], module_name[256];
    PyObject *sys_path, *folder, *module;
    snprintf(file, sizeof file, "%s/slavemodule.txt", in->resources);
    if (!read_first_line(file, module_name, sizeof module_name)) {
        add_error(in, fmi2Error, "fmi2Instantiate: cannot read %s (is the resource location "
                  "this FMU's resources folder?)", file);
        return -1;
    }
    sys_path = PySys_GetObject("path"); /* borrowed */
    folder = PyUnicode_DecodeFSDefault(in->resources);
    if (!sys_path || !folder || !PyList_Check(sys_path)) {
        Py_XDECREF(folder);
        add_exception(in, "fmi2Instantiate: sys.path");
        return -1;
    }
    if (PySequence_Contains(sys_path, folder) == 0)
        PyList_Insert(sys_path, 0, folder);
    Py_DECREF(folder);
    module = PyImport_ImportModule(module_name);
    if (!module) {
        char what[PATH_MAX + 1024];
        snprintf(what, sizeof what, "fmi2Instantiate: cannot import the FMU's module %s "
                 "with Python %s (%s)", module_name, config.version, config.source);
        add_exception(in, what);
        return -1;
    }
    in->cls = PyObject_GetAttrString(module, config.model);
    PyErr_Clear();
    if (!in->cls)
        in->cls = defined_slave_class(module);
    Py_DECREF(module);
    if (!in->cls) {
        add_error(in, fmi2Error, "fmi2Instantiate: module %s has no slave class: none named "
                  "%s (the model identifier), nor one Fmi2Slave class defined there",
                  module_name, config.model);
        return -1;
    }
    return 0;
}

/* Construct a new slave of in->cls and find its store (GIL held); 0 done. */
static int create_slave(Instance *in)
{
    PyObject *args = PyTuple_New(0);
    PyObject *kwargs = Py_BuildValue("{s:s,s:O&,s:O}", "instance_name", in->name,
                                     "resources", PyUnicode_DecodeFSDefault, in->resources,
                                     "visible", in->visible ? Py_True : Py_False);
    in->store = NULL;
    in->slave = args && kwargs ? PyObject_Call(in->cls, args, kwargs) : NULL;
    Py_XDECREF(args);
    Py_XDECREF(kwargs);
    if (!in->slave) {
        add_exception(in, "creating the slave");
        return -1;
    }
    if (PyObject_HasAttrString(in->slave, "_auvtrack_store")) {
        PyObject *address = PyObject_CallMethod(in->slave, "_auvtrack_store", NULL);
        in->store = address ? (AuvtrackStore *)PyLong_AsVoidPtr(address) : NULL;
        Py_XDECREF(address);
        if (PyErr_Occurred()) {
            add_exception(in, "the slave's store");
            in->store = NULL;
        }
    }
    return 0;
}

static void free_categories(Instance *in)
{
    for (size_t i = 0; i < in->n_categories; ++i)
        free(in->categories[i]);
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
}

static void destroy(Instance *in)
{
    free_categories(in);
    free(in->messages);
    free(in->name);
    free(in->resources);
    in->magic = 0;
    free(in);
}

static fmi2Component instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                 fmi2String resources, const fmi2CallbackFunctions *cb,
                                 fmi2Boolean visible, fmi2Boolean logging_on)
{
    char text[1024];
    Instance *in;
    PyGILState_STATE gil;
    int ok;
    if (!cb)
        return NULL; /* FMI 2.0 requires the callbacks; nothing to log through */
    if (!name || !*name) {
        log_now(cb, "", fmi2Error, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        log_now(cb, name, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only "
                "(fmuType fmi2CoSimulation)");
        return NULL;
    }
    if (config.guid[0] && (!guid || strcmp(guid, config.guid) != 0)) {
        snprintf(text, sizeof text, "fmi2Instantiate: GUID %s is not this FMU's (%s): the "
                 "model description is of another build", guid ? guid : "(NULL)", config.guid);
        log_now(cb, name, fmi2Error, text);
        return NULL;
    }
    if (!python_alive()) {
        log_now(cb, name, fmi2Error, "fmi2Instantiate: the host's Python has shut down");
        return NULL;
    }
    in = calloc(1, sizeof *in);
    if (!in || !(in->name = strdup(name))) {
        free(in);
        log_now(cb, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    in->magic = INSTANCE_MAGIC;
    in->host = *cb;
    in->visible = visible;
    in->logging_on = logging_on;
    in->resources = resource_folder(resources);
    if (!in->resources) {
        snprintf(text, sizeof text, "fmi2Instantiate: fmuResourceLocation %s is not a file "
                 "URI of the FMU's resources folder", resources ? resources : "(NULL)");
        log_now(cb, name, fmi2Error, text);
        destroy(in);
        return NULL;
    }
    gil = PyGILState_Ensure();
    ok = find_class(in) == 0 && create_slave(in) == 0;
    drain(in);
    if (!ok) {
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
    }
    PyGILState_Release(gil);
    if (emit(in) >= fmi2Error && ok) { /* the slave refused in its constructor */
        gil = PyGILState_Ensure();
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
        PyGILState_Release(gil);
        ok = 0;
    }
    if (!ok) {
        int interrupted = in->interrupted;
        destroy(in);
        hand_back(interrupted); /* importing the module or constructing the slave */
        return NULL;
    }
    return in;
}

static void free_instance(fmi2Component c)
{
    Instance *in = instance_of(c);
    if (!in)
        return;
    if (python_alive()) {
        PyGILState_STATE gil = PyGILState_Ensure();
        in->store = NULL;
        Py_CLEAR(in->strings);
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
        PyErr_Clear();
        PyGILState_Release(gil);
    } /* else the host's Python is gone, and its objects with it */
    for (size_t i = 0; i < in->n_messages; ++i) {
        free(in->messages[i].category);
        free(in->messages[i].text);
    }
    destroy(in);
}

static fmi2Status set_debug_logging(fmi2Component c, fmi2Boolean on, size_t n,
                                    const fmi2String categories[])
{
    Instance *in = instance_of(c);
    if (!in)
        return fmi2Error;
    free_categories(in);
    in->logging_on = on;
    if (on && n > 0 && categories) {
        in->categories = calloc(n, sizeof *in->categories);
        if (!in->categories)
            return fmi2Error;
        for (size_t i = 0; i < n; ++i)
            in->categories[i] = strdup(categories[i] ? categories[i] : "");
        in->n_categories = n;
    }
    return fmi2OK;
}

/* ---- life cycle --------------------------------------------------------------------------- */

static fmi2Status setup_experiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                   fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    Instance *in = instance_of(c);
    PyObject *stop_value, *tol_value;
    BEGIN(in, "fmi2SetupExperiment");
    stop_value = stop_defined ? PyFloat_FromDouble(stop) : Py_NewRef(Py_None);
    tol_value = tol_defined ? PyFloat_FromDouble(tol) : Py_NewRef(Py_None);
    CALL_METHOD(in, "setup_experiment", "dOO", start, stop_value,
                tol_value);
    Py_XDECREF(stop_value);
    Py_XDECREF(tol_value);
    return finish(in, gil, fmi2OK, "fmi2SetupExperiment");
}

#define LIFE_CYCLE(NAME, FUNCTION, METHOD)                                                  \
    static fmi2Status NAME(fmi2Component c)                                               \
    {                                                                                     \
        Instance *in = instance_of(c);                                                    \
        BEGIN(in, FUNCTION);                                                              \
        CALL_METHOD(in, METHOD, NULL);                                                    \
        return finish(in, gil, fmi2OK, FUNCTION);                                         \
    }
LIFE_CYCLE(enter_initialization_mode, "fmi2EnterInitializationMode",
           "enter_initialization_mode")
LIFE_CYCLE(exit_initialization_mode, "fmi2ExitInitializationMode", "exit_initialization_mode")
LIFE_CYCLE(terminate, "fmi2Terminate", "terminate")

/* pythonfmu's fmi2Reset: a new slave of the same class, in the instantiated state. */
static fmi2Status reset(fmi2Component c)
{
    Instance *in = instance_of(c);
    fmi2Status status = fmi2OK;
    BEGIN(in, "fmi2Reset");
    in->store = NULL;
    Py_CLEAR(in->slave);
    Py_CLEAR(in->strings);
    if (create_slave(in) != 0) {
        in->fatal = 1;
        status = fmi2Fatal;
    }
    return finish(in, gil, status, "fmi2Reset");
}

/* ---- variables ------------------------------------------------------------------------ */

/* The ready store of IN when it holds every vr[i] as TYPE (and settable, if asked). */
static const AuvtrackStore *store_for(const Instance *in, const fmi2ValueReference vr[],
                                      size_t n, int type, int settable)
{
    const AuvtrackStore *s = in ? in->store : NULL;
    if (!s || !s->ready || in->fatal)
        return NULL;
    for (size_t i = 0; i < n; ++i) {
        unsigned int code = vr[i] < s->n_vr ? s->code[vr[i]] : 0;
        if ((code & STORE_TYPE) != (unsigned int)type || (settable && !(code & STORE_SETTABLE)))
            return NULL;
    }
    return s;
}

static PyObject *reference_list(const fmi2ValueReference vr[], size_t n)
{
    PyObject *list = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; list && i < n; ++i) {
        PyObject *item = PyLong_FromUnsignedLong(vr[i]);
        if (!item) {
            Py_CLEAR(list);
            break;
        }
        PyList_SET_ITEM(list, (Py_ssize_t)i, item);
    }
    return list;
}

/* slave.METHOD(vrs) as a sequence of N items (new reference), NULL on error. */
static PyObject *get_values(Instance *in, const char *method, const fmi2ValueReference vr[],
                            size_t n)
{
    PyObject *vrs = reference_list(vr, n), *result, *items;
    if (!vrs)
        return NULL;
    result = PyObject_CallMethod(in->slave, method, "O", vrs);
    Py_DECREF(vrs);
    if (!result)
        return NULL;
    items = PySequence_Fast(result, "the slave's getter did not return a sequence");
    Py_DECREF(result);
    if (items && PySequence_Fast_GET_SIZE(items) != (Py_ssize_t)n) {
        PyErr_Format(PyExc_ValueError, "%s returned %zd values for %zu value references",
                     method, PySequence_Fast_GET_SIZE(items), n);
        Py_CLEAR(items);
    }
    return items;
}

static int to_real(PyObject *o, fmi2Real *v) { *v = PyFloat_AsDouble(o); return 0; }
static int to_boolean(PyObject *o, fmi2Boolean *v)
{
    int b = PyObject_IsTrue(o);
    *v = b > 0;
    return b < 0 ? -1 : 0;
}
static int to_integer(PyObject *o, fmi2Integer *v)
{
    long x = PyLong_AsLong(o);
    if (!PyErr_Occurred() && (x < INT_MIN || x > INT_MAX))
        PyErr_Format(PyExc_OverflowError, "%ld does not fit a 32-bit fmi2Integer", x);
    *v = (fmi2Integer)x;
    return 0;
}
static PyObject *from_boolean(fmi2Boolean v) { return PyBool_FromLong(v != 0); }
static PyObject *from_integer(fmi2Integer v) { return PyLong_FromLong(v); }
static PyObject *from_string(fmi2String v) { return PyUnicode_FromString(v ? v : ""); }

static int is_finite(fmi2Real v) { return isfinite(v); }
static int any_value(fmi2Integer v) { (void)v; return 1; }
#define AS_IS(v) (v)
#define AS_BIT(v) ((v) != 0)

/* slave.METHOD(vrs, values) with VALUE[i] converted by FROM. */
#define SETTER(NAME, TYPE, FROM)                                                            \
    static void NAME(Instance *in, const char *method, const fmi2ValueReference vr[],    \
                     size_t n, const TYPE value[])                                         \
    {                                                                                     \
        PyObject *vrs = reference_list(vr, n), *values = PyList_New((Py_ssize_t)n);       \
        for (size_t i = 0; vrs && values && i < n; ++i) {                                 \
            PyObject *item = FROM(value[i]);                                              \
            if (!item) {                                                                  \
                Py_CLEAR(values);                                                         \
                break;                                                                    \
            }                                                                             \
            PyList_SET_ITEM(values, (Py_ssize_t)i, item);                                 \
        }                                                                                 \
        if (vrs && values) {                                                              \
            PyObject *result = PyObject_CallMethod(in->slave, method, "OO", vrs, values); \
            Py_XDECREF(result);                                                           \
        }                                                                                 \
        Py_XDECREF(vrs);                                                                  \
        Py_XDECREF(values);                                                               \
    }
SETTER(set_values_real, fmi2Real, PyFloat_FromDouble)
SETTER(set_values_integer, fmi2Integer, from_integer)
SETTER(set_values_boolean, fmi2Boolean, from_boolean)
SETTER(set_values_string, fmi2String, from_string)

static int no_arrays(Instance *in, const void *vr, const void *value, size_t n,
                     const char *function)
{
    if (n == 0 || (vr && value))
        return 0;
    add_error(in, fmi2Error, "%s: NULL value reference or value array for %zu variables",
              function, n);
    return -1;
}

/* fmi2Get/SetNAME: from and to the store when it holds every variable (and accepts every
 * value: ACCEPT), else through the slave's get_/set_METHOD. */
#define GET_SET(TYPE, NAME, METHOD, CODE, ARRAY, TO, FROM_C, ACCEPT, STORED)                  \
    static fmi2Status get_##METHOD(fmi2Component c, const fmi2ValueReference vr[],       \
                                   size_t n, TYPE value[])                                 \
    {                                                                                     \
        Instance *in = instance_of(c);                                                    \
        const AuvtrackStore *s = vr ? store_for(in, vr, n, CODE, 0) : NULL;               \
        PyObject *items;                                                                  \
        if (s && value) {                                                                 \
            for (size_t i = 0; i < n; ++i)                                                \
                value[i] = s->ARRAY[s->slot[vr[i]]];                                      \
            return fmi2OK;                                                                \
        }                                                                                 \
        BEGIN(in, "fmi2Get" #NAME);                                                       \
        if (n == 0 || no_arrays(in, vr, value, n, "fmi2Get" #NAME) != 0)                  \
            return finish(in, gil, n == 0 ? fmi2OK : fmi2Error, "fmi2Get" #NAME);        \
        items = get_values(in, "get_" #METHOD, vr, n);                                    \
        for (size_t i = 0; items && i < n && !PyErr_Occurred(); ++i)                      \
            TO(PySequence_Fast_GET_ITEM(items, (Py_ssize_t)i), &value[i]);                \
        Py_XDECREF(items);                                                                \
        return finish(in, gil, fmi2OK, "fmi2Get" #NAME);                                  \
    }                                                                                     \
    static fmi2Status set_##METHOD(fmi2Component c, const fmi2ValueReference vr[],       \
                                   size_t n, const TYPE value[])                           \
    {                                                                                     \
        Instance *in = instance_of(c);                                                    \
        const AuvtrackStore *s = vr && value ? store_for(in, vr, n, CODE, 1) : NULL;      \
        for (size_t i = 0; s && i < n; ++i)                                               \
            if (!ACCEPT(value[i]))                                                        \
                s = NULL;                                                                 \
        if (s) {                                                                          \
            for (size_t i = 0; i < n; ++i)                                                \
                s->ARRAY[s->slot[vr[i]]] = STORED(value[i]);                              \
            return fmi2OK;                                                                \
        }                                                                                 \
        BEGIN(in, "fmi2Set" #NAME);                                                       \
        if (n > 0 && no_arrays(in, vr, value, n, "fmi2Set" #NAME) == 0)                   \
            FROM_C(in, "set_" #METHOD, vr, n, value);                                     \
        return finish(in, gil, fmi2OK, "fmi2Set" #NAME);                                  \
    }
GET_SET(fmi2Real, Real, real, STORE_REAL, real, to_real, set_values_real, is_finite, AS_IS)
GET_SET(fmi2Integer, Integer, integer, STORE_INTEGER, integer, to_integer, set_values_integer,
        any_value, AS_IS)
GET_SET(fmi2Boolean, Boolean, boolean, STORE_BOOLEAN, boolean, to_boolean, set_values_boolean,
        any_value, AS_BIT)

/* Strings point into the str objects of the last fmi2GetString (kept until the next). */
static fmi2Status get_string(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             fmi2String value[])
{
    Instance *in = instance_of(c);
    PyObject *items;
    BEGIN(in, "fmi2GetString");
    if (n == 0 || no_arrays(in, vr, value, n, "fmi2GetString") != 0)
        return finish(in, gil, n == 0 ? fmi2OK : fmi2Error, "fmi2GetString");
    items = get_values(in, "get_string", vr, n);
    for (size_t i = 0; items && i < n && !PyErr_Occurred(); ++i) {
        PyObject *item = PySequence_Fast_GET_ITEM(items, (Py_ssize_t)i);
        value[i] = PyUnicode_Check(item) ? PyUnicode_AsUTF8(item) : NULL;
        if (!value[i] && !PyErr_Occurred())
            PyErr_Format(PyExc_TypeError, "get_string gave a %s, not a str",
                         Py_TYPE(item)->tp_name);
    }
    if (items && !PyErr_Occurred())
        Py_XSETREF(in->strings, items);
    else
        Py_XDECREF(items);
    return finish(in, gil, fmi2OK, "fmi2GetString");
}

static fmi2Status set_string(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             const fmi2String value[])
{
    Instance *in = instance_of(c);
    BEGIN(in, "fmi2SetString");
    if (n > 0 && no_arrays(in, vr, value, n, "fmi2SetString") == 0)
        set_values_string(in, "set_string", vr, n, value);
    return finish(in, gil, fmi2OK, "fmi2SetString");
}

/* ---- FMU state: a State holding the object the slave's _get_fmu_state returned ----------- */

static State *state_of(fmi2FMUstate s)
{
    State *state = (State *)s;
    return state && state->magic == STATE_MAGIC ? state : NULL;
}

static fmi2Status get_fmu_state(fmi2Component c, fmi2FMUstate *s)
{
    Instance *in = instance_of(c);
    PyObject *object;
    BEGIN(in, "fmi2GetFMUstate");
    if (!s || (*s && !state_of(*s))) {
        add_error(in, fmi2Error, "fmi2GetFMUstate: %s", !s ? "FMUstate is NULL"
                  : "*FMUstate is not NULL and not an FMU state of this FMU");
        return finish(in, gil, fmi2Error, "fmi2GetFMUstate");
    }
    object = PyObject_CallMethod(in->slave, "_get_fmu_state", NULL);
    if (object) {
        State *state = *s ? state_of(*s) : calloc(1, sizeof *state);
        if (state) {
            state->magic = STATE_MAGIC;
            Py_XSETREF(state->object, object);
            *s = state;
        } else {
            Py_DECREF(object);
            PyErr_NoMemory();
        }
    }
    return finish(in, gil, fmi2OK, "fmi2GetFMUstate");
}

#define STATE_ARGUMENT(in, s, function)                                                     \
    State *state = state_of(s);                                                           \
    if (!state) {                                                                         \
        add_error(in, fmi2Error, "%s: not an FMU state of this FMU", function);           \
        return finish(in, gil, fmi2Error, function);                                      \
    }

static fmi2Status set_fmu_state(fmi2Component c, fmi2FMUstate s)
{
    Instance *in = instance_of(c);
    BEGIN(in, "fmi2SetFMUstate");
    STATE_ARGUMENT(in, s, "fmi2SetFMUstate");
    CALL_METHOD(in, "_set_fmu_state", "O", state->object);
    return finish(in, gil, fmi2OK, "fmi2SetFMUstate");
}

static fmi2Status free_fmu_state(fmi2Component c, fmi2FMUstate *s)
{
    Instance *in = instance_of(c);
    if (in && s && !*s)
        return fmi2OK;
    BEGIN(in, "fmi2FreeFMUstate");
    STATE_ARGUMENT(in, s ? *s : NULL, "fmi2FreeFMUstate");
    Py_CLEAR(state->object);
    state->magic = 0;
    free(state);
    *s = NULL;
    return finish(in, gil, fmi2OK, "fmi2FreeFMUstate");
}

/* The state as bytes (new reference), from the class's _fmu_state_to_bytes. */
static PyObject *state_bytes(Instance *in, State *state)
{
    PyObject *bytes = PyObject_CallMethod(in->cls, "_fmu_state_to_bytes", "O", state->object);
    if (bytes && !PyBytes_Check(bytes)) {
        PyErr_Format(PyExc_TypeError, "_fmu_state_to_bytes gave a %s, not bytes",
                     Py_TYPE(bytes)->tp_name);
        Py_CLEAR(bytes);
    }
    return bytes;
}

static fmi2Status serialized_fmu_state_size(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    Instance *in = instance_of(c);
    PyObject *bytes;
    BEGIN(in, "fmi2SerializedFMUstateSize");
    STATE_ARGUMENT(in, s, "fmi2SerializedFMUstateSize");
    bytes = state_bytes(in, state);
    if (bytes && size)
        *size = (size_t)PyBytes_GET_SIZE(bytes);
    Py_XDECREF(bytes);
    return finish(in, gil, fmi2OK, "fmi2SerializedFMUstateSize");
}

static fmi2Status serialize_fmu_state(fmi2Component c, fmi2FMUstate s, fmi2Byte out[],
                                      size_t size)
{
    Instance *in = instance_of(c);
    PyObject *bytes;
    BEGIN(in, "fmi2SerializeFMUstate");
    STATE_ARGUMENT(in, s, "fmi2SerializeFMUstate");
    bytes = state_bytes(in, state);
    if (bytes && (size_t)PyBytes_GET_SIZE(bytes) > size)
        PyErr_Format(PyExc_ValueError, "the state takes %zd bytes, the buffer has %zu",
                     PyBytes_GET_SIZE(bytes), size);
    else if (bytes && out)
        memcpy(out, PyBytes_AS_STRING(bytes), (size_t)PyBytes_GET_SIZE(bytes));
    Py_XDECREF(bytes);
    return finish(in, gil, fmi2OK, "fmi2SerializeFMUstate");
}

static fmi2Status deserialize_fmu_state(fmi2Component c, const fmi2Byte data[], size_t size,
                                        fmi2FMUstate *s)
{
    Instance *in = instance_of(c);
    PyObject *object;
    BEGIN(in, "fmi2DeSerializeFMUstate");
    if (!s || (!data && size)) {
        add_error(in, fmi2Error, "fmi2DeSerializeFMUstate: NULL %s", !s ? "FMUstate" : "bytes");
        return finish(in, gil, fmi2Error, "fmi2DeSerializeFMUstate");
    }
    object = PyObject_CallMethod(in->cls, "_fmu_state_from_bytes", "y#", data ? data : "",
                                 (Py_ssize_t)size);
    if (object) {
        State *state = calloc(1, sizeof *state);
        if (state) {
            state->magic = STATE_MAGIC;
            state->object = object;
            *s = state;
        } else {
            Py_DECREF(object);
            PyErr_NoMemory();
        }
    }
    return finish(in, gil, fmi2OK, "fmi2DeSerializeFMUstate");
}

/* ---- stepping ----------------------------------------------------------------------------- */

/* The store's Real outputs: their first slot in *first, their count (the slots of Real
 * variables that are not settable; fmus/store.py lays them out consecutively). */
static size_t real_outputs(const AuvtrackStore *s, size_t *first)
{
    size_t lo = (size_t)-1, hi = 0;
    for (unsigned int vr = 0; vr < s->n_vr; ++vr)
        if (s->code[vr] == STORE_REAL) {
            size_t slot = s->slot[vr];
            lo = slot < lo ? slot : lo;
            hi = slot + 1 > hi ? slot + 1 : hi;
        }
    *first = lo == (size_t)-1 ? 0 : lo;
    return lo == (size_t)-1 ? 0 : hi - lo;
}

/* step(t, h) through the vectorcall protocol (no argument tuple); -1 with an exception. */
static long call_step(PyObject *step, double t, double h)
{
    PyObject *args[2] = {PyFloat_FromDouble(t), PyFloat_FromDouble(h)};
    PyObject *result = args[0] && args[1] ? PyObject_Vectorcall(step, args, 2, NULL) : NULL;
    long code = result ? PyLong_AsLong(result) : -1;
    Py_XDECREF(args[0]);
    Py_XDECREF(args[1]);
    Py_XDECREF(result);
    return code;
}

/* The slave's direct step (GIL held) on an interval that is finite and > 0: the Real
 * outputs are held before it and put back when it failed or left one not finite, which the
 * slave's _outputs_refused(t, h, values) then reports; returns the step's code, -1 with an
 * exception, HELD_MAX + 1: not taken (too many outputs to hold). */
static long direct_step(const AuvtrackStore *s, Instance *in, double t, double h)
{
    fmi2Real held[HELD_MAX];
    size_t first, n = real_outputs(s, &first);
    fmi2Real *outputs = s->real + first;
    long code;
    if (n > HELD_MAX)
        return HELD_MAX + 1;
    memcpy(held, outputs, n * sizeof *held);
    code = call_step(s->step, t, h);
    if (code == STEP_DONE && !PyErr_Occurred()) {
        size_t i = 0;
        while (i < n && isfinite(outputs[i]))
            ++i;
        if (i == n)
            return STEP_DONE;
        PyObject *values = PyTuple_New((Py_ssize_t)n);
        for (i = 0; values && i < n; ++i) {
            PyObject *value = PyFloat_FromDouble(outputs[i]);
            if (!value) {
                Py_CLEAR(values);
                break;
            }
            PyTuple_SET_ITEM(values, (Py_ssize_t)i, value);
        }
        memcpy(outputs, held, n * sizeof *held);
        if (values)
            CALL_METHOD(in, "_outputs_refused", "ddO", t, h, values);
        Py_XDECREF(values);
        return PyErr_Occurred() ? -1 : STEP_PENDING;
    }
    if (code == STEP_FAILED)
        memcpy(outputs, held, n * sizeof *held);
    return code;
}

static fmi2Status do_step(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Instance *in = instance_of(c);
    const AuvtrackStore *s = store_for(in, NULL, 0, 0, 0);
    PyObject *result;
    fmi2Status status = fmi2OK;
    (void)no_prior;
    BEGIN(in, "fmi2DoStep");
    /* the slave's direct step; an interval it refuses goes to do_step, which reports it */
    if (s && s->step && isfinite(t) && h > 0.0 && h < INFINITY) {
        long code = direct_step(s, in, t, h);
        if (code == STEP_DONE && !PyErr_Occurred()) {
            PyGILState_Release(gil);
            return fmi2OK;
        }
        if (code == STEP_INTERRUPTED)
            in->interrupted = 1;
        if (PyErr_Occurred())
            return finish(in, gil, fmi2Error, "fmi2DoStep");
    } /* else, or to deliver the direct step's outcome and messages: */
    result = PyObject_CallMethod(in->slave, "do_step", "dd", t, h);
    if (result) {
        int done = PyObject_IsTrue(result);
        status = done > 0 ? fmi2OK : fmi2Discard;
        Py_DECREF(result);
    }
    return finish(in, gil, status, "fmi2DoStep");
}

static fmi2Status get_status(fmi2Component c, fmi2StatusKind kind, int type, void *value)
{
    Instance *in = instance_of(c);
    if (!in)
        return fmi2Error;
    if (type == STATUS_BOOLEAN && kind == fmi2Terminated && value) {
        *(fmi2Boolean *)value = 0; /* a pythonfmu slave cannot ask to end the simulation */
        return fmi2OK;
    }
    return fmi2Discard; /* no asynchronous step, so no other status to report */
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *why)
{
    Instance *in = instance_of(c);
    char text[256];
    if (!in)
        return fmi2Error;
    snprintf(text, sizeof text, "%s is not supported (%s)", function, why);
    log_now(&in->host, in->name, fmi2Error, text);
    return fmi2Error;
}

static const AuvtrackRuntime RUNTIME = {
    AUVTRACK_RUNTIME_ABI, start, instantiate, free_instance, set_debug_logging,
    setup_experiment, enter_initialization_mode, exit_initialization_mode, terminate, reset,
    get_real, get_integer, get_boolean, get_string, set_real, set_integer, set_boolean,
    set_string, get_fmu_state, set_fmu_state, free_fmu_state, serialized_fmu_state_size,
    serialize_fmu_state, deserialize_fmu_state, unsupported, do_step, get_status,
};

EXPORT const AuvtrackRuntime *auvtrack_python_runtime(void) { return &RUNTIME; }
