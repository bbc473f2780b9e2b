/* A tiny FMI 2.0 co-simulation model for the master tests, written for them.
 *
 * y = k * u (direct feedthrough), x' = u (explicit Euler), n counts steps,
 * mode_out = mode (Enumeration "Mode"), level_echo = level_in (Enumeration
 * "Level" in, Integer out), b_out = b_in. A step longer than max_step is
 * refused with fmi2Discard and a log message. FMU state: a copy of the struct.
 * The FMI types are declared here; they follow the FMI 2.0 standard's C API. */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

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
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

enum { K, U, Y, X, MAX_STEP, NREAL };
enum { N, MODE, MODE_OUT, LEVEL_IN, LEVEL_ECHO, NINT };  /* value references NREAL + i */
enum { B_IN, B_OUT, NBOOL };

typedef struct {
    fmi2Real r[NREAL];
    fmi2Integer i[NINT];
    fmi2Boolean b[NBOOL];
} Values;

typedef struct {
    Values v;
    fmi2CallbackFunctions cb;
    char name[64];
} Model;

static void update(Model *m) {
    m->v.r[Y] = m->v.r[K] * m->v.r[U];
    m->v.i[MODE_OUT] = m->v.i[MODE];
    m->v.i[LEVEL_ECHO] = m->v.i[LEVEL_IN];
    m->v.b[B_OUT] = m->v.b[B_IN];
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { return fmi2OK; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                     const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name);
    m->v.r[K] = 2.0;
    m->v.r[MAX_STEP] = 1e300;
    m->v.i[MODE] = 1;
    m->v.i[LEVEL_IN] = 10;
    update(m);
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real t0, fmi2Boolean stop, fmi2Real t1) { return fmi2OK; }
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { update(c); return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update(c); return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

#define ACCESS(T, NAME, FIELD, BASE, COUNT)                                               \
    EXPORT fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
        Model *m = c;                                                                           \
        for (size_t j = 0; j < n; j++) {                                                        \
            unsigned idx = vr[j] - (unsigned)(BASE);                                            \
            if (idx >= (unsigned)(COUNT)) return fmi2Error;                                     \
            v[j] = m->v.FIELD[idx];                                                             \
        }                                                                                       \
        return fmi2OK;                                                                          \
    }                                                                                           \
    EXPORT fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        Model *m = c;                                                                           \
        for (size_t j = 0; j < n; j++) {                                                        \
            unsigned idx = vr[j] - (unsigned)(BASE);                                            \
            if (idx >= (unsigned)(COUNT)) return fmi2Error;                                     \
            m->v.FIELD[idx] = v[j];                                                             \
        }                                                                                       \
        update(m);                                                                              \
        return fmi2OK;                                                                          \
    }

ACCESS(fmi2Real, Real, r, 0, NREAL)
ACCESS(fmi2Integer, Integer, i, NREAL, NINT)
ACCESS(fmi2Boolean, Boolean, b, NREAL + NINT, NBOOL)

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    if (*s == NULL) *s = malloc(sizeof(Values));
    if (*s == NULL) return fmi2Error;
    memcpy(*s, &((Model *)c)->v, sizeof(Values));
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    memcpy(&((Model *)c)->v, s, sizeof(Values));
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { free(*s); *s = NULL; return fmi2OK; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) { *size = sizeof(Values); return fmi2OK; }
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) { memcpy(b, s, sizeof(Values)); return fmi2OK; }
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    return fmi2GetFMUstate(c, s) == fmi2OK ? (memcpy(*s, b, sizeof(Values)), fmi2OK) : fmi2Error;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) { return fmi2Error; }
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Model *m = c;
    if (h > m->v.r[MAX_STEP]) {
        m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Discard, "logStatusDiscard",
                     "step size %g exceeds max_step %g", h, m->v.r[MAX_STEP]);
        return fmi2Discard;
    }
    m->v.r[X] += m->v.r[U] * h;
    m->v.i[N] += 1;
    update(m);
    return fmi2OK;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { return fmi2Discard; }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { return fmi2Discard; }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { return fmi2Discard; }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { return fmi2Discard; }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { return fmi2Discard; }
