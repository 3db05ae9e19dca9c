/* What every native layer of ours in a process shares (rendezvous.c).
 *
 * The layout is this header's RENDEZVOUS_VERSION, which the soname carries: layers of
 * another layout meet among themselves.  The Python C API is the stable ABI's, declared
 * here so that a layer needs no Python headers (a lean FMU's layer works with any Python 3).
 */
#ifndef RENDEZVOUS_H
#define RENDEZVOUS_H

#include <limits.h>
#include <pthread.h>

#define RENDEZVOUS_VERSION 1
#define RENDEZVOUS_SONAME "libflexible_robot_rendezvous.so.1"
#define RENDEZVOUS_FILE "flexible_robot_rendezvous.so"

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
    pthread_mutex_t lock;       /* held while a layer brings Python up or instantiates */
    struct python_api api;      /* set once a layer has found a running interpreter */
    void *python;               /* the libpython a layer loaded and started, else NULL */
    char python_version[16];    /* its X.Y */
    char home[2 * PATH_MAX];    /* the runtime folder it was started from */
};

/* The process's rendezvous (the first copy loaded). */
struct rendezvous *rendezvous(void);

/* Give the calling thread a Python thread state it keeps until it ends, where it has none. */
void rendezvous_keep_thread_state(void);

/* Call guard (pythonfmu's finalizePythonInterpreter) at exit, before the C++ destructors of
 * the binary loaded just now. */
void rendezvous_reset_at_exit(void (*guard)(void));

#endif
