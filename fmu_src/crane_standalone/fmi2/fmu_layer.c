/* The generic FMI 2.0 co-simulation layer of the standalone FMUs (no Python).
 *
 * Every fmi2 entry point: argument checks, the life cycle of the pythonfmu flavour's
 * TableSlave (crane_fmi/slave_base.py) and the checks of its C shim
 * (crane_fmi/shim_src/fmi2_shim.c), with the same messages, and the standard's
 * statuses where pythonfmu cannot give them:
 *  - what the Python slave reports with report_error (bad parameters, misuse) answers
 *    fmi2Error and puts the instance in its error state (`failed`): steps are refused
 *    until fmi2Reset or fmi2SetFMUstate; getting values stays possible;
 *  - what the shim refuses (NULL arrays, unknown value references, String calls, FMU
 *    states this instance did not hand out, a short buffer) answers fmi2Error and
 *    changes nothing;
 *  - a step the model cannot do answers fmi2Discard with fmi2Terminated true;
 *  - fmi2Fatal is never answered.
 * The model is reached only through its FmuModel hooks (fmu_model.h). No mutable
 * globals but the locked set of live instances (fmu_registry.c): everything else lives
 * in the instance. fmu_layer_config.h is written by the
 * builder (crane_standalone.config_header.layer_header) from the Python slave's
 * constants.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_layer_config.h"
#include "fmu_model.h"
#include "fmu_registry.h"
#include "fmu_state.h"
#include "fmu_text.h"

/* Tag of a live instance; cleared when it is freed, so that a stale pointer is refused
 * in most cases (a pointer this library never handed out is read, not trusted). */
#define TAG_LIVE 0x464e5243u
#define TAG_FREED 0x44454146u

/* An FMU state as the host holds it: the serialized record itself (as in the Python
 * flavour), so that serializing is a copy and every restore goes through the parser. */
typedef struct StateNode {
    struct StateNode *next;
    unsigned char *bytes;
    size_t size;
} StateNode;

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                         "logAll"};
#define N_CATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

typedef struct {
    uint32_t tag;
    const FmuModel *model;
    fmi2CallbackFunctions cb;
    char *name;
    unsigned categories;            /* enabled log categories (bits of CATEGORIES) */
    /* the Python slave's flags */
    int initialized, terminated, failed;
    int in_initialization;          /* between enter and exit initialization */
    TextBuf first_error;
    double time;
    double *values;                 /* by value reference */
    double *model_parameters;       /* the parameters the model block was built from */
    int have_model_parameters;
    unsigned char *warned;          /* inputs warned about saturation */
    void *block;                    /* the model's own */
    int block_created, block_used;  /* create succeeded; initialize was called on it */
    StateNode *states;              /* handed out, not yet freed */
    TextBuf why;                    /* a failing hook's reason (fmu_why) */
} Instance;

/* ---- logging --------------------------------------------------------------------- */

static const char *category_of(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return CATEGORIES[0];
    case fmi2Discard: return CATEGORIES[1];
    case fmi2Error: return CATEGORIES[2];
    case fmi2Fatal: return CATEGORIES[3];
    default: return CATEGORIES[4];  /* pythonfmu: logStatusOk is no category of the FMU: logAll */
    }
}

static int category_enabled(unsigned categories, fmi2Status status)
{
    const char *cat = category_of(status);
    if (status >= fmi2Error || (categories & (1u << 4)))
        return 1;                   /* errors always: the host learns why a call failed */
    for (unsigned i = 0; i < N_CATEGORIES; i++)
        if (CATEGORIES[i] == cat)
            return (categories >> i) & 1u;
    return 0;
}

/* Any message reaches the logger escaped: never a printf format of its own. */
static void emit(const fmi2CallbackFunctions *cb, const char *name, unsigned categories, fmi2Status status,
                 const char *message)
{
    if (!cb || !cb->logger || !category_enabled(categories, status))
        return;
    TextBuf out = {0};
    text_escape_for_log(&out, message);
    cb->logger(cb->componentEnvironment, name ? name : "", status, category_of(status), text_str(&out));
    text_free(&out);
}

/* A message in the shim's form ("fmi2X: ..."), before or outside an instance. */
static void say(const fmi2CallbackFunctions *cb, const char *name, unsigned categories, fmi2Status status,
                const char *format, ...)
{
    TextBuf msg = {0};
    va_list ap;
    va_start(ap, format);
    text_vprintf(&msg, format, ap);
    va_end(ap);
    emit(cb, name, categories, status, text_str(&msg));
    text_free(&msg);
}

/* A message in the Python slave's form ("<instance name>: ..."). */
static void log_named(Instance *s, fmi2Status status, const char *message)
{
    TextBuf msg = {0};
    text_put(&msg, s->name);
    text_put(&msg, ": ");
    text_put(&msg, message);
    emit(&s->cb, s->name, s->categories, status, text_str(&msg));
    text_free(&msg);
}

/* The Python slave's report_error: logged, and the instance is in its error state. */
static fmi2Status report_error(Instance *s, const char *message)
{
    if (!s->failed) {
        text_clear(&s->first_error);
        text_put(&s->first_error, message);
    }
    s->failed = 1;
    log_named(s, fmi2Error, message);
    return fmi2Error;
}

static fmi2Status report_errorf(Instance *s, const char *format, ...)
{
    TextBuf msg = {0};
    va_list ap;
    va_start(ap, format);
    text_vprintf(&msg, format, ap);
    va_end(ap);
    report_error(s, text_str(&msg));
    text_free(&msg);
    return fmi2Error;
}

/* The shim's refusal: logged, nothing changes. */
static fmi2Status refuse(Instance *s, const char *fn, const char *why)
{
    say(&s->cb, s->name, s->categories, fmi2Error, "%s: refused: %s", fn, why);
    return fmi2Error;
}

void fmu_why(FmuContext *ctx, const char *format, ...)
{
    Instance *s = ctx->layer;
    va_list ap;
    text_clear(&s->why);
    va_start(ap, format);
    text_vprintf(&s->why, format, ap);
    va_end(ap);
}

void fmu_log(FmuContext *ctx, FmuLogLevel level, const char *format, ...)
{
    Instance *s = ctx->layer;
    TextBuf msg = {0};
    va_list ap;
    va_start(ap, format);
    text_vprintf(&msg, format, ap);
    va_end(ap);
    log_named(s, (fmi2Status)level, text_str(&msg));
    text_free(&msg);
}

/* The reason of the last failing hook, or a stand-in if it gave none. */
static const char *why_of(Instance *s) { return s->why.len ? text_str(&s->why) : "RuntimeError: (no reason given)"; }

/* ---- instance checks ------------------------------------------------------------- */

/* A usable instance, or refused: without an instance there is no logger to say it. */
static int usable(const Instance *s, const char *fn)
{
    if (!s) {
        fprintf(stderr, "%s: refused: the instance (fmi2Component) is NULL\n", fn);
        return 0;
    }
    if (!registry_has(s) || s->tag != TAG_LIVE || s->model != &fmu_model) {
        fprintf(stderr, "%s: refused: instance %p was not created by this FMU or was freed already; it is left "
                        "alone\n", fn, (const void *)s);
        return 0;
    }
    return 1;
}

#define INSTANCE(c, fn)              \
    Instance *s = (Instance *)(c);   \
    if (!usable(s, fn))              \
        return fmi2Error;
#define NEED(ok, fn, why)            \
    if (!(ok))                       \
        return refuse(s, fn, why);

static FmuContext context(Instance *s, double *values, double time)
{
    FmuContext ctx = {values, time, s->name, s};
    text_clear(&s->why);
    return ctx;
}

static const FmuVariable *var(const Instance *s, size_t vr) { return &s->model->variables[vr]; }

/* ---- the model block ------------------------------------------------------------- */

static void block_release(Instance *s, void *block, int created)
{
    if (block && created && s->model->free)
        s->model->free(block);
    free(block);
}

/* A zeroed, created block, or NULL with why (out of memory or the create hook). */
static void *block_new(Instance *s, FmuContext *ctx)
{
    void *block = calloc(1, s->model->instance_size ? s->model->instance_size : 1);
    if (!block) {
        fmu_why(ctx, "MemoryError: out of memory");
        return NULL;
    }
    if (s->model->create && s->model->create(block, ctx) != FMU_OK) {
        block_release(s, block, 1);
        return NULL;
    }
    return block;
}

/* Replace the instance's block by a fresh one; 0 (why set) if that failed. */
static int block_renew(Instance *s, FmuContext *ctx)
{
    block_release(s, s->block, s->block_created);
    s->have_model_parameters = 0;
    s->block_used = 0;
    s->block = block_new(s, ctx);
    s->block_created = s->block != NULL;
    return s->block != NULL;
}

/* A created block that no initialize has seen (the one of fmi2Instantiate, unless used). */
static int block_fresh(Instance *s, FmuContext *ctx)
{
    if (s->block && s->block_created && !s->block_used)
        return 1;
    return block_renew(s, ctx);
}

/* ---- parameters ------------------------------------------------------------------ */

static int in_range(const FmuVariable *v, double x) { return !(x < v->min) && !(x > v->max); }

/* "; "-joined problems of the parameters in values (the Python slave's wording); 0 if none. */
static int parameter_problems(const Instance *s, const double *values, TextBuf *out)
{
    int found = 0;
    char r[FMU_NUMBER_TEXT];
    for (size_t i = 0; i < s->model->n_variables; i++) {
        const FmuVariable *v = var(s, i);
        if (v->causality != FMU_PARAMETER)
            continue;
        if (isfinite(values[i]) && in_range(v, values[i]))
            continue;
        text_put(out, found++ ? "; " : "");
        if (!isfinite(values[i]))
            text_printf(out, "%s is not finite", v->name);
        else
            text_printf(out, "%s=%s outside [%s, %s]", v->name, fmu_repr(values[i], r), v->min_text, v->max_text);
    }
    return found;
}

static void copy_parameters(const Instance *s, const double *values, double *into)
{
    for (size_t i = 0; i < s->model->n_variables; i++)
        into[i] = var(s, i)->causality == FMU_PARAMETER ? values[i] : 0.0;
}

static int same_parameters(const Instance *s, const double *values)
{
    for (size_t i = 0; i < s->model->n_variables; i++)
        if (var(s, i)->causality == FMU_PARAMETER && !(values[i] == s->model_parameters[i]))
            return 0;
    return 1;
}

/* ---- life cycle ------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static void start_values(Instance *s)
{
    for (size_t i = 0; i < s->model->n_variables; i++)
        s->values[i] = var(s, i)->start;
}

static void instance_free(Instance *s)
{
    if (!s)
        return;
    block_release(s, s->block, s->block_created);
    for (StateNode *n = s->states, *next; n; n = next) {
        next = n->next;
        free(n->bytes);
        free(n);
    }
    text_free(&s->first_error);
    text_free(&s->why);
    free(s->name);
    free(s->values);
    free(s->model_parameters);
    free(s->warned);
    s->tag = TAG_FREED;
    free(s);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *fn = "fmi2Instantiate";
    const unsigned categories = loggingOn ? ALL_CATEGORIES : 0u;
    (void)visible;
    if (!functions)                 /* no logger to say why */
        return NULL;
    if (!instanceName || !fmuResourceLocation) {
        say(functions, instanceName, categories, fmi2Error, "%s: instanceName or fmuResourceLocation is NULL", fn);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, fmu_model.guid) != 0) {
        say(functions, instanceName, categories, fmi2Error, "%s: GUID %.100s does not match this FMU's %s", fn,
            fmuGUID ? fmuGUID : "(NULL)", fmu_model.guid);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        say(functions, instanceName, categories, fmi2Error,
            "%s: fmuType %d: this FMU is for co-simulation only (%d)", fn, (int)fmuType, (int)fmi2CoSimulation);
        return NULL;
    }
    size_t n = fmu_model.n_variables ? fmu_model.n_variables : 1;
    Instance *s = calloc(1, sizeof *s);
    if (s) {
        s->model = &fmu_model;
        s->cb = *functions;
        s->categories = categories;
        s->name = malloc(strlen(instanceName) + 1);
        s->values = calloc(n, sizeof *s->values);
        s->model_parameters = calloc(n, sizeof *s->model_parameters);
        s->warned = calloc(n, 1);
    }
    if (!s || !s->name || !s->values || !s->model_parameters || !s->warned) {
        say(functions, instanceName, categories, fmi2Error, "%s: out of memory", fn);
        instance_free(s);
        return NULL;
    }
    strcpy(s->name, instanceName);
    start_values(s);
    FmuContext ctx = context(s, s->values, s->time);
    if (!block_renew(s, &ctx)) {
        say(functions, instanceName, categories, fmi2Error, "%s: %s", fn, why_of(s));
        instance_free(s);
        return NULL;
    }
    if (!registry_add(s)) {
        say(functions, instanceName, categories, fmi2Error, "%s: out of memory", fn);
        instance_free(s);
        return NULL;
    }
    s->tag = TAG_LIVE;
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *s = (Instance *)c;
    if (!s || !usable(s, "fmi2FreeInstance"))
        return;
    registry_remove(s);
    instance_free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    const char *fn = "fmi2SetDebugLogging";
    INSTANCE(c, fn)
    NEED(nCategories == 0 || categories, fn, "categories is NULL with nCategories > 0")
    unsigned bits = 0;
    for (size_t i = 0; i < nCategories; i++) {
        NEED(categories[i], fn, "a category is NULL")
        unsigned k = 0;
        while (k < N_CATEGORIES && strcmp(categories[i], CATEGORIES[k]) != 0)
            k++;
        if (k == N_CATEGORIES) {
            say(&s->cb, s->name, s->categories, fmi2Error, "%s: refused: %.100s is not a log category of this FMU "
                "(modelDescription.xml)", fn, categories[i]);
            return fmi2Error;
        }
        bits |= 1u << k;
    }
    if (nCategories == 0)
        bits = ALL_CATEGORIES;
    s->categories = loggingOn ? (s->categories | bits) : (s->categories & ~bits);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c, "fmi2SetupExperiment")
    char r[FMU_NUMBER_TEXT];
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (s->terminated)
        return report_error(s, "fmi2SetupExperiment after fmi2Terminate refused");
    if (s->initialized)
        return report_error(s, "fmi2SetupExperiment after initialization refused");
    if (!isfinite(startTime))
        return report_errorf(s, "start time %s is not finite", fmu_repr(startTime, r));
    s->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c, "fmi2EnterInitializationMode")
    if (s->terminated)
        return report_error(s, "fmi2EnterInitializationMode after fmi2Terminate refused");
    if (s->initialized)
        return report_error(s, "fmi2EnterInitializationMode after initialization refused");
    if (s->failed)
        return fmi2OK;
    s->in_initialization = 1;
    if (s->model->enter_initialization) {
        FmuContext ctx = context(s, s->values, s->time);
        if (s->model->enter_initialization(s->block, &ctx) != FMU_OK)
            return report_errorf(s, "enter initialization failed: %s", why_of(s));
    }
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c, "fmi2ExitInitializationMode")
    s->in_initialization = 0;
    if (s->model->check_parameters && !(s->failed || s->initialized || s->terminated)) {
        FmuContext ctx = context(s, s->values, s->time);
        if (s->model->check_parameters(s->block, &ctx) != FMU_OK)
            return report_error(s, why_of(s));
    }
    if (s->terminated)
        return report_error(s, "fmi2ExitInitializationMode after fmi2Terminate refused");
    if (s->initialized)
        return report_error(s, "fmi2ExitInitializationMode called twice");
    TextBuf problems = {0};
    if (parameter_problems(s, s->values, &problems)) {
        report_errorf(s, "invalid parameters: %s", text_str(&problems));
        text_free(&problems);
        return fmi2Error;
    }
    text_free(&problems);
    FmuContext ctx = context(s, s->values, s->time);
    if (!block_fresh(s, &ctx))
        return report_errorf(s, "initialization failed: %s", why_of(s));
    s->block_used = 1;
    if (s->model->initialize(s->block, &ctx) != FMU_OK)
        return report_errorf(s, "initialization failed: %s", why_of(s));
    copy_parameters(s, s->values, s->model_parameters);
    s->have_model_parameters = 1;
    s->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c, "fmi2Terminate")
    s->terminated = 1;
    if (s->model->terminate) {
        FmuContext ctx = context(s, s->values, s->time);
        s->model->terminate(s->block, &ctx);
    }
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c, "fmi2Reset")
    FmuContext ctx = context(s, s->values, 0.0);
    s->initialized = s->terminated = s->failed = s->in_initialization = 0;
    text_clear(&s->first_error);
    s->time = 0.0;
    start_values(s);
    memset(s->warned, 0, s->model->n_variables);
    int ok;
    if (s->model->reset && s->block && s->block_created) {
        ok = s->model->reset(s->block, &ctx) == FMU_OK;
        s->have_model_parameters = 0;
        s->block_used = 0;
    } else {
        ok = block_renew(s, &ctx);
    }
    if (!ok)
        return report_errorf(s, "reset failed: %s", why_of(s));
    return fmi2OK;
}

/* ---- values ---------------------------------------------------------------------- */

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

/* The shim's check: every reference one of this FMU's of that type. */
static int unknown_reference(Instance *s, const char *fn, FmuType type, const fmi2ValueReference vr[], size_t nvr)
{
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= s->model->n_variables || var(s, vr[i])->type != type) {
            say(&s->cb, s->name, s->categories, fmi2Error, "%s: refused: value reference %u (vr[%lu]) is not a %s "
                "variable of this FMU (modelDescription.xml)", fn, (unsigned)vr[i], (unsigned long)i,
                TYPE_NAMES[type]);
            return 1;
        }
    return 0;
}

/* Before a get: the model's outputs in initialization mode. fmi2OK or fmi2Error. */
static fmi2Status before_get(Instance *s)
{
    if (!s->in_initialization || !s->model->outputs_in_initialization || s->failed || s->initialized ||
        s->terminated)
        return fmi2OK;
    FmuContext ctx = context(s, s->values, s->time);
    if (s->model->outputs_in_initialization(s->block, &ctx) != FMU_OK)
        return report_errorf(s, "start outputs failed: %s", why_of(s));
    return fmi2OK;
}

#define GET(f, ctype, type, convert)                                                      \
    fmi2Status f(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) \
    {                                                                                     \
        INSTANCE(c, #f)                                                                   \
        NEED(nvr == 0 || (vr && value), #f, "vr or value is NULL with nvr > 0")           \
        if (unknown_reference(s, #f, type, vr, nvr))                                      \
            return fmi2Error;                                                             \
        fmi2Status status = before_get(s);                                                \
        for (size_t i = 0; i < nvr; i++)                                                  \
            value[i] = convert(s->values[vr[i]]);                                         \
        return status;                                                                    \
    }

static fmi2Real as_real(double x) { return x; }
/* Python's int() where finite (the values are whole numbers), 0 otherwise */
static fmi2Integer as_integer(double x)
{
    if (!isfinite(x))
        return 0;
    return x >= 2147483647.0 ? 2147483647 : x <= -2147483648.0 ? (fmi2Integer)(-2147483647 - 1) : (fmi2Integer)x;
}
static fmi2Boolean as_boolean(double x) { return x != 0.0 ? fmi2True : fmi2False; }

GET(fmi2GetReal, fmi2Real, FMU_REAL, as_real)
GET(fmi2GetInteger, fmi2Integer, FMU_INTEGER, as_integer)
GET(fmi2GetBoolean, fmi2Boolean, FMU_BOOLEAN, as_boolean)

/* "[a, b, ...]" of the first ten references (Python's list repr). */
static void put_reference_list(TextBuf *t, const fmi2ValueReference *vr, const unsigned char *pick, size_t nvr)
{
    size_t shown = 0;
    text_put(t, "[");
    for (size_t i = 0; i < nvr && shown < 10; i++)
        if (pick[i])
            text_printf(t, "%s%u", shown++ ? ", " : "", (unsigned)vr[i]);
    text_put(t, "]");
}

static void put_name_list(TextBuf *t, const Instance *s, const fmi2ValueReference *vr, const unsigned char *pick,
                          size_t nvr)
{
    size_t shown = 0;
    text_put(t, "[");
    for (size_t i = 0; i < nvr; i++)
        if (pick[i]) {
            text_put(t, shown++ ? ", " : "");
            text_quoted(t, var(s, vr[i])->name);
        }
    text_put(t, "]");
}

/* The Python slave's _store / _store_checked on values already of its type. */
static fmi2Status store(Instance *s, const char *what, FmuType type, const fmi2ValueReference vr[], size_t nvr,
                        const double x[])
{
    if (s->terminated)
        return report_errorf(s, "%s after fmi2Terminate refused", what);
    unsigned char *pick = calloc(nvr ? nvr : 1, 1);
    if (!pick)
        return report_errorf(s, "%s failed: MemoryError: out of memory", what);
    TextBuf msg = {0};
    char r[FMU_NUMBER_TEXT];
    fmi2Status status = fmi2OK;
    int any = 0, fixed = 0;
    for (size_t i = 0; i < nvr; i++)
        any |= pick[i] = var(s, vr[i])->causality == FMU_OUTPUT;
    if (any) {
        text_printf(&msg, "%s with invalid value references ", what);
        put_reference_list(&msg, vr, pick, nvr);
        text_printf(&msg, ": not %s variables of this FMU that one can set (0 .. %lu)", TYPE_NAMES[type],
                    (unsigned long)s->model->n_variables - 1);
        status = report_error(s, text_str(&msg));
        goto done;
    }
    for (size_t i = 0; i < nvr; i++)
        fixed |= pick[i] = var(s, vr[i])->causality == FMU_PARAMETER && var(s, vr[i])->variability == FMU_FIXED;
    if (fixed && s->initialized) {
        text_put(&msg, "fixed parameters ");
        put_name_list(&msg, s, vr, pick, nvr);
        text_put(&msg, " cannot change after initialization; kept their values");
        status = report_error(s, text_str(&msg));
        goto done;
    }
    any = 0;
    for (size_t i = 0; i < nvr; i++)
        any |= pick[i] = !isfinite(x[i]);
    if (any) {
        text_put(&msg, "non-finite value for ");
        put_name_list(&msg, s, vr, pick, nvr);
        text_put(&msg, "; kept previous values");
        status = report_error(s, text_str(&msg));
    }
    for (size_t i = 0; i < nvr; i++) {
        const FmuVariable *v = var(s, vr[i]);
        if (pick[i] || in_range(v, x[i]))
            continue;
        text_clear(&msg);
        if (v->causality == FMU_PARAMETER) {
            if (s->initialized) {
                text_printf(&msg, "parameter %s=%s outside [%s, %s]", v->name, fmu_repr(x[i], r), v->min_text,
                            v->max_text);
                status = report_error(s, text_str(&msg));
            }
        } else if (!s->warned[vr[i]]) {
            s->warned[vr[i]] = 1;
            text_printf(&msg, "input %s=%s outside [%s, %s], saturated", v->name, fmu_repr(x[i], r), v->min_text,
                        v->max_text);
            log_named(s, fmi2Warning, text_str(&msg));
            if (status < fmi2Warning)
                status = fmi2Warning;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        if (pick[i])
            continue;
        const FmuVariable *v = var(s, vr[i]);
        double y = x[i];
        if (v->causality == FMU_INPUT)          /* np.clip: minimum(maximum(x, lo), hi) */
            y = y < v->min ? v->min : y > v->max ? v->max : y;
        s->values[vr[i]] = y;
    }
done:
    text_free(&msg);
    free(pick);
    return status;
}

#define SET(f, ctype, type, what, convert)                                                      \
    fmi2Status f(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) \
    {                                                                                           \
        INSTANCE(c, #f)                                                                         \
        NEED(nvr == 0 || (vr && value), #f, "vr or value is NULL with nvr > 0")                 \
        if (unknown_reference(s, #f, type, vr, nvr))                                            \
            return fmi2Error;                                                                   \
        double small[16], *x = nvr <= 16 ? small : malloc(nvr * sizeof *x);                     \
        if (!x)                                                                                 \
            return report_errorf(s, "%s failed: MemoryError: out of memory", what);             \
        for (size_t i = 0; i < nvr; i++)                                                        \
            x[i] = convert(value[i]);                                                           \
        fmi2Status status = store(s, what, type, vr, nvr, x);                                   \
        if (x != small)                                                                         \
            free(x);                                                                            \
        return status;                                                                          \
    }

static double from_real(fmi2Real v) { return v; }
static double from_integer(fmi2Integer v) { return (double)v; }
static double from_boolean(fmi2Boolean v) { return v ? 1.0 : 0.0; }

SET(fmi2SetReal, fmi2Real, FMU_REAL, "set_real", from_real)
SET(fmi2SetInteger, fmi2Integer, FMU_INTEGER, "set_integer", from_integer)
SET(fmi2SetBoolean, fmi2Boolean, FMU_BOOLEAN, "set_boolean", from_boolean)

/* No String variables: answered as the shim answers. */
static fmi2Status no_strings(Instance *s, const char *fn, const fmi2ValueReference vr[], size_t nvr)
{
    if (nvr == 0)
        return fmi2OK;
    NEED(vr, fn, "vr is NULL with nvr > 0")
    say(&s->cb, s->name, s->categories, fmi2Error, "%s: refused: value reference %u%s is not a String variable "
        "(this FMU has none)", fn, (unsigned)vr[0], nvr > 1 ? " (the first given)" : "");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    INSTANCE(c, "fmi2GetString")
    (void)value;
    return no_strings(s, "fmi2GetString", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    INSTANCE(c, "fmi2SetString")
    (void)value;
    return no_strings(s, "fmi2SetString", vr, nvr);
}

/* ---- stepping -------------------------------------------------------------------- */

static int outputs_finite(const Instance *s)
{
    for (size_t i = 0; i < s->model->n_variables; i++)
        if (var(s, i)->causality == FMU_OUTPUT && !isfinite(s->values[i]))
            return 0;
    return 1;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(c, "fmi2DoStep")
    char rt[FMU_NUMBER_TEXT], rh[FMU_NUMBER_TEXT], rl[FMU_NUMBER_TEXT];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s->failed) {
        TextBuf msg = {0};
        text_printf(&msg, "do_step at t=%s refused: the instance is in the error state since: ", fmu_repr(t, rt));
        text_put(&msg, text_str(&s->first_error));
        log_named(s, fmi2Error, text_str(&msg));
        text_free(&msg);
        return fmi2Error;
    }
    if (s->terminated)
        return report_error(s, "fmi2DoStep after fmi2Terminate refused");
    if (!s->initialized)
        return report_error(s, "do_step called before exit_initialization_mode");
    if (!(h > 0.0 && isfinite(h)))
        return report_errorf(s, "communication step size %s is not a positive finite number", fmu_repr(h, rh));
    if (!(fabs(t - s->time) <= FMU_STEP_TIME_TOLERANCE * (fabs(s->time) > 1.0 ? fabs(s->time) : 1.0)))
        return report_errorf(s, "do_step at t=%s refused: the last step ended at t=%s (steps must follow each "
                             "other; restore a state to go back)", fmu_repr(t, rt), fmu_repr(s->time, rl));
    FmuContext ctx = context(s, s->values, s->time);
    FmuResult result = s->model->do_step(s->block, &ctx, t, h);
    if (result != FMU_OK) {
        report_errorf(s, "step at t=%s (h=%s) failed: %s", fmu_repr(t, rt), fmu_repr(h, rh), why_of(s));
        return result == FMU_DISCARD ? fmi2Discard : fmi2Error;
    }
    if (!(s->model->outputs_finite ? s->model->outputs_finite(s->block, &ctx) : outputs_finite(s))) {
        TextBuf msg = {0};
        size_t shown = 0;
        text_printf(&msg, "step at t=%s produced non-finite values: [", fmu_repr(t, rt));
        for (size_t i = 0; i < s->model->n_variables; i++)
            if (!isfinite(s->values[i])) {
                text_put(&msg, shown++ ? ", " : "");
                text_quoted(&msg, var(s, i)->name);
            }
        text_put(&msg, "]");
        report_error(s, text_str(&msg));
        text_free(&msg);
        return fmi2Discard;
    }
    s->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c, "fmi2CancelStep")
    return refuse(s, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending (canRunAsynchronuously is false)");
}

/* ---- status inquiries ------------------------------------------------------------ */

static fmi2Status not_available(Instance *s, const char *fn, const char *why)
{
    say(&s->cb, s->name, s->categories, fmi2Discard, "%s: %s", fn, why);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s_kind, fmi2Status *value)
{
    INSTANCE(c, "fmi2GetStatus")
    NEED(value, "fmi2GetStatus", "value is NULL")
    (void)s_kind;
    return not_available(s, "fmi2GetStatus", "no status of this kind: fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    INSTANCE(c, "fmi2GetRealStatus")
    NEED(value, "fmi2GetRealStatus", "value is NULL")
    if (kind != fmi2LastSuccessfulTime)
        return not_available(s, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is a Real status");
    *value = s->time;               /* where the last completed step ended (or the start time) */
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value)
{
    INSTANCE(c, "fmi2GetIntegerStatus")
    NEED(value, "fmi2GetIntegerStatus", "value is NULL")
    (void)kind;
    return not_available(s, "fmi2GetIntegerStatus", "there is no Integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    INSTANCE(c, "fmi2GetBooleanStatus")
    NEED(value, "fmi2GetBooleanStatus", "value is NULL")
    if (kind != fmi2Terminated)
        return not_available(s, "fmi2GetBooleanStatus", "only fmi2Terminated is a Boolean status");
    *value = s->failed ? fmi2True : fmi2False;  /* no step goes on after a refused one */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value)
{
    INSTANCE(c, "fmi2GetStringStatus")
    NEED(value, "fmi2GetStringStatus", "value is NULL")
    (void)kind;
    return not_available(s, "fmi2GetStringStatus", "no status of this kind: fmi2DoStep never returns fmi2Pending");
}

/* ---- derivatives: not provided ----------------------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    INSTANCE(c, "fmi2GetDirectionalDerivative")
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return refuse(s, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative is false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(c, "fmi2SetRealInputDerivatives")
    (void)vr, (void)nvr, (void)order, (void)value;
    return refuse(s, "fmi2SetRealInputDerivatives", "not accepted (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    INSTANCE(c, "fmi2GetRealOutputDerivatives")
    (void)vr, (void)nvr, (void)order, (void)value;
    return refuse(s, "fmi2GetRealOutputDerivatives", "not provided (maxOutputDerivativeOrder is 0)");
}

/* ---- FMU states ------------------------------------------------------------------ */

static StateNode **find_state(Instance *s, const void *handle)
{
    for (StateNode **p = &s->states; *p; p = &(*p)->next)
        if (*p == handle)
            return p;
    return NULL;
}

#define KNOWN_STATE(fn, handle)                                                                       \
    StateNode **at_ = find_state(s, handle);                                                          \
    if (!at_)                                                                                         \
        return refuse(s, fn, "FMUstate was not handed out by this instance, or was freed already (FMI " \
                      "2.0, 2.1.8); it is left alone");                                               \
    StateNode *node = *at_;

static StateNode *adopt(Instance *s, unsigned char *bytes, size_t size)
{
    StateNode *node = malloc(sizeof *node);
    if (!node) {
        free(bytes);
        return NULL;
    }
    node->bytes = bytes;
    node->size = size;
    node->next = s->states;
    s->states = node;
    return node;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    const char *fn = "fmi2GetFMUstate";
    INSTANCE(c, fn)
    NEED(state, fn, "FMUstate is NULL")
    StateNode *old = NULL;
    if (*state) {                   /* FMI 2.0: a state of this instance, to be overwritten */
        KNOWN_STATE(fn, *state)
        old = node;
    }
    size_t n_model = s->initialized && s->model->state_size ? s->model->state_size(s->block) : 0, size = 0;
    double *model = malloc((n_model ? n_model : 1) * sizeof *model);
    unsigned flags = (s->initialized ? STATE_INITIALIZED : 0u) | (s->failed ? STATE_FAILED : 0u) |
                     (s->terminated ? STATE_TERMINATED : 0u);
    unsigned char *bytes = NULL;
    if (model) {
        if (n_model)
            s->model->get_state(s->block, model);
        bytes = state_encode(s->model->state_identity, s->time, flags, s->values, s->model->n_variables, model,
                             n_model, &size);
        free(model);
    }
    if (!bytes)
        return report_error(s, "get FMU state failed: MemoryError: out of memory");
    if (old) {
        free(old->bytes);
        old->bytes = bytes;
        old->size = size;
        return fmi2OK;
    }
    StateNode *node = adopt(s, bytes, size);
    if (!node)
        return report_error(s, "get FMU state failed: MemoryError: out of memory");
    *state = node;
    return fmi2OK;
}

/* The Python slave's _restore: 1, or 0 with why (nothing changed). */
static int restore(Instance *s, const ParsedState *p, TextBuf *why)
{
    size_t n = s->model->n_variables;
    const double *values = p->numbers, *model = p->numbers + n;
    if (p->flags & STATE_FAILED) {
        text_put(why, "the state was taken after an error");
        return 0;
    }
    size_t bad = 0;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(values[i]) && bad++ < 10) {
            text_put(why, bad == 1 ? "non-finite values for [" : ", ");
            text_quoted(why, var(s, i)->name);
        }
    if (bad) {
        text_put(why, "]");
        return 0;
    }
    TextBuf problems = {0};
    if (parameter_problems(s, values, &problems)) {
        text_printf(why, "invalid parameters: %s", text_str(&problems));
        text_free(&problems);
        return 0;
    }
    text_free(&problems);
    int initialized = (p->flags & STATE_INITIALIZED) != 0;
    if (initialized) {
        /* the model simulates with the state's parameters, not the ones it was built with */
        double *scratch = malloc(n * sizeof *scratch);
        if (!scratch) {
            text_put(why, "MemoryError: out of memory");
            return 0;
        }
        memcpy(scratch, values, n * sizeof *scratch);
        FmuContext ctx = context(s, scratch, p->time);
        int rebuild = !s->have_model_parameters || !same_parameters(s, values);
        void *block = rebuild ? block_new(s, &ctx) : s->block;
        int ok = block && (!rebuild || s->model->initialize(block, &ctx) == FMU_OK);
        if (ok) {
            memcpy(scratch, values, n * sizeof *scratch);   /* initialize may write outputs */
            ok = s->model->set_state(block, &ctx, model, p->n_model) == FMU_OK;
        }
        free(scratch);
        if (!ok) {
            text_put(why, why_of(s));
            if (rebuild)
                block_release(s, block, block != NULL);
            return 0;
        }
        if (rebuild) {
            block_release(s, s->block, s->block_created);
            s->block = block;
            s->block_created = s->block_used = 1;
            copy_parameters(s, values, s->model_parameters);
            s->have_model_parameters = 1;
        }
        s->in_initialization = 0;
    }
    memcpy(s->values, values, n * sizeof *s->values);
    s->time = p->time;
    s->initialized = initialized;
    s->terminated = (p->flags & STATE_TERMINATED) != 0;
    s->failed = 0;                  /* FMI: restoring a state recovers from an error */
    text_clear(&s->first_error);
    return 1;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    const char *fn = "fmi2SetFMUstate";
    INSTANCE(c, fn)
    NEED(state, fn, "FMUstate is NULL")
    KNOWN_STATE(fn, state)
    ParsedState parsed;
    TextBuf why = {0};
    fmi2Status status = fmi2OK;
    if (!state_decode(node->bytes, node->size, s->model->state_identity, s->model->n_variables, &parsed, &why) ||
        !restore(s, &parsed, &why))
        status = report_errorf(s, "FMU state refused: %s", text_str(&why));
    state_parsed_free(&parsed);
    text_free(&why);
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    const char *fn = "fmi2FreeFMUstate";
    INSTANCE(c, fn)
    NEED(state, fn, "FMUstate is NULL")
    if (!*state)                    /* FMI 2.0, 2.1.8: a NULL state is ignored */
        return fmi2OK;
    KNOWN_STATE(fn, *state)
    *at_ = node->next;
    free(node->bytes);
    free(node);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    const char *fn = "fmi2SerializedFMUstateSize";
    INSTANCE(c, fn)
    NEED(state && size, fn, "FMUstate or size is NULL")
    KNOWN_STATE(fn, state)
    *size = node->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    const char *fn = "fmi2SerializeFMUstate";
    INSTANCE(c, fn)
    NEED(state && (bytes || size == 0), fn, "FMUstate is NULL, or bytes with size > 0")
    KNOWN_STATE(fn, state)
    if (size < node->size) {
        say(&s->cb, s->name, s->categories, fmi2Error, "%s: refused: size %lu is smaller than the state's %lu bytes "
            "(fmi2SerializedFMUstateSize)", fn, (unsigned long)size, (unsigned long)node->size);
        return fmi2Error;
    }
    memcpy(bytes, node->bytes, node->size);
    return fmi2OK;
}

/* The bytes are parsed here (a host learns at once that they are no state of this
 * FMU); what they hold is checked when the state is set, as in the Python flavour. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state)
{
    const char *fn = "fmi2DeSerializeFMUstate";
    INSTANCE(c, fn)
    NEED(state && (serializedState || size == 0), fn, "FMUstate is NULL, or bytes with size > 0")
    ParsedState parsed;
    TextBuf why = {0};
    const unsigned char *b = (const unsigned char *)serializedState;
    if (!state_decode(b, size, s->model->state_identity, s->model->n_variables, &parsed, &why)) {
        TextBuf msg = {0};
        text_printf(&msg, "FMU state refused: %s", text_str(&why));
        log_named(s, fmi2Error, text_str(&msg));
        text_free(&msg);
        text_free(&why);
        return fmi2Error;
    }
    state_parsed_free(&parsed);
    text_free(&why);
    unsigned char *copy = malloc(size);
    StateNode *node = copy ? (memcpy(copy, b, size), adopt(s, copy, size)) : NULL;
    if (!node)
        return refuse(s, fn, "out of memory");
    *state = node;
    return fmi2OK;
}
