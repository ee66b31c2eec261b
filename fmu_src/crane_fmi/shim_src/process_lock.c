/* One lock for the whole process, shared by every copy of the shim.
 *
 * Each pythonfmu FMU carries its own copy of the shim and of pythonfmu's library, so a
 * static mutex guards only one FMU's threads. Two different FMUs instantiated at once
 * on two threads both start the interpreter (pythonfmu's PyState: Py_IsInitialized,
 * then Py_Initialize: a crash, or "Fatal Python error: pyinit_core_reconfigure"), and
 * in a running interpreter their slave scripts' imports interleave (the GIL changes
 * hands every few ms): one drops the other's modules from sys.modules while it imports
 * them (findClass KeyError('crane_fmi.slave_base'), "is not bundled" refusals).
 *
 * The lock must be found by every copy without shared memory or a library of its own
 * beside each FMU, and work before the interpreter exists:
 *  - Linux: a name in the abstract socket namespace holding the process id. bind() of
 *    a name succeeds for one socket at a time, atomically, in the kernel; closing the
 *    socket (or the process ending, also by a crash) frees the name, so nothing is
 *    left behind. A waiter tries again every 0.2 ms; an instantiation takes
 *    milliseconds to seconds of Python, so the polling costs nothing measurable. This
 *    copy's threads first wait on its own mutex, so polling is between FMUs only.
 *    Where sockets are not allowed (a sandbox), only this copy's mutex is taken.
 *  - Windows: a named mutex "Local\crane-fmu-shim-<process id>" (CreateMutexW opens the
 *    one mutex of that name for every copy).
 * A thread that holds Python's GIL (a host calling through ctypes.PyDLL or a C
 * extension that keeps it) lets it go while it waits (Linux): the holder of this lock
 * needs the GIL to finish, so the lock is always taken before the GIL, never after.
 */
#ifdef _WIN32
#define _WIN32_WINNT 0x0600        /* InitOnceExecuteOnce */
#include <windows.h>
#include <wchar.h>
#else
#define _GNU_SOURCE                /* SOCK_CLOEXEC, RTLD_DEFAULT */
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>
#endif

#include "process_lock.h"

#ifdef _WIN32
static HANDLE mutex;
static INIT_ONCE mutex_once = INIT_ONCE_STATIC_INIT;

static BOOL CALLBACK open_mutex(PINIT_ONCE once, PVOID param, PVOID *context)
{
    wchar_t name[64];
    (void)once, (void)param, (void)context;
    swprintf(name, sizeof name / sizeof *name, L"Local\\crane-fmu-shim-%lu", (unsigned long)GetCurrentProcessId());
    mutex = CreateMutexW(NULL, FALSE, name);    /* NULL: then nothing is locked, as before */
    return TRUE;
}

int process_lock(void)
{
    InitOnceExecuteOnce(&mutex_once, open_mutex, NULL, NULL);
    if (!mutex)
        return 0;
    DWORD r = WaitForSingleObject(mutex, INFINITE);
    return r == WAIT_OBJECT_0 || r == WAIT_ABANDONED;   /* abandoned: its holder's thread ended */
}

void process_unlock(int held)
{
    if (held)
        ReleaseMutex(mutex);
}
#else
static pthread_mutex_t copy_lock = PTHREAD_MUTEX_INITIALIZER;

/* The socket bound to the process's name (its descriptor), or -1 where sockets cannot
 * be made. */
static int bind_name(void)
{
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof addr);
    addr.sun_family = AF_UNIX;
    /* sun_path[0] = '\0': the abstract namespace, no file */
    int n = snprintf(addr.sun_path + 1, sizeof addr.sun_path - 1, "crane-fmu-shim-lock-%ld", (long)getpid());
    socklen_t len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
    const struct timespec pause = {0, 200000};
    for (;;) {
        int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd < 0)
            return -1;
        if (bind(fd, (const struct sockaddr *)&addr, len) == 0)
            return fd;
        int err = errno;
        close(fd);
        if (err != EADDRINUSE)
            return -1;
        nanosleep(&pause, NULL);
    }
}

/* The calling thread's Python thread state if it holds the GIL (released now), else
 * NULL. Python's functions are looked up in the global scope, where the shim (or the
 * host) put libpython; without an interpreter nobody holds a GIL. */
static void *release_gil(void)
{
    int (*initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void *(*this_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyGILState_GetThisThreadState");
    void *(*current)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "_PyThreadState_UncheckedGet");
    void *(*save)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (!current)               /* its name from Python 3.13 on */
        current = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyThreadState_GetUnchecked");
    if (!initialized || !this_thread || !current || !save || !dlsym(RTLD_DEFAULT, "PyEval_RestoreThread") ||
        !initialized())
        return NULL;
    void *mine = this_thread();
    return mine && mine == current() ? save() : NULL;
}

int process_lock(void)
{
    void *python = release_gil();
    pthread_mutex_lock(&copy_lock);
    int held = bind_name();
    if (python) {
        void (*restore)(void *) = (void (*)(void *))dlsym(RTLD_DEFAULT, "PyEval_RestoreThread");
        restore(python);        /* there: release_gil looked */
    }
    return held;
}

void process_unlock(int held)
{
    if (held >= 0)
        close(held);
    pthread_mutex_unlock(&copy_lock);
}
#endif
