/* Shared by the two libraries of our FMI 2.0 co-simulation binary (docs/design.md, "Our FMI binary"):
 *
 *   binaries/linux64/<model>.so       fmi2_entry.c: the fmi2* functions a host calls; no
 *                                     Python symbols, so any host can dlopen it
 *   binaries/linux64/auvtrack_python.so
 *                                     fmi2_python.c: the same functions on top of a
 *                                     pythonfmu Fmi2Slave, compiled against Python.h; loaded
 *                                     by the first once the Python runtime is in the process
 *
 * The FMI 2.0 types are declared here with the ABI of the standard's headers.
 */
#ifndef AUVTRACK_FMI2_BINARY_H
#define AUVTRACK_FMI2_BINARY_H

#include <limits.h>
#include <stddef.h>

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
typedef int fmi2Status;
typedef int fmi2StatusKind;
typedef int fmi2Type;
enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending };
enum { fmi2ModelExchange, fmi2CoSimulation };
enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated };

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* The Python an FMU runs in: resources/auvtrack_python.cfg, written by fmus/build.py, with
 * keys of the same names (`path`, `site`, `preload`, `package` repeated); AUVTRACK_FMU_PYTHON
 * may name a file whose keys replace these (fmus/python_config.py writes one for any Python). */
#define AUVTRACK_MAX_PATHS 32
typedef struct {
    char version[16];                        /* "3.11": major.minor */
    char libpython[PATH_MAX];                /* shared libpython to load, "" none */
    char home[PATH_MAX];                     /* PyConfig.home (sys.prefix) */
    char executable[PATH_MAX];               /* PyConfig.executable (sys.executable) */
    char path[AUVTRACK_MAX_PATHS][PATH_MAX]; /* PyConfig.module_search_paths (stdlib) */
    int n_paths;
    char site[AUVTRACK_MAX_PATHS][PATH_MAX]; /* site-packages, added by site.addsitedir */
    int n_site;
    char guid[64];                           /* the model description's, "" unchecked */
    char source[PATH_MAX + 64];              /* where it was read, for messages */
    char model[256];                         /* the model identifier (the binary's name) */
    /* self-contained FMUs (docs/design.md, "Self-contained FMUs") */
    char fmu_root[PATH_MAX];                 /* the unzipped FMU's folder: "@fmu/" in values */
    int self_contained;                      /* some value was "@fmu/...": Python is inside */
    char runtime[80];                        /* the bundled runtime's digest, "" none */
    char glibc[16];                          /* the oldest glibc the runtime needs, "" any */
    char preload[AUVTRACK_MAX_PATHS][PATH_MAX]; /* loaded before libpython unless a library
                                                 * of that file name is in the process */
    int n_preload;
    char package[AUVTRACK_MAX_PATHS][PATH_MAX]; /* "numpy 2.4.6": bundled, with its version */
    int n_package;
} AuvtrackConfig;

/* fmi2_python.c's functions, as fmi2_entry.c calls them (AUVTRACK_RUNTIME_ABI checks that
 * both come from one build). */
#define AUVTRACK_RUNTIME_ABI 2
typedef struct {
    int abi;
    /* 0: the runtime is ready; AUVTRACK_CLASH: the process's Python cannot run this FMU
     * (another runtime, other package versions); -1 another failure; error says why */
    int (*start)(const AuvtrackConfig *config, char *error, size_t size);
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*free_instance)(fmi2Component);
    fmi2Status (*set_debug_logging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*setup_experiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                   fmi2Boolean, fmi2Real);
    fmi2Status (*enter_initialization_mode)(fmi2Component);
    fmi2Status (*exit_initialization_mode)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*get_integer)(fmi2Component, const fmi2ValueReference[], size_t,
                              fmi2Integer[]);
    fmi2Status (*get_boolean)(fmi2Component, const fmi2ValueReference[], size_t,
                              fmi2Boolean[]);
    fmi2Status (*get_string)(fmi2Component, const fmi2ValueReference[], size_t,
                             fmi2String[]);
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
    fmi2Status (*unsupported)(fmi2Component, const char *function, const char *why);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*get_status)(fmi2Component, fmi2StatusKind, int type, void *value);
} AuvtrackRuntime;

#define AUVTRACK_CLASH 2

/* The runtime library's one exported symbol. */
typedef const AuvtrackRuntime *(*AuvtrackRuntimeFn)(void);
#define AUVTRACK_RUNTIME_SYMBOL "auvtrack_python_runtime"
#define AUVTRACK_RUNTIME_LIBRARY "auvtrack_python.so"

/* get_status's type: which fmi2Get*Status asked */
enum { STATUS_STATUS, STATUS_REAL, STATUS_INTEGER, STATUS_BOOLEAN, STATUS_STRING };

#endif
