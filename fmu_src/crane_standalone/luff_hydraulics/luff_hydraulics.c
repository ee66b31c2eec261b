/* LuffHydraulics in C: crane_parts/luff_hydraulics.py line by line (the Python model is
 * the reference; the same operations in the same order, the same libm calls: pow for
 * Python's **, so both flavours give the same numbers), and the slave adapter of
 * crane_fmi/slaves/luff_hydraulics_slave.py as FmuModel hooks.
 *
 * State [spool, p_a, p_b]; see the Python module for the equations.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <math.h>
#include <string.h>

#include "LuffHydraulics_config.h"
#include "fmu_model.h"

#define PI 3.141592653589793238462643383279502884    /* math.pi */

/* LuffHydraulicsParameters, in its field order */
typedef struct {
    double bore_diameter, rod_diameter, stroke, retracted_length, dead_volume_a, dead_volume_b, supply_pressure,
        tank_pressure, relief_pressure, relief_conductance, bulk_modulus, oil_density, discharge_coefficient,
        valve_max_area, valve_overlap, valve_time_constant, transition_pressure, leakage_conductance,
        viscous_friction, coulomb_friction, friction_velocity, initial_force, max_substep;
} Parameters;

typedef struct {
    Parameters p;
    double area_a, area_b, k_orifice;
    double state[3];
} LuffHydraulics;

/* Python's max(a, b) / min(a, b): the first argument unless the second is larger/smaller */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* the FMU parameter behind each field (crane_fmi/tables/luff_hydraulics.py PARAMETERS) */
static void read_parameters(Parameters *p, const double *v)
{
    p->bore_diameter = v[VR_CYLINDER_BORE_DIAMETER];
    p->rod_diameter = v[VR_CYLINDER_ROD_DIAMETER];
    p->stroke = v[VR_CYLINDER_STROKE];
    p->retracted_length = v[VR_CYLINDER_RETRACTED_LENGTH];
    p->dead_volume_a = v[VR_CHAMBER_DEAD_VOLUME_A];
    p->dead_volume_b = v[VR_CHAMBER_DEAD_VOLUME_B];
    p->supply_pressure = v[VR_SUPPLY_PRESSURE];
    p->tank_pressure = v[VR_TANK_PRESSURE];
    p->relief_pressure = v[VR_RELIEF_PRESSURE];
    p->relief_conductance = v[VR_RELIEF_CONDUCTANCE];
    p->bulk_modulus = v[VR_OIL_BULK_MODULUS];
    p->oil_density = v[VR_OIL_DENSITY];
    p->discharge_coefficient = v[VR_VALVE_DISCHARGE_COEFFICIENT];
    p->valve_max_area = v[VR_VALVE_MAX_AREA];
    p->valve_overlap = v[VR_VALVE_OVERLAP];
    p->valve_time_constant = v[VR_VALVE_TIME_CONSTANT];
    p->transition_pressure = v[VR_VALVE_TRANSITION_PRESSURE];
    p->leakage_conductance = v[VR_HOLDING_LEAKAGE_CONDUCTANCE];
    p->viscous_friction = v[VR_CYLINDER_VISCOUS_FRICTION];
    p->coulomb_friction = v[VR_CYLINDER_COULOMB_FRICTION];
    p->friction_velocity = v[VR_CYLINDER_FRICTION_VELOCITY];
    p->initial_force = v[VR_CYLINDER_INITIAL_FORCE];
    p->max_substep = v[VR_SOLVER_MAX_SUBSTEP];
}

/* LuffHydraulicsParameters.check */
static int check(const Parameters *p, FmuContext *ctx)
{
    static const char *const names[] = {
        "bore_diameter", "rod_diameter", "stroke", "retracted_length", "dead_volume_a", "dead_volume_b",
        "supply_pressure", "tank_pressure", "relief_pressure", "relief_conductance", "bulk_modulus", "oil_density",
        "discharge_coefficient", "valve_max_area", "valve_overlap", "valve_time_constant", "transition_pressure",
        "leakage_conductance", "viscous_friction", "coulomb_friction", "friction_velocity", "initial_force",
        "max_substep"};
    const double *fields = &p->bore_diameter;
    if (!(0.0 < p->rod_diameter && p->rod_diameter < p->bore_diameter)) {
        fmu_why(ctx, "ValueError: rod diameter must be positive and smaller than the bore");
        return 0;
    }
    if (!(p->tank_pressure < p->supply_pressure && p->supply_pressure < p->relief_pressure)) {
        fmu_why(ctx, "ValueError: need tank pressure < supply pressure < relief pressure");
        return 0;
    }
    if (!(0.0 <= p->valve_overlap && p->valve_overlap < 1.0)) {
        fmu_why(ctx, "ValueError: valve overlap must be in [0, 1)");
        return 0;
    }
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!isfinite(fields[i])) {
            fmu_why(ctx, "ValueError: %s is not finite", names[i]);
            return 0;
        }
    return 1;
}

/* ---- algebra ----------------------------------------------------------------------- */

static double stroke_position(const LuffHydraulics *m, double position)
{
    return py_min(py_max(position - m->p.retracted_length, 0.0), m->p.stroke);
}

static void volumes(const LuffHydraulics *m, double s, double *va, double *vb)
{
    *va = m->p.dead_volume_a + m->area_a * s;
    *vb = m->p.dead_volume_b + m->area_b * (m->p.stroke - s);
}

static double friction(const LuffHydraulics *m, double velocity)
{
    return m->p.viscous_friction * velocity + m->p.coulomb_friction * tanh(velocity / m->p.friction_velocity);
}

static double force(const LuffHydraulics *m, const double state[3], double velocity)
{
    return state[1] * m->area_a - state[2] * m->area_b - friction(m, velocity);
}

static double opening(const LuffHydraulics *m, double spool)
{
    return m->p.valve_max_area * py_max(fabs(spool) - m->p.valve_overlap, 0.0) / (1.0 - m->p.valve_overlap);
}

static void orifice(const LuffHydraulics *m, double area, double dp, double *q, double *dq)
{
    double pt2 = pow(m->p.transition_pressure, 2.0);
    double r = dp * dp + pt2;
    double root = pow(r, 0.25);
    *q = m->k_orifice * area * dp / root;
    *dq = m->k_orifice * area * (1.0 / root - 0.5 * dp * dp / (root * r));
}

static void relief(const LuffHydraulics *m, double pressure, double *q, double *dq)
{
    double g = m->p.relief_conductance;
    if (pressure > m->p.relief_pressure) {
        *q = -g * (pressure - m->p.relief_pressure), *dq = -g;
        return;
    }
    if (pressure < 0.0) {
        *q = -g * pressure, *dq = -g;
        return;
    }
    *q = 0.0, *dq = 0.0;
}

/* net valve flows into A and B and the diagonal Jacobian entries */
static void chamber_flows(const LuffHydraulics *m, double spool, double pa, double pb, double out[4])
{
    double area = opening(m, spool), ps = m->p.supply_pressure, pt = m->p.tank_pressure;
    double qa, dqa, qb, dqb;
    if (spool > 0.0) {              /* P -> A, B -> T */
        orifice(m, area, ps - pa, &qa, &dqa);
        orifice(m, area, pb - pt, &qb, &dqb);
        dqa = -dqa, qb = -qb, dqb = -dqb;
    } else {                        /* P -> B, A -> T */
        orifice(m, area, ps - pb, &qb, &dqb);
        orifice(m, area, pa - pt, &qa, &dqa);
        qa = -qa, dqa = -dqa, dqb = -dqb;
    }
    double g = m->p.leakage_conductance;
    qa -= g * (pa - pt);
    qb -= g * (pb - pt);
    dqa -= g;
    dqb -= g;
    double qra, dqra, qrb, dqrb;
    relief(m, pa, &qra, &dqra);
    relief(m, pb, &qrb, &dqrb);
    out[0] = qa + qra, out[1] = qb + qrb, out[2] = dqa + dqra, out[3] = dqb + dqrb;
}

static double valve_flow(const LuffHydraulics *m, const double state[3])
{
    double q[4];
    chamber_flows(m, state[0], state[1], state[2], q);
    return q[0];
}

/* ---- dynamics ---------------------------------------------------------------------- */

static int initial_state(const LuffHydraulics *m, double velocity, double state[3], FmuContext *ctx)
{
    const Parameters *p = &m->p;
    double f = p->initial_force + friction(m, velocity);
    double pb = p->tank_pressure;
    double pa = (f + pb * m->area_b) / m->area_a;
    if (pa < p->tank_pressure) {
        pa = p->tank_pressure;
        pb = (pa * m->area_a - f) / m->area_b;
    }
    if (py_max(pa, pb) > p->relief_pressure) {
        char a[FMU_NUMBER_TEXT], b[FMU_NUMBER_TEXT], c[FMU_NUMBER_TEXT];
        fmu_why(ctx, "ValueError: initial force %s N needs %s Pa, above the relief pressure %s Pa",
                fmu_g(p->initial_force, a), fmu_g(py_max(pa, pb), b), fmu_g(p->relief_pressure, c));
        return 0;
    }
    state[0] = 0.0, state[1] = pa, state[2] = pb;
    return 1;
}

/* LuffHydraulics.step into out; 0 (why set) where Python raises */
static int step(const LuffHydraulics *m, const double state[3], double position, double velocity, double command,
                double step_size, double out[3], FmuContext *ctx)
{
    const Parameters *p = &m->p;
    double ratio = ceil(step_size / p->max_substep - 1e-9);
    if (isinf(ratio)) {             /* math.ceil(inf) */
        fmu_why(ctx, "OverflowError: cannot convert float infinity to integer");
        return 0;
    }
    double n = ratio > 1.0 ? ratio : 1.0;   /* max(1, ceil(...)) */
    double h = step_size / n;
    double decay = exp(-h / p->valve_time_constant);
    double spool = state[0], pa = state[1], pb = state[2];
    double u = py_min(py_max(command, -1.0), 1.0);
    double aa = m->area_a, ab = m->area_b, beta = p->bulk_modulus;
    for (double k = 0.0; k < n; k += 1.0) {
        spool = u + (spool - u) * decay;
        double s = stroke_position(m, position + velocity * (k + 1.0) * h);
        double va, vb;
        volumes(m, s, &va, &vb);
        double ca = h * beta / va, cb = h * beta / vb;
        double xa = pa, xb = pb;
        int converged = 0;
        for (int it = 0; it < 30; it++) {   /* Newton on the backward-Euler residual */
            double q[4];
            chamber_flows(m, spool, xa, xb, q);
            double ra = xa - pa - ca * (q[0] - aa * velocity);
            double rb = xb - pb - cb * (q[1] + ab * velocity);
            double ja = 1.0 - ca * q[2], jb = 1.0 - cb * q[3];
            double da = ra / ja, db = rb / jb;
            xa = xa - da, xb = xb - db;
            if (fabs(da) + fabs(db) < 1e-6 * (fabs(xa) + fabs(xb) + 1.0)) {
                converged = 1;
                break;
            }
        }
        if (!converged) {
            char t[FMU_NUMBER_TEXT];
            fmu_why(ctx, "RuntimeError: pressure iteration did not converge (h=%s s)", fmu_g(h, t));
            return 0;
        }
        pa = xa, pb = xb;
    }
    out[0] = spool, out[1] = pa, out[2] = pb;
    return 1;
}

/* ---- the slave (crane_fmi/slaves/luff_hydraulics_slave.py) ---------------------------- */

static void write_outputs(const LuffHydraulics *m, double *v, double velocity)
{
    const double *s = m->state;
    v[VR_CYLINDER_FORCE] = force(m, s, velocity);
    v[VR_CHAMBER_PRESSURE_A] = s[1];
    v[VR_CHAMBER_PRESSURE_B] = s[2];
    v[VR_VALVE_FLOW] = valve_flow(m, s);
    v[VR_VALVE_SPOOL] = s[0];
}

static FmuResult initialize(void *model, FmuContext *ctx)
{
    LuffHydraulics *m = model;
    read_parameters(&m->p, ctx->values);
    if (!check(&m->p, ctx))
        return FMU_ERROR;
    m->area_a = PI / 4.0 * pow(m->p.bore_diameter, 2.0);
    m->area_b = PI / 4.0 * (pow(m->p.bore_diameter, 2.0) - pow(m->p.rod_diameter, 2.0));
    m->k_orifice = m->p.discharge_coefficient * sqrt(2.0 / m->p.oil_density);
    double velocity = ctx->values[VR_CYLINDER_VELOCITY];
    if (!initial_state(m, velocity, m->state, ctx))
        return FMU_ERROR;
    write_outputs(m, ctx->values, velocity);
    return FMU_OK;
}

static FmuResult do_step(void *model, FmuContext *ctx, double t, double h)
{
    LuffHydraulics *m = model;
    const double *v = ctx->values;
    double next[3];
    (void)t;
    if (!step(m, m->state, v[VR_CYLINDER_POSITION], v[VR_CYLINDER_VELOCITY], v[VR_VALVE_COMMAND], h, next, ctx))
        return FMU_DISCARD;
    memcpy(m->state, next, sizeof next);
    write_outputs(m, ctx->values, v[VR_CYLINDER_VELOCITY]);
    return FMU_OK;
}

static size_t state_size(const void *model)
{
    (void)model;
    return 3;
}

static void get_state(const void *model, double *state)
{
    memcpy(state, ((const LuffHydraulics *)model)->state, 3 * sizeof *state);
}

static FmuResult set_state(void *model, FmuContext *ctx, const double *state, size_t n)
{
    LuffHydraulics *m = model;
    if (n != 3) {
        fmu_why(ctx, "ValueError: model state has %lu numbers, expected 3", (unsigned long)n);
        return FMU_ERROR;
    }
    for (size_t i = 0; i < n; i++)
        if (!isfinite(state[i])) {
            fmu_why(ctx, "ValueError: model state holds non-finite numbers");
            return FMU_ERROR;
        }
    memcpy(m->state, state, 3 * sizeof *state);
    return FMU_OK;
}

static const FmuVariable variables[FMU_N_VARIABLES] = {FMU_VARIABLE_TABLE};

const FmuModel fmu_model = {
    .identifier = FMU_MODEL_IDENTIFIER,
    .guid = FMU_GUID,
    .state_identity = FMU_STATE_IDENTITY,
    .n_variables = FMU_N_VARIABLES,
    .variables = variables,
    .instance_size = sizeof(LuffHydraulics),
    .initialize = initialize,
    .do_step = do_step,
    .state_size = state_size,
    .get_state = get_state,
    .set_state = set_state,
};
