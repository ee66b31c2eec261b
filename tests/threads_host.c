/* A host without Python that instantiates FMUs on several threads at once, as a
 * parallel co-simulation master does (tests/test_host_threads.py, issue 23 item 5).
 *
 * usage: threads_host THREADS STEPS BINARY URI GUID [BINARY URI GUID ...]
 * Every FMU's binary is loaded first; then thread k takes FMU k mod n, and all of them
 * call fmi2Instantiate at the same moment (a barrier), initialize, run STEPS steps of
 * 10 ms, terminate and free. Prints "threads=<k> ok" when all succeeded; exit status
 * 1 when a call failed (the thread and call on stderr).
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void *step_finished;
    void *env;
} callbacks_t;

typedef struct {
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int);
    int (*setup)(void *, int, double, double, int, double);
    int (*enter)(void *);
    int (*exit_init)(void *);
    int (*do_step)(void *, double, double, int);
    int (*terminate)(void *);
    void (*free_instance)(void *);
    const char *uri, *guid;
} Fmu;

typedef struct {
    const Fmu *fmu;
    int index, steps, failed;
} Job;

static pthread_barrier_t start_line;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    (void)env, (void)category;
    if (status >= 3)        /* the message as text, never as a format */
        fprintf(stderr, "[%s %d] %s\n", name, status, message);
}

static void *run(void *arg)
{
    Job *job = arg;
    const Fmu *f = job->fmu;
    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    char name[32];
    snprintf(name, sizeof name, "thread%d", job->index);
    pthread_barrier_wait(&start_line);
    void *c = f->instantiate(name, 1, f->guid, f->uri, &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "threads_host: %s: fmi2Instantiate returned NULL\n", name);
        job->failed = 1;
        return NULL;
    }
    if (f->setup(c, 0, 0.0, 0.0, 0, 0.0) || f->enter(c) || f->exit_init(c)) {
        fprintf(stderr, "threads_host: %s: initialization failed\n", name);
        job->failed = 1;
    }
    for (int k = 0; k < job->steps && !job->failed; k++)
        if (f->do_step(c, k * 0.01, 0.01, 1)) {
            fprintf(stderr, "threads_host: %s: fmi2DoStep at step %d failed\n", name, k);
            job->failed = 1;
        }
    if (!job->failed && f->terminate(c)) {
        fprintf(stderr, "threads_host: %s: fmi2Terminate failed\n", name);
        job->failed = 1;
    }
    f->free_instance(c);
    return NULL;
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "threads_host: %s missing\n", name);
        exit(1);
    }
    return p;
}

int main(int argc, char **argv)
{
    if (argc < 6 || (argc - 3) % 3 != 0) {
        fprintf(stderr, "usage: %s THREADS STEPS BINARY URI GUID [BINARY URI GUID ...]\n", argv[0]);
        return 2;
    }
    int threads = atoi(argv[1]), steps = atoi(argv[2]), n = (argc - 3) / 3;
    if (threads < 1 || threads > 64 || steps < 0) {
        fprintf(stderr, "threads_host: THREADS must be 1..64, STEPS >= 0\n");
        return 2;
    }
    Fmu fmus[16];
    if (n > 16)
        n = 16;
    for (int i = 0; i < n; i++) {
        void *lib = dlopen(argv[3 + 3 * i], RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            fprintf(stderr, "threads_host: dlopen: %s\n", dlerror());
            return 1;
        }
        fmus[i] = (Fmu){sym(lib, "fmi2Instantiate"), sym(lib, "fmi2SetupExperiment"),
                        sym(lib, "fmi2EnterInitializationMode"), sym(lib, "fmi2ExitInitializationMode"),
                        sym(lib, "fmi2DoStep"), sym(lib, "fmi2Terminate"), sym(lib, "fmi2FreeInstance"),
                        argv[4 + 3 * i], argv[5 + 3 * i]};
    }
    pthread_t tid[64];
    Job jobs[64];
    pthread_barrier_init(&start_line, NULL, (unsigned)threads);
    for (int k = 0; k < threads; k++) {
        jobs[k] = (Job){&fmus[k % n], k, steps, 0};
        if (pthread_create(&tid[k], NULL, run, &jobs[k]) != 0) {
            fprintf(stderr, "threads_host: pthread_create failed\n");
            return 1;
        }
    }
    int failed = 0;
    for (int k = 0; k < threads; k++) {
        pthread_join(tid[k], NULL);
        failed |= jobs[k].failed;
    }
    pthread_barrier_destroy(&start_line);
    if (failed)
        return 1;
    printf("threads=%d ok\n", threads);
    return 0;
}
