/* A thin C front for pythonfmu 0.7.0's export library.
 *
 * The FMU's binaries/<platform>/<modelIdentifier>.{so,dll} is this shim; pythonfmu's
 * library sits beside it under its own name (INNER_NAME) and gets every fmi2 call the
 * shim does not answer itself. The shim adds what pythonfmu's C++ wrapper lacks:
 *  - fmi2Instantiate checks the GUID against the FMU's own (pythonfmu ignores it);
 *  - NULL arguments pythonfmu would dereference are refused with fmi2Error;
 *  - fmi2GetString/fmi2SetString are answered here: the FMUs have no String
 *    variables, and pythonfmu's conversion of the C strings can fail fatally;
 *  - instance and FMU-state pointers are checked against registries of what this
 *    library handed out (a garbage, freed or another instance's pointer is refused with
 *    fmi2Error, never dereferenced); the host gets the shim's own state handles;
 *  - after pythonfmu returned fmi2Fatal for an instance, nothing more reaches it:
 *    pythonfmu has released that instance's slave, and a later call or
 *    fmi2FreeInstance touches it again (fmi2Terminate after a fatal fmi2DoStep
 *    segfaults the host); a leak is better than a double free;
 *  - on Linux, libpython is made global before pythonfmu's library is loaded, so a
 *    host without Python needs no LD_PRELOAD (pythonfmu's library does not link
 *    libpython, and numpy's extension modules look its symbols up globally);
 *  - pythonfmu gets the resource folder as a path it can read (any valid file URI,
 *    host_strings.c) and the instance name as UTF-8, or the instance is refused with
 *    NULL; the slave's messages reach the host's logger with '%' escaped;
 *  - fmi2LastSuccessfulTime and fmi2Terminated are the slave's time and failed state
 *    (SlaveStatus), not pythonfmu's bookkeeping of the host's calls;
 *  - pythonfmu's fmi2Instantiate runs under one lock for the whole process, shared by
 *    every FMU's copy of the shim (process_lock.c), and its library's interpreter state
 *    is dropped before its static destructors at exit (finalize_inner_first).
 *
 * crane_fmi/shim_build.py writes shim_config.h, which defines SHIM_LIBPYTHON (the
 * building interpreter's libpython) and SHIM_LIBPYTHON_SONAME (tried where that path
 * does not exist), and links each FMU's own GUID in as shim_guid (one small C file
 * per FMU, so that this file is compiled once per platform and interpreter).
 */
#ifdef _WIN32
#define _WIN32_WINNT 0x0600        /* InitOnceExecuteOnce */
#define __USE_MINGW_ANSI_STDIO 1   /* C99 snprintf: always terminated, %ls */
#include <windows.h>
#define INNER_NAME L"pythonfmu-export.dll"
#else
#define _GNU_SOURCE                /* dladdr, dlinfo, dl_iterate_phdr, RTLD_DEFAULT */
#include <dlfcn.h>
#include <link.h>
#include <pthread.h>
#include <stdint.h>
#define INNER_NAME "libpythonfmu-export.so"
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fast_path.h"
#include "fmi2_shim.h"
#include "host_strings.h"
#include "process_lock.h"
#include "shim_config.h"

extern const char shim_guid[];      /* this FMU's, as in its modelDescription.xml */
/* Its value references per type, sorted (linked in beside the GUID). */
extern const unsigned int shim_vr_real[], shim_vr_integer[], shim_vr_boolean[];
extern const unsigned long shim_n_vr_real, shim_n_vr_integer, shim_n_vr_boolean;

/* ---- pythonfmu's functions, looked up once ------------------------------------ */
#define POINTER(f) static __typeof__(f) *inner_##f;
FMI2_FUNCTIONS(POINTER)
#undef POINTER

static char load_error[700];       /* empty once everything was found */

#ifdef _WIN32
static BOOL CALLBACK load_inner(PINIT_ONCE once, PVOID param, PVOID *context)
{
    HMODULE self, lib;
    wchar_t path[MAX_PATH + 64];
    (void)once, (void)param, (void)context;
    /* the inner library is found beside this DLL, wherever the host extracted it */
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(void *)&fmi2Instantiate, &self)) {
        snprintf(load_error, sizeof load_error, "cannot find this DLL's path (Windows error %lu)", GetLastError());
        return TRUE;
    }
    DWORD n = GetModuleFileNameW(self, path, MAX_PATH);
    wchar_t *slash = wcsrchr(path, L'\\');
    if (n == 0 || n >= MAX_PATH || !slash) {
        snprintf(load_error, sizeof load_error, "cannot find this DLL's path (Windows error %lu)", GetLastError());
        return TRUE;
    }
    wcscpy(slash + 1, INNER_NAME);
    /* altered search path: the DLLs it needs are looked for in its own folder first */
    lib = LoadLibraryExW(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (!lib) {
        DWORD err = GetLastError();
        snprintf(load_error, sizeof load_error, "cannot load %ls beside this DLL (Windows error %lu%s)",
                 INNER_NAME, err, err == ERROR_MOD_NOT_FOUND
                 ? ": a DLL it needs was not found; is a Python 3 with python3.dll on PATH?" : "");
        return TRUE;
    }
#define RESOLVE(f)                                                                          \
    if (!(inner_##f = (__typeof__(f) *)(void *)GetProcAddress(lib, #f)) && !load_error[0]) \
        snprintf(load_error, sizeof load_error, "%ls does not export %s", INNER_NAME, #f);
    FMI2_FUNCTIONS(RESOLVE)
    return TRUE;
}

static INIT_ONCE load_once = INIT_ONCE_STATIC_INIT;
static void load(void) { InitOnceExecuteOnce(&load_once, load_inner, NULL, NULL); }
static SRWLOCK registry_lock = SRWLOCK_INIT;
static void lock(void) { AcquireSRWLockExclusive(&registry_lock); }
static void unlock(void) { ReleaseSRWLockExclusive(&registry_lock); }
#else
static void *inner_lib;
static void (*inner_finalize)(void);
extern int __cxa_atexit(void (*)(void *), void *, void *);

/* Unloaded with this library, as pythonfmu's own was when it was the FMU's binary: a
 * host that extracts and loads the FMU afresh for every run (fmpy's simulate_fmu)
 * would otherwise keep one more copy of it per run (measured: 295 kB per run). */
__attribute__((destructor)) static void unload_inner(void)
{
    void *lib = inner_lib;
    inner_lib = NULL, inner_finalize = NULL;    /* finalize_inner_first: nothing left to do */
    if (lib)
        dlclose(lib);
}

/* Is the library loaded at base address `base` the first copy of pythonfmu's library
 * in the process (dl_iterate_phdr lists the objects in load order)? */
static int first_of_name(struct dl_phdr_info *info, size_t size, void *data)
{
    uintptr_t *base = data;
    const char *name = info->dlpi_name, *slash = name ? strrchr(name, '/') : NULL;
    (void)size;
    if (!slash || strcmp(slash + 1, INNER_NAME) != 0)
        return 0;
    *base = *base == (uintptr_t)info->dlpi_addr;   /* 1: ours is the first; stop either way */
    return 1;
}

/* pythonfmu's library drops its interpreter state (a static shared_ptr) in its ELF
 * destructor (onLibraryUnload -> finalizePythonInterpreter: pyState = nullptr). At
 * dlclose that runs before its C++ static destructors; at exit() glibc runs the static
 * destructors first, the shared_ptr's among them, and the ELF destructors after, so
 * the assignment releases the freed control block again: a write into freed memory,
 * which a later free() reports ("corrupted unsorted chunks", "corrupted double-linked
 * list": numpy's libgfortran at exit, rc 134; with PYTHONMALLOC=malloc after every run
 * of 50 and more instances). Registered with atexit() after that library was loaded,
 * this runs before its static destructors and leaves them a null shared_ptr. The
 * process's first copy of that library stays loaded when this one goes (its
 * STB_GNU_UNIQUE symbols make it NODELETE; later copies go with their shims), so for
 * it the same call is also registered for the program, with pythonfmu's own function
 * (pinned: it is there at exit; the System V ABI ignores the unused argument). */
static void finalize_inner_first(void)
{
    if (inner_lib && inner_finalize)
        inner_finalize();
}

static void load_inner(void)
{
    Dl_info info;
    char path[4096];
    void *lib;
    if (!dladdr((void *)&fmi2Instantiate, &info) || !info.dli_fname ||
        strlen(info.dli_fname) + sizeof INNER_NAME >= sizeof path) {
        snprintf(load_error, sizeof load_error, "cannot find this library's path");
        return;
    }
    strcpy(path, info.dli_fname);
    char *slash = strrchr(path, '/');
    strcpy(slash ? slash + 1 : path, INNER_NAME);
    /* A host with Python (fmpy) has libpython's symbols already. Otherwise load it
     * with RTLD_GLOBAL: pythonfmu's library and numpy's extensions resolve
     * Python's C API from the global scope. If neither name loads, the dlopen below
     * reports the first missing Python symbol. */
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized") && !dlopen(SHIM_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL))
        dlopen(SHIM_LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL);
    lib = inner_lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", INNER_NAME, dlerror());
        return;
    }
#define RESOLVE(f)                                                         \
    if (!(inner_##f = (__typeof__(f) *)dlsym(lib, #f)) && !load_error[0]) \
        snprintf(load_error, sizeof load_error, "%s does not export %s", INNER_NAME, #f);
    FMI2_FUNCTIONS(RESOLVE)
    inner_finalize = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (inner_finalize && atexit(finalize_inner_first) != 0)
        inner_finalize = NULL;
    struct link_map *map = NULL;
    uintptr_t first = 0;
    if (inner_finalize && dlinfo(lib, RTLD_DI_LINKMAP, &map) == 0 && map) {
        first = (uintptr_t)map->l_addr;
        if (dl_iterate_phdr(first_of_name, &first) == 1 && first == 1 &&
            dlopen(path, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE))
            __cxa_atexit((void (*)(void *))inner_finalize, NULL, NULL);
    }
}

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static void load(void) { pthread_once(&load_once, load_inner); }
static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static void lock(void) { pthread_mutex_lock(&registry_lock); }
static void unlock(void) { pthread_mutex_unlock(&registry_lock); }
#endif

/* ---- instances and logging ---------------------------------------------------- */
/* An FMU state as the host sees it: the shim's handle around pythonfmu's state, so
 * that fmi2GetFMUstate can overwrite a state in place (FMI 2.0, 2.1.8) and every
 * handle can be checked against its instance's list before pythonfmu sees it. */
typedef struct {
    fmi2FMUstate inner;
} State;

/* A value-reference list found valid before: a host asks with the same lists every
 * step, and comparing one costs less than looking each reference up again. */
#define VR_MEMO 4
typedef struct {
    const unsigned int *known;      /* the list of the type it was checked against */
    size_t n;
    fmi2ValueReference *vr;
} VrMemo;

/* What the slave keeps here of itself (ctypes twin: crane_fmi.fast_path.SlaveStatus),
 * for fmi2LastSuccessfulTime and fmi2Terminated: pythonfmu answers those from its own
 * bookkeeping, the host's requested time after a refused step, NaN before the first
 * step, and what it was before an fmi2Reset or fmi2SetFMUstate. */
typedef struct {
    double time;                    /* where the last completed step ended, or the start */
    int failed;                     /* the slave is in its failed state */
    int logging;                    /* written here: pythonfmu passes messages on (loggingOn) */
} SlaveStatus;

typedef struct {
    fmi2Component inner;            /* pythonfmu's instance */
    fmi2CallbackFunctions cb;       /* the host's callbacks (logger never NULL here) */
    fmi2CallbackFunctions to_inner; /* pythonfmu's: its messages go through forward() */
    char *name;                     /* the host's instance name, as given */
    int fatal;                      /* pythonfmu answered fmi2Fatal once */
    State **states;                 /* the states handed out for this instance, not yet freed */
    size_t n_states, cap_states;
    FastPath fast;                  /* TruckCrane's steps in C (fast_path.c) */
    SlaveStatus slave;              /* written by the slave, once it asked for it */
    int slave_known;                /* the slave asked (crane_shim_slave_status) */
    int logging_on;                 /* pythonfmu's logger passes messages on (else drops all) */
    VrMemo memo[VR_MEMO];
    unsigned memo_next;
} Shim;

/* The instances this library created and has not freed: a pointer is looked up here
 * (compared, never dereferenced) before it is used. A short array: hosts run a few
 * instances, scanning it costs nanoseconds against a call into Python. */
static Shim **live;
static size_t n_live, cap_live;

static void silent(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...)
{
    (void)env, (void)name, (void)s, (void)cat, (void)msg;
}

/* Log through the host's logger. The host may treat the message as a printf format
 * (FMI 2.0, 2.1.5), and parts of it come from the host's arguments: '%' is doubled
 * and anything but printable ASCII becomes '?'. */
static void say(const fmi2CallbackFunctions *cb, const char *instance, fmi2Status status, const char *fmt, ...)
{
    char raw[512], msg[1024];
    size_t j = 0;
    va_list ap;
    if (!cb || !cb->logger)
        return;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    for (const char *p = raw; *p && j + 2 < sizeof msg; p++) {
        unsigned char c = (unsigned char)*p;
        if (c == '%')
            msg[j++] = '%';
        msg[j++] = (c >= 0x20 && c < 0x7f) ? (char)c : '?';
    }
    msg[j] = '\0';
    cb->logger(cb->componentEnvironment, instance ? instance : "", status,
               status == fmi2Fatal ? "logStatusFatal" : status == fmi2Error ? "logStatusError" : "logStatusWarning",
               msg);
}

/* pythonfmu's logger: the slave's messages, from Python, on to the host's logger as
 * text (pythonfmu passes them as the format). env is the instance: pythonfmu passes
 * the componentEnvironment of the callbacks it was given, the shim's to_inner. */
static void forward(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    const Shim *s = (const Shim *)env;
    char *escaped;
    (void)name;                     /* pythonfmu's UTF-8 copy: the host gets its own */
    if (!s)
        return;
    escaped = hs_percent_escaped(message);
    s->cb.logger(s->cb.componentEnvironment, s->name, status, category,
                 escaped ? escaped : "(a message of the FMU was dropped: out of memory)");
    free(escaped);
}

/* The instance whose slave pythonfmu constructs in this thread (fmi2Instantiate,
 * fmi2Reset): the one crane_shim_slave_status belongs to. */
static __thread Shim *constructing;

/* Called by the slave's constructor (ctypes, crane_fmi.fast_path.shim_slave_status):
 * where it keeps its time and failed state, or NULL (not constructed through this
 * library, or another layout). */
FMI2_EXPORT SlaveStatus *crane_shim_slave_status(int size)
{
    Shim *s = constructing;
    if (!s || size != (int)sizeof s->slave)
        return NULL;
    s->slave.time = 0.0, s->slave.failed = 0;
    s->slave.logging = s->logging_on;
    s->slave_known = 1;
    return &s->slave;
}

static int is_live(const void *c)
{
    for (size_t i = n_live; i-- > 0;)
        if (live[i] == c)
            return 1;
    return 0;
}

static int register_instance(Shim *s)
{
    int ok = 1;
    lock();
    if (n_live == cap_live) {
        size_t cap = cap_live ? 2 * cap_live : 16;
        Shim **grown = realloc(live, cap * sizeof *grown);
        if (grown)
            live = grown, cap_live = cap;
        else
            ok = 0;
    }
    if (ok)
        live[n_live++] = s;
    unlock();
    return ok;
}

/* 1 if s was live (and is not any more). */
static int unregister_instance(const void *s)
{
    int found = 0;
    lock();
    for (size_t i = 0; i < n_live; i++)
        if (live[i] == s) {
            memmove(live + i, live + i + 1, (n_live - i - 1) * sizeof *live);
            n_live--;
            found = 1;
            break;
        }
    unlock();
    return found;
}

/* A call with an instance pointer this library does not know: no instance logger to
 * say so through, so the most recently created live instance's (its host's), else
 * stderr. The callbacks are copied under the lock and called outside it: the logger
 * may wait for the host's own locks (a Python host's GIL). */
static void say_unknown(const void *c, const char *fn)
{
    fmi2CallbackFunctions cb = {0};
    char why[160];
    lock();
    if (n_live)
        cb = live[n_live - 1]->cb;
    unlock();
    if (c == NULL)
        snprintf(why, sizeof why, "the instance (fmi2Component) is NULL");
    else
        snprintf(why, sizeof why, "instance %p was not created by this FMU or was freed already; "
                 "it is left alone", c);
    if (cb.logger)
        say(&cb, "", fmi2Error, "%s: refused: %s", fn, why);
    else
        fprintf(stderr, "%s: refused: %s\n", fn, why);
}

/* fmi2OK if the call may go to pythonfmu; else the status to answer. */
static fmi2Status usable(Shim *s, const char *fn)
{
    int known;
    lock();
    known = s && is_live(s);
    unlock();
    if (!known) {
        say_unknown(s, fn);
        return fmi2Error;
    }
    if (s->fatal) {
        say(&s->cb, s->name, fmi2Fatal, "%s: refused: this instance answered fmi2Fatal before; "
            "only fmi2FreeInstance may follow (FMI 2.0, 2.1.3)", fn);
        return fmi2Fatal;
    }
    return fmi2OK;
}

static fmi2Status seen(Shim *s, fmi2Status status)
{
    if (status == fmi2Fatal) {
        s->fatal = 1;
        fast_drop(&s->fast);        /* pythonfmu released the slave the spec belongs to */
    }
    return status;
}

static fmi2Status refuse(Shim *s, const char *fn, const char *why)
{
    say(&s->cb, s->name, fmi2Error, "%s: refused: %s", fn, why);
    return fmi2Error;
}

/* A usable instance s, or return. SHIM also hands the fast path's scalars back to
 * Python and drops it: the call goes to Python. SHIM_FAST leaves that to the call (it
 * may be answered in C). */
#define SHIM_FAST(c, fn)                    \
    Shim *s = (Shim *)(c);                  \
    {                                       \
        fmi2Status u_ = usable(s, fn);      \
        if (u_ != fmi2OK)                   \
            return u_;                      \
    }
#define SHIM(c, fn)                         \
    SHIM_FAST(c, fn)                        \
    fast_release(&s->fast);
#define NEED(ok, fn, why)                   \
    if (!(ok))                              \
        return refuse(s, fn, why);
#define ARRAYS(fn) NEED(nvr == 0 || (vr && value), fn, "vr or value is NULL with nvr > 0")

/* ---- the FMI 2.0 functions ---------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *fn = "fmi2Instantiate";
    if (!functions)             /* no logger to say why */
        return NULL;
    if (!instanceName || !fmuResourceLocation) {
        say(functions, instanceName, fmi2Error, "%s: instanceName or fmuResourceLocation is NULL", fn);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, shim_guid) != 0) {
        say(functions, instanceName, fmi2Error, "%s: GUID %.100s does not match this FMU's %s", fn,
            fmuGUID ? fmuGUID : "(NULL)", shim_guid);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        say(functions, instanceName, fmi2Error, "%s: fmuType %d: this FMU is for co-simulation only (%d)",
            fn, (int)fmuType, (int)fmi2CoSimulation);
        return NULL;
    }
    load();
    if (load_error[0]) {
        say(functions, instanceName, fmi2Error, "%s: %s", fn, load_error);
        return NULL;
    }
    char why[700];
    char *folder = hs_resource_folder(fmuResourceLocation, why, sizeof why);
    if (!folder || hs_unreadable_for_pythonfmu(folder, why, sizeof why)) {
        say(functions, instanceName, fmi2Error, "%s: fmuResourceLocation %.300s: %s", fn, fmuResourceLocation, why);
        free(folder);
        return NULL;
    }
    Shim *s = calloc(1, sizeof *s);
    char *utf8_name = hs_utf8_repaired(instanceName);   /* pythonfmu needs UTF-8 */
    size_t name_size = strlen(instanceName) + 1;
    if (s)
        s->name = malloc(name_size);
    if (!s || !s->name || !utf8_name) {
        say(functions, instanceName, fmi2Error, "%s: out of memory", fn);
        free(folder), free(utf8_name);
        if (s)
            free(s->name);
        free(s);
        return NULL;
    }
    memcpy(s->name, instanceName, name_size);
    s->cb = *functions;         /* pythonfmu keeps a pointer: give it one that lives as long */
    if (!s->cb.logger)
        s->cb.logger = silent;
    s->to_inner = s->cb;
    s->to_inner.logger = forward;
    s->to_inner.componentEnvironment = s;
    s->logging_on = loggingOn != 0;
    Shim *outer = constructing;
    constructing = s;
    /* one at a time in the process, whichever FMU: process_lock.c says why */
    int held = process_lock();
    s->inner = inner_fmi2Instantiate(utf8_name, fmuType, fmuGUID, folder, &s->to_inner, visible, loggingOn);
    process_unlock(held);
    constructing = outer;
    free(folder), free(utf8_name);                      /* pythonfmu keeps copies */
    if (!s->inner) {
        free(s->name);
        free(s);
        return NULL;
    }
    if (!register_instance(s)) {
        say(functions, instanceName, fmi2Error, "%s: out of memory", fn);
        inner_fmi2FreeInstance(s->inner);
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Shim *s = (Shim *)c;
    if (!s)
        return;
    if (!unregister_instance(s)) {  /* freed before, or never ours: logged, left alone */
        say_unknown(s, "fmi2FreeInstance");
        return;
    }
    if (s->fatal) {             /* pythonfmu released its slave already: leave it, and our copy */
        say(&s->cb, s->name, fmi2Warning, "fmi2FreeInstance: not passed on after fmi2Fatal: pythonfmu "
            "released this instance's slave already, freeing it again could crash the host");
        return;
    }
    /* the states the host did not free die with their instance (FMI 2.0, 2.1.8) */
    for (size_t i = 0; i < s->n_states; i++) {
        inner_fmi2FreeFMUstate(s->inner, &s->states[i]->inner);
        free(s->states[i]);
    }
    free(s->states);
    for (int i = 0; i < VR_MEMO; i++)
        free(s->memo[i].vr);
    fast_drop(&s->fast);            /* the slave goes: nothing to hand back */
    inner_fmi2FreeInstance(s->inner);
    free(s->name);
    free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    SHIM(c, "fmi2SetDebugLogging")
    NEED(n == 0 || categories, "fmi2SetDebugLogging", "categories is NULL with nCategories > 0")
    for (size_t i = 0; i < n; i++)
        NEED(categories[i], "fmi2SetDebugLogging", "a category is NULL")
    fmi2Status status = seen(s, inner_fmi2SetDebugLogging(s->inner, loggingOn, n, categories));
    if (status == fmi2OK)
        s->logging_on = s->slave.logging = loggingOn != 0;
    return status;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop)
{
    SHIM(c, "fmi2SetupExperiment")
    return seen(s, inner_fmi2SetupExperiment(s->inner, tolDefined, tol, start, stopDefined, stop));
}

/* Calls with the instance as their only argument. */
#define PLAIN(f)                              \
    fmi2Status f(fmi2Component c)             \
    {                                         \
        SHIM(c, #f)                           \
        return seen(s, inner_##f(s->inner));  \
    }
PLAIN(fmi2EnterInitializationMode)
PLAIN(fmi2Terminate)
PLAIN(fmi2CancelStep)

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    SHIM(c, "fmi2ExitInitializationMode")
    fast_enter(&s->fast);           /* the slave attaches the fast path when it can */
    fmi2Status status = inner_fmi2ExitInitializationMode(s->inner);
    fast_leave();
    return seen(s, status);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    SHIM_FAST(c, "fmi2Reset")
    fast_drop(&s->fast);            /* pythonfmu makes a new slave: nothing to hand back */
    Shim *outer = constructing;
    constructing = s;
    s->slave_known = 0;             /* until the new slave asks */
    fmi2Status status = inner_fmi2Reset(s->inner);
    constructing = outer;
    return seen(s, status);
}

/* Is every reference one of this FMU's of that type? pythonfmu cannot refuse an unknown
 * one (its getter answers NaN with fmi2OK), so it is refused here, never passed on. */
static int unknown_reference(Shim *s, const char *fn, const char *kind, const unsigned int *known,
                             unsigned long n_known, const fmi2ValueReference vr[], size_t nvr)
{
    for (int m = 0; m < VR_MEMO; m++)
        if (s->memo[m].known == known && s->memo[m].n == nvr && memcmp(s->memo[m].vr, vr, nvr * sizeof *vr) == 0)
            return 0;
    for (size_t i = 0; i < nvr; i++) {
        unsigned long lo = 0, hi = n_known;
        while (lo < hi) {                   /* binary search: the list is sorted */
            unsigned long mid = lo + (hi - lo) / 2;
            if (known[mid] < vr[i])
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo == n_known || known[lo] != vr[i]) {
            say(&s->cb, s->name, fmi2Error, "%s: refused: value reference %u (vr[%lu]) is not a %s "
                "variable of this FMU (modelDescription.xml)", fn, (unsigned)vr[i], (unsigned long)i, kind);
            return 1;
        }
    }
    VrMemo *memo = &s->memo[s->memo_next++ % VR_MEMO];
    fmi2ValueReference *copy = nvr ? realloc(memo->vr, nvr * sizeof *vr) : NULL;
    if (copy) {                     /* out of memory: not remembered, nothing else */
        memcpy(copy, vr, nvr * sizeof *vr);
        memo->vr = copy, memo->n = nvr, memo->known = known;
    }
    return 0;
}

/* Get/set of Real, Integer and Boolean values, offered to the fast path first (answered
 * in C while it is attached; NOT_ANSWERED: calls it never takes). */
#define NOT_ANSWERED(fast, vr, nvr, value) 0
#define VALUES(f, type, kind, list, answer)                             \
    fmi2Status f(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[]) \
    {                                                                   \
        SHIM_FAST(c, #f)                                                \
        ARRAYS(#f)                                                      \
        if (unknown_reference(s, #f, kind, shim_vr_##list, shim_n_vr_##list, vr, nvr)) \
            return fmi2Error;                                           \
        if (answer(&s->fast, vr, nvr, value))                           \
            return fmi2OK;                                              \
        fast_release(&s->fast);                                         \
        return seen(s, inner_##f(s->inner, vr, nvr, value));            \
    }
VALUES(fmi2GetReal, fmi2Real, "Real", real, fast_get_real)
VALUES(fmi2GetBoolean, fmi2Boolean, "Boolean", boolean, fast_get_boolean)
VALUES(fmi2SetReal, const fmi2Real, "Real", real, fast_set_real)
VALUES(fmi2GetInteger, fmi2Integer, "Integer", integer, NOT_ANSWERED)
VALUES(fmi2SetInteger, const fmi2Integer, "Integer", integer, NOT_ANSWERED)
VALUES(fmi2SetBoolean, const fmi2Boolean, "Boolean", boolean, NOT_ANSWERED)

/* No String variables in these FMUs: answered here, never passed on. */
static fmi2Status no_strings(Shim *s, const char *fn, const fmi2ValueReference vr[], size_t nvr)
{
    if (nvr == 0)
        return fmi2OK;
    if (!vr)
        return refuse(s, fn, "vr is NULL with nvr > 0");
    say(&s->cb, s->name, fmi2Error, "%s: refused: value reference %u%s is not a String variable "
        "(this FMU has none)", fn, vr[0], nvr > 1 ? " (the first given)" : "");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    SHIM(c, "fmi2GetString")
    (void)value;
    return no_strings(s, "fmi2GetString", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    SHIM(c, "fmi2SetString")
    (void)value;
    return no_strings(s, "fmi2SetString", vr, nvr);
}

/* FMU states: the host holds the shim's State handles; each is looked up in its
 * instance's list before pythonfmu sees the state inside it. */
static size_t state_index(const Shim *s, const void *handle)
{
    for (size_t i = 0; i < s->n_states; i++)
        if (s->states[i] == handle)
            return i;
    return (size_t)-1;
}

#define KNOWN_STATE(fn, handle)                                                                   \
    size_t at_ = state_index(s, handle);                                                          \
    if (at_ == (size_t)-1)                                                                        \
        return refuse(s, fn, "FMUstate was not handed out by this instance, or was freed already " \
                      "(FMI 2.0, 2.1.8); it is left alone");                                       \
    State *st = s->states[at_];

/* A new handle for pythonfmu's state, in s's list; NULL (state freed) if out of memory. */
static State *adopt(Shim *s, fmi2FMUstate inner)
{
    State *st = malloc(sizeof *st);
    if (st && s->n_states == s->cap_states) {
        size_t cap = s->cap_states ? 2 * s->cap_states : 8;
        State **grown = realloc(s->states, cap * sizeof *grown);
        if (grown)
            s->states = grown, s->cap_states = cap;
        else
            free(st), st = NULL;
    }
    if (!st) {
        inner_fmi2FreeFMUstate(s->inner, &inner);
        return NULL;
    }
    st->inner = inner;
    s->states[s->n_states++] = st;
    return st;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    const char *fn = "fmi2GetFMUstate";
    SHIM(c, fn)
    NEED(state, fn, "FMUstate is NULL")
    State *old = NULL;
    if (*state) {               /* FMI 2.0: a state of this instance, to be overwritten */
        KNOWN_STATE(fn, *state)
        old = st;
    }
    fmi2FMUstate inner = NULL;
    fmi2Status status = seen(s, inner_fmi2GetFMUstate(s->inner, &inner));
    if (status > fmi2Warning)
        return status;
    if (!inner)
        return refuse(s, fn, "pythonfmu returned no state");
    if (old) {                  /* the same handle, now holding the new state */
        fmi2FMUstate previous = old->inner;
        old->inner = inner;
        inner_fmi2FreeFMUstate(s->inner, &previous);
        return status;
    }
    State *st = adopt(s, inner);
    if (!st)
        return refuse(s, fn, "out of memory");
    *state = st;
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    SHIM(c, "fmi2SetFMUstate")
    NEED(state, "fmi2SetFMUstate", "FMUstate is NULL")
    KNOWN_STATE("fmi2SetFMUstate", state)
    return seen(s, inner_fmi2SetFMUstate(s->inner, st->inner));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    SHIM(c, "fmi2FreeFMUstate")
    NEED(state, "fmi2FreeFMUstate", "FMUstate is NULL")
    if (!*state)                /* FMI 2.0, 2.1.8: a NULL state is ignored */
        return fmi2OK;
    KNOWN_STATE("fmi2FreeFMUstate", *state)
    s->states[at_] = s->states[--s->n_states];
    fmi2Status status = seen(s, inner_fmi2FreeFMUstate(s->inner, &st->inner));
    free(st);
    *state = NULL;              /* FMI 2.0, 2.1.8: "returns a null pointer" */
    return status;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    SHIM(c, "fmi2SerializedFMUstateSize")
    NEED(state && size, "fmi2SerializedFMUstateSize", "FMUstate or size is NULL")
    KNOWN_STATE("fmi2SerializedFMUstateSize", state)
    return seen(s, inner_fmi2SerializedFMUstateSize(s->inner, st->inner, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    SHIM(c, "fmi2SerializeFMUstate")
    NEED(state && (bytes || size == 0), "fmi2SerializeFMUstate", "FMUstate is NULL, or bytes with size > 0")
    KNOWN_STATE("fmi2SerializeFMUstate", state)
    /* pythonfmu copies only what fits and answers fmi2OK: a short buffer would hold a
     * truncated state */
    size_t need = 0;
    fmi2Status status = seen(s, inner_fmi2SerializedFMUstateSize(s->inner, st->inner, &need));
    if (status > fmi2Warning)
        return status;
    if (size < need) {
        say(&s->cb, s->name, fmi2Error, "fmi2SerializeFMUstate: refused: size %lu is smaller than the "
            "state's %lu bytes (fmi2SerializedFMUstateSize)", (unsigned long)size, (unsigned long)need);
        return fmi2Error;
    }
    return seen(s, inner_fmi2SerializeFMUstate(s->inner, st->inner, bytes, size));
}

/* The new state is this instance's (*state on entry is not looked at: FMI 2.0 asks for
 * a new copy). */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    const char *fn = "fmi2DeSerializeFMUstate";
    SHIM(c, fn)
    NEED(state && (bytes || size == 0), fn, "FMUstate is NULL, or bytes with size > 0")
    fmi2FMUstate inner = NULL;
    fmi2Status status = seen(s, inner_fmi2DeSerializeFMUstate(s->inner, bytes, size, &inner));
    if (status > fmi2Warning)
        return status;
    if (!inner)
        return refuse(s, fn, "pythonfmu returned no state");
    State *st = adopt(s, inner);
    if (!st)
        return refuse(s, fn, "out of memory");
    *state = st;
    return status;
}

/* Derivatives: not provided by these FMUs; pythonfmu answers fmi2Error itself. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    SHIM(c, "fmi2GetDirectionalDerivative")
    return seen(s, inner_fmi2GetDirectionalDerivative(s->inner, vUnknown, nUnknown, vKnown, nKnown, dvKnown,
                                                      dvUnknown));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    SHIM(c, "fmi2SetRealInputDerivatives")
    return seen(s, inner_fmi2SetRealInputDerivatives(s->inner, vr, nvr, order, value));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    SHIM(c, "fmi2GetRealOutputDerivatives")
    return seen(s, inner_fmi2GetRealOutputDerivatives(s->inner, vr, nvr, order, value));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    SHIM_FAST(c, "fmi2DoStep")
    if (fast_do_step(&s->fast, t, h))
        return fmi2OK;
    fast_release(&s->fast);
    fast_enter(&s->fast);           /* the slave attaches again after a step it completed */
    fmi2Status status = inner_fmi2DoStep(s->inner, t, h, noSetFMUStatePriorToCurrentPoint);
    fast_leave();
    return seen(s, status);
}

/* Status inquiries: the value pointer is written by pythonfmu, in its C++ (0.7.0's
 * fmi2.cpp, from its own bookkeeping: the slave is not asked), so the fast path stays. */
#define STATUS(f, type)                                                    \
    fmi2Status f(fmi2Component c, const fmi2StatusKind kind, type *value)  \
    {                                                                      \
        SHIM_FAST(c, #f)                                                   \
        NEED(value, #f, "value is NULL")                                   \
        return seen(s, inner_##f(s->inner, kind, value));                  \
    }
STATUS(fmi2GetStatus, fmi2Status)
STATUS(fmi2GetIntegerStatus, fmi2Integer)
STATUS(fmi2GetStringStatus, fmi2String)

/* fmi2LastSuccessfulTime and fmi2Terminated: the slave's time (the fast path's while it
 * runs the steps) and failed state, as the standalone FMUs answer them; pythonfmu's
 * answers (SlaveStatus) where the slave did not ask for a SlaveStatus. */
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    SHIM_FAST(c, "fmi2GetRealStatus")
    NEED(value, "fmi2GetRealStatus", "value is NULL")
    if (kind == fmi2LastSuccessfulTime && s->slave_known) {
        *value = fast_time(&s->fast, s->slave.time);
        return fmi2OK;
    }
    return seen(s, inner_fmi2GetRealStatus(s->inner, kind, value));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    SHIM_FAST(c, "fmi2GetBooleanStatus")
    NEED(value, "fmi2GetBooleanStatus", "value is NULL")
    if (kind == fmi2Terminated && s->slave_known) {
        *value = s->slave.failed ? 1 : 0;   /* no step goes on after a refused one */
        return fmi2OK;
    }
    return seen(s, inner_fmi2GetBooleanStatus(s->inner, kind, value));
}
