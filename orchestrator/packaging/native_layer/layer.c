/* The native layer of our FMUs: the FMU's binary, in front of pythonfmu's.
 *
 * pythonfmu's binary (renamed <modelIdentifier>_pythonfmu beside this one) runs the model in the Python
 * of the process that loads it.  This layer loads it and passes every FMI call on to it
 * (forwarders.inc, generated from the FMI headers), and around the instantiation does what
 * pythonfmu's binary does not do for real hosts:
 *
 *   - One process-wide lock (rendezvous.c, one copy per process whichever FMU came first)
 *     serialises every bring-up and instantiation of every FMU of ours: two FMUs started in
 *     two threads at once load and start one Python, not two.
 *   - Python: a host's running interpreter is kept (fmpy, libcosimpy, another FMU's).  A
 *     self-contained FMU (BUNDLED_PYTHON) in a process without Python loads the libpython
 *     under its resources/python and starts it isolated (bundled_python.c); it never starts
 *     a libpython it did not load itself (a host that links Python without starting it is
 *     refused, naming both versions).  A lean FMU leaves a libpython the host loaded but did
 *     not start to pythonfmu (the export README's LD_PRELOAD), and without any Python in the
 *     process says so instead of failing in the loader.
 *   - The resource location: every form the standard allows (file:/p, file:///p,
 *     file://localhost/p, percent-encoded bytes; FMI 3.0's path, with or without its
 *     trailing separator, or NULL) is decoded here and handed to pythonfmu in the one form
 *     it reads (it strips "file://" and decodes only %20).
 *   - The entry module (resources/slavemodule.txt) is imported before pythonfmu does, so a
 *     module that cannot be imported is a logged message and a NULL instance (pythonfmu3's
 *     failed instantiation would crash the host); no Python source is built from a path:
 *     the helpers are constant code called with the paths as arguments.
 *   - pythonfmu's interpreter guard (finalizePythonInterpreter: its unload hook reads the
 *     guard after the C++ runtime has freed it) is dropped after each instantiation, unless
 *     pythonfmu started the interpreter itself (where the interpreter ran before, the guard
 *     holds nothing), and at exit before the C++ runtime's destructors run (rendezvous.c).
 *   - A native thread without a Python thread state is given one it keeps (pythonfmu's
 *     PyGILState_Ensure/Release would make and free one at every call), freed when the
 *     thread ends (rendezvous.c).
 *   - A function pythonfmu's binary lacks (pythonfmu 0.7's Model Exchange functions) returns
 *     an error and says so through the instance's logger.
 *   - FMI 3.0 Model Exchange instances: the state machine, the array sizes and the time are
 *     checked before pythonfmu3 sees a call (model_exchange.h).
 *
 * Whatever fails is logged through the importer's callback, naming the FMU and what it could
 * not find, and the instantiation returns NULL.
 *
 * The same source is the Windows layer, cross-compiled with mingw-w64: system.h holds what
 * differs (LoadLibraryExW by full path for dlopen, the python3X.dll among the process's
 * modules for the global scope, UTF-16 paths), bundled_python_windows.c the start of the
 * embeddable CPython, and resource_folder also decodes Windows' forms (file:///C:/..,
 * file://D:\.., backslashes).
 *
 * Compiled by native_layer/build.py with FMI_VERSION and PLATFORM defined, and for a
 * self-contained FMU BUNDLED_PYTHON with RUNTIME_FOLDER (under resources/), PYTHON_LIBRARY
 * (its path in that folder) and PYTHON_VERSION.  The binary is the same for every FMU of a
 * kind: it is named <modelIdentifier> as FMI requires, and takes that name, for its messages
 * and for pythonfmu's binary beside it (<modelIdentifier>_pythonfmu), from its own file.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "system.h"

#if FMI_VERSION == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

#include "rendezvous.h"

#ifdef BUNDLED_PYTHON
#define KIND " (self-contained)"
int start_bundled_python(library python, const char *home, char *failure, size_t size);
#else
#define KIND ""
#endif

#define MESSAGE_SIZE (4 * PATH_MAX)
#define PY_FILE_INPUT 257 /* Py_file_input */

static char root[PATH_MAX];         /* the FMU's folder, above binaries/PLATFORM/ */
static char binaries[PATH_MAX];     /* root/binaries/PLATFORM, this library's folder */
static char identifier[256] = "FMU"; /* the model identifier: this library's file name */
static struct rendezvous *meeting;  /* the process's; NULL where its library is missing */
static char meeting_failure[MESSAGE_SIZE];
static struct python_api *py;       /* meeting->api once Python is found */
static int ready;                   /* pythonfmu's binary loaded, Python found */
static int guard_owns_python;       /* pythonfmu's binary started the interpreter */
static void (*drop_guard)(void);    /* pythonfmu's finalizePythonInterpreter */
static void (*keep_thread_state)(void); /* rendezvous_keep_thread_state */
static void (*reset_at_exit)(void (*)(void)); /* rendezvous_reset_at_exit */
static __thread int thread_kept;

static void resolve(library original);

#define SAY(buffer, format, ...) \
    snprintf(buffer, MESSAGE_SIZE, "%s" KIND ": " format, identifier, ##__VA_ARGS__)

/* The folder this library was loaded from (ROOT/binaries/PLATFORM), into folder, and its
 * file name without the suffix (the model identifier) into identifier. */
static int own_folder(char *folder)
{
    if (!library_path_of((const void *)&own_folder, folder)) return 0;
    char *slash = strrchr(folder, '/');
    if (slash == NULL) return 0;
    *slash = '\0';
    size_t length = strlen(slash + 1), suffix = strlen(LIBRARY_SUFFIX);
    if (length > suffix && length - suffix < sizeof identifier
            && strcmp(slash + 1 + length - suffix, LIBRARY_SUFFIX) == 0)
        snprintf(identifier, sizeof identifier, "%.*s", (int)(length - suffix), slash + 1);
    return 1;
}

/* Under the loader's lock (a constructor): find the process's rendezvous or load ours. */
__attribute__((constructor)) static void meet(void)
{
    char folder[PATH_MAX];
    if (!own_folder(folder)) {
        SAY(meeting_failure, "cannot find the folder it was loaded from");
        return;
    }
    snprintf(binaries, sizeof binaries, "%s", folder);
    snprintf(root, sizeof root, "%s", folder);
    for (int level = 0; level < 2; level++) {
        char *slash = strrchr(root, '/');
        if (slash != NULL) *slash = '\0';
    }
    char why[MESSAGE_SIZE] = "";
    library shared = library_loaded(RENDEZVOUS_SONAME);
    if (shared == NULL) {
        char path[PATH_MAX + 64];
        snprintf(path, sizeof path, "%s/" RENDEZVOUS_FILE, folder);
        shared = library_load_kept(path, why, sizeof why);
    }
    struct rendezvous *(*find)(void) =
        shared ? (struct rendezvous *(*)(void))library_symbol(shared, "rendezvous") : NULL;
    if (find == NULL || find()->version != RENDEZVOUS_VERSION) {
        SAY(meeting_failure, "cannot load " RENDEZVOUS_FILE " beside it: %s",
            shared ? "another layout" : why);
        return;
    }
    keep_thread_state = (void (*)(void))library_symbol(shared, "rendezvous_keep_thread_state");
    reset_at_exit = (void (*)(void (*)(void)))library_symbol(shared, "rendezvous_reset_at_exit");
    meeting = find();
}

/* The Python C API of python (a library, or NULL: the process's) into the rendezvous, once. */
static int look_up(library python, char *failure)
{
    if (meeting->api.IsInitialized != NULL) {
        py = &meeting->api;
        return 1;
    }
    struct python_api api;
#define LOOK_UP(field, name) \
    if ((*(void **)&api.field = python ? library_symbol(python, name) \
                                       : process_symbol(name)) == NULL) { \
        SAY(failure, "the Python library has no %s", name); \
        return 0; \
    }
    LOOK_UP(IsInitialized, "Py_IsInitialized")
    LOOK_UP(GetVersion, "Py_GetVersion")
    LOOK_UP(GILState_Ensure, "PyGILState_Ensure")
    LOOK_UP(GILState_Release, "PyGILState_Release")
    LOOK_UP(GILState_GetThisThreadState, "PyGILState_GetThisThreadState")
    LOOK_UP(Eval_SaveThread, "PyEval_SaveThread")
    LOOK_UP(Eval_RestoreThread, "PyEval_RestoreThread")
    LOOK_UP(ThreadState_Clear, "PyThreadState_Clear")
    LOOK_UP(ThreadState_DeleteCurrent, "PyThreadState_DeleteCurrent")
    LOOK_UP(Import_ImportModule, "PyImport_ImportModule")
    LOOK_UP(Import_ExecCodeModule, "PyImport_ExecCodeModule")
    LOOK_UP(CompileString, "Py_CompileString")
    LOOK_UP(Object_GetAttrString, "PyObject_GetAttrString")
    LOOK_UP(Object_CallFunction, "PyObject_CallFunction")
    LOOK_UP(Unicode_DecodeFSDefault, "PyUnicode_DecodeFSDefault")
    LOOK_UP(Unicode_AsUTF8AndSize, "PyUnicode_AsUTF8AndSize")
    LOOK_UP(DecRef, "Py_DecRef")
    LOOK_UP(Err_Print, "PyErr_Print")
    LOOK_UP(Err_Occurred, "PyErr_Occurred")
    LOOK_UP(Err_Clear, "PyErr_Clear")
#undef LOOK_UP
    meeting->api = api;
    py = &meeting->api;
    return 1;
}

#ifdef BUNDLED_PYTHON
/* "3.11" of a Py_GetVersion() text. */
static void major_minor(const char *version, char *out, size_t size)
{
    size_t length = strspn(version, "0123456789.");
    const char *second = memchr(version, '.', length);
    const char *third = second ? memchr(second + 1, '.', length - (second + 1 - version)) : NULL;
    if (third != NULL) length = third - version;
    snprintf(out, size, "%.*s", (int)length, version);
}
#endif

/* The helpers the layer runs in Python, constant code called with paths as arguments. */
static const char HELPERS[] =
    "import importlib, os, sys, traceback\n"
    "def offer(site, version):\n"
    "    '''The bundled packages after the host's own, for a host of the bundle's version.'''\n"
    "    if '%d.%d' % sys.version_info[:2] == version and site not in sys.path:\n"
    "        sys.path.append(site)\n"
    "def relocate(old, new):\n"
    "    '''Every path under the vanished runtime folder old, to the same runtime at new.'''\n"
    "    def moved(path):\n"
    "        if isinstance(path, str) and (path == old or path.startswith(old + os.sep)):\n"
    "            return new + path[len(old):]\n"
    "        return path\n"
    "    sys.path[:] = [moved(p) for p in sys.path]\n"
    "    for module in list(sys.modules.values()):\n"
    "        paths = getattr(module, '__path__', None)\n"
    "        if isinstance(paths, list):\n"
    "            paths[:] = [moved(p) for p in paths]\n"
    "    for name in ('prefix', 'exec_prefix', 'base_prefix', 'base_exec_prefix'):\n"
    "        setattr(sys, name, moved(getattr(sys, name)))\n"
    "    sys.path_importer_cache.clear()\n"
    "def import_entry(resources, module):\n"
    "    '''The model's entry module imported: '' or why it cannot be.'''\n"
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
    "    return ''\n";
#define HELPERS_MODULE "_flexible_robot_native_layer_1"

/* Call helper name(a, b) with two file-system paths or texts; its str result into answer
 * (NULL: ignore it).  With the GIL. */
static int call_helper(const char *name, const char *a, const char *b, char *answer,
                       char *failure)
{
    py_object *module = py->Import_ImportModule(HELPERS_MODULE);
    if (module == NULL) {
        py->Err_Clear();
        py_object *code = py->CompileString(HELPERS, "<" HELPERS_MODULE ">", PY_FILE_INPUT);
        module = code ? py->Import_ExecCodeModule(HELPERS_MODULE, code) : NULL;
        if (code != NULL) py->DecRef(code);
    }
    py_object *function = module ? py->Object_GetAttrString(module, name) : NULL;
    py_object *first = py->Unicode_DecodeFSDefault(a), *second = py->Unicode_DecodeFSDefault(b);
    py_object *result = function && first && second
        ? py->Object_CallFunction(function, "OO", first, second) : NULL;
    int ok = result != NULL;
    if (ok && answer != NULL) {
        const char *text = py->Unicode_AsUTF8AndSize(result, NULL);
        snprintf(answer, MESSAGE_SIZE, "%s", text ? text : "(an answer that is not text)");
    }
    if (!ok) {
        SAY(failure, "its Python helper %s failed (the traceback is on stderr)", name);
        if (py->Err_Occurred()) py->Err_Print();
    }
    py_object *owned[] = {result, second, first, function, module};
    for (size_t i = 0; i < sizeof owned / sizeof owned[0]; i++)
        if (owned[i] != NULL) py->DecRef(owned[i]);
    return ok;
}

static int with_gil(const char *name, const char *a, const char *b, char *answer, char *failure)
{
    int state = py->GILState_Ensure();
    int ok = call_helper(name, a, b, answer, failure);
    py->GILState_Release(state);
    return ok;
}

#ifdef BUNDLED_PYTHON
static char home[PATH_MAX + 32];    /* this FMU's runtime: ROOT/resources/RUNTIME_FOLDER */

/* The runtime's folder: ROOT/resources/RUNTIME_FOLDER (python, or python-windows), or for an
 * FMU unpacked in a container's resources/NN/ that carries none, the container's; 0 where
 * neither is. */
static int find_runtime(void)
{
    char library_file[sizeof home + 64 + sizeof PYTHON_LIBRARY];
    snprintf(home, sizeof home, "%s/resources/" RUNTIME_FOLDER, root);
    snprintf(library_file, sizeof library_file, "%s/" PYTHON_LIBRARY, home);
    if (file_readable(library_file)) return 1;
    char outer[PATH_MAX];
    snprintf(outer, sizeof outer, "%s", root);
    char *slash = strrchr(outer, '/');
    if (slash == NULL) return 0;
    *slash = '\0';
    const char *name = strrchr(outer, '/') ? strrchr(outer, '/') + 1 : outer;
    if (strcmp(name, "resources") != 0) return 0;
    char shared[sizeof home];
    snprintf(shared, sizeof shared, "%s/" RUNTIME_FOLDER, outer);
    snprintf(library_file, sizeof library_file, "%s/" PYTHON_LIBRARY, shared);
    if (!file_readable(library_file)) return 0;
    snprintf(home, sizeof home, "%s", shared);
    return 1;
}

/* Load and start the bundled Python (none runs in the process).  It is loaded RTLD_LOCAL,
 * started (its start imports no extension module), and only then made global, for
 * pythonfmu's binary and the extension modules: one whose start failed is unloaded again,
 * so that it leaves nothing behind for another FMU. */
static int start_ours(char *failure)
{
    char library_file[sizeof home + 64 + sizeof PYTHON_LIBRARY];
    snprintf(library_file, sizeof library_file, "%s/" PYTHON_LIBRARY, home);
    char why[MESSAGE_SIZE];
    library python = library_load(library_file, why, sizeof why);
    if (python == NULL) {
        SAY(failure, "cannot load the bundled Python library: %s", why);
        return 0;
    }
    if (!start_bundled_python(python, home, why, sizeof why)) {
        library_unload(python);
        SAY(failure, "cannot start the bundled Python (home %s): %s", home, why);
        return 0;
    }
    library_make_global(library_file);
    meeting->python = python;
    snprintf(meeting->python_version, sizeof meeting->python_version, "%s", PYTHON_VERSION);
    snprintf(meeting->home, sizeof meeting->home, "%s", home);
    if (!look_up(python, failure)) return 0;
    py->Eval_SaveThread();
    return 1;
}

/* In the interpreter another FMU of ours started: where its runtime folder has gone (that
 * FMU unloaded and deleted), move the interpreter's paths to this FMU's runtime if it is
 * the same Python, else refuse. */
static int follow_runtime(int found, char *failure)
{
    if (strcmp(meeting->home, home) == 0 || file_readable(meeting->home)) return 1;
    if (!found || strcmp(meeting->python_version, PYTHON_VERSION) != 0) {
        SAY(failure, "this process runs the Python %s an FMU started from %s, which has been "
            "deleted since; this FMU brings %s", meeting->python_version, meeting->home,
            found ? "Python " PYTHON_VERSION : "no runtime");
        return 0;
    }
    if (!with_gil("relocate", meeting->home, home, NULL, failure)) return 0;
    snprintf(meeting->home, sizeof meeting->home, "%s", home);
    return 1;
}

/* In a running interpreter: this FMU's bundled packages after those it has. */
static int offer_packages(int found, char *failure)
{
    char site[sizeof home + 16];
    snprintf(site, sizeof site, "%s/site-packages", home);
    return !found || with_gil("offer", site, PYTHON_VERSION, NULL, failure);
}
#endif

/* Find or start the process's Python (under the lock). */
static int find_python(char *failure)
{
#ifdef BUNDLED_PYTHON
    int found = find_runtime();
    if (meeting->python != NULL) return look_up(meeting->python, failure)
                                         && follow_runtime(found, failure)
                                         && offer_packages(found, failure);
#endif
    if (process_symbol("Py_IsInitialized") == NULL) {
#ifdef BUNDLED_PYTHON
        if (!found) {
            SAY(failure, "cannot load the bundled Python library: no %s/" PYTHON_LIBRARY,
                home);
            return 0;
        }
        return start_ours(failure);
#else
        SAY(failure, "no Python in this process: this FMU runs its model in the importer's "
            "Python (fmpy, or a libpython with numpy and scipy loaded as the export README "
            "says); its self-contained build needs none");
        return 0;
#endif
    }
    if (!look_up(NULL, failure)) return 0;
    if (!py->IsInitialized()) {
#ifdef BUNDLED_PYTHON
        char theirs[16];
        major_minor(py->GetVersion(), theirs, sizeof theirs);
        SAY(failure, "the process has Python %s's library loaded but not started; this FMU "
            "starts only the Python " PYTHON_VERSION " it brings, in a process without "
            "another", theirs);
        py = NULL;
        return 0;
#else
        /* pythonfmu's binary starts it, as it does without this layer; in UTF-8 mode, so
         * that a folder name outside ASCII reads right under the C locale of a bare host */
        int *utf8_mode = (int *)process_symbol("Py_UTF8Mode");
        if (utf8_mode != NULL) *utf8_mode = 1;
        return 1;
#endif
    }
#ifdef BUNDLED_PYTHON
    return offer_packages(found, failure);
#else
    return 1;
#endif
}

static int bring_up(char *failure)
{
    if (ready) return 1;
    if (meeting == NULL) {
        snprintf(failure, MESSAGE_SIZE, "%s", meeting_failure);
        return 0;
    }
    if (!find_python(failure)) return 0;
    char binary[PATH_MAX + 320];
    snprintf(binary, sizeof binary, "%s/%s_pythonfmu" LIBRARY_SUFFIX, binaries, identifier);
    char why[MESSAGE_SIZE];
    library original = library_load(binary, why, sizeof why);
    if (original == NULL) {
        SAY(failure, "cannot load pythonfmu's binary: %s", why);
        return 0;
    }
    resolve(original);
    drop_guard = (void (*)(void))library_symbol(original, "finalizePythonInterpreter");
    if (drop_guard != NULL) reset_at_exit(drop_guard);
    ready = 1;
    return 1;
}

static int hex(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
         : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* The resources folder the importer names (a file URI in FMI 2.0, a path in FMI 3.0; NULL
 * or empty: the FMU's own), decoded and without a trailing '/', into folder. */
static int resource_folder(const char *given, char *folder, char *failure)
{
    if (given == NULL || given[0] == '\0') {
        snprintf(folder, PATH_MAX, "%s/resources", root);
        return 1;
    }
    const char *path = given;
    int uri = strncmp(given, "file:", 5) == 0;
    if (uri) {
        path = given + 5;
#ifdef _WIN32
        if (path[0] == '/' && path[1] == '/' && isalpha((unsigned char)path[2]) && path[3] == ':')
            path += 2; /* file://D:\... (a drive where the authority would be) */
#endif
        if (strncmp(path, "//", 2) == 0) { /* an authority: empty or localhost */
            const char *end = strchr(path + 2, '/');
            size_t length = end ? (size_t)(end - path - 2) : strlen(path + 2);
            if (end == NULL || (length != 0 && !(length == 9 && strncmp(path + 2, "localhost", 9) == 0))) {
                SAY(failure, "the resource location %s names another host", given);
                return 0;
            }
            path = end;
        }
    }
    size_t n = 0;
    for (const char *c = path; *c != '\0' && n < PATH_MAX - 1; c++) {
        if (uri && c[0] == '%' && hex(c[1]) >= 0 && hex(c[2]) >= 0) {
            folder[n++] = (char)(hex(c[1]) * 16 + hex(c[2]));
            c += 2;
        } else {
            folder[n++] = *c;
        }
    }
    folder[n] = '\0';
#ifdef _WIN32
    for (char *c = folder; *c; c++) /* file:///C:\dir\ and FMI 3.0's C:\dir\ */
        if (*c == '\\') *c = '/';
    if (folder[0] == '/' && isalpha((unsigned char)folder[1]) && folder[2] == ':')
        memmove(folder, folder + 1, n--); /* /C:/dir of file:///C:/dir */
#endif
    while (n > 1 && folder[n - 1] == '/') folder[--n] = '\0';
    if (!absolute(folder)) {
        SAY(failure, "the resource location %s is not an absolute file URI or path", given);
        return 0;
    }
    if (strstr(folder, "%20") != NULL) { /* pythonfmu would read it as a space */
        SAY(failure, "its resources folder %s holds \"%%20\", which pythonfmu reads as a space",
            folder);
        return 0;
    }
    return 1;
}

/* folder, in the form pythonfmu's binary can open (after this layer's own use of it). */
static int handed_folder(char *folder, char *failure)
{
    char given[PATH_MAX];
    snprintf(given, sizeof given, "%s", folder);
    if (ascii_form(folder)) return 1;
    SAY(failure, "its resources folder %s has letters outside ASCII and no short (8.3) name; "
        "pythonfmu's binary opens files by ANSI paths and cannot read it: unpack the FMU "
        "into a folder with an ASCII name", given);
    return 0;
}

/* Import the FMU's entry module (resources/slavemodule.txt) before pythonfmu does (see the
 * top).  The module stays imported; pythonfmu finds it in sys.modules. */
static int entry_importable(const char *resources, char *failure)
{
    char path[PATH_MAX + 32], module[256] = "";
    snprintf(path, sizeof path, "%s/slavemodule.txt", resources);
    FILE *file = file_open(path);
    if (file == NULL || fscanf(file, "%255s", module) != 1) {
        if (file != NULL) fclose(file);
        SAY(failure, "cannot read %s", path);
        return 0;
    }
    fclose(file);
    char answer[MESSAGE_SIZE];
    if (!with_gil("import_entry", resources, module, answer, failure)) return 0;
    if (answer[0] != '\0') {
        SAY(failure, "cannot import its model %s: %s", module, answer);
        return 0;
    }
    return 1;
}

/* Whether the process's Python runs (rather than being left for pythonfmu to start). */
static int running_now(void)
{
    return py != NULL && py->IsInitialized();
}

static void keep_thread(void)
{
    if (py == NULL || !py->IsInitialized()) return; /* not started yet (pythonfmu will) */
    keep_thread_state();
    thread_kept = 1;
}

#define ENTER() do { if (!thread_kept && ready) keep_thread(); } while (0)

/* The instances made, with how to reach their importer's logger. */
struct instance {
    void *handle;
#if FMI_VERSION == 2
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char name[128];
#else
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
    int model_exchange;         /* a Model Exchange instance: its state is kept */
    int mode;                   /* its state (model_exchange.h) */
    size_t states, indicators;  /* its model's numbers of states and event indicators */
#endif
    struct instance *next;
};
static struct instance *instances;
static plain_lock instances_lock = PLAIN_LOCK_INIT;

static void remember(struct instance entry)
{
    struct instance *made = malloc(sizeof *made);
    if (made == NULL) return;
    *made = entry;
    plain_lock_take(&instances_lock);
    made->next = instances;
    instances = made;
    plain_lock_release(&instances_lock);
}

static void forget(void *handle)
{
    plain_lock_take(&instances_lock);
    for (struct instance **entry = &instances; *entry != NULL; entry = &(*entry)->next)
        if ((*entry)->handle == handle) {
            struct instance *gone = *entry;
            *entry = gone->next;
            free(gone);
            break;
        }
    plain_lock_release(&instances_lock);
}

/* Log that pythonfmu's binary lacks function name, through handle's importer. */
static void missing(void *handle, const char *name)
{
    char message[256];
    snprintf(message, sizeof message, "%s: %s is not implemented (pythonfmu's binary has no "
             "such function)", identifier, name);
    plain_lock_take(&instances_lock);
    for (struct instance *entry = instances; entry != NULL; entry = entry->next)
        if (entry->handle == handle && entry->logger != NULL) {
#if FMI_VERSION == 2
            entry->logger(entry->environment, entry->name, fmi2Error, "logError", "%s", message);
#else
            entry->logger(entry->environment, fmi3Error, "logError", message);
#endif
            break;
        }
    plain_lock_release(&instances_lock);
}

#if FMI_VERSION == 2
#define REPORT(message) do { \
    if (functions != NULL && functions->logger != NULL) \
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError", \
                          "%s", message); \
} while (0)
#define REMEMBER(made) do { \
    struct instance entry = {made, functions ? functions->logger : NULL, \
                             functions ? functions->componentEnvironment : NULL, "", NULL}; \
    snprintf(entry.name, sizeof entry.name, "%s", instanceName ? instanceName : ""); \
    remember(entry); \
} while (0)
#ifdef _WIN32
#define HANDED(folder, handed) snprintf(handed, sizeof handed, "file:///%s", folder)
#else
#define HANDED(folder, handed) snprintf(handed, sizeof handed, "file://%s", folder)
#endif
#define MADE(function, made) ((void)0)
#else
#define REPORT(message) do { \
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logError", message); \
} while (0)
#define REMEMBER(made) remember((struct instance){.handle = made, .logger = logMessage, \
                                                .environment = instanceEnvironment})
#define HANDED(folder, handed) snprintf(handed, sizeof handed, "%s", folder)
/* A Model Exchange instance's state is kept (model_exchange.h). */
#define MADE(function, made) do { \
    if (strcmp(#function, "fmi3InstantiateModelExchange") == 0) track_model_exchange(made); \
} while (0)
#endif

/* The body of an instantiation function: given is its resource argument, call its call of
 * pythonfmu's function with `handed` in place of that argument. */
#define INSTANTIATE(type, function, given, call) do { \
    char failure[MESSAGE_SIZE], folder[PATH_MAX], handed[PATH_MAX + 8]; \
    if (meeting != NULL) meeting_lock(&meeting->lock); \
    int ok = bring_up(failure) && resource_folder(given, folder, failure) \
             && (!running_now() || entry_importable(folder, failure)) \
             && handed_folder(folder, failure); \
    if (ok && real_##function == NULL) { \
        SAY(failure, "pythonfmu's binary has no " #function); \
        ok = 0; \
    } \
    type made = NULL; \
    if (ok) { \
        if (!running_now()) guard_owns_python = 1; \
        HANDED(folder, handed); \
        ENTER(); \
        made = call; \
        if (made != NULL && !guard_owns_python && drop_guard != NULL) drop_guard(); \
        if (made != NULL) REMEMBER(made); \
        if (made != NULL) MADE(function, made); \
    } else { \
        REPORT(failure); \
    } \
    if (meeting != NULL) meeting_unlock(&meeting->lock); \
    return made; \
} while (0)

#define MISSING(handle, name) missing(handle, name)
#define FREED(handle) forget(handle)

#include "forwarders.inc"
