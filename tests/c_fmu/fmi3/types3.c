/* A test FMU for FMI 3.0 co-simulation, written from the FMI 3.0 standard; compiled by
 * tests/fmu_kit.py (build_types3) against fmpy's copy of the standard's headers
 * (fmpy/c-code/fmi3Functions.h declares every function below, so a wrong signature does
 * not compile). Its purpose is the type mapping: every FMI 3.0 type but Clock (Float64,
 * Float32, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean, String,
 * Binary, an Enumeration) and a Float64 and an Int32 array.
 *
 * The model, over each step with the inputs held:
 *   x' = k * enable + u,  x(startTime) = x0                       Float64 output
 *   count += increment per step                                   Int32 output
 *   v = (x, 2 x, 3 x)                                             Float64[3] output
 *   y = gain * x  (single precision, direct feedthrough of gain)  Float32 output
 *   ticks = count * tick                                          UInt64 output
 * and, computed at the end of each step from the inputs held over it and the count at its
 * end (and, before the first step, from the inputs as they are and count = 0: the initial
 * unknowns; an input set after initialization shows in them after the next step):
 *   i8_out = i8 + count      Int8,   wrapping as int8 does: modulo 2^8 in two's
 *   u8_out = u8 + count      UInt8,  complement (120 + 8 = -128), and so for each type,
 *   i16_out = i16 + count    Int16,  in its own width (count < 0 subtracts)
 *   u16_out = u16 + count    UInt16
 *   u32_out = u32 + count    UInt32
 *   i64_out = i64 + count    Int64 (the start of i64, 2^53 + 1, is no double)
 *   pair_out = pair + count  Int32[2], each element (wrapping too)
 *   mode_out = the item after mode, in the order off -> slow -> fast -> off
 *            (Enumeration Mode: off = 1, slow = 2, fast = 5; get and set as Int64)
 *   greeting = "hello, " + label + "#" + count   (String; the instance owns its memory:
 *            valid until the next call)
 *   blob_out = the bytes of blob reversed        (Binary; blob may hold 00 bytes)
 * Value references: 0 time, 1 x0, 2 k (parameters), 3 u (input), 4 x, 5 enable (Boolean
 * input), 6 increment (Int32 input), 7 count, 8 v, 9 gain (Float32 input), 10 y, 11 tick
 * (UInt64 parameter), 12 ticks; then inputs and their outputs: 13 i8, 14 i8_out, 15 u8,
 * 16 u8_out, 17 i16, 18 i16_out, 19 u16, 20 u16_out, 21 u32, 22 u32_out, 23 i64,
 * 24 i64_out, 25 mode, 26 mode_out, 27 label, 28 greeting, 29 blob, 30 blob_out, 31 pair,
 * 32 pair_out.
 * The FMU state can be got, set and serialized (the variables' values, strings and
 * binaries copied in). No event mode, early return, clocks, configuration mode or
 * directional derivatives: those functions return fmi3Error with a message. Errors
 * (fmi3Error and a message): a wrong instantiation token (no instance), an unknown value
 * reference or one of another type, nValues not the number of values the references hold,
 * setting an output or the time, a parameter after initialization, a non-finite Float, a
 * mode that is no item of Mode, a label of more than LABEL_MAX bytes or NULL, a blob of
 * more than BLOB_SIZE bytes (maxSize), a step that does not start where the last ended.
 * -DEND_AT=T: the step that reaches t = T (or passes it) ends at T, returning
 * terminateSimulation = true and lastSuccessfulTime T (the FMI 3.0 way to end a simulation).
 * Broken variants, for the tests of auvtrack check (each breaks the one rule a check tests):
 *   -DNAN_AFTER=T            x (and what follows from it) is NaN after t = T
 *   -DSET_STATE_KEEPS_COUNT  fmi3SetFMUState leaves count as it is
 *   -DRESET_KEEPS_COUNT      fmi3Reset leaves count as it is
 *   -DSHARED_STATE           every instantiation returns the same one instance
 *   -DFAIL_WITHOUT_LOGGING   fmi3ExitInitializationMode fails with loggingOn = false
 *   -DABORT_AT_EXIT          a destructor raises SIGABRT (link with -Wl,-z,nodelete: at exit)
 *   -DONCE_PER_PROCESS       a second instantiation in the process returns NULL (logged), as
 *                            canBeInstantiatedOnlyOncePerProcess="true" allows
 *   -DNO_SERIALIZATION       fmi3SerializedFMUStateSize raises SIGSEGV (for a model
 *                            description with canSerializeFMUState="false")
 *   -DNO_FMU_STATE           fmi3GetFMUState raises SIGSEGV (canGetAndSetFMUState="false")
 *   -DFIXED_STEP             fmi3DoStep with another step size than the first returns
 *                            fmi3Error (canHandleVariableCommunicationStepSize="false")
 */
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{9a1d3c5e-7b2f-4e60-8c4d-2f3e4a5b6c03}"

enum { VR_TIME, VR_X0, VR_K, VR_U, VR_X, VR_ENABLE, VR_INCREMENT, VR_COUNT, VR_V, VR_GAIN,
       VR_Y, VR_TICK, VR_TICKS, VR_I8, VR_I8_OUT, VR_U8, VR_U8_OUT, VR_I16, VR_I16_OUT,
       VR_U16, VR_U16_OUT, VR_U32, VR_U32_OUT, VR_I64, VR_I64_OUT, VR_MODE, VR_MODE_OUT,
       VR_LABEL, VR_GREETING, VR_BLOB, VR_BLOB_OUT, VR_PAIR, VR_PAIR_OUT, NVR };
enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED };
enum { OFF = 1, SLOW = 2, FAST = 5 };   /* the items of the enumeration type Mode */

#define LABEL_MAX 127   /* bytes of a label, without its NUL */
#define BLOB_SIZE 16    /* bytes of a blob at most (maxSize in modelDescription.xml) */

typedef struct {            /* the inputs i8 ... pair, or the outputs i8_out ... pair_out */
    int8_t i8;
    uint8_t u8;
    int16_t i16;
    uint16_t u16;
    uint32_t u32;
    int64_t i64, item;      /* item: mode or mode_out */
    int32_t pair[2];
    char text[LABEL_MAX + 32];  /* label or greeting */
    size_t size;            /* of blob or blob_out */
    uint8_t blob[BLOB_SIZE];
} Typed;

typedef struct {            /* everything an FMU state holds */
    double time, x0, k, u, x;
    bool enable;
    int32_t increment, count;
    float gain;
    uint64_t tick;
    int mode;
    Typed in, out;
} Values;

typedef struct {
    Values s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[64];
    bool logging;
} Instance;

#ifdef ABORT_AT_EXIT
__attribute__((destructor)) static void crash(void) { raise(SIGABRT); }
#endif
#ifdef SHARED_STATE
static Instance the_one;
#endif

#define STATE_MAGIC 0x54797033u  /* "Typ3" */
typedef struct {
    unsigned magic;
    Values s;
} Serialized;

static void fail(Instance *m, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void fail(Instance *m, const char *fmt, ...)
{
    char text[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (m->log)
        m->log(m->env, fmi3Error, "logStatusError", text);
}

/* The outputs i8_out ... pair_out of the inputs and count (the rules above). */
static void compute(Values *s)
{
    const Typed *in = &s->in;
    Typed *out = &s->out;
    uint64_t n = (uint64_t)(int64_t)s->count;  /* + n: modulo 2^64, then each type's width */
    out->i8 = (int8_t)(in->i8 + n);             /* (GCC converts to a signed type modulo) */
    out->u8 = (uint8_t)(in->u8 + n);
    out->i16 = (int16_t)(in->i16 + n);
    out->u16 = (uint16_t)(in->u16 + n);
    out->u32 = (uint32_t)(in->u32 + n);
    out->i64 = (int64_t)(in->i64 + n);
    for (int j = 0; j < 2; ++j)
        out->pair[j] = (int32_t)(in->pair[j] + n);
    out->item = in->item == OFF ? SLOW : in->item == SLOW ? FAST : OFF;
    snprintf(out->text, sizeof out->text, "hello, %.*s#%d", LABEL_MAX, in->text,
             (int)s->count);
    out->size = in->size;
    for (size_t j = 0; j < in->size; ++j)
        out->blob[j] = in->blob[in->size - 1 - j];
}

static void defaults(Values *s)
{
    static const Typed start = {.i8 = 120, .u8 = 250, .i16 = 32760, .u16 = 65530,
                                .u32 = 4294967290u, .i64 = 9007199254740993,  /* 2^53 + 1 */
                                .item = SLOW, .pair = {2147483647, -7}, .text = "world",
                                .size = 4, .blob = {0xca, 0x00, 0xfe, 0xed}};
    memset(s, 0, sizeof *s);
    s->x0 = 1.0;
    s->k = 2.0;
    s->enable = true;
    s->increment = 1;
    s->gain = 0.5f;
    s->tick = 4294967297u;  /* 2^32 + 1: ticks needs all 64 bits after one step */
    s->x = s->x0;
    s->mode = INSTANTIATED;
    s->in = start;
    compute(s);
}

/* ---- variable access ------------------------------------------------------------------- */

/* The type of each value reference (a letter: d Float64, f Float32, c Int8, C UInt8,
 * h Int16, H UInt16, i Int32, I UInt32, q Int64 or the Enumeration, u UInt64, b Boolean,
 * s String, y Binary) and its causality (t independent, p parameter, i input, o output). */
static const char TYPES[NVR + 1] = "dddddbiidffuuccCChhHHIIqqqqssyyii";
static const char CAUSALITY[NVR + 1] = "tppioiiooiopoioioioioioioioioioio";

/* The number of values of VR: 3 for v, 2 for pair and pair_out, else 1 (a scalar). */
static size_t width(fmi3ValueReference vr)
{
    return vr == VR_V ? 3 : vr == VR_PAIR || vr == VR_PAIR_OUT ? 2 : 1;
}

/* The number of values of the references VR, or 0 and an error if one is not of TYPE. */
static int count_values(Instance *m, const char *fn, char type, const fmi3ValueReference vr[],
                        size_t n, size_t nValues)
{
    size_t total = 0;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= NVR || TYPES[vr[i]] != type) {
            fail(m, "%s: no variable of this type has value reference %u", fn, vr[i]);
            return 0;
        }
        total += width(vr[i]);
    }
    if (total != nValues) {
        fail(m, "%s: the value references hold %zu values, not nValues = %zu", fn, total,
             nValues);
        return 0;
    }
    return 1;
}

/* May VR be set now (WRONG: NULL, or what the value is not and must be)? */
static int settable(Instance *m, const char *fn, fmi3ValueReference vr, const char *wrong)
{
    static const char *const names[NVR] = {
        "time", "x0", "k", "u", "x", "enable", "increment", "count", "v", "gain", "y", "tick",
        "ticks", "i8", "i8_out", "u8", "u8_out", "i16", "i16_out", "u16", "u16_out", "u32",
        "u32_out", "i64", "i64_out", "mode", "mode_out", "label", "greeting", "blob",
        "blob_out", "pair", "pair_out"};
    int parameter = CAUSALITY[vr] == 'p';
    if (!parameter && CAUSALITY[vr] != 'i') {
        fail(m, "%s: %s cannot be set (it is %s)", fn, names[vr],
             vr == VR_TIME ? "the independent variable" : "an output");
        return 0;
    }
    if (parameter && m->s.mode != INSTANTIATED && m->s.mode != INITIALIZATION) {
        fail(m, "%s: parameter %s is fixed and cannot be set after initialization", fn,
             names[vr]);
        return 0;
    }
    if (m->s.mode == TERMINATED) {
        fail(m, "%s: the instance is terminated", fn);
        return 0;
    }
    if (wrong) {
        fail(m, "%s: %s must be %s", fn, names[vr], wrong);
        return 0;
    }
    return 1;
}

static double current_x(const Instance *m)
{
    return m->s.mode == INSTANTIATED || m->s.mode == INITIALIZATION ? m->s.x0 : m->s.x;
}

/* The outputs i8_out ... pair_out: those of the last step, or before the first one those
 * of the inputs as they are (the initial unknowns). */
static const Typed *outputs(Instance *m)
{
    if (m->s.mode == INSTANTIATED || m->s.mode == INITIALIZATION)
        compute(&m->s);
    return &m->s.out;
}

/* Element J of Float64 VR. */
static double float64(Instance *m, fmi3ValueReference vr, size_t j)
{
    switch (vr) {
    case VR_TIME: return m->s.time;
    case VR_X0: return m->s.x0;
    case VR_K: return m->s.k;
    case VR_U: return m->s.u;
    default: return (double)(j + 1) * current_x(m);  /* x, and v = (x, 2 x, 3 x) */
    }
}

/* The getters and setters of one type: VALUE is the value of element j of vr[i] (of the
 * type, LETTER in TYPES), TARGET where a set value of it goes, copied there by
 * COPY(TARGET, value); VALID(vr, v) is NULL if v may be set, else what it must be. */
#define GETTER(NAME, T, LETTER, VALUE)                                                       \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, T values[],     \
                    size_t nValues)                                                          \
    {                                                                                        \
        Instance *m = c;                                                                     \
        size_t k = 0;                                                                        \
        if (!count_values(m, #NAME, LETTER, vr, n, nValues))                                 \
            return fmi3Error;                                                                \
        for (size_t i = 0; i < n; ++i)                                                       \
            for (size_t j = 0; j < width(vr[i]); ++j)                                        \
                values[k++] = (VALUE);                                                       \
        return fmi3OK;                                                                       \
    }
#define SETTER(NAME, T, LETTER, VALID, TARGET, COPY)                                         \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n,                 \
                    const T values[], size_t nValues)                                        \
    {                                                                                        \
        Instance *m = c;                                                                     \
        size_t k = 0;                                                                        \
        if (!count_values(m, #NAME, LETTER, vr, n, nValues))                                 \
            return fmi3Error;                                                                \
        for (size_t i = 0; i < n; ++i)                                                       \
            for (size_t j = 0; j < width(vr[i]); ++j, ++k)                                   \
                if (!settable(m, #NAME, vr[i], VALID(vr[i], values[k])))                     \
                    return fmi3Error;                                                        \
        k = 0;                                                                               \
        for (size_t i = 0; i < n; ++i)                                                       \
            for (size_t j = 0; j < width(vr[i]); ++j, ++k)                                   \
                COPY(TARGET, values[k]);                                                     \
        return fmi3OK;                                                                       \
    }
#define ANY(vr, v) NULL
#define FINITE(vr, v) (isfinite(v) ? NULL : "finite")
#define ITEM(vr, v) ((vr) != VR_MODE || (v) == OFF || (v) == SLOW || (v) == FAST ? NULL :     \
                     "an item of Mode (off = 1, slow = 2, fast = 5)")
#define LABEL(vr, v) ((v) && strlen(v) <= LABEL_MAX ? NULL : "a string (not NULL) of at most 127 bytes")
#define ASSIGN(target, v) (*(target) = (v))
#define COPY_STRING(target, v) strcpy(target, v)
/* An input (VR_IN, member MEMBER of the inputs) or its output (of the outputs). */
#define IN_OR_OUT(VR_IN, MEMBER) (vr[i] == (VR_IN) ? m->s.in.MEMBER : outputs(m)->MEMBER)

GETTER(fmi3GetFloat64, fmi3Float64, 'd', float64(m, vr[i], j))
SETTER(fmi3SetFloat64, fmi3Float64, 'd', FINITE,
       vr[i] == VR_X0 ? &m->s.x0 : vr[i] == VR_K ? &m->s.k : &m->s.u, ASSIGN)
GETTER(fmi3GetFloat32, fmi3Float32, 'f',
       vr[i] == VR_GAIN ? m->s.gain : m->s.gain * (float)current_x(m))
SETTER(fmi3SetFloat32, fmi3Float32, 'f', FINITE, &m->s.gain, ASSIGN)
GETTER(fmi3GetInt32, fmi3Int32, 'i', vr[i] == VR_INCREMENT ? m->s.increment
                                     : vr[i] == VR_COUNT ? m->s.count : IN_OR_OUT(VR_PAIR, pair[j]))
SETTER(fmi3SetInt32, fmi3Int32, 'i', ANY,
       vr[i] == VR_INCREMENT ? &m->s.increment : &m->s.in.pair[j], ASSIGN)
GETTER(fmi3GetUInt64, fmi3UInt64, 'u',
       vr[i] == VR_TICK ? m->s.tick : (uint64_t)m->s.count * m->s.tick)
SETTER(fmi3SetUInt64, fmi3UInt64, 'u', ANY, &m->s.tick, ASSIGN)
GETTER(fmi3GetBoolean, fmi3Boolean, 'b', m->s.enable)
SETTER(fmi3SetBoolean, fmi3Boolean, 'b', ANY, &m->s.enable, ASSIGN)
/* the types of one input (VR_IN, MEMBER) and its output: fmi3GetT and fmi3SetT */
#define IN_AND_OUT(T, LETTER, VR_IN, MEMBER)                                                 \
    GETTER(fmi3Get##T, fmi3##T, LETTER, IN_OR_OUT(VR_IN, MEMBER))                            \
    SETTER(fmi3Set##T, fmi3##T, LETTER, ANY, &m->s.in.MEMBER, ASSIGN)
IN_AND_OUT(Int8, 'c', VR_I8, i8)
IN_AND_OUT(UInt8, 'C', VR_U8, u8)
IN_AND_OUT(Int16, 'h', VR_I16, i16)
IN_AND_OUT(UInt16, 'H', VR_U16, u16)
IN_AND_OUT(UInt32, 'I', VR_U32, u32)
/* Int64 and the Enumeration mode: FMI 3.0 gets and sets enumerations as Int64 */
GETTER(fmi3GetInt64, fmi3Int64, 'q', vr[i] == VR_I64 || vr[i] == VR_I64_OUT
                                     ? IN_OR_OUT(VR_I64, i64) : IN_OR_OUT(VR_MODE, item))
SETTER(fmi3SetInt64, fmi3Int64, 'q', ITEM,
       vr[i] == VR_I64 ? &m->s.in.i64 : &m->s.in.item, ASSIGN)
/* the strings are the instance's: valid until it changes them (a set, a step, a state) */
GETTER(fmi3GetString, fmi3String, 's', IN_OR_OUT(VR_LABEL, text))
SETTER(fmi3SetString, fmi3String, 's', LABEL, m->s.in.text, COPY_STRING)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         size_t sizes[], fmi3Binary values[], size_t nValues)
{
    Instance *m = c;
    if (!count_values(m, "fmi3GetBinary", 'y', vr, n, nValues))
        return fmi3Error;
    for (size_t i = 0; i < n; ++i) {
        const Typed *of = vr[i] == VR_BLOB ? &m->s.in : outputs(m);
        sizes[i] = of->size;
        values[i] = of->blob;   /* the instance's, as the strings */
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues)
{
    Instance *m = c;
    if (!count_values(m, "fmi3SetBinary", 'y', vr, n, nValues))
        return fmi3Error;
    for (size_t i = 0; i < n; ++i)
        if (!settable(m, "fmi3SetBinary", vr[i], sizes[i] > BLOB_SIZE ? "at most 16 bytes"
                      : sizes[i] > 0 && !values[i] ? "bytes (not NULL)" : NULL))
            return fmi3Error;
    for (size_t i = 0; i < n; ++i) {    /* the one input blob */
        m->s.in.size = sizes[i];
        if (sizes[i] > 0)
            memcpy(m->s.in.blob, values[i], sizes[i]);
    }
    return fmi3OK;
}

/* Clocks: this FMU has none, any reference is an error. */
#define NO_VARIABLES(NAME, TYPE, ...)                                                        \
    fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, __VA_ARGS__)   \
    {                                                                                        \
        if (n == 0)                                                                          \
            return fmi3OK;                                                                   \
        fail(c, #NAME ": this FMU has no " TYPE " variables (value reference %u)", vr[0]);   \
        return fmi3Error;                                                                    \
    }
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
NO_VARIABLES(fmi3GetClock, "Clock", fmi3Clock values[])
NO_VARIABLES(fmi3SetClock, "Clock", const fmi3Clock values[])
NO_VARIABLES(fmi3GetIntervalDecimal, "Clock", fmi3Float64 intervals[],
             fmi3IntervalQualifier qualifiers[])
NO_VARIABLES(fmi3GetIntervalFraction, "Clock", fmi3UInt64 counters[], fmi3UInt64 resolutions[],
             fmi3IntervalQualifier qualifiers[])
NO_VARIABLES(fmi3GetShiftDecimal, "Clock", fmi3Float64 shifts[])
NO_VARIABLES(fmi3GetShiftFraction, "Clock", fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NO_VARIABLES(fmi3SetIntervalDecimal, "Clock", const fmi3Float64 intervals[])
NO_VARIABLES(fmi3SetIntervalFraction, "Clock", const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[])
NO_VARIABLES(fmi3SetShiftDecimal, "Clock", const fmi3Float64 shifts[])
NO_VARIABLES(fmi3SetShiftFraction, "Clock", const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[])
#pragma GCC diagnostic pop

/* ---- life cycle ------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String token,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Instance probe = {.env = env, .log = logMessage}, *m;
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)required; (void)intermediateUpdate;
    if (!token || strcmp(token, TOKEN) != 0) {
        fail(&probe, "wrong instantiation token %s (this FMU is " TOKEN ")",
             token ? token : "(null)");
        return NULL;
    }
    if (eventModeUsed) {
        fail(&probe, "event mode is not supported (hasEventMode=false)");
        return NULL;
    }
    if (nRequired > 0) {
        fail(&probe, "no intermediate variables (providesIntermediateUpdate=false)");
        return NULL;
    }
#ifdef ONCE_PER_PROCESS
    static int instantiated; /* instances made in this process */
    if (instantiated++) {
        fail(&probe, "canBeInstantiatedOnlyOncePerProcess: this process made an instance "
             "before");
        return NULL;
    }
#endif
#ifdef SHARED_STATE
    m = &the_one;
#else
    m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
#endif
    probe.logging = loggingOn;
    *m = probe;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    defaults(&m->s);
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage)
{
    Instance probe = {.env = env, .log = logMessage};
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    fail(&probe, "Types3 is a co-simulation FMU only (no ModelExchange element)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String token,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    Instance probe = {.env = env, .log = logMessage};
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lock; (void)unlock;
    fail(&probe, "Types3 is a co-simulation FMU only (no ScheduledExecution element)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
#ifndef SHARED_STATE
    free(c);
#else
    (void)c;
#endif
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *m = c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (m->s.mode != INSTANTIATED) {
        fail(m, "fmi3EnterInitializationMode: only after instantiation or fmi3Reset");
        return fmi3Error;
    }
    if (!isfinite(startTime)) {
        fail(m, "fmi3EnterInitializationMode: startTime must be finite (got %g)", startTime);
        return fmi3Error;
    }
    m->s.time = startTime;
    m->s.mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    Instance *m = c;
    if (m->s.mode != INITIALIZATION) {
        fail(m, "fmi3ExitInitializationMode: not in initialization mode");
        return fmi3Error;
    }
#ifdef FAIL_WITHOUT_LOGGING
    if (!m->logging) {
        fail(m, "fmi3ExitInitializationMode: this FMU needs loggingOn=true");
        return fmi3Error;
    }
#endif
    m->s.x = m->s.x0;
    m->s.mode = STEP;
    compute(&m->s);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *m = c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = false;
    *lastSuccessfulTime = m->s.time;
    if (m->s.mode != STEP) {
        fail(m, "fmi3DoStep: not in step mode (initialize first)");
        return fmi3Error;
    }
    if (!(h > 0.0) || !isfinite(h) || fabs(t - m->s.time) > 1e-9 * fmax(1.0, fabs(m->s.time))) {
        fail(m, "fmi3DoStep(%.17g, %.17g): the step must start at %.17g and have a finite "
             "size > 0", t, h, m->s.time);
        return fmi3Error;
    }
#ifdef FIXED_STEP
    static double first_step; /* the step size of the process's first fmi3DoStep */
    if (first_step == 0)
        first_step = h;
    if (h != first_step) {
        fail(m, "canHandleVariableCommunicationStepSize=false: step size %g, not %g", h,
             first_step);
        return fmi3Error;
    }
#endif
#ifdef END_AT
    if (t + h >= END_AT - 1e-9) {
        h = END_AT - t;
        *terminateSimulation = true;
    }
#endif
    m->s.x += (m->s.k * (m->s.enable ? 1.0 : 0.0) + m->s.u) * h;
    m->s.count += m->s.increment;
    compute(&m->s);
    m->s.time = t + h;
    *lastSuccessfulTime = m->s.time;
#ifdef NAN_AFTER
    if (m->s.time > NAN_AFTER)
        m->s.x = NAN;
#endif
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    ((Instance *)c)->s.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    Values *s = &((Instance *)c)->s;
    int32_t count = s->count;
    defaults(s);
#ifdef RESET_KEEPS_COUNT
    s->count = count;
#endif
    (void)count;
    return fmi3OK;
}

/* ---- FMU state ------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
#ifdef NO_FMU_STATE
    raise(SIGSEGV);   /* canGetAndSetFMUState="false": a host never calls this */
#endif
    Values *copy = *state ? *state : malloc(sizeof *copy);
    if (!copy)
        return fmi3Error;
    *copy = ((Instance *)c)->s;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    if (!state) {
        fail(c, "fmi3SetFMUState: no FMU state (NULL)");
        return fmi3Error;
    }
    int32_t count = ((Instance *)c)->s.count;
    ((Instance *)c)->s = *(Values *)state;
#ifdef SET_STATE_KEEPS_COUNT
    ((Instance *)c)->s.count = count;
#endif
    (void)count;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    (void)c;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    (void)c; (void)state;
#ifdef NO_SERIALIZATION
    raise(SIGSEGV);   /* canSerializeFMUState="false": a host never calls this */
#endif
    *size = sizeof(Serialized);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size)
{
    Serialized out = {STATE_MAGIC, *(Values *)state};
    if (size != sizeof out) {
        fail(c, "fmi3SerializeFMUState: size must be %zu (got %zu)", sizeof out, size);
        return fmi3Error;
    }
    memcpy(bytes, &out, sizeof out);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state)
{
    Serialized in;
    if (size != sizeof in || (memcpy(&in, bytes, sizeof in), in.magic != STATE_MAGIC)) {
        fail(c, "fmi3DeserializeFMUState: not a serialized state of this FMU (%zu bytes)", size);
        return fmi3Error;
    }
    if (!*state && !(*state = malloc(sizeof(Values))))
        return fmi3Error;
    *(Values *)*state = in.s;
    return fmi3OK;
}

/* ---- what this FMU does not do --------------------------------------------------------- */

#define REFUSE(NAME, WHY, ...)                                                               \
    fmi3Status NAME(fmi3Instance c, __VA_ARGS__)                                             \
    {                                                                                        \
        fail(c, #NAME ": " WHY);                                                             \
        return fmi3Error;                                                                    \
    }
#define REFUSE0(NAME, WHY)                                                                   \
    fmi3Status NAME(fmi3Instance c)                                                          \
    {                                                                                        \
        fail(c, #NAME ": " WHY);                                                             \
        return fmi3Error;                                                                    \
    }
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
REFUSE0(fmi3EnterEventMode, "no event mode (hasEventMode=false)")
REFUSE0(fmi3EnterStepMode, "no event mode to leave (hasEventMode=false)")
REFUSE0(fmi3EnterConfigurationMode, "no structural parameters")
REFUSE0(fmi3ExitConfigurationMode, "no structural parameters")
REFUSE0(fmi3EvaluateDiscreteStates, "no event mode (hasEventMode=false)")
REFUSE0(fmi3EnterContinuousTimeMode, "co-simulation only")
REFUSE(fmi3UpdateDiscreteStates, "no event mode (hasEventMode=false)", fmi3Boolean *a,
       fmi3Boolean *b, fmi3Boolean *d, fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g)
REFUSE(fmi3GetNumberOfVariableDependencies, "not provided", fmi3ValueReference vr, size_t *n)
REFUSE(fmi3GetVariableDependencies, "not provided", fmi3ValueReference vr, size_t a[],
       fmi3ValueReference b[], size_t d[], fmi3DependencyKind e[], size_t n)
REFUSE(fmi3GetDirectionalDerivative, "not provided (providesDirectionalDerivatives=false)",
       const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
       const fmi3Float64 s[], size_t ns, fmi3Float64 d[], size_t nd)
REFUSE(fmi3GetAdjointDerivative, "not provided (providesAdjointDerivatives=false)",
       const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk,
       const fmi3Float64 s[], size_t ns, fmi3Float64 d[], size_t nd)
REFUSE(fmi3CompletedIntegratorStep, "co-simulation only", fmi3Boolean no, fmi3Boolean *e,
       fmi3Boolean *t)
REFUSE(fmi3SetTime, "co-simulation only", fmi3Float64 t)
REFUSE(fmi3SetContinuousStates, "co-simulation only", const fmi3Float64 x[], size_t n)
REFUSE(fmi3GetContinuousStateDerivatives, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetEventIndicators, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetContinuousStates, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetNominalsOfContinuousStates, "co-simulation only", fmi3Float64 x[], size_t n)
REFUSE(fmi3GetNumberOfEventIndicators, "co-simulation only", size_t *n)
REFUSE(fmi3GetNumberOfContinuousStates, "co-simulation only", size_t *n)
REFUSE(fmi3GetOutputDerivatives, "not provided (maxOutputDerivativeOrder=0)",
       const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
REFUSE(fmi3ActivateModelPartition, "co-simulation only", fmi3ValueReference clock,
       fmi3Float64 t)
#pragma GCC diagnostic pop
