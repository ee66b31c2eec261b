/* TruckCrane in C: the slave adapter of crane_fmi/slaves/truck_crane_slave.py as
 * FmuModel hooks over the C simulator (truck_crane/native_src/crane_sim.c, which
 * follows truck_crane.simulator.CraneSimulator). The variable table is the pythonfmu
 * flavour's (crane_fmi/tables/truck_crane.py): inputs, outputs and parameters in three
 * contiguous blocks, in the orders of signals.INPUTS, signals.OUTPUTS and
 * parameters.PARAMETERS; create() checks that the C tables have those orders.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <math.h>
#include <string.h>

#include "TruckCrane_config.h"
#include "crane_input_index.h"
#include "crane_sim.h"
#include "fmu_model.h"

static const FmuVariable variables[FMU_N_VARIABLES];

/* value references of the blocks and of the variables the adapter reads by name */
typedef struct {
    size_t in0, out0, par0;
    size_t start_out[4], start_par[4];   /* q[11], q[12], q[13], q[15] and their start parameters */
    size_t hoist_force;
} Layout;

typedef struct {
    crane_sim *sim;
    Layout vr;
} TruckCrane;

static int find(const char *name, size_t *vr)
{
    size_t i;
    for (i = 0; i < FMU_N_VARIABLES; i++) {
        if (strcmp(variables[i].name, name) == 0) {
            *vr = i;
            return 1;
        }
    }
    return 0;
}

/* The value references by name, and the check that the blocks are in the C tables'
 * orders (a table and a C library from different builds cannot run together). */
static int layout(Layout *l, FmuContext *ctx)
{
    static const char *const start_out[4] = {"q[11]", "q[12]", "q[13]", "q[15]"};
    static const char *const start_par[4] = {"slew.angle_start", "luff.angle_start",
                                             "hoist.rope_length_start", "boom.length_start"};
    const crane_param_info *par = crane_param_table();
    int i, np = crane_param_count();
    if (!find(crane_sim_input_name(0), &l->in0) || !find("q[0]", &l->out0)
        || !find(par[0].name, &l->par0) || !find("hoist.force", &l->hoist_force)) {
        fmu_why(ctx, "RuntimeError: the variable table lacks the crane's inputs, outputs or parameters");
        return 0;
    }
    for (i = 0; i < 4; i++) {
        if (!find(start_out[i], &l->start_out[i]) || !find(start_par[i], &l->start_par[i])) {
            fmu_why(ctx, "RuntimeError: the variable table lacks %s or %s", start_out[i], start_par[i]);
            return 0;
        }
    }
    if (l->in0 + CRANE_NU > FMU_N_VARIABLES || l->out0 + CRANE_NOUT > FMU_N_VARIABLES
        || l->par0 + (size_t)np > FMU_N_VARIABLES) {
        fmu_why(ctx, "RuntimeError: the variable table is shorter than the crane's blocks");
        return 0;
    }
    for (i = 0; i < CRANE_NU; i++)
        if (strcmp(variables[l->in0 + i].name, crane_sim_input_name(i)) != 0)
            goto mismatch;
    /* the outputs: the table and crane_output_index.h are both signals.OUTPUTS */
    if (strcmp(variables[l->out0 + CRANE_NOUT - 1].name, "ground.pressure_exceeded") != 0) {
        i = CRANE_NOUT - 1;
        goto mismatch;
    }
    for (i = 0; i < np; i++)
        if (strcmp(variables[l->par0 + i].name, par[i].name) != 0)
            goto mismatch;
    return 1;
mismatch:
    fmu_why(ctx, "RuntimeError: the variable table's order differs from the C model's (variable %d)", i);
    return 0;
}

static FmuResult create(void *model, FmuContext *ctx)
{
    TruckCrane *m = model;
    return layout(&m->vr, ctx) ? FMU_OK : FMU_ERROR;
}

static void free_model(void *model)
{
    TruckCrane *m = model;
    crane_sim_free(m->sim);
    m->sim = NULL;
}

/* exit_initialization_mode: the physics package's checks first, so that the host log
 * carries its message (ranges that depend on other parameters too) */
static FmuResult check_parameters(void *model, FmuContext *ctx)
{
    TruckCrane *m = model;
    char msg[CRANE_SIM_MSG];
    if (crane_params_check(ctx->values + m->vr.par0, msg, sizeof msg) != 0) {
        fmu_why(ctx, "%s", msg);
        return FMU_ERROR;
    }
    return FMU_OK;
}

/* in initialization mode the drive coordinates' outputs are their start parameters */
static FmuResult outputs_in_initialization(void *model, FmuContext *ctx)
{
    TruckCrane *m = model;
    int i;
    for (i = 0; i < 4; i++)
        ctx->values[m->vr.start_out[i]] = ctx->values[m->vr.start_par[i]];
    return FMU_OK;
}

static void write_outputs(TruckCrane *m, double *v)
{
    memcpy(v + m->vr.out0, crane_sim_outputs(m->sim, NULL), CRANE_NOUT * sizeof *v);
}

static FmuResult initialize(void *model, FmuContext *ctx)
{
    TruckCrane *m = model;
    double *v = ctx->values;
    char msg[CRANE_SIM_MSG], warning[CRANE_SIM_MSG];
    /* why as the Python slave writes it: "<exception class>: <message>" */
    m->sim = crane_sim_new(v + m->vr.par0, msg, sizeof msg);
    if (m->sim == NULL) {
        fmu_why(ctx, "%s: %s", strncmp(msg, "parameter ", 10) == 0 ? "ParameterError" : "MemoryError", msg);
        return FMU_ERROR;
    }
    if (crane_sim_initialize(m->sim, ctx->time, msg, sizeof msg, warning, sizeof warning) != 0) {
        fmu_why(ctx, "%s: %s", m->sim->error_class, msg);
        return FMU_ERROR;
    }
    if (warning[0])
        fmu_log(ctx, FMU_LOG_WARNING, "%s", warning);
    /* force hoist mode: start from the static rope force unless the host set one */
    if (v[m->vr.hoist_force] == 0.0)
        v[m->vr.hoist_force] = m->sim->u[CRANE_IN_hoist_force];
    crane_sim_set_inputs(m->sim, v + m->vr.in0);
    write_outputs(m, v);
    fmu_log(ctx, FMU_LOG_OK, "initialized at t=%s s, standalone C model", fmu_g(ctx->time, (char[FMU_NUMBER_TEXT]){0}));
    return FMU_OK;
}

static FmuResult do_step(void *model, FmuContext *ctx, double t, double h)
{
    TruckCrane *m = model;
    char msg[CRANE_SIM_MSG], g[FMU_NUMBER_TEXT];
    crane_sim_set_inputs(m->sim, ctx->values + m->vr.in0);
    if (crane_sim_step(m->sim, h, msg, sizeof msg) != 0) {
        fmu_why(ctx, "SimulationError: %s", msg);
        return FMU_DISCARD;
    }
    write_outputs(m, ctx->values);
    if (m->sim->stop_event[0])  /* held at an end stop (force-mode drive, two-blocking) */
        fmu_log(ctx, FMU_LOG_WARNING, "t=%s s: %s", fmu_g(t + h, g), m->sim->stop_event);
    return FMU_OK;
}

static int outputs_finite(const void *model, const FmuContext *ctx)
{
    const TruckCrane *m = model;
    int finite = 0;
    (void)ctx;
    crane_sim_outputs(m->sim, &finite);
    return finite;
}

static size_t state_size(const void *model)
{
    (void)model;
    return CRANE_SIM_NSTATE;
}

static void get_state(const void *model, double *state)
{
    crane_sim_get_state(((const TruckCrane *)model)->sim, state);
}

static FmuResult set_state(void *model, FmuContext *ctx, const double *state, size_t n)
{
    TruckCrane *m = model;
    char msg[CRANE_SIM_MSG];
    if (crane_sim_set_state(m->sim, state, n, msg, sizeof msg) != 0) {
        fmu_why(ctx, "ValueError: %s", msg);
        return FMU_ERROR;
    }
    return FMU_OK;
}

static const FmuVariable variables[FMU_N_VARIABLES] = {FMU_VARIABLE_TABLE};

const FmuModel fmu_model = {
    .identifier = FMU_MODEL_IDENTIFIER,
    .guid = FMU_GUID,
    .state_identity = FMU_STATE_IDENTITY,
    .n_variables = FMU_N_VARIABLES,
    .variables = variables,
    .instance_size = sizeof(TruckCrane),
    .create = create,
    .free = free_model,
    .check_parameters = check_parameters,
    .initialize = initialize,
    .outputs_in_initialization = outputs_in_initialization,
    .do_step = do_step,
    .outputs_finite = outputs_finite,
    .state_size = state_size,
    .get_state = get_state,
    .set_state = set_state,
};
