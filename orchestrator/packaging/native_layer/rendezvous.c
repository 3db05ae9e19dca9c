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
#include <pthread.h>
#include <stddef.h>

#include "rendezvous.h"

static struct rendezvous meeting = {
    .version = RENDEZVOUS_VERSION,
    .lock = PTHREAD_RECURSIVE_MUTEX_INITIALIZER_NP,
};
static pthread_once_t key_once = PTHREAD_ONCE_INIT;
static pthread_key_t kept;

/* At the end of a thread that was given a state: free it (with the GIL, which it takes). */
static void free_kept_state(void *state)
{
    struct python_api *py = &meeting.api;
    if (py->IsInitialized == NULL || !py->IsInitialized()) return; /* finalized by its host */
    py->Eval_RestoreThread(state);
    py->ThreadState_Clear(state);
    py->ThreadState_DeleteCurrent();
}

static void make_key(void)
{
    pthread_key_create(&kept, free_kept_state);
}

__attribute__((visibility("default"))) struct rendezvous *rendezvous(void)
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
__attribute__((visibility("default"))) void rendezvous_reset_at_exit(void (*guard)(void))
{
    __cxa_atexit(reset, (void *)guard, &__dso_handle);
}

__attribute__((visibility("default"))) void rendezvous_keep_thread_state(void)
{
    struct python_api *py = &meeting.api;
    if (py->GILState_GetThisThreadState() != NULL) return; /* a Python thread, or kept */
    py->GILState_Ensure();
    pthread_setspecific(kept, py->Eval_SaveThread());
}
