/* What every native layer of ours in a process shares (rendezvous.c).
 *
 * The layout is this header's RENDEZVOUS_VERSION, which the soname carries: layers of
 * another layout meet among themselves.  On Windows the library is flexible_robot_rendezvous.dll
 * (Windows finds a loaded library by its file name).  The Python C API is the stable ABI's, declared
 * here so that a layer needs no Python headers (a lean FMU's layer works with any Python 3).
 */
#ifndef RENDEZVOUS_H
#define RENDEZVOUS_H

#include <limits.h>

#define RENDEZVOUS_VERSION 1
#ifdef _WIN32
#include <windows.h>
#ifndef PATH_MAX
#define PATH_MAX MAX_PATH
#endif
/* Windows finds a loaded library by its file name: the name is the soname. */
#define RENDEZVOUS_SONAME "flexible_robot_rendezvous.dll"
#define RENDEZVOUS_FILE RENDEZVOUS_SONAME
#define RENDEZVOUS_EXPORT __declspec(dllexport)
typedef CRITICAL_SECTION rendezvous_lock;  /* recursive */
#define meeting_lock(lock) EnterCriticalSection(lock)
#define meeting_unlock(lock) LeaveCriticalSection(lock)
#else
#include <pthread.h>
#define RENDEZVOUS_SONAME "libflexible_robot_rendezvous.so.1"
#define RENDEZVOUS_FILE "flexible_robot_rendezvous.so"
#define RENDEZVOUS_EXPORT __attribute__((visibility("default")))
typedef pthread_mutex_t rendezvous_lock;  /* recursive */
#define meeting_lock(lock) pthread_mutex_lock(lock)
#define meeting_unlock(lock) pthread_mutex_unlock(lock)
#endif

typedef struct _object py_object;
typedef struct _ts py_thread_state;

/* The functions of the process's Python the layers call (looked up in its libpython). */
struct python_api {
    int (*IsInitialized)(void);
    const char *(*GetVersion)(void);
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    py_thread_state *(*GILState_GetThisThreadState)(void);
    py_thread_state *(*Eval_SaveThread)(void);
    void (*Eval_RestoreThread)(py_thread_state *);
    void (*ThreadState_Clear)(py_thread_state *);
    void (*ThreadState_DeleteCurrent)(void);
    py_object *(*Import_ImportModule)(const char *);
    py_object *(*Import_ExecCodeModule)(const char *, py_object *);
    py_object *(*CompileString)(const char *, const char *, int);
    py_object *(*Object_GetAttrString)(py_object *, const char *);
    py_object *(*Object_CallFunction)(py_object *, const char *, ...);
    py_object *(*Unicode_DecodeFSDefault)(const char *);
    const char *(*Unicode_AsUTF8AndSize)(py_object *, long *);
    void (*DecRef)(py_object *);
    void (*Err_Print)(void);
    py_object *(*Err_Occurred)(void);
    void (*Err_Clear)(void);
};

struct rendezvous {
    int version;
    rendezvous_lock lock;       /* held while a layer brings Python up or instantiates */
    struct python_api api;      /* set once a layer has found a running interpreter */
    void *python;               /* the libpython a layer loaded and started, else NULL */
    char python_version[16];    /* its X.Y */
    char home[2 * PATH_MAX];    /* the runtime folder it was started from */
};

/* The process's rendezvous (the first copy loaded). */
RENDEZVOUS_EXPORT struct rendezvous *rendezvous(void);

/* Give the calling thread a Python thread state it keeps until it ends, where it has none. */
RENDEZVOUS_EXPORT void rendezvous_keep_thread_state(void);

/* Call guard (pythonfmu's finalizePythonInterpreter) at exit, before the C++ destructors of
 * the binary loaded just now (Linux; on Windows the layer drops the guard after each
 * instantiation, and nothing is registered). */
RENDEZVOUS_EXPORT void rendezvous_reset_at_exit(void (*guard)(void));

#endif
