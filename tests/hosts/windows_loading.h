/* dlopen, dlsym, dlclose and dlerror for the project's C hosts cross-compiled with mingw-w64
 * (fmi_host.c, stress_host.c): an FMU's binary loaded as the FMI Library loads it,
 * LoadLibraryW with no flags, from a UTF-8 path; or, as the environment says:
 *
 *   FMI_HOST_LOADER=search                 LoadLibraryExW with LOAD_LIBRARY_SEARCH_DEFAULT_DIRS,
 *                                          as a host that hardens its DLL search does
 *   FMI_HOST_LOADER=dll-directory:FOLDER   SetDllDirectoryW to FOLDER first, as fmi4c does
 *   FMI_HOST_PROCESS_STATE=1               the working folder, the DLL directory and PATH on
 *                                          stderr before the first load ("process before: ...");
 *                                          the host prints them again with process_state()
 */
#ifndef WINDOWS_LOADING_H
#define WINDOWS_LOADING_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>

#define RTLD_NOW 0
#define RTLD_LOCAL 0
#define RTLD_GLOBAL 0
/* What a DLL could change of the process: its working folder, DLL directory and PATH. */
static inline void process_state(const char *when)
{
    if (getenv("FMI_HOST_PROCESS_STATE") == NULL) return;
    wchar_t wide[2][2048] = {L"", L""};
    char text[2][4096];
    GetCurrentDirectoryW(2048, wide[0]);
    GetDllDirectoryW(2048, wide[1]);
    for (int i = 0; i < 2; i++)
        WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, text[i], sizeof text[i], NULL, NULL);
    const char *path = getenv("PATH");
    fprintf(stderr, "process %s: cwd=%s dll-directory=%s PATH=%s\n", when, text[0], text[1],
            path ? path : "(none)");
}

static inline void *dlopen(const char *path, int flags)
{
    (void)flags;
    static int loaded;
    wchar_t wide[2048], folder[2048];
    if (!MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, 2048)) return NULL;
    const char *loader = getenv("FMI_HOST_LOADER");
    if (loader != NULL && strncmp(loader, "dll-directory:", 14) == 0) {
        if (!MultiByteToWideChar(CP_UTF8, 0, loader + 14, -1, folder, 2048)
                || !SetDllDirectoryW(folder)) return NULL;
    }
    if (!loaded++) process_state("before");
    if (loader != NULL && strcmp(loader, "search") == 0)
        return (void *)LoadLibraryExW(wide, NULL, LOAD_LIBRARY_SEARCH_DEFAULT_DIRS);
    return (void *)LoadLibraryW(wide);
}
#define dlsym(library, name) ((void *)GetProcAddress((HMODULE)(library), name))
#define dlclose(library) (!FreeLibrary((HMODULE)(library)))
static inline const char *dlerror(void)
{
    static char text[32];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}

#endif
