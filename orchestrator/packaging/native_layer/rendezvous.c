/* The one place every native layer of ours in a process meets (rendezvous.h).
 *
 * Each FMU carries a copy of this library beside its layer; the first layer loaded in a
 * process loads its copy (RTLD_NODELETE) from its constructor, which runs under the dynamic
 * loader's lock, and every later layer finds that copy by its soname (RTLD_NOLOAD), so the
 * process has one, whichever FMU came first and whichever has been unloaded since.
 *
 * It holds the lock under which layers load and start Python and instantiate, what the
 * interpreter a layer started is, the thread states the layers keep for native threads (a
 * state made for a thread, rendezvous_keep_thread_state, is freed when that thread ends), and
 * the resets of pythonfmu's guards at exit (rendezvous_reset_at_exit).
 */
#define _GNU_SOURCE /* PTHREAD_RECURSIVE_MUTEX_INITIALIZER_NP */
#include <stddef.h>

#include "rendezvous.h"

/* At the end of a thread that was given a state: free it (with the GIL, which it takes). */
static void free_kept_state(void *state);

#ifdef _WIN32
/* Windows: the lock is made, and the fiber-local slot whose callback frees a thread's kept
 * state when the thread ends, when the library is loaded. */
static struct rendezvous meeting = {.version = RENDEZVOUS_VERSION};
static DWORD kept = FLS_OUT_OF_INDEXES;

static void WINAPI free_at_thread_end(void *state)
{
    if (state != NULL) free_kept_state(state);
}

BOOL WINAPI DllMain(HINSTANCE instance, DWORD reason, LPVOID reserved)
{
    (void)instance, (void)reserved;
    if (reason == DLL_PROCESS_ATTACH) {
        InitializeCriticalSection(&meeting.lock);
        kept = FlsAlloc(free_at_thread_end);
    }
    return TRUE;
}

static void keep(void *state)
{
    FlsSetValue(kept, state);
}

RENDEZVOUS_EXPORT struct rendezvous *rendezvous(void)
{
    return &meeting;
}

RENDEZVOUS_EXPORT void rendezvous_reset_at_exit(void (*guard)(void))
{
    (void)guard;
}
#else
#include <pthread.h>

static struct rendezvous meeting = {
    .version = RENDEZVOUS_VERSION,
    .lock = PTHREAD_RECURSIVE_MUTEX_INITIALIZER_NP,
};
static pthread_once_t key_once = PTHREAD_ONCE_INIT;
static pthread_key_t kept;

static void make_key(void)
{
    pthread_key_create(&kept, free_kept_state);
}

static void keep(void *state)
{
    pthread_setspecific(kept, state);
}

RENDEZVOUS_EXPORT struct rendezvous *rendezvous(void)
{
    pthread_once(&key_once, make_key);
    return &meeting;
}

extern void *__dso_handle;
extern int __cxa_atexit(void (*)(void *), void *, void *);

static void reset(void *guard)
{
    ((void (*)(void))guard)();
}

/* Registered right after pythonfmu's binary is loaded, so run at exit before that binary's
 * C++ static destructors; as this library's, never when a layer is unloaded (a lean FMU's
 * guard may own the interpreter: resetting it finalizes Python). */
RENDEZVOUS_EXPORT void rendezvous_reset_at_exit(void (*guard)(void))
{
    __cxa_atexit(reset, (void *)guard, &__dso_handle);
}
#endif

static void free_kept_state(void *state)
{
    struct python_api *py = &meeting.api;
    if (py->IsInitialized == NULL || !py->IsInitialized()) return; /* finalized by its host */
    py->Eval_RestoreThread(state);
    py->ThreadState_Clear(state);
    py->ThreadState_DeleteCurrent();
}

RENDEZVOUS_EXPORT void rendezvous_keep_thread_state(void)
{
    struct python_api *py = &meeting.api;
    if (py->GILState_GetThisThreadState() != NULL) return; /* a Python thread, or kept */
    py->GILState_Ensure();
    keep(py->Eval_SaveThread());
}
