/* The start of a self-contained FMU's bundled Python on Windows (layer.c): the official
 * embeddable CPython, in resources/python-windows.
 *
 * Its python3X._pth beside python3X.dll isolates it (no PYTHONHOME, PYTHONPATH, user site or
 * registry PythonCore path reaches it, `site` is not imported) and lists its path: the
 * standard library's zip, its own folder and site-packages.  Before the start, UTF-8 mode,
 * unbuffered output, no bytecode and the legacy standard streams (the console classes fail
 * on std handles that are pipes) are set through the interpreter's configuration variables,
 * so that no Python header is needed.  python3.dll, the stable ABI pythonfmu's binary links,
 * is loaded from the same folder first: Windows binds a later import of python3.dll to it;
 * so is msvcp140.dll, which pythonfmu's FMI 2.0 DLL links, unless the host has loaded one
 * (Windows binds to that one then, whatever its version: microsoft/STL #4730).
 * The embeddable build's start aborts the process on a damaged standard library, so the
 * files it needs are checked first, the zip's directory too (a truncated or overwritten zip
 * has none where its end record says).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "system.h"

static const char *const SET[] = {"Py_UTF8Mode", "Py_UnbufferedStdioFlag",
                                  "Py_DontWriteBytecodeFlag", "Py_LegacyWindowsStdioFlag"};

/* Whether the zip at path ends with its end-of-central-directory record, and the directory
 * it points to lies in the file and begins with a directory entry. */
static int zip_whole(const char *path)
{
    FILE *file = file_open(path);
    if (file == NULL) return 0;
    unsigned char *tail = NULL, head[4];
    long size = fseek(file, 0, SEEK_END) == 0 ? ftell(file) : -1;
    long length = size < 65557 ? size : 65557;  /* the record and the longest comment */
    int whole = 0;
    if (length >= 22 && (tail = malloc((size_t)length)) != NULL
            && fseek(file, size - length, SEEK_SET) == 0
            && fread(tail, 1, (size_t)length, file) == (size_t)length) {
        for (long at = length - 22; at >= 0 && !whole; at--) {
            const unsigned char *r = tail + at;
            if (r[0] != 'P' || r[1] != 'K' || r[2] != 5 || r[3] != 6) continue;
            unsigned long bytes = r[12] | r[13] << 8 | r[14] << 16 | (unsigned long)r[15] << 24;
            unsigned long offset = r[16] | r[17] << 8 | r[18] << 16 | (unsigned long)r[19] << 24;
            whole = offset + bytes <= (unsigned long)(size - length + at)
                    && fseek(file, (long)offset, SEEK_SET) == 0 && fread(head, 1, 4, file) == 4
                    && memcmp(head, "PK\1\2", 4) == 0;
        }
    }
    free(tail);
    fclose(file);
    return whole;
}

/* Start the Python of python (loaded from home); 0 and why in failure if not. */
int start_bundled_python(library python, const char *home, char *failure, size_t size)
{
    char path[2 * PATH_MAX], why[512];
    const char *needed[] = {"python3.dll", PYTHON_ZIP, PYTHON_PTH};
    for (size_t i = 0; i < sizeof needed / sizeof needed[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", home, needed[i]);
        if (!file_readable(path)) {
            snprintf(failure, size, "its runtime has no %s", path);
            return 0;
        }
    }
    snprintf(path, sizeof path, "%s/%s", home, PYTHON_ZIP);
    if (!zip_whole(path)) {
        snprintf(failure, size, "its standard library %s is damaged (not a whole zip)", path);
        return 0;
    }
    snprintf(path, sizeof path, "%s/python3.dll", home);
    if (library_load_kept(path, why, sizeof why) == NULL) {
        snprintf(failure, size, "cannot load %s", why);
        return 0;
    }
    /* pythonfmu's FMI 2.0 DLL links msvcp140.dll: the runtime's, unless the host has one */
    snprintf(path, sizeof path, "%s/msvcp140.dll", home);
    if (library_loaded("msvcp140.dll") == NULL && file_readable(path)
            && library_load_kept(path, why, sizeof why) == NULL) {
        snprintf(failure, size, "cannot load %s", why);
        return 0;
    }
    for (size_t i = 0; i < sizeof SET / sizeof SET[0]; i++) {
        int *flag = (int *)library_symbol(python, SET[i]);
        if (flag == NULL) {
            snprintf(failure, size, "the Python library has no %s", SET[i]);
            return 0;
        }
        *flag = 1;
    }
    void (*initialize)(int) = (void (*)(int))library_symbol(python, "Py_InitializeEx");
    int (*initialized)(void) = (int (*)(void))library_symbol(python, "Py_IsInitialized");
    if (initialize == NULL || initialized == NULL) {
        snprintf(failure, size, "the Python library has no Py_InitializeEx");
        return 0;
    }
    initialize(0);
    if (!initialized()) {
        snprintf(failure, size, "Py_InitializeEx did not start it");
        return 0;
    }
    return 1;
}
