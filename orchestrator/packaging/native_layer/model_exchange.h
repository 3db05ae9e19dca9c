/* The FMI 3.0 Model Exchange state machine, kept by the layer for pythonfmu3's instances.
 *
 * pythonfmu3's binary passes fmi3EnterEventMode, fmi3EnterContinuousTimeMode,
 * fmi3CompletedIntegratorStep and the state and derivative functions on to the model
 * whatever state the instance is in, and trusts the importer's array sizes (a size other
 * than the model's leaves a Python exception set in the host's interpreter).  The layer
 * keeps the state of each Model Exchange instance and refuses, with fmi3Error and a message
 * through the importer's logger, a call the standard does not allow in that state (FMI 3.0,
 * section 3.2: the state machine of Model Exchange), an array size other than the number of
 * states or event indicators the model has, a NULL array, and a time that is not finite.
 * Co-simulation instances are not tracked here (pythonfmu3 and the model keep their
 * contract).  Included by layer.c, after its table of instances.
 */
#include <math.h>

/* The states of a Model Exchange instance, as bits (a call's allowed states are a mask). */
#define MODE_INSTANTIATED    0x01
#define MODE_INITIALIZATION  0x02
#define MODE_EVENT           0x04
#define MODE_CONTINUOUS_TIME 0x08
#define MODE_TERMINATED      0x10
#define MODE_ANY             0xff
#define MODE_UNCHANGED       0

/* What a size argument counts. */
#define COUNT_STATES     0
#define COUNT_INDICATORS 1

static const char *mode_name(int mode)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INITIALIZATION: return "Initialization Mode";
    case MODE_EVENT: return "Event Mode";
    case MODE_CONTINUOUS_TIME: return "Continuous-Time Mode";
    case MODE_TERMINATED: return "Terminated";
    default: return "an unknown state";
    }
}

/* Called with instances_lock held: the entry of a tracked (Model Exchange) instance. */
static struct instance *tracked(void *handle)
{
    for (struct instance *entry = instances; entry != NULL; entry = entry->next)
        if (entry->handle == handle) return entry->model_exchange ? entry : NULL;
    return NULL;
}

static void refuse(struct instance *entry, const char *message)
{
    if (entry->logger != NULL) entry->logger(entry->environment, fmi3Error, "logError", message);
}

/* Whether a call of name on handle is allowed in its state (allowed: a mask of states). */
static int mode_allows(void *handle, int allowed, const char *name)
{
    int ok = 1;
    plain_lock_take(&instances_lock);
    struct instance *entry = tracked(handle);
    if (entry != NULL && !(entry->mode & allowed)) {
        char message[256];
        snprintf(message, sizeof message, "%s: %s is not allowed in %s "
                 "(FMI 3.0 Model Exchange)", identifier, name, mode_name(entry->mode));
        refuse(entry, message);
        ok = 0;
    }
    plain_lock_release(&instances_lock);
    return ok;
}

/* Whether size (of array, an argument of name) is the model's number of what counts. */
static int size_matches(void *handle, int what, size_t size, const void *array, const char *name)
{
    int ok = 1;
    plain_lock_take(&instances_lock);
    struct instance *entry = tracked(handle);
    if (entry != NULL) {
        size_t expected = what == COUNT_STATES ? entry->states : entry->indicators;
        const char *counted = what == COUNT_STATES ? "continuous states" : "event indicators";
        char message[256];
        if (size != expected) {
            snprintf(message, sizeof message, "%s: %s for %zu %s: the model has "
                     "%zu", identifier, name, size, counted, expected);
            ok = 0;
        } else if (size > 0 && array == NULL) {
            snprintf(message, sizeof message, "%s: %s with a NULL array of "
                     "%zu %s", identifier, name, size, counted);
            ok = 0;
        }
        if (!ok) refuse(entry, message);
    }
    plain_lock_release(&instances_lock);
    return ok;
}

/* Whether time, an argument of name, is a finite number. */
static int time_finite(void *handle, double time, const char *name)
{
    int ok = 1;
    plain_lock_take(&instances_lock);
    struct instance *entry = tracked(handle);
    if (entry != NULL && !isfinite(time)) {
        char message[256];
        snprintf(message, sizeof message, "%s: %s with time = %g: not a finite "
                 "number", identifier, name, time);
        refuse(entry, message);
        ok = 0;
    }
    plain_lock_release(&instances_lock);
    return ok;
}

/* After a call that succeeded: handle's state becomes mode (MODE_UNCHANGED: stays). */
static void mode_becomes(void *handle, int mode)
{
    if (mode == MODE_UNCHANGED) return;
    plain_lock_take(&instances_lock);
    struct instance *entry = tracked(handle);
    if (entry != NULL) entry->mode = mode;
    plain_lock_release(&instances_lock);
}

/* Track a Model Exchange instance just made: Instantiated, its sizes asked of the model. */
static void track_model_exchange(void *handle)
{
    size_t states = 0, indicators = 0;
    if (real_fmi3GetNumberOfContinuousStates != NULL)
        real_fmi3GetNumberOfContinuousStates(handle, &states);
    if (real_fmi3GetNumberOfEventIndicators != NULL)
        real_fmi3GetNumberOfEventIndicators(handle, &indicators);
    plain_lock_take(&instances_lock);
    for (struct instance *entry = instances; entry != NULL; entry = entry->next)
        if (entry->handle == handle) {
            entry->model_exchange = 1;
            entry->mode = MODE_INSTANTIATED;
            entry->states = states;
            entry->indicators = indicators;
        }
    plain_lock_release(&instances_lock);
}
