/* The one mutable global of the standalone layer: the set of live instances, behind a
 * lock (instances are created and freed from any thread). A plain array: hosts hold a
 * few instances, and a lookup per call costs some ten nanoseconds. */
#include "fmu_registry.h"

#include <stdlib.h>

#ifdef _WIN32
#include <windows.h>
static SRWLOCK lock = SRWLOCK_INIT;
#define LOCK() AcquireSRWLockExclusive(&lock)
#define UNLOCK() ReleaseSRWLockExclusive(&lock)
#else
#include <pthread.h>
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK() pthread_mutex_lock(&lock)
#define UNLOCK() pthread_mutex_unlock(&lock)
#endif

static const void **live;
static size_t n_live, cap_live;

int registry_add(const void *instance)
{
    int ok = 1;
    LOCK();
    if (n_live == cap_live) {
        size_t cap = cap_live ? 2 * cap_live : 8;
        const void **grown = realloc((void *)live, cap * sizeof *live);
        if (grown) {
            live = grown;
            cap_live = cap;
        } else {
            ok = 0;
        }
    }
    if (ok)
        live[n_live++] = instance;
    UNLOCK();
    return ok;
}

void registry_remove(const void *instance)
{
    LOCK();
    for (size_t i = 0; i < n_live; i++) {
        if (live[i] == instance) {
            live[i] = live[--n_live];
            break;
        }
    }
    if (n_live == 0) {             /* nothing held at exit: no leak to report */
        free((void *)live);
        live = NULL;
        cap_live = 0;
    }
    UNLOCK();
}

int registry_has(const void *instance)
{
    int found = 0;
    LOCK();
    for (size_t i = 0; i < n_live && !found; i++)
        found = live[i] == instance;
    UNLOCK();
    return found;
}
