/* LuffHydraulics in C: crane_parts/luff_hydraulics.py line by line (the Python model is
 * the reference; the same operations in the same order, the same libm calls: pow for
 * Python's ** where the exponent is not constant, x * x and sqrt where it is, since gcc
 * turns pow(x, 2.0) into x * x and libm's pow does not round that alike), and the slave
 * adapter of crane_fmi/slaves/luff_hydraulics_slave.py as FmuModel hooks.
 *
 * State [spool, g_P, g_L, g_A, g_B, s, pilot]; see the Python module for the circuit and
 * the equations.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <math.h>
#include <string.h>

#include "LuffHydraulics_config.h"
#include "fmu_model.h"

#define PI 3.141592653589793238462643383279502884    /* math.pi */

enum { P = 0, L = 1, A = 2, B = 3, NODES = 4 };     /* nodes: pump line, line A, bore side, rod side */
enum { PILOT = 2 + NODES, STATE_SIZE = 3 + NODES }; /* [spool, g_P, g_L, g_A, g_B, s, pilot] */

/* LuffHydraulicsParameters, in its field order */
typedef struct {
    double bore_diameter, rod_diameter, stroke, retracted_length, min_dead_length, viscous_friction,
        coulomb_friction, friction_velocity, initial_force, cushion_length, cushion_area, port_area, dead_volume_a,
        dead_volume_b, line_volume_a, pump_line_volume, pump_max_flow, pump_pressure, pump_regulator_band,
        tank_pressure, ambient_pressure, relief_pressure, relief_conductance, bulk_modulus, air_fraction,
        air_exponent, vapour_pressure, oil_density, discharge_coefficient, valve_max_area, valve_overlap,
        valve_time_constant, transition_pressure, valve_return_ratio, valve_neutral_area, valve_leakage,
        cbv_pilot_ratio, cbv_setting, cbv_opening_pressure, cbv_pilot_time, cbv_max_area, cbv_check_area,
        cbv_check_pressure, cbv_leakage, break_area, coupling_impedance, max_substep;
} Parameters;

typedef struct {
    Parameters p;
    double area_a, area_b, k_orifice;
    double state[STATE_SIZE];
} LuffHydraulics;

/* net inflows of the nodes and their Jacobian dq[i][j] = dQ_i/dg_j */
typedef struct {
    double q[NODES], dq[NODES][NODES];
} Flows;

/* Python's max(a, b) / min(a, b): the first argument unless the second is larger/smaller */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* the FMU parameter behind each field, in field order (crane_fmi/tables/luff_hydraulics.py) */
static const struct {
    const char *name;
    int vr;
} fields[] = {
    {"bore_diameter", VR_CYLINDER_BORE_DIAMETER}, {"rod_diameter", VR_CYLINDER_ROD_DIAMETER},
    {"stroke", VR_CYLINDER_STROKE}, {"retracted_length", VR_CYLINDER_RETRACTED_LENGTH},
    {"min_dead_length", VR_CYLINDER_MIN_DEAD_LENGTH}, {"viscous_friction", VR_CYLINDER_VISCOUS_FRICTION},
    {"coulomb_friction", VR_CYLINDER_COULOMB_FRICTION}, {"friction_velocity", VR_CYLINDER_FRICTION_VELOCITY},
    {"initial_force", VR_CYLINDER_INITIAL_FORCE}, {"cushion_length", VR_CUSHION_LENGTH},
    {"cushion_area", VR_CUSHION_AREA}, {"port_area", VR_CYLINDER_PORT_AREA},
    {"dead_volume_a", VR_CHAMBER_DEAD_VOLUME_A}, {"dead_volume_b", VR_CHAMBER_DEAD_VOLUME_B},
    {"line_volume_a", VR_LINE_VOLUME_A}, {"pump_line_volume", VR_PUMP_LINE_VOLUME},
    {"pump_max_flow", VR_PUMP_MAX_FLOW}, {"pump_pressure", VR_PUMP_PRESSURE_SETTING},
    {"pump_regulator_band", VR_PUMP_REGULATOR_BAND}, {"tank_pressure", VR_TANK_PRESSURE},
    {"ambient_pressure", VR_AMBIENT_PRESSURE}, {"relief_pressure", VR_RELIEF_PRESSURE},
    {"relief_conductance", VR_RELIEF_CONDUCTANCE}, {"bulk_modulus", VR_OIL_BULK_MODULUS},
    {"air_fraction", VR_OIL_AIR_FRACTION}, {"air_exponent", VR_OIL_AIR_EXPONENT},
    {"vapour_pressure", VR_OIL_VAPOUR_PRESSURE}, {"oil_density", VR_OIL_DENSITY},
    {"discharge_coefficient", VR_VALVE_DISCHARGE_COEFFICIENT}, {"valve_max_area", VR_VALVE_MAX_AREA},
    {"valve_overlap", VR_VALVE_OVERLAP}, {"valve_time_constant", VR_VALVE_TIME_CONSTANT},
    {"transition_pressure", VR_VALVE_TRANSITION_PRESSURE}, {"valve_return_ratio", VR_VALVE_RETURN_AREA_RATIO},
    {"valve_neutral_area", VR_VALVE_NEUTRAL_AREA}, {"valve_leakage", VR_VALVE_LEAKAGE_CONDUCTANCE},
    {"cbv_pilot_ratio", VR_COUNTERBALANCE_PILOT_RATIO}, {"cbv_setting", VR_COUNTERBALANCE_SETTING},
    {"cbv_opening_pressure", VR_COUNTERBALANCE_OPENING_PRESSURE}, {"cbv_pilot_time", VR_COUNTERBALANCE_PILOT_TIME},
    {"cbv_max_area", VR_COUNTERBALANCE_MAX_AREA},
    {"cbv_check_area", VR_COUNTERBALANCE_CHECK_AREA}, {"cbv_check_pressure", VR_COUNTERBALANCE_CHECK_PRESSURE},
    {"cbv_leakage", VR_COUNTERBALANCE_LEAKAGE_CONDUCTANCE}, {"break_area", VR_FAULT_BREAK_AREA},
    {"coupling_impedance", VR_COUPLING_IMPEDANCE}, {"max_substep", VR_SOLVER_MAX_SUBSTEP},
};

static void read_parameters(Parameters *p, const double *v)
{
    p->bore_diameter = v[VR_CYLINDER_BORE_DIAMETER];
    p->rod_diameter = v[VR_CYLINDER_ROD_DIAMETER];
    p->stroke = v[VR_CYLINDER_STROKE];
    p->retracted_length = v[VR_CYLINDER_RETRACTED_LENGTH];
    p->min_dead_length = v[VR_CYLINDER_MIN_DEAD_LENGTH];
    p->viscous_friction = v[VR_CYLINDER_VISCOUS_FRICTION];
    p->coulomb_friction = v[VR_CYLINDER_COULOMB_FRICTION];
    p->friction_velocity = v[VR_CYLINDER_FRICTION_VELOCITY];
    p->initial_force = v[VR_CYLINDER_INITIAL_FORCE];
    p->cushion_length = v[VR_CUSHION_LENGTH];
    p->cushion_area = v[VR_CUSHION_AREA];
    p->port_area = v[VR_CYLINDER_PORT_AREA];
    p->dead_volume_a = v[VR_CHAMBER_DEAD_VOLUME_A];
    p->dead_volume_b = v[VR_CHAMBER_DEAD_VOLUME_B];
    p->line_volume_a = v[VR_LINE_VOLUME_A];
    p->pump_line_volume = v[VR_PUMP_LINE_VOLUME];
    p->pump_max_flow = v[VR_PUMP_MAX_FLOW];
    p->pump_pressure = v[VR_PUMP_PRESSURE_SETTING];
    p->pump_regulator_band = v[VR_PUMP_REGULATOR_BAND];
    p->tank_pressure = v[VR_TANK_PRESSURE];
    p->ambient_pressure = v[VR_AMBIENT_PRESSURE];
    p->relief_pressure = v[VR_RELIEF_PRESSURE];
    p->relief_conductance = v[VR_RELIEF_CONDUCTANCE];
    p->bulk_modulus = v[VR_OIL_BULK_MODULUS];
    p->air_fraction = v[VR_OIL_AIR_FRACTION];
    p->air_exponent = v[VR_OIL_AIR_EXPONENT];
    p->vapour_pressure = v[VR_OIL_VAPOUR_PRESSURE];
    p->oil_density = v[VR_OIL_DENSITY];
    p->discharge_coefficient = v[VR_VALVE_DISCHARGE_COEFFICIENT];
    p->valve_max_area = v[VR_VALVE_MAX_AREA];
    p->valve_overlap = v[VR_VALVE_OVERLAP];
    p->valve_time_constant = v[VR_VALVE_TIME_CONSTANT];
    p->transition_pressure = v[VR_VALVE_TRANSITION_PRESSURE];
    p->valve_return_ratio = v[VR_VALVE_RETURN_AREA_RATIO];
    p->valve_neutral_area = v[VR_VALVE_NEUTRAL_AREA];
    p->valve_leakage = v[VR_VALVE_LEAKAGE_CONDUCTANCE];
    p->cbv_pilot_ratio = v[VR_COUNTERBALANCE_PILOT_RATIO];
    p->cbv_setting = v[VR_COUNTERBALANCE_SETTING];
    p->cbv_opening_pressure = v[VR_COUNTERBALANCE_OPENING_PRESSURE];
    p->cbv_pilot_time = v[VR_COUNTERBALANCE_PILOT_TIME];
    p->cbv_max_area = v[VR_COUNTERBALANCE_MAX_AREA];
    p->cbv_check_area = v[VR_COUNTERBALANCE_CHECK_AREA];
    p->cbv_check_pressure = v[VR_COUNTERBALANCE_CHECK_PRESSURE];
    p->cbv_leakage = v[VR_COUNTERBALANCE_LEAKAGE_CONDUCTANCE];
    p->break_area = v[VR_FAULT_BREAK_AREA];
    p->coupling_impedance = v[VR_COUPLING_IMPEDANCE];
    p->max_substep = v[VR_SOLVER_MAX_SUBSTEP];
}

/* LuffHydraulicsParameters.check */
static int check(const Parameters *p, const double *v, FmuContext *ctx)
{
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
        if (!isfinite(v[fields[i].vr])) {
            fmu_why(ctx, "ValueError: %s is not finite", fields[i].name);
            return 0;
        }
    if (!(0.0 < p->rod_diameter && p->rod_diameter < p->bore_diameter)) {
        fmu_why(ctx, "ValueError: rod diameter must be positive and smaller than the bore");
        return 0;
    }
    if (!(p->retracted_length >= p->stroke + p->min_dead_length)) {
        char a[FMU_NUMBER_TEXT], b[FMU_NUMBER_TEXT], c[FMU_NUMBER_TEXT];
        fmu_why(ctx, "ValueError: a single-stage cylinder needs retracted length >= stroke + dead length "
                "(%s < %s + %s m)", fmu_g(p->retracted_length, a), fmu_g(p->stroke, b), fmu_g(p->min_dead_length, c));
        return 0;
    }
    if (!(p->tank_pressure < p->pump_pressure && p->pump_pressure < p->relief_pressure)) {
        fmu_why(ctx, "ValueError: need tank pressure < pump pressure < relief pressure");
        return 0;
    }
    if (!(p->vapour_pressure < p->ambient_pressure)) {
        fmu_why(ctx, "ValueError: vapour pressure must be below the ambient pressure");
        return 0;
    }
    if (!(0.0 <= p->valve_overlap && p->valve_overlap < 1.0)) {
        fmu_why(ctx, "ValueError: valve overlap must be in [0, 1)");
        return 0;
    }
    return 1;
}

/* a Newton update old -> new kept above the vapour pressure: halve the way there instead */
static double above_floor(double old, double next, double floor_)
{
    return next > floor_ ? next : old - 0.5 * (old - floor_);
}

/* series_area: two orifices in series, and the derivative by a1 */
static double series_area(double a1, double a2, double *da1)
{
    double r = a1 * a1 + a2 * a2;
    double root = sqrt(r);
    *da1 = a2 * a2 * a2 / (r * root);
    return a1 * a2 / root;
}

/* ---- algebra ----------------------------------------------------------------------- */

static double stroke_position(const LuffHydraulics *m, double position)
{
    return py_min(py_max(position - m->p.retracted_length, 0.0), m->p.stroke);
}

static void volumes(const LuffHydraulics *m, double s, double v[NODES])
{
    const Parameters *p = &m->p;
    v[P] = p->pump_line_volume;
    v[L] = p->line_volume_a;
    v[A] = p->dead_volume_a + m->area_a * s;
    v[B] = p->dead_volume_b + m->area_b * (p->stroke - s);
}

static double specific_volume(const LuffHydraulics *m, double g, double *dv)
{
    const Parameters *p = &m->p;
    double liquid = (1.0 - p->air_fraction) * exp(-g / p->bulk_modulus);
    double above_vapour = g + p->ambient_pressure - p->vapour_pressure;
    double gas = p->air_fraction * pow((p->ambient_pressure - p->vapour_pressure) / above_vapour,
                                       1.0 / p->air_exponent);
    *dv = -liquid / p->bulk_modulus - gas / (p->air_exponent * above_vapour);
    return liquid + gas;
}

static double friction(const LuffHydraulics *m, double velocity)
{
    return m->p.viscous_friction * velocity + m->p.coulomb_friction * tanh(velocity / m->p.friction_velocity);
}

static double force(const LuffHydraulics *m, const double state[STATE_SIZE], double velocity)
{
    return state[1 + A] * m->area_a - state[1 + B] * m->area_b - friction(m, velocity);
}

static double opening(const LuffHydraulics *m, double spool)
{
    return m->p.valve_max_area * py_max(fabs(spool) - m->p.valve_overlap, 0.0) / (1.0 - m->p.valve_overlap);
}

static double neutral_opening(const LuffHydraulics *m, double spool)
{
    if (m->p.valve_overlap <= 0.0)
        return 0.0;
    return m->p.valve_neutral_area * py_max(1.0 - fabs(spool) / m->p.valve_overlap, 0.0);
}

static double cushion(const LuffHydraulics *m, double travel_left)
{
    const Parameters *p = &m->p;
    return p->cushion_area + (p->port_area - p->cushion_area) * py_min(travel_left / p->cushion_length, 1.0);
}

static double cbv_opening(const LuffHydraulics *m, double ga, double pilot, double *dy_a)
{
    const Parameters *p = &m->p;
    double y = (ga + p->cbv_pilot_ratio * pilot - p->cbv_setting) / p->cbv_opening_pressure;
    *dy_a = 0.0;
    if (y <= 0.0)
        return 0.0;
    if (y >= 1.0)
        return 1.0;
    *dy_a = 1.0 / p->cbv_opening_pressure;
    return y;
}

static double pump_flow(const LuffHydraulics *m, double gp, double *d)
{
    const Parameters *p = &m->p;
    double x = (p->pump_pressure - gp) / p->pump_regulator_band;
    *d = 0.0;
    if (x >= 1.0)
        return p->pump_max_flow;
    if (x <= 0.0)
        return 0.0;
    *d = -p->pump_max_flow / p->pump_regulator_band;
    return p->pump_max_flow * x;
}

/* flow through an orifice, its derivative by dp and the flow per area */
static double orifice(const LuffHydraulics *m, double area, double dp, double *dq, double *per_area)
{
    double pt = m->p.transition_pressure;
    double r = dp * dp + pt * pt;
    double root = sqrt(sqrt(r));
    *per_area = m->k_orifice * dp / root;
    *dq = m->k_orifice * area * (1.0 / root - 0.5 * dp * dp / (root * r));
    return area * *per_area;
}

/* flow f from node i to node j, d = df/d(g_i - g_j) */
static void link(Flows *fl, int i, int j, double f, double d)
{
    fl->q[i] -= f;
    fl->q[j] += f;
    fl->dq[i][i] -= d;
    fl->dq[i][j] += d;
    fl->dq[j][i] += d;
    fl->dq[j][j] -= d;
}

/* flow f out of node i to a fixed pressure, d = df/dg_i */
static void drain(Flows *fl, int i, double f, double d)
{
    fl->q[i] -= f;
    fl->dq[i][i] -= d;
}

static void flows(const LuffHydraulics *m, double spool, const double g[NODES], double s, double line_break,
                  double pilot, Flows *fl)
{
    const Parameters *p = &m->p;
    double f, d, per_area, da, dy_a;
    memset(fl, 0, sizeof *fl);
    double pt = p->tank_pressure;
    double area = opening(m, spool);
    if (spool > 0.0) {              /* P -> L, B -> T through the rod-side cushion */
        f = orifice(m, area, g[P] - g[L], &d, &per_area);
        link(fl, P, L, f, d);
        double a_out = series_area(p->valve_return_ratio * area, cushion(m, p->stroke - s), &da);
        f = orifice(m, a_out, g[B] - pt, &d, &per_area);
        drain(fl, B, f, d);
    } else {                        /* P -> B, L -> T */
        f = orifice(m, area, g[P] - g[B], &d, &per_area);
        link(fl, P, B, f, d);
        f = orifice(m, p->valve_return_ratio * area, g[L] - pt, &d, &per_area);
        drain(fl, L, f, d);
    }
    double a_neutral = neutral_opening(m, spool);
    if (a_neutral > 0.0) {          /* spool centred: A -> T, B -> T vent the pilot */
        static const int vented[] = {L, B};
        for (int k = 0; k < 2; k++) {
            f = orifice(m, a_neutral, g[vented[k]] - pt, &d, &per_area);
            drain(fl, vented[k], f, d);
        }
    }
    static const int ports[] = {P, L, B};   /* leakage of the blocked ports */
    for (int k = 0; k < 3; k++)
        drain(fl, ports[k], p->valve_leakage * (g[ports[k]] - pt), p->valve_leakage);
    f = pump_flow(m, g[P], &d);
    drain(fl, P, -f, -d);
    /* counterbalance valve A -> L, the bore-side cushion in series with it */
    double y = cbv_opening(m, g[A], pilot, &dy_a);
    double a_cbv = y * p->cbv_max_area;
    da = 1.0;
    if (g[A] > g[L])
        a_cbv = series_area(a_cbv, cushion(m, s), &da);
    f = orifice(m, a_cbv, g[A] - g[L], &d, &per_area);
    link(fl, A, L, f, d);
    double c = per_area * da * p->cbv_max_area * dy_a;
    fl->dq[A][A] -= c;
    fl->dq[L][A] += c;
    double dp = g[L] - g[A];        /* check valve L -> A */
    if (dp > 0.0) {
        double x = py_min(dp / p->cbv_check_pressure, 1.0);
        f = orifice(m, x * p->cbv_check_area, dp, &d, &per_area);
        if (x < 1.0)
            d += per_area * p->cbv_check_area / p->cbv_check_pressure;
        link(fl, L, A, f, d);
    }
    link(fl, A, L, p->cbv_leakage * (g[A] - g[L]), p->cbv_leakage);
    static const int lines[] = {L, B};   /* port relief, anti-cavitation from the tank line, a broken line */
    for (int k = 0; k < 2; k++) {
        int i = lines[k];
        if (g[i] > p->relief_pressure)
            drain(fl, i, p->relief_conductance * (g[i] - p->relief_pressure), p->relief_conductance);
        else if (g[i] < pt)
            drain(fl, i, p->relief_conductance * (g[i] - pt), p->relief_conductance);
        if (line_break > 0.0) {
            f = orifice(m, line_break * p->break_area, g[i], &d, &per_area);
            drain(fl, i, f, d);
        }
    }
}

static double valve_flow(const LuffHydraulics *m, const double state[STATE_SIZE])
{
    const Parameters *p = &m->p;
    const double *g = state + 1;
    double d, per_area, f;
    double area = opening(m, state[0]);
    if (state[0] > 0.0)
        f = orifice(m, area, g[P] - g[L], &d, &per_area);
    else
        f = -orifice(m, p->valve_return_ratio * area, g[L] - p->tank_pressure, &d, &per_area);
    f -= orifice(m, neutral_opening(m, state[0]), g[L] - p->tank_pressure, &d, &per_area);
    return f - p->valve_leakage * (g[L] - p->tank_pressure);
}

/* ---- dynamics ---------------------------------------------------------------------- */

static int initial_state(const LuffHydraulics *m, double velocity, double state[STATE_SIZE], FmuContext *ctx)
{
    const Parameters *p = &m->p;
    char a[FMU_NUMBER_TEXT], b[FMU_NUMBER_TEXT], c[FMU_NUMBER_TEXT];
    double f = p->initial_force + friction(m, velocity);
    double gb = p->tank_pressure;
    double ga = (f + gb * m->area_b) / m->area_a;
    if (ga < p->tank_pressure) {
        ga = p->tank_pressure;
        gb = (ga * m->area_a - f) / m->area_b;
    }
    if (py_max(ga, gb) > p->relief_pressure) {
        fmu_why(ctx, "ValueError: initial force %s N needs %s Pa, above the relief pressure %s Pa",
                fmu_g(p->initial_force, a), fmu_g(py_max(ga, gb), b), fmu_g(p->relief_pressure, c));
        return 0;
    }
    double dy_a;
    if (cbv_opening(m, ga, gb, &dy_a) > 0.0) {
        fmu_why(ctx, "ValueError: initial force %s N opens the counterbalance valve (bore side %s Pa, setting %s Pa)",
                fmu_g(p->initial_force, a), fmu_g(ga, b), fmu_g(p->cbv_setting, c));
        return 0;
    }
    double k = p->pump_max_flow / p->pump_regulator_band;
    double gp = (k * p->pump_pressure + p->valve_leakage * p->tank_pressure) / (k + p->valve_leakage);
    state[0] = 0.0, state[1 + P] = gp, state[1 + L] = p->tank_pressure, state[1 + A] = ga, state[1 + B] = gb;
    state[1 + NODES] = -1.0, state[PILOT] = gb;
    return 1;
}

/* LuffHydraulics.check_state */
static int check_state(const LuffHydraulics *m, const double state[STATE_SIZE], FmuContext *ctx)
{
    double floor_ = m->p.vapour_pressure - m->p.ambient_pressure;
    for (int i = 0; i < NODES; i++)
        if (!(state[1 + i] > floor_)) {
            fmu_why(ctx, "ValueError: model state holds a pressure at or below the vapour pressure");
            return 0;
        }
    double s = state[1 + NODES];
    if (!((0.0 <= s && s <= m->p.stroke) || s == -1.0)) {
        fmu_why(ctx, "ValueError: model state holds a piston position outside the stroke");
        return 0;
    }
    return 1;
}

/* solve: a x = b by Gaussian elimination with partial pivoting (a, b are overwritten) */
static int solve(double a[NODES][NODES], double b[NODES], double x[NODES], FmuContext *ctx)
{
    for (int c = 0; c < NODES; c++) {
        int piv = c;
        for (int r = c + 1; r < NODES; r++)
            if (fabs(a[r][c]) > fabs(a[piv][c]))
                piv = r;
        double row[NODES];
        memcpy(row, a[c], sizeof row);
        memcpy(a[c], a[piv], sizeof row);
        memcpy(a[piv], row, sizeof row);
        double t = b[c];
        b[c] = b[piv], b[piv] = t;
        if (a[c][c] == 0.0) {
            fmu_why(ctx, "RuntimeError: singular pressure iteration");
            return 0;
        }
        for (int r = c + 1; r < NODES; r++) {
            double f = a[r][c] / a[c][c];
            for (int k = c + 1; k < NODES; k++)
                a[r][k] -= f * a[c][k];
            b[r] -= f * b[c];
        }
    }
    for (int c = NODES - 1; c >= 0; c--) {
        double t = b[c];
        for (int k = c + 1; k < NODES; k++)
            t -= a[c][k] * x[k];
        x[c] = t / a[c][c];
    }
    return 1;
}

/* LuffHydraulics._residual: backward-Euler residual, its Jacobian, the merit */
static double residual(const LuffHydraulics *m, double spool, const double x[NODES], double s,
                       const double vol[NODES], const double content[NODES], double h, double line_break,
                       double pilot, double res[NODES], double jac[NODES][NODES])
{
    Flows fl;
    flows(m, spool, x, s, line_break, pilot, &fl);
    for (int i = 0; i < NODES; i++)
        for (int j = 0; j < NODES; j++)
            jac[i][j] = -h * fl.dq[i][j];
    double merit = 0.0;
    for (int i = 0; i < NODES; i++) {
        double dv, v = specific_volume(m, x[i], &dv);
        res[i] = vol[i] / v - content[i] - h * fl.q[i];
        jac[i][i] -= vol[i] * dv / (v * v);
        double scaled = res[i] * m->p.bulk_modulus / vol[i];
        merit += scaled * scaled;
    }
    return merit;
}

/* LuffHydraulics._newton: the pressures g (in and out) at the end of a sub-step */
static int newton(const LuffHydraulics *m, double spool, double g[NODES], double s, const double vol[NODES],
                  const double content[NODES], double h, double line_break, double pilot, FmuContext *ctx)
{
    double floor_ = m->p.vapour_pressure - m->p.ambient_pressure;
    double x[NODES], res[NODES], jac[NODES][NODES];
    memcpy(x, g, sizeof x);
    double merit = residual(m, spool, x, s, vol, content, h, line_break, pilot, res, jac);
    for (int it = 0; it < 50; it++) {
        double delta[NODES];
        if (!solve(jac, res, delta, ctx))
            return 0;
        double size = 0.0, step = 0.0;     /* sums, so that a NaN fails the test below */
        for (int i = 0; i < NODES; i++) {
            size += fabs(x[i] - delta[i]);
            step += fabs(delta[i]);
        }
        if (step < 1e-9 * (size + m->p.ambient_pressure)) {
            for (int i = 0; i < NODES; i++)
                g[i] = above_floor(x[i], x[i] - delta[i], floor_);
            return 1;
        }
        double alpha = 1.0, trial[NODES], res_t[NODES], jac_t[NODES][NODES], merit_t = 0.0;
        for (int ls = 0; ls < 10; ls++) {
            for (int i = 0; i < NODES; i++)
                trial[i] = above_floor(x[i], x[i] - alpha * delta[i], floor_);
            merit_t = residual(m, spool, trial, s, vol, content, h, line_break, pilot, res_t, jac_t);
            if (merit_t < (1.0 - 1e-4 * alpha) * merit)
                break;
            alpha *= 0.5;
        }
        memcpy(x, trial, sizeof x);
        memcpy(res, res_t, sizeof res);
        memcpy(jac, jac_t, sizeof jac);
        merit = merit_t;
    }
    char t[FMU_NUMBER_TEXT];
    fmu_why(ctx, "RuntimeError: pressure iteration did not converge (h=%s s)", fmu_g(h, t));
    return 0;
}

/* LuffHydraulics.step into out; 0 (why set) where Python raises */
static int step(const LuffHydraulics *m, const double state[STATE_SIZE], double position, double velocity,
                double command, double step_size, double line_break, double out[STATE_SIZE], FmuContext *ctx)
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
    double pilot_decay = exp(-h / p->cbv_pilot_time);
    double spool = state[0], pilot = state[PILOT], g[NODES];
    memcpy(g, state + 1, sizeof g);
    double s0 = state[1 + NODES];
    if (s0 < 0.0)                   /* the first step: the pressures hold at the length it starts at */
        s0 = stroke_position(m, position);
    double u = py_min(py_max(command, -1.0), 1.0);
    double s_end = stroke_position(m, position + velocity * step_size);
    double vol[NODES], content[NODES];
    volumes(m, s0, vol);
    for (double k = 0.0; k < n; k += 1.0) {
        for (int i = 0; i < NODES; i++) {
            double dv;
            content[i] = vol[i] / specific_volume(m, g[i], &dv);
        }
        spool = u + (spool - u) * decay;
        pilot = g[B] + (pilot - g[B]) * pilot_decay;
        double s = s0 + (s_end - s0) * (k + 1.0) / n;
        volumes(m, s, vol);
        if (!newton(m, spool, g, s, vol, content, h, line_break, pilot, ctx))
            return 0;
    }
    out[0] = spool;
    memcpy(out + 1, g, sizeof g);
    out[1 + NODES] = s_end;
    out[PILOT] = pilot;
    return 1;
}

/* ---- the slave (crane_fmi/slaves/luff_hydraulics_slave.py) ---------------------------- */

static void write_outputs(const LuffHydraulics *m, double *v, double velocity)
{
    const double *s = m->state, *g = m->state + 1;
    double d, dy_a;
    double pump = pump_flow(m, g[P], &d);
    double f = force(m, s, velocity);
    v[VR_CYLINDER_FORCE] = f;
    v[VR_COUPLING_FORCE] = f + m->p.coupling_impedance * velocity;
    v[VR_CHAMBER_PRESSURE_A] = g[A];
    v[VR_CHAMBER_PRESSURE_B] = g[B];
    v[VR_LINE_PRESSURE_A] = g[L];
    v[VR_PUMP_PRESSURE] = g[P];
    v[VR_PUMP_FLOW] = pump;
    v[VR_PUMP_POWER] = g[P] * pump;
    v[VR_VALVE_FLOW] = valve_flow(m, s);
    v[VR_VALVE_SPOOL] = s[0];
    v[VR_COUNTERBALANCE_OPENING] = cbv_opening(m, g[A], s[PILOT], &dy_a);
}

static FmuResult initialize(void *model, FmuContext *ctx)
{
    LuffHydraulics *m = model;
    read_parameters(&m->p, ctx->values);
    if (!check(&m->p, ctx->values, ctx))
        return FMU_ERROR;
    m->area_a = PI / 4.0 * (m->p.bore_diameter * m->p.bore_diameter);
    m->area_b = PI / 4.0 * (m->p.bore_diameter * m->p.bore_diameter - m->p.rod_diameter * m->p.rod_diameter);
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
    double next[STATE_SIZE];
    (void)t;
    if (!step(m, m->state, v[VR_CYLINDER_POSITION], v[VR_CYLINDER_VELOCITY], v[VR_VALVE_COMMAND], h,
              v[VR_FAULT_LINE_BREAK], next, ctx))
        return FMU_DISCARD;
    memcpy(m->state, next, sizeof next);
    write_outputs(m, ctx->values, v[VR_CYLINDER_VELOCITY]);
    return FMU_OK;
}

static size_t state_size(const void *model)
{
    (void)model;
    return STATE_SIZE;
}

static void get_state(const void *model, double *state)
{
    memcpy(state, ((const LuffHydraulics *)model)->state, STATE_SIZE * sizeof *state);
}

static FmuResult set_state(void *model, FmuContext *ctx, const double *state, size_t n)
{
    LuffHydraulics *m = model;
    if (n != STATE_SIZE) {
        fmu_why(ctx, "ValueError: model state has %lu numbers, expected %d", (unsigned long)n, (int)STATE_SIZE);
        return FMU_ERROR;
    }
    for (size_t i = 0; i < n; i++)
        if (!isfinite(state[i])) {
            fmu_why(ctx, "ValueError: model state holds non-finite numbers");
            return FMU_ERROR;
        }
    if (!check_state(m, state, ctx))
        return FMU_ERROR;
    memcpy(m->state, state, STATE_SIZE * sizeof *state);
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
