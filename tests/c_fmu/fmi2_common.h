/* What our one-file test FMUs share: the trivial FMI 2.0 functions (platform, version,
 * debug logging, freeing a calloc'ed instance) and those they do not support (each returns
 * fmi2Error). Include after defining EXPORT, the types C (fmi2Component), S (fmi2Status),
 * VR (fmi2ValueReference), OK and ERROR, and <stdlib.h>; compile_c_fmu (tests/fmu_kit.py)
 * puts this folder on the include path. An FMU that has Integer variables defines
 * FMU_HAS_INTEGER first (and its own fmi2Get/SetInteger), one that reports fmi2Terminated
 * FMU_HAS_BOOLEAN_STATUS (and its own fmi2GetBooleanStatus), one that reports its last
 * successful time FMU_HAS_REAL_STATUS (and its own fmi2GetRealStatus); likewise
 * FMU_HAS_BOOLEAN, FMU_HAS_STRING, FMU_HAS_FMU_STATE (get, set, free), FMU_HAS_SERIALIZATION
 * (the three of the serialized state), FMU_HAS_DERIVATIVES (directional, input and output
 * derivatives) and FMU_HAS_FREE_INSTANCE for an FMU with its own functions of those. */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT S fmi2SetDebugLogging(C c, int on, size_t n, const char *const cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return OK;
}
#ifndef FMU_HAS_FREE_INSTANCE
EXPORT void fmi2FreeInstance(C c) { free(c); }
#endif
#define UNSUPPORTED(NAME, ...) \
    EXPORT S NAME(C c, __VA_ARGS__) { (void)c; return ERROR; }
#ifndef FMU_HAS_INTEGER
UNSUPPORTED(fmi2GetInteger, const VR *vr, size_t n, int *v)
UNSUPPORTED(fmi2SetInteger, const VR *vr, size_t n, const int *v)
#endif
#ifndef FMU_HAS_BOOLEAN
UNSUPPORTED(fmi2GetBoolean, const VR *vr, size_t n, int *v)
UNSUPPORTED(fmi2SetBoolean, const VR *vr, size_t n, const int *v)
#endif
#ifndef FMU_HAS_STRING
UNSUPPORTED(fmi2GetString, const VR *vr, size_t n, const char **v)
UNSUPPORTED(fmi2SetString, const VR *vr, size_t n, const char *const *v)
#endif
#ifndef FMU_HAS_FMU_STATE
UNSUPPORTED(fmi2GetFMUstate, void **s)
UNSUPPORTED(fmi2SetFMUstate, void *s)
UNSUPPORTED(fmi2FreeFMUstate, void **s)
#endif
#ifndef FMU_HAS_SERIALIZATION
UNSUPPORTED(fmi2SerializedFMUstateSize, void *s, size_t *n)
UNSUPPORTED(fmi2SerializeFMUstate, void *s, char *b, size_t n)
UNSUPPORTED(fmi2DeSerializeFMUstate, const char *b, size_t n, void **s)
#endif
#ifndef FMU_HAS_DERIVATIVES
UNSUPPORTED(fmi2GetDirectionalDerivative, const VR *u, size_t nu, const VR *z, size_t nz,
            const double *dv, double *dz)
UNSUPPORTED(fmi2SetRealInputDerivatives, const VR *vr, size_t n, const int *o, const double *v)
UNSUPPORTED(fmi2GetRealOutputDerivatives, const VR *vr, size_t n, const int *o, double *v)
#endif
UNSUPPORTED(fmi2GetStatus, int k, int *v)
#ifndef FMU_HAS_REAL_STATUS
UNSUPPORTED(fmi2GetRealStatus, int k, double *v)
#endif
UNSUPPORTED(fmi2GetIntegerStatus, int k, int *v)
#ifndef FMU_HAS_BOOLEAN_STATUS
UNSUPPORTED(fmi2GetBooleanStatus, int k, int *v)
#endif
UNSUPPORTED(fmi2GetStringStatus, int k, const char **v)
