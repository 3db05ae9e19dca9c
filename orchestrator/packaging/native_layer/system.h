/* What the native layer asks of the operating system, for Linux (dlopen) and Windows
 * (LoadLibrary), so that layer.c reads the same on both.
 *
 * Paths are UTF-8 with '/' separators on both systems (Windows accepts them; a Windows API
 * gets them as UTF-16).  A library is loaded by its full path, never searched for: on
 * Windows with LOAD_WITH_ALTERED_SEARCH_PATH, so that its own dependencies load from its
 * folder, whatever the importer's DLL search settings (SetDllDirectory, its working folder,
 * PATH), which are left as they were.
 */
#ifndef SYSTEM_H
#define SYSTEM_H

#include <stdio.h>

#ifdef _WIN32
#include <windows.h>
#include <psapi.h>
#include <wchar.h>

#ifndef PATH_MAX
#define PATH_MAX MAX_PATH
#endif
#define LIBRARY_SUFFIX ".dll"

typedef HMODULE library;

/* text (UTF-8) as UTF-16 into wide (size characters); 0 if it does not fit. */
static inline int widened(const char *text, wchar_t *wide, int size)
{
    return MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, text, -1, wide, size) > 0;
}

static inline void system_error(char *why, size_t size)
{
    DWORD code = GetLastError();
    char text[256] = "";
    FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0,
                   text, sizeof text, NULL);
    text[strcspn(text, "\r\n")] = '\0';
    snprintf(why, size, "Windows error %lu%s%s", (unsigned long)code, text[0] ? ": " : "", text);
}

/* Load the library at path, its dependencies from its own folder; NULL and why if not. */
static inline library library_load(const char *path, char *why, size_t size)
{
    wchar_t wide[2 * PATH_MAX];
    if (!widened(path, wide, 2 * PATH_MAX)) {
        snprintf(why, size, "%s: not a UTF-8 path", path);
        return NULL;
    }
    library loaded = LoadLibraryExW(wide, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (loaded == NULL) {
        char error[320];
        system_error(error, sizeof error);
        snprintf(why, size, "%s: %s", path, error);
    }
    return loaded;
}

/* The same, kept loaded until the process ends. */
static inline library library_load_kept(const char *path, char *why, size_t size)
{
    library loaded = library_load(path, why, size);
    HMODULE pinned;
    if (loaded != NULL)
        GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_PIN | GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS,
                           (LPCWSTR)(void *)loaded, &pinned);
    return loaded;
}

/* The library of file name name already loaded in the process, else NULL. */
static inline library library_loaded(const char *name)
{
    wchar_t wide[PATH_MAX];
    return widened(name, wide, PATH_MAX) ? GetModuleHandleW(wide) : NULL;
}

static inline void *library_symbol(library from, const char *name)
{
    return (void *)GetProcAddress(from, name);
}

static inline void library_unload(library loaded)
{
    FreeLibrary(loaded);
}

/* Windows has no global symbol scope: a library's imports bind by module name. */
static inline void library_make_global(const char *path)
{
    (void)path;
}

/* name in the Python library the process has loaded (python3X.dll), else NULL. */
static inline void *process_symbol(const char *name)
{
    HMODULE modules[1024];
    DWORD bytes = 0;
    if (!K32EnumProcessModules(GetCurrentProcess(), modules, sizeof modules, &bytes)) return NULL;
    for (DWORD i = 0; i < bytes / sizeof modules[0]; i++) {
        wchar_t file[MAX_PATH];
        if (!GetModuleBaseNameW(GetCurrentProcess(), modules[i], file, MAX_PATH)) continue;
        if (_wcsnicmp(file, L"python3", 7) != 0 || _wcsicmp(file, L"python3.dll") == 0)
            continue;  /* python3.dll forwards to python3X.dll, which is the one searched */
        void *found = (void *)GetProcAddress(modules[i], name);
        if (found != NULL) return found;
    }
    return NULL;
}

/* The path of the library holding address, '/'-separated, into path (PATH_MAX bytes). */
static inline int library_path_of(const void *address, char *path)
{
    HMODULE self;
    wchar_t wide[PATH_MAX];
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS
                            | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)address, &self)) return 0;
    DWORD length = GetModuleFileNameW(self, wide, PATH_MAX);
    if (length == 0 || length >= PATH_MAX) return 0;
    if (!WideCharToMultiByte(CP_UTF8, 0, wide, -1, path, PATH_MAX, NULL, NULL)) return 0;
    for (char *c = path; *c; c++)
        if (*c == '\\') *c = '/';
    return 1;
}

/* path, where it has letters outside ASCII, by its short (8.3) name, '/'-separated (pythonfmu's
 * Windows binaries open files by narrow paths, in the ANSI code page); 0 if that has such
 * letters too (no short names on its volume). */
static inline int ascii_form(char *path)
{
    int plain = 1;
    for (const char *c = path; *c; c++)
        if ((unsigned char)*c >= 0x80) plain = 0;
    if (plain) return 1;
    wchar_t wide[2 * PATH_MAX], shortened[2 * PATH_MAX];
    if (!widened(path, wide, 2 * PATH_MAX)) return 0;
    DWORD length = GetShortPathNameW(wide, shortened, 2 * PATH_MAX);
    if (length == 0 || length >= PATH_MAX) return 0;
    for (DWORD i = 0; i < length; i++)
        if (shortened[i] >= 0x80) return 0;
    for (DWORD i = 0; i <= length; i++)
        path[i] = shortened[i] == L'\\' ? '/' : (char)shortened[i];
    return 1;
}

static inline int file_readable(const char *path)
{
    wchar_t wide[2 * PATH_MAX];
    return widened(path, wide, 2 * PATH_MAX) && GetFileAttributesW(wide) != INVALID_FILE_ATTRIBUTES;
}

static inline FILE *file_open(const char *path)
{
    wchar_t wide[2 * PATH_MAX];
    return widened(path, wide, 2 * PATH_MAX) ? _wfopen(wide, L"rb") : NULL;
}

/* Whether path is absolute: a drive (C:/) or a UNC path (//server/share). */
static inline int absolute(const char *path)
{
    return (((path[0] | 0x20) >= 'a' && (path[0] | 0x20) <= 'z') && path[1] == ':'
            && path[2] == '/') || (path[0] == '/' && path[1] == '/');
}

/* A lock for the layer's own table. */
typedef SRWLOCK plain_lock;
#define PLAIN_LOCK_INIT SRWLOCK_INIT
#define plain_lock_take(lock) AcquireSRWLockExclusive(lock)
#define plain_lock_release(lock) ReleaseSRWLockExclusive(lock)

#else /* Linux */
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <unistd.h>

#define LIBRARY_SUFFIX ".so"

typedef void *library;

static inline library library_load(const char *path, char *why, size_t size)
{
    library loaded = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (loaded == NULL) snprintf(why, size, "%s", dlerror());
    return loaded;
}

static inline library library_load_kept(const char *path, char *why, size_t size)
{
    library loaded = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (loaded == NULL) snprintf(why, size, "%s", dlerror());
    return loaded;
}

/* The library of soname name already loaded in the process, else NULL. */
static inline library library_loaded(const char *name)
{
    return dlopen(name, RTLD_NOW | RTLD_NOLOAD);
}

static inline void *library_symbol(library from, const char *name)
{
    return dlsym(from, name);
}

static inline void library_unload(library loaded)
{
    dlclose(loaded);
}

/* Make the symbols of the loaded library at path global: for the libraries that link
 * libpython without naming it (pythonfmu's binary, the extension modules). */
static inline void library_make_global(const char *path)
{
    dlopen(path, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
}

/* name in the process's global scope (a libpython the host loaded), else NULL. */
static inline void *process_symbol(const char *name)
{
    return dlsym(RTLD_DEFAULT, name);
}

static inline int library_path_of(const void *address, char *path)
{
    Dl_info info;
    return dladdr(address, &info) && realpath(info.dli_fname, path);
}

static inline int file_readable(const char *path)
{
    return access(path, R_OK) == 0;
}

/* Nothing to do: pythonfmu's Linux binaries open any path's bytes. */
static inline int ascii_form(char *path)
{
    (void)path;
    return 1;
}

static inline FILE *file_open(const char *path)
{
    return fopen(path, "r");
}

static inline int absolute(const char *path)
{
    return path[0] == '/';
}

typedef pthread_mutex_t plain_lock;
#define PLAIN_LOCK_INIT PTHREAD_MUTEX_INITIALIZER
#define plain_lock_take(lock) pthread_mutex_lock(lock)
#define plain_lock_release(lock) pthread_mutex_unlock(lock)
#endif

#endif
