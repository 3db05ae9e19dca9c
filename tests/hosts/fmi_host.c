/* A small FMI co-simulation importer that is not a Python program: FMI 2.0, or FMI 3.0 when
 * compiled with -DFMI_VERSION=3.
 *
 * It declares the few FMI types it needs itself, loads each FMU's binary with dlopen (on
 * Windows, cross-compiled with mingw-w64: windows_loading.h, LoadLibraryW with no flags or a
 * loader variant; with FMI_HOST_PROCESS_STATE=1 it prints "process after: ..." after every
 * instantiation) and
 * drives the FMUs the way the project's master does in Jacobi mode: instantiate, set up,
 * set parameters, enter initialisation, exchange outputs to inputs until nothing changes,
 * exit initialisation, then at t_k = t0 + k h: read every output, record, set every input
 * from its source, step every FMU.  Everything it knows comes from a configuration file the
 * test writes from the model descriptions and the SSD:
 *
 *   fmu <binary> <instance> <guid> <resource-uri>    (separated by tabs; UTF-8 paths)
 *   real|integer|boolean <fmu> <vr> <value>       a parameter, set before initialisation
 *   input <fmu> <vr>                              the FMU's inputs, in order
 *   output <fmu> <vr>                             the FMU's Real outputs, in order
 *   connect <to-fmu> <input-index> <from-fmu> <output-index>
 *   run <t0> <h> <steps>
 *
 * It prints one line per communication point: k, then every FMU's outputs (%.17g), and last,
 * on stderr, "host times: start-up S s, stepping S s": from before the first dlopen to the
 * first step, and the steps with their recording (CLOCK_MONOTONIC).  It calls nothing but
 * FMI functions, and exits after freeing every instance.  Exit codes: 0 done, 1 a failed
 * call, 2 bad usage.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include "windows_loading.h"
#else
#include <dlfcn.h>
#endif
#include <time.h>

#include "fmi_types.h"

#define MAX_FMUS 8
#define MAX_VARS 64

typedef struct {
    void *library;
    fmi2Component component;
    char binary[1024], instance[128], guid[128], resources[1024];
    SetReal set_real; GetReal get_real; DoStep do_step;
    Call exit_, terminate; FreeInstance free_instance;
#if FMI_VERSION == 2
    SetInteger set_integer, set_boolean; Call enter; SetupExperiment setup;
#else
    SetInt32 set_integer; SetBool set_boolean; EnterInitialization enter;
#endif
    fmi2ValueReference in_vr[MAX_VARS], out_vr[MAX_VARS];
    fmi2Real in[MAX_VARS], out[MAX_VARS];
    int n_in, n_out;
    int feed_src[MAX_VARS], feed_index[MAX_VARS]; /* per input: source FMU and output index */
} Fmu;

static Fmu fmus[MAX_FMUS];
static int n_fmus;

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    if (status < 1) return;
    va_list arguments; /* FMI 2.0: the message is a printf format */
    va_start(arguments, message);
    fprintf(stderr, "[%s] ", instance);
    vfprintf(stderr, message, arguments);
    fprintf(stderr, "\n");
    va_end(arguments);
}
#else
static void log_message(void *env, int status, const char *category, const char *message) {
    if (status >= 1) fprintf(stderr, "%s\n", message);
}
#endif

/* The version's calls, so that the loop below is written once. */
#if FMI_VERSION == 2
#define SET_REAL(f, vr, n, v) (f)->set_real((f)->component, vr, n, v)
#define GET_REAL(f, vr, n, v) (f)->get_real((f)->component, vr, n, v)
#define DO_STEP(f, t, h) (f)->do_step((f)->component, t, h, 1)
#else
#define SET_REAL(f, vr, n, v) (f)->set_real((f)->component, vr, n, v, n)
#define GET_REAL(f, vr, n, v) (f)->get_real((f)->component, vr, n, v, n)
static bool returned[3];
static double last_time;
#define DO_STEP(f, t, h) (f)->do_step((f)->component, t, h, true, &returned[0], &returned[1], \
                                      &returned[2], &last_time)
#endif

static void *symbol(Fmu *f, const char *name) {
    void *s = dlsym(f->library, name);
    if (!s) { fprintf(stderr, "%s: no symbol %s\n", f->binary, name); exit(1); }
    return s;
}

static void check(fmi2Status status, const char *call, const Fmu *f) {
    if (status > 1) { fprintf(stderr, "%s of %s returned %d\n", call, f->instance, status); exit(1); }
}

static double seconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return now.tv_sec + 1e-9 * now.tv_nsec;
}

int main(int argc, char **argv) {
    double started = seconds();
    if (argc != 2) { fprintf(stderr, "usage: %s CONFIG\n", argv[0]); return 2; }
    FILE *config = fopen(argv[1], "r");
    if (!config) { perror(argv[1]); return 2; }
#if FMI_VERSION == 2
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
#endif
    char kind[32];
    double t0 = 0.0, h = 1e-3;
    long steps = 0;
    for (int i = 0; i < MAX_FMUS; i++)
        for (int j = 0; j < MAX_VARS; j++) fmus[i].feed_src[j] = -1;
    /* pass 1: load and instantiate as the FMUs are declared, set up, then parameters */
    while (fscanf(config, "%31s", kind) == 1) {
        if (!strcmp(kind, "fmu")) {
            Fmu *f = &fmus[n_fmus++];
            if (fscanf(config, "\t%1023[^\t]\t%127[^\t]\t%127[^\t]\t%1023[^\n]", f->binary,
                       f->instance, f->guid, f->resources) != 4) return 2;
            f->library = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
            if (!f->library) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
            f->do_step = (DoStep)symbol(f, F("DoStep"));
            f->exit_ = (Call)symbol(f, F("ExitInitializationMode"));
            f->terminate = (Call)symbol(f, F("Terminate"));
            f->free_instance = (FreeInstance)symbol(f, F("FreeInstance"));
#if FMI_VERSION == 2
            f->set_real = (SetReal)symbol(f, "fmi2SetReal");
            f->get_real = (GetReal)symbol(f, "fmi2GetReal");
            f->set_integer = (SetInteger)symbol(f, "fmi2SetInteger");
            f->set_boolean = (SetInteger)symbol(f, "fmi2SetBoolean");
            f->enter = (Call)symbol(f, "fmi2EnterInitializationMode");
            f->setup = (SetupExperiment)symbol(f, "fmi2SetupExperiment");
            Instantiate instantiate = (Instantiate)symbol(f, "fmi2Instantiate");
            f->component = instantiate(f->instance, 1, f->guid, f->resources, &callbacks, 0, 1);
#else
            f->set_real = (SetReal)symbol(f, "fmi3SetFloat64");
            f->get_real = (GetReal)symbol(f, "fmi3GetFloat64");
            f->set_integer = (SetInt32)symbol(f, "fmi3SetInt32");
            f->set_boolean = (SetBool)symbol(f, "fmi3SetBoolean");
            f->enter = (EnterInitialization)symbol(f, "fmi3EnterInitializationMode");
            Instantiate instantiate = (Instantiate)symbol(f, "fmi3InstantiateCoSimulation");
            f->component = instantiate(f->instance, f->guid, f->resources, false, true, false,
                                       false, NULL, 0, NULL, log_message, NULL);
#endif
            if (!f->component) { fprintf(stderr, "Instantiate of %s failed\n", f->instance); return 1; }
        } else if (!strcmp(kind, "real") || !strcmp(kind, "integer") || !strcmp(kind, "boolean")) {
            int i; fmi2ValueReference vr; double value;
            if (fscanf(config, "%d %u %lf", &i, &vr, &value) != 3) return 2;
            Fmu *f = &fmus[i];
            if (kind[0] == 'r') check(SET_REAL(f, &vr, 1, &value), "SetReal", f);
#if FMI_VERSION == 2
            else {
                fmi2Integer v = (fmi2Integer)value;
                check((kind[0] == 'i' ? f->set_integer : f->set_boolean)(f->component, &vr, 1, &v),
                      "SetInteger/Boolean", f);
            }
#else
            else if (kind[0] == 'i') {
                int v = (int)value;
                check(f->set_integer(f->component, &vr, 1, &v, 1), "SetInt32", f);
            } else {
                bool v = value != 0.0;
                check(f->set_boolean(f->component, &vr, 1, &v, 1), "SetBoolean", f);
            }
#endif
        } else if (!strcmp(kind, "input") || !strcmp(kind, "output")) {
            int i; fmi2ValueReference vr;
            if (fscanf(config, "%d %u", &i, &vr) != 2) return 2;
            if (kind[0] == 'i') fmus[i].in_vr[fmus[i].n_in++] = vr;
            else fmus[i].out_vr[fmus[i].n_out++] = vr;
        } else if (!strcmp(kind, "connect")) {
            int to, input, from, output;
            if (fscanf(config, "%d %d %d %d", &to, &input, &from, &output) != 4) return 2;
            fmus[to].feed_src[input] = from;
            fmus[to].feed_index[input] = output;
        } else if (!strcmp(kind, "run")) {
            if (fscanf(config, "%lf %lf %ld", &t0, &h, &steps) != 3) return 2;
        } else { fprintf(stderr, "unknown line %s\n", kind); return 2; }
    }
    fclose(config);
#ifdef _WIN32
    process_state("after");
#endif
    /* (the parameters above were set after instantiation, before set-up: both are allowed) */
#if FMI_VERSION == 2
    for (int i = 0; i < n_fmus; i++)
        check(fmus[i].setup(fmus[i].component, 0, 0.0, t0, 1, t0 + steps * h), "SetupExperiment", &fmus[i]);
    for (int i = 0; i < n_fmus; i++) check(fmus[i].enter(fmus[i].component), "EnterInitializationMode", &fmus[i]);
#else
    for (int i = 0; i < n_fmus; i++)
        check(fmus[i].enter(fmus[i].component, false, 0.0, t0, true, t0 + steps * h),
              "EnterInitializationMode", &fmus[i]);
#endif
    for (int pass = 0, changed = 1; changed && pass <= n_fmus + 1; pass++) {
        changed = 0;
        for (int i = 0; i < n_fmus; i++)
            check(GET_REAL(&fmus[i], fmus[i].out_vr, fmus[i].n_out, fmus[i].out), "GetReal", &fmus[i]);
        for (int i = 0; i < n_fmus; i++) {
            Fmu *f = &fmus[i];
            int any = 0;
            for (int j = 0; j < f->n_in; j++)
                if (f->feed_src[j] >= 0) {
                    fmi2Real v = fmus[f->feed_src[j]].out[f->feed_index[j]];
                    if (v != f->in[j]) { f->in[j] = v; changed = 1; }
                    any = 1;
                }
            if (any) check(SET_REAL(f, f->in_vr, f->n_in, f->in), "SetReal", f);
        }
    }
    for (int i = 0; i < n_fmus; i++) check(fmus[i].exit_(fmus[i].component), "ExitInitializationMode", &fmus[i]);
    double stepping = seconds();
    for (long k = 0; k <= steps; k++) {
        double t = t0 + k * h;
        printf("%ld", k);
        for (int i = 0; i < n_fmus; i++) {
            check(GET_REAL(&fmus[i], fmus[i].out_vr, fmus[i].n_out, fmus[i].out), "GetReal", &fmus[i]);
            for (int j = 0; j < fmus[i].n_out; j++) printf(",%.17g", fmus[i].out[j]);
        }
        printf("\n");
        for (int i = 0; i < n_fmus; i++) {
            Fmu *f = &fmus[i];
            int any = 0;
            for (int j = 0; j < f->n_in; j++)
                if (f->feed_src[j] >= 0) { f->in[j] = fmus[f->feed_src[j]].out[f->feed_index[j]]; any = 1; }
            if (any) check(SET_REAL(f, f->in_vr, f->n_in, f->in), "SetReal", f);
        }
        if (k == steps) break;
        for (int i = 0; i < n_fmus; i++) check(DO_STEP(&fmus[i], t, h), "DoStep", &fmus[i]);
    }
    fflush(stdout);
    double stepped = seconds();
    for (int i = 0; i < n_fmus; i++) { fmus[i].terminate(fmus[i].component); fmus[i].free_instance(fmus[i].component); }
    fprintf(stderr, "host times: start-up %.6f s, stepping %.6f s\n", stepping - started,
            stepped - stepping);
    return 0;
}
