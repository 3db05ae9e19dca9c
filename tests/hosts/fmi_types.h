/* The few FMI types and function types the suite's C importers declare themselves (FMI 2.0,
 * or FMI 3.0 with -DFMI_VERSION=3): they include no FMI header, as a tool of their own
 * might not.  F("DoStep") names a function of the version. */
#ifndef FMI_TYPES_H
#define FMI_TYPES_H

#include <stddef.h>

#ifndef FMI_VERSION
#define FMI_VERSION 2
#endif

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef const char *fmi2String;
typedef int fmi2Boolean;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal */

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Status (*Call)(fmi2Component);
typedef void (*FreeInstance)(fmi2Component);
#if FMI_VERSION == 2
#define F(name) "fmi2" name
typedef fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                      fmi2Boolean, fmi2Real);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t,
                              const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const fmi2Integer *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
#else
#include <stdbool.h>
#define F(name) "fmi3" name
typedef void (*LogMessage)(void *, int, const char *, const char *);
typedef fmi2Component (*Instantiate)(const char *, const char *, const char *, bool, bool, bool,
                                     bool, const unsigned int *, size_t, void *, LogMessage,
                                     void *);
typedef fmi2Status (*EnterInitialization)(fmi2Component, bool, double, double, bool, double);
typedef fmi2Status (*SetReal)(fmi2Component, const unsigned int *, size_t, const double *, size_t);
typedef fmi2Status (*GetReal)(fmi2Component, const unsigned int *, size_t, double *, size_t);
typedef fmi2Status (*SetInt32)(fmi2Component, const unsigned int *, size_t, const int *, size_t);
typedef fmi2Status (*SetBool)(fmi2Component, const unsigned int *, size_t, const bool *, size_t);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, bool, bool *, bool *, bool *,
                             double *);
#endif

#endif
