/* A C importer that does to FMUs what real hosts do besides running them one at a time:
 * FMI 2.0, or FMI 3.0 when compiled with -DFMI_VERSION=3.
 *
 *   stress_host [--preload LIBRARY] MODE ARGUMENTS
 *
 * An FMU is given as four arguments, BINARY TOKEN RESOURCE VRS: its binary, its GUID (FMI 3.0:
 * instantiation token), the resource location handed to it, and the value references of the
 * Real outputs to print, comma-separated.  A run instantiates it, initialises it at t = 0,
 * takes STEPS steps of 1 ms, reads the outputs and frees it; it prints "LABEL: v1 v2 ..."
 * (%.17g), or "LABEL: NULL" where the instantiation failed (the FMU's messages are on stderr).
 *
 *   together STEPS N FMU...   N FMUs (N x 4 arguments), one run each, each in its own
 *                             thread, all released at once by a barrier (their first
 *                             instantiation in the process happens concurrently)
 *   apart STEPS N FMU...      the same runs one after another in the main thread
 *   threads STEPS N FMU       N threads, each a run of its own instance of the same FMU, at once
 *   forms STEPS FMU FORM...   one run per resource location FORM (in place of RESOURCE;
 *                             "(null)" passes NULL)
 *   churn N FMU               one instance; N short-lived threads, one after another, each
 *                             calls GetReal once; prints "rss K: KB" after every N/10 threads
 *   reload STEPS N FOLDER BINARY TOKEN VRS FOLDER BINARY TOKEN VRS
 *                             N runs, of the two FMUs in turn (BINARY relative to the FMU's
 *                             FOLDER): loads it, one run with the resource location of its
 *                             folder, dlclose, then renames that folder to FOLDER.k+1 (the
 *                             folder of every run before, the first among them, is gone)
 *
 * --preload dlopens LIBRARY with RTLD_GLOBAL first: a host that links a libpython of its own
 * without starting it.  Exit codes: 0 done (NULL instances included), 1 a failed call, 2 usage.
 *
 * Cross-compiled with mingw-w64 (-static, -lpsapi) it is a Windows host: loading as
 * windows_loading.h does, winpthreads' threads, the working set for the resident memory.
 */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include "windows_loading.h"
#include <psapi.h>
#else
#include <dlfcn.h>
#include <unistd.h>
#endif

#include "fmi_types.h"

#define MAX_RUNS 64
#define MAX_OUTPUTS 32

typedef struct {
    const char *binary, *token, *resource, *label;
    void *library;
    fmi2ValueReference vr[MAX_OUTPUTS];
    int n_vr;
    int steps;
    char result[MAX_OUTPUTS * 26 + 64];
} Run;

static void fail(const char *what, const char *label)
{
    fprintf(stderr, "%s of %s failed\n", what, label);
    exit(1);
}

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    if (status < 1) return;
    va_list arguments;
    va_start(arguments, message);
    fprintf(stderr, "[%s] ", instance);
    vfprintf(stderr, message, arguments);
    fprintf(stderr, "\n");
    va_end(arguments);
}
static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
#else
static void log_message(void *env, int status, const char *category, const char *message)
{
    if (status >= 1) fprintf(stderr, "%s\n", message);
}
#endif

static void *symbol(Run *run, const char *name)
{
    void *found = dlsym(run->library, name);
    if (found == NULL) fail(name, run->label);
    return found;
}

static fmi2Component instantiate(Run *run)
{
#if FMI_VERSION == 2
    Instantiate make = (Instantiate)symbol(run, "fmi2Instantiate");
    return make(run->label, 1, run->token, run->resource, &callbacks, 0, 0);
#else
    Instantiate make = (Instantiate)symbol(run, "fmi3InstantiateCoSimulation");
    return make(run->label, run->token, run->resource, false, false, false, false, NULL, 0,
                NULL, log_message, NULL);
#endif
}

static void get_outputs(Run *run, fmi2Component c, double *values)
{
#if FMI_VERSION == 2
    GetReal get = (GetReal)symbol(run, "fmi2GetReal");
    if (get(c, run->vr, run->n_vr, values) > 1) fail("GetReal", run->label);
#else
    GetReal get = (GetReal)symbol(run, "fmi3GetFloat64");
    if (get(c, run->vr, run->n_vr, values, run->n_vr) > 1) fail("GetFloat64", run->label);
#endif
}

/* One run (see the top); its line into run->result. */
static void *execute(void *argument)
{
    Run *run = argument;
    if (run->library == NULL) run->library = dlopen(run->binary, RTLD_NOW | RTLD_LOCAL);
    if (run->library == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        exit(1);
    }
    fmi2Component c = instantiate(run);
    if (c == NULL) {
        snprintf(run->result, sizeof run->result, "%s: NULL", run->label);
        return NULL;
    }
#if FMI_VERSION == 2
    SetupExperiment setup = (SetupExperiment)symbol(run, "fmi2SetupExperiment");
    if (setup(c, 0, 0.0, 0.0, 0, 0.0) > 1) fail("SetupExperiment", run->label);
    if (((Call)symbol(run, "fmi2EnterInitializationMode"))(c) > 1) fail("Enter", run->label);
#else
    EnterInitialization enter = (EnterInitialization)symbol(run, "fmi3EnterInitializationMode");
    if (enter(c, false, 0.0, 0.0, false, 0.0) > 1) fail("Enter", run->label);
#endif
    if (((Call)symbol(run, F("ExitInitializationMode")))(c) > 1) fail("Exit", run->label);
    DoStep step = (DoStep)symbol(run, F("DoStep"));
    for (int k = 0; k < run->steps; k++) {
#if FMI_VERSION == 2
        if (step(c, k * 1e-3, 1e-3, 1) > 1) fail("DoStep", run->label);
#else
        bool event, terminate, early;
        double reached;
        if (step(c, k * 1e-3, 1e-3, true, &event, &terminate, &early, &reached) > 1)
            fail("DoStep", run->label);
#endif
    }
    double values[MAX_OUTPUTS];
    get_outputs(run, c, values);
    int n = snprintf(run->result, sizeof run->result, "%s:", run->label);
    for (int i = 0; i < run->n_vr; i++)
        n += snprintf(run->result + n, sizeof run->result - n, " %.17g", values[i]);
    ((Call)symbol(run, F("Terminate")))(c);
    ((FreeInstance)symbol(run, F("FreeInstance")))(c);
    return NULL;
}

static pthread_barrier_t start_line;

static void *at_the_barrier(void *argument)
{
    pthread_barrier_wait(&start_line);
    return execute(argument);
}

static int value_references(const char *text, fmi2ValueReference *vr)
{
    int n = 0;
    for (const char *c = text; *c != '\0' && n < MAX_OUTPUTS; n++) {
        char *end;
        vr[n] = (fmi2ValueReference)strtoul(c, &end, 10);
        c = *end == ',' ? end + 1 : end;
    }
    return n;
}

static Run describe(char **argument, int steps, const char *label)
{
    Run run = {argument[0], argument[1], argument[2], strdup(label), NULL, {0}, 0, steps, ""};
    run.n_vr = value_references(argument[3], run.vr);
    return run;
}

static void in_threads(Run *runs, int n)
{
    pthread_t threads[MAX_RUNS];
    pthread_barrier_init(&start_line, NULL, n);
    for (int i = 0; i < n; i++) pthread_create(&threads[i], NULL, at_the_barrier, &runs[i]);
    for (int i = 0; i < n; i++) pthread_join(threads[i], NULL);
}

static long resident_kb(void)
{
#ifdef _WIN32
    PROCESS_MEMORY_COUNTERS counters;
    if (!GetProcessMemoryInfo(GetCurrentProcess(), &counters, sizeof counters)) return -1;
    return (long)(counters.WorkingSetSize / 1024);
#else
    long pages = 0, resident = 0;
    FILE *statm = fopen("/proc/self/statm", "r");
    if (statm == NULL || fscanf(statm, "%ld %ld", &pages, &resident) != 2) return -1;
    fclose(statm);
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
#endif
}

static fmi2Component churned;
static Run *churning;

static void *read_once(void *unused)
{
    double values[MAX_OUTPUTS];
    get_outputs(churning, churned, values);
    return NULL;
}

int main(int argc, char **argv)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    if (argc > 2 && strcmp(argv[1], "--preload") == 0) {
        if (dlopen(argv[2], RTLD_NOW | RTLD_GLOBAL) == NULL) {
            fprintf(stderr, "dlopen: %s\n", dlerror());
            return 1;
        }
        argv += 2, argc -= 2;
    }
    if (argc < 3) return 2;
    const char *mode = argv[1];
    static Run runs[MAX_RUNS];
    char label[64];
    if (strcmp(mode, "together") == 0 || strcmp(mode, "apart") == 0) {
        int steps = atoi(argv[2]), n = atoi(argv[3]);
        if (n < 1 || n > MAX_RUNS || argc != 4 + 4 * n) return 2;
        for (int i = 0; i < n; i++) {
            snprintf(label, sizeof label, "fmu%d", i);
            runs[i] = describe(argv + 4 + 4 * i, steps, label);
        }
        if (mode[0] == 't') in_threads(runs, n);
        else for (int i = 0; i < n; i++) execute(&runs[i]);
        for (int i = 0; i < n; i++) printf("%s\n", runs[i].result);
    } else if (strcmp(mode, "threads") == 0) {
        int steps = atoi(argv[2]), n = atoi(argv[3]);
        if (n < 1 || n > MAX_RUNS || argc != 8) return 2;
        for (int i = 0; i < n; i++) {
            snprintf(label, sizeof label, "thread%d", i);
            runs[i] = describe(argv + 4, steps, label);
        }
        in_threads(runs, n);
        for (int i = 0; i < n; i++) printf("%s\n", runs[i].result);
    } else if (strcmp(mode, "forms") == 0) {
        int steps = atoi(argv[2]), n = argc - 7;
        if (n < 1 || n > MAX_RUNS) return 2;
        for (int i = 0; i < n; i++) {
            snprintf(label, sizeof label, "form%d", i);
            runs[i] = describe(argv + 3, steps, label);
            runs[i].resource = strcmp(argv[7 + i], "(null)") == 0 ? NULL : argv[7 + i];
            execute(&runs[i]);
            printf("%s\n", runs[i].result);
        }
    } else if (strcmp(mode, "churn") == 0) {
        long n = atol(argv[2]);
        if (n < 10 || argc != 7) return 2;
        static Run run;
        run = describe(argv + 3, 0, "churned");
        run.library = dlopen(run.binary, RTLD_NOW | RTLD_LOCAL);
        if (run.library == NULL || (churned = instantiate(&run)) == NULL) fail("Instantiate", "churned");
        churning = &run;
        for (long k = 1; k <= n; k++) {
            pthread_t thread;
            if (pthread_create(&thread, NULL, read_once, NULL) != 0) fail("pthread_create", "churn");
            pthread_join(thread, NULL);
            if (k % (n / 10) == 0) printf("rss %ld: %ld\n", k, resident_kb());
        }
        ((FreeInstance)symbol(&run, F("FreeInstance")))(churned);
    } else if (strcmp(mode, "reload") == 0) {
        int steps = atoi(argv[2]), n = atoi(argv[3]);
        if (n < 1 || argc != 12) return 2;
        char folder[2][4096 + 16], binary[8192], resource[8192];
        for (int i = 0; i < 2; i++) snprintf(folder[i], sizeof folder[i], "%s", argv[4 + 4 * i]);
        for (int k = 0; k < n; k++) {
            char **fmu = argv + 4 + 4 * (k % 2), *path = folder[k % 2];
            snprintf(binary, sizeof binary, "%s/%s", path, fmu[1]);
#if FMI_VERSION == 2
            snprintf(resource, sizeof resource, "file://%s/resources", path);
#else
            snprintf(resource, sizeof resource, "%s/resources/", path);
#endif
            char *given[] = {binary, fmu[2], resource, fmu[3]};
            snprintf(label, sizeof label, "reload%d", k);
            Run run = describe(given, steps, label);
            execute(&run);
            printf("%s\n", run.result);
            if (dlclose(run.library) != 0) fail("dlclose", label);
            char moved[4096]; /* the folder it ran from is gone: moved to a new name */
            snprintf(moved, sizeof moved, "%s.%d", fmu[0], k + 1);
            if (rename(path, moved) != 0) fail("rename", moved);
            snprintf(path, sizeof folder[0], "%s", moved);
        }
    } else {
        return 2;
    }
    return 0;
}
