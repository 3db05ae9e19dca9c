/* The start of a self-contained FMU's bundled Python (layer.c), compiled against that
 * Python's own headers: PyConfig's layout is the version's.
 *
 * Isolated (no environment variable, user site or working folder reaches it), in UTF-8
 * mode (a folder name in any script reads right whatever the host's locale), with its home,
 * prefixes and executable inside the runtime folder (nothing on PATH, no venv's pyvenv.cfg
 * and no site-packages outside the FMU: `site` is not run, the bundled packages are on the
 * path), unbuffered (what the model prints reaches the host's stdout before it exits), and
 * writing no bytecode (the FMU ships its own; its folder may be read-only).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>

static struct {
    void (*PreConfig_InitIsolatedConfig)(PyPreConfig *);
    PyStatus (*PreInitialize)(const PyPreConfig *);
    void (*Config_InitIsolatedConfig)(PyConfig *);
    PyStatus (*Config_SetBytesString)(PyConfig *, wchar_t **, const char *);
    PyStatus (*InitializeFromConfig)(const PyConfig *);
    void (*Config_Clear)(PyConfig *);
    int (*Status_Exception)(PyStatus);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    void (*Mem_RawFree)(void *);
    PyStatus (*WideStringList_Append)(PyWideStringList *, const wchar_t *);
} py;

static int append_path(PyConfig *config, const char *home, const char *part)
{
    char path[2 * PATH_MAX];
    snprintf(path, sizeof path, "%s/%s", home, part);
    wchar_t *wide = py.DecodeLocale(path, NULL);
    if (wide == NULL) return 0;
    PyStatus status = py.WideStringList_Append(&config->module_search_paths, wide);
    py.Mem_RawFree(wide);
    return !py.Status_Exception(status);
}

static int set_path(PyConfig *config, wchar_t **field, const char *home, const char *part)
{
    char path[2 * PATH_MAX];
    snprintf(path, sizeof path, "%s%s", home, part);
    return !py.Status_Exception(py.Config_SetBytesString(config, field, path));
}

/* Start the Python of library (dlopen'ed from HOME/lib); 0 and why in failure if not. */
int start_bundled_python(void *library, const char *home, char *failure, size_t size)
{
#define LOOK_UP(field, name) \
    if ((*(void **)&py.field = dlsym(library, name)) == NULL) { \
        snprintf(failure, size, "the Python library has no %s", name); \
        return 0; \
    }
    LOOK_UP(PreConfig_InitIsolatedConfig, "PyPreConfig_InitIsolatedConfig")
    LOOK_UP(PreInitialize, "Py_PreInitialize")
    LOOK_UP(Config_InitIsolatedConfig, "PyConfig_InitIsolatedConfig")
    LOOK_UP(Config_SetBytesString, "PyConfig_SetBytesString")
    LOOK_UP(InitializeFromConfig, "Py_InitializeFromConfig")
    LOOK_UP(Config_Clear, "PyConfig_Clear")
    LOOK_UP(Status_Exception, "PyStatus_Exception")
    LOOK_UP(DecodeLocale, "Py_DecodeLocale")
    LOOK_UP(Mem_RawFree, "PyMem_RawFree")
    LOOK_UP(WideStringList_Append, "PyWideStringList_Append")
#undef LOOK_UP
    PyPreConfig preconfig;
    py.PreConfig_InitIsolatedConfig(&preconfig);
    preconfig.utf8_mode = 1;
    PyStatus status = py.PreInitialize(&preconfig);
    if (py.Status_Exception(status)) {
        snprintf(failure, size, "%s", status.err_msg ? status.err_msg : "its pre-initialisation failed");
        return 0;
    }
    PyConfig config;
    py.Config_InitIsolatedConfig(&config);
    config.module_search_paths_set = 1;
    config.site_import = 0;
    config.write_bytecode = 0;
    config.buffered_stdio = 0;
    int set = set_path(&config, &config.home, home, "")
        && set_path(&config, &config.prefix, home, "")
        && set_path(&config, &config.exec_prefix, home, "")
        && set_path(&config, &config.base_prefix, home, "")
        && set_path(&config, &config.base_exec_prefix, home, "")
        && set_path(&config, &config.program_name, home, "/bin/python3")
        && set_path(&config, &config.executable, home, "/bin/python3")
        && set_path(&config, &config.base_executable, home, "/bin/python3")
        && append_path(&config, home, "lib/python" PYTHON_VERSION)
        && append_path(&config, home, "lib/python" PYTHON_VERSION "/lib-dynload")
        && append_path(&config, home, "site-packages");
    if (!set) {
        py.Config_Clear(&config);
        snprintf(failure, size, "cannot set its paths");
        return 0;
    }
    status = py.InitializeFromConfig(&config);
    py.Config_Clear(&config);
    if (py.Status_Exception(status)) {
        snprintf(failure, size, "%s%s%s", status.func ? status.func : "",
                 status.func ? ": " : "", status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    return 1;
}
