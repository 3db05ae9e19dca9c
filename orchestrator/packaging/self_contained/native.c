/* The native layer of a self-contained FMU: the FMU's binary, in front of pythonfmu's.
 *
 * pythonfmu's binary (renamed ORIGINAL_BINARY beside this one) runs the model in the Python
 * interpreter of the process that loads it and links no libpython.  This layer makes the
 * FMU bring its own: at the first instantiation in a process,
 *
 *   - where the process has no interpreter (no Py_IsInitialized among its global symbols:
 *     a C or C++ host), it loads the bundled resources/python/lib/PYTHON_LIBRARY with
 *     RTLD_GLOBAL and starts it isolated, with resources/python as its home and the bundled
 *     standard library and packages (resources/python/site-packages) as its whole path;
 *   - where the process runs Python already (fmpy, libcosimpy, ecospy, another FMU of
 *     this kind), it keeps that interpreter and appends the bundled packages to the end of
 *     sys.path when the versions match, so they serve only where the host lacks a package;
 *
 * then loads ORIGINAL_BINARY, whose Python symbols now resolve, and passes every FMI call
 * on to it (forwarders.inc, generated from the FMI headers).  Before each instantiation it
 * imports the FMU's entry module itself.  Whatever fails (a library, the interpreter, a
 * module) is logged through the importer's callback, naming the FMU and what it could not
 * find, and the instantiation returns NULL: pythonfmu3's own failed instantiation would
 * crash the process.
 *
 * Speed: pythonfmu takes the GIL around every call with PyGILState_Ensure/Release, which in
 * a thread without a Python thread state creates one and destroys it again each time.  So
 * every calling thread that has none is given one for good (ENTER), and pythonfmu's pair
 * then only takes and releases the GIL.
 *
 * Exit: pythonfmu keeps an interpreter guard in a static shared_ptr that its unload hook
 * resets after the C++ runtime has destroyed it (a use-after-free at process exit that
 * corrupts the heap).  The guard does nothing where the interpreter was running before it,
 * which is always so behind this layer, so it is dropped after each instantiation
 * (INSTANTIATED).  The interpreter this layer starts is never finalized: a host needs to
 * call nothing but the FMI functions, and a process exits with it running.
 *
 * The runtime is ROOT/resources/python, or, for an FMU unpacked inside another FMU's
 * resources/ folder (fmucontainer's resources/NN/) that carries none, that folder's python/:
 * the container's one runtime then serves all its FMUs.
 *
 * Compiled by orchestrator/packaging/self_contained/build.py with FMI_VERSION, PLATFORM,
 * ORIGINAL_BINARY, PYTHON_LIBRARY and PYTHON_VERSION defined.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#if FMI_VERSION == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

/* The Python C API, looked up in whichever libpython the process has. */
static struct {
    int (*IsInitialized)(void);
    PyGILState_STATE (*GILState_Ensure)(void);
    void (*GILState_Release)(PyGILState_STATE);
    PyThreadState *(*GILState_GetThisThreadState)(void);
    PyThreadState *(*Eval_SaveThread)(void);
    void (*Config_InitIsolatedConfig)(PyConfig *);
    PyStatus (*Config_SetBytesString)(PyConfig *, wchar_t **, const char *);
    PyStatus (*InitializeFromConfig)(const PyConfig *);
    void (*Config_Clear)(PyConfig *);
    int (*Status_Exception)(PyStatus);
    int (*Run_SimpleString)(const char *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    void (*Mem_RawFree)(void *);
    PyStatus (*WideStringList_Append)(PyWideStringList *, const wchar_t *);
    PyObject *(*Import_AddModule)(const char *);
    PyObject *(*Module_GetDict)(PyObject *);
    PyObject *(*Dict_GetItemString)(PyObject *, const char *);
    const char *(*Unicode_AsUTF8)(PyObject *);
} py;

static char root[PATH_MAX];       /* the FMU's folder, above binaries/PLATFORM/ */
static char home[2 * PATH_MAX];   /* its runtime: ROOT/resources/python or ROOT/../python */
static char failure[3 * PATH_MAX]; /* why the FMU cannot start; empty while it can */
static int ready;
static pthread_once_t once = PTHREAD_ONCE_INIT;
static void (*drop_guard)(void);  /* pythonfmu's finalizePythonInterpreter */
static __thread int thread_has_state;

static void resolve(void *library);

#define FAIL(...) snprintf(failure, sizeof failure, MODEL_IDENTIFIER " (self-contained): " __VA_ARGS__)

/* The FMU's folder: this library is ROOT/binaries/PLATFORM/<file>. */
static int find_root(void)
{
    Dl_info info;
    if (!dladdr((void *)&find_root, &info) || !realpath(info.dli_fname, root)) return 0;
    for (int level = 0; level < 3; level++) {
        char *slash = strrchr(root, '/');
        if (slash == NULL) return 0;
        *slash = '\0';
    }
    return 1;
}

/* The runtime's folder (see the top); 0 where neither candidate holds the library. */
static int find_runtime(void)
{
    char library[3 * PATH_MAX];
    snprintf(home, sizeof home, "%s/resources/python", root);
    snprintf(library, sizeof library, "%s/lib/%s", home, PYTHON_LIBRARY);
    if (access(library, R_OK) == 0) return 1;
    char outer[PATH_MAX];
    snprintf(outer, sizeof outer, "%s", root);
    char *slash = strrchr(outer, '/');
    if (slash != NULL) {
        *slash = '\0';
        if (strcmp(strrchr(outer, '/') ? strrchr(outer, '/') + 1 : outer, "resources") == 0) {
            char shared[2 * PATH_MAX];
            snprintf(shared, sizeof shared, "%s/python", outer);
            snprintf(library, sizeof library, "%s/lib/%s", shared, PYTHON_LIBRARY);
            if (access(library, R_OK) == 0) {
                snprintf(home, sizeof home, "%s", shared);
                return 1;
            }
        }
    }
    snprintf(home, sizeof home, "%s/resources/python", root);
    return 0;
}

static int look_up(void *python)
{
#define LOOK_UP(field, name) \
    if ((py.field = (__typeof__(py.field))dlsym(python, name)) == NULL) { \
        FAIL("the Python library has no %s", name); \
        return 0; \
    }
    LOOK_UP(IsInitialized, "Py_IsInitialized")
    LOOK_UP(GILState_Ensure, "PyGILState_Ensure")
    LOOK_UP(GILState_Release, "PyGILState_Release")
    LOOK_UP(GILState_GetThisThreadState, "PyGILState_GetThisThreadState")
    LOOK_UP(Eval_SaveThread, "PyEval_SaveThread")
    LOOK_UP(Config_InitIsolatedConfig, "PyConfig_InitIsolatedConfig")
    LOOK_UP(Config_SetBytesString, "PyConfig_SetBytesString")
    LOOK_UP(InitializeFromConfig, "Py_InitializeFromConfig")
    LOOK_UP(Config_Clear, "PyConfig_Clear")
    LOOK_UP(Status_Exception, "PyStatus_Exception")
    LOOK_UP(Run_SimpleString, "PyRun_SimpleString")
    LOOK_UP(DecodeLocale, "Py_DecodeLocale")
    LOOK_UP(Mem_RawFree, "PyMem_RawFree")
    LOOK_UP(WideStringList_Append, "PyWideStringList_Append")
    LOOK_UP(Import_AddModule, "PyImport_AddModule")
    LOOK_UP(Module_GetDict, "PyModule_GetDict")
    LOOK_UP(Dict_GetItemString, "PyDict_GetItemString")
    LOOK_UP(Unicode_AsUTF8, "PyUnicode_AsUTF8")
#undef LOOK_UP
    return 1;
}

static int append_path(PyConfig *config, const char *base, const char *part)
{
    char path[2 * PATH_MAX];
    snprintf(path, sizeof path, "%s/%s", base, part);
    wchar_t *wide = py.DecodeLocale(path, NULL);
    if (wide == NULL) return 0;
    PyStatus status = py.WideStringList_Append(&config->module_search_paths, wide);
    py.Mem_RawFree(wide);
    return !py.Status_Exception(status);
}

/* Start the bundled interpreter, isolated: home and path inside the FMU only. */
static int start_bundled(void)
{
    PyConfig config;
    py.Config_InitIsolatedConfig(&config);
    config.module_search_paths_set = 1;
    config.write_bytecode = 0; /* the FMU ships its bytecode; its folder may be read-only */
    PyStatus status = py.Config_SetBytesString(&config, &config.home, home);
    if (py.Status_Exception(status)
        || !append_path(&config, home, "lib/python" PYTHON_VERSION)
        || !append_path(&config, home, "lib/python" PYTHON_VERSION "/lib-dynload")
        || !append_path(&config, home, "site-packages")) {
        py.Config_Clear(&config);
        FAIL("cannot set the bundled Python's path (home %s)", home);
        return 0;
    }
    status = py.InitializeFromConfig(&config);
    py.Config_Clear(&config);
    if (py.Status_Exception(status)) {
        FAIL("cannot start the bundled Python (home %s): %s%s%s", home,
             status.func ? status.func : "", status.func ? ": " : "",
             status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    py.Eval_SaveThread();
    return 1;
}

/* In a host's interpreter: the bundled packages after the host's own, same version only. */
static void offer_bundled_packages(void)
{
    char code[4 * PATH_MAX];
    snprintf(code, sizeof code,
             "import sys\n"
             "if sys.version_info[:2] == tuple(map(int, '" PYTHON_VERSION "'.split('.'))) "
             "and r'''%s/site-packages''' not in sys.path:\n"
             "    sys.path.append(r'''%s/site-packages''')\n",
             home, home);
    PyGILState_STATE state = py.GILState_Ensure();
    py.Run_SimpleString(code);
    py.GILState_Release(state);
}

static void start(void)
{
    if (!find_root()) {
        FAIL("cannot find the folder it was unpacked to");
        return;
    }
    void *python = RTLD_DEFAULT;
    int found = find_runtime();
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) { /* no interpreter in this process */
        char library[3 * PATH_MAX];
        snprintf(library, sizeof library, "%s/lib/%s", home, PYTHON_LIBRARY);
        python = dlopen(library, RTLD_NOW | RTLD_GLOBAL);
        if (python == NULL) {
            FAIL("cannot load the bundled Python library: %s", dlerror());
            return;
        }
    }
    if (!look_up(python)) return;
    if (!py.IsInitialized()) {
        if (!start_bundled()) return;
    } else if (found) {
        offer_bundled_packages();
    }
    char binary[2 * PATH_MAX];
    snprintf(binary, sizeof binary, "%s/binaries/" PLATFORM "/" ORIGINAL_BINARY, root);
    void *library = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        FAIL("cannot load pythonfmu's binary: %s", dlerror());
        return;
    }
    resolve(library);
    drop_guard = (void (*)(void))dlsym(library, "finalizePythonInterpreter");
    ready = 1;
}

/* Import the FMU's entry module (resources/slavemodule.txt) before pythonfmu does: a module
 * it cannot import (a package missing from the host and the bundle, a damaged bundle) is
 * then a logged message and a NULL instance, where pythonfmu3's failed instantiation
 * crashes the process.  An FMI 3.0 entry module imports its model itself and keeps the
 * ImportError as MODEL_IMPORT_ERROR (fmu_build.py), which counts as a failed import here.
 * The module stays imported; pythonfmu finds it in sys.modules. */
static int entry_importable(char *message, size_t size)
{
    char path[2 * PATH_MAX], module[256] = "";
    snprintf(path, sizeof path, "%s/resources/slavemodule.txt", root);
    FILE *file = fopen(path, "r");
    if (file == NULL || fscanf(file, "%255s", module) != 1) {
        if (file != NULL) fclose(file);
        snprintf(message, size, MODEL_IDENTIFIER " (self-contained): cannot read %s", path);
        return 0;
    }
    fclose(file);
    char code[4 * PATH_MAX];
    snprintf(code, sizeof code,
             "def _fmu_import_entry(resources, module):\n"
             "    import importlib, sys, traceback\n"
             "    added = resources not in sys.path\n"
             "    if added:\n"
             "        sys.path.insert(0, resources)\n"
             "    try:\n"
             "        error = getattr(importlib.import_module(module), 'MODEL_IMPORT_ERROR', None)\n"
             "        if error is not None:\n"
             "            raise error\n"
             "    except BaseException as error:\n"
             "        return ''.join(traceback.format_exception_only(type(error), error)).strip()\n"
             "    finally:\n"
             "        if added:\n"
             "            sys.path.remove(resources)\n"
             "    return ''\n"
             "_fmu_entry_failure = _fmu_import_entry(r'''%s/resources''', '%s')\n"
             "del _fmu_import_entry\n", root, module);
    PyGILState_STATE state = py.GILState_Ensure();
    int ok = py.Run_SimpleString(code) == 0;
    const char *failed = NULL;
    if (ok) {
        PyObject *result = py.Dict_GetItemString(py.Module_GetDict(py.Import_AddModule("__main__")),
                                                 "_fmu_entry_failure");
        failed = result != NULL ? py.Unicode_AsUTF8(result) : "no answer";
        if (failed != NULL && failed[0] != '\0')
            snprintf(message, size, MODEL_IDENTIFIER " (self-contained): cannot import its model "
                     "%s: %s", module, failed);
        ok = failed != NULL && failed[0] == '\0';
    } else {
        snprintf(message, size, MODEL_IDENTIFIER " (self-contained): cannot run Python code");
    }
    py.GILState_Release(state);
    return ok;
}

/* A calling thread without a Python thread state gets one that it keeps (see the top). */
static void keep_thread_state(void)
{
    thread_has_state = 1;
    if (py.GILState_GetThisThreadState() == NULL) {
        py.GILState_Ensure();
        py.Eval_SaveThread();
    }
}

#define ENTER() do { if (!thread_has_state && ready) keep_thread_state(); } while (0)
#define INSTANTIATED() do { if (drop_guard != NULL) drop_guard(); } while (0)

#if FMI_VERSION == 2
#define REPORT(message) do { \
    if (functions != NULL && functions->logger != NULL) \
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError", \
                          "%s", message); \
} while (0)
#else
#define REPORT(message) do { \
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logError", message); \
} while (0)
#endif

#define BRING_UP() do { \
    pthread_once(&once, start); \
    if (!ready) { REPORT(failure); return NULL; } \
    char unimportable[2 * PATH_MAX]; \
    if (!entry_importable(unimportable, sizeof unimportable)) { REPORT(unimportable); return NULL; } \
} while (0)

#define MISSING(name) do { \
    char message[256]; \
    snprintf(message, sizeof message, MODEL_IDENTIFIER " (self-contained): pythonfmu's binary has no %s", name); \
    REPORT(message); \
} while (0)

#include "forwarders.inc"
