/* CraneController in C: crane_parts/crane_controller.py line by line (the Python model
 * is the reference: same operations in the same order, numpy's interp and sum as numpy
 * computes them), and the slave adapter of crane_fmi/slaves/crane_controller_slave.py
 * as FmuModel hooks.
 *
 * State [luff_integral, limiter_factor, slew_cmd, latched, filtered_fraction].
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#endif
#include <math.h>
#include <string.h>

#include "CraneController_config.h"
#include "fmu_model.h"

#define VALVE_COMMAND 1
#define SPEED_COMMAND 2
#define POINTS 4                    /* crane_fmi.tables.crane_controller.PROFILE_POINTS */
enum { LUFF, SLEW, HOIST, TELESCOPE, PROFILES };    /* PROFILE_NAMES order */

typedef struct {
    double times[POINTS], values[POINTS];
} Profile;

/* CraneControllerParameters */
typedef struct {
    Profile profiles[PROFILES];
    int luff_output_mode;
    double luff_kp, luff_ki, luff_max_speed, slew_kp, slew_max_acceleration;
    int limiter_enabled;
    double limiter_threshold_fraction, limiter_ramp_time, limiter_dynamic_allowance, limiter_release_margin,
        limiter_release_filter_time;
} Parameters;

typedef struct {
    Parameters p;
    double state[5];
} CraneController;

static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* numpy.interp(x, times, values) for four points (numpy's compiled_base.c: the linear
 * search of binary_search_with_guess for short tables, an exact hit returns its value) */
static double profile_at(const Profile *pr, double x)
{
    const double *xp = pr->times, *fp = pr->values;
    if (isnan(x))
        return x;
    if (x > xp[POINTS - 1])
        return fp[POINTS - 1];
    if (x < xp[0])
        return fp[0];
    int j = 1;
    while (j < POINTS && x >= xp[j])
        j++;
    j -= 1;
    if (j == POINTS - 1 || xp[j] == x)
        return fp[j];
    double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    double r = slope * (x - xp[j]) + fp[j];
    if (isnan(r)) {                 /* numpy: try from the other end */
        r = slope * (x - xp[j + 1]) + fp[j + 1];
        if (isnan(r) && fp[j] == fp[j + 1])
            r = fp[j];
    }
    return r;
}

/* support_fraction: min over mean (numpy's sum of four: left to right) */
static double support_fraction(const double s[4])
{
    double total = 0.0, least = s[0];
    for (int i = 0; i < 4; i++)
        total += s[i];
    for (int i = 1; i < 4; i++)
        if (s[i] < least)
            least = s[i];
    if (total <= 0.0)
        return 1.0;
    return least / (total / 4.0);
}

static const unsigned PROFILE_T[PROFILES][POINTS] = {
    {VR_LUFF_PROFILE_T1, VR_LUFF_PROFILE_T2, VR_LUFF_PROFILE_T3, VR_LUFF_PROFILE_T4},
    {VR_SLEW_PROFILE_T1, VR_SLEW_PROFILE_T2, VR_SLEW_PROFILE_T3, VR_SLEW_PROFILE_T4},
    {VR_HOIST_PROFILE_T1, VR_HOIST_PROFILE_T2, VR_HOIST_PROFILE_T3, VR_HOIST_PROFILE_T4},
    {VR_TELESCOPE_PROFILE_T1, VR_TELESCOPE_PROFILE_T2, VR_TELESCOPE_PROFILE_T3, VR_TELESCOPE_PROFILE_T4}};
static const unsigned PROFILE_V[PROFILES][POINTS] = {
    {VR_LUFF_PROFILE_V1, VR_LUFF_PROFILE_V2, VR_LUFF_PROFILE_V3, VR_LUFF_PROFILE_V4},
    {VR_SLEW_PROFILE_V1, VR_SLEW_PROFILE_V2, VR_SLEW_PROFILE_V3, VR_SLEW_PROFILE_V4},
    {VR_HOIST_PROFILE_V1, VR_HOIST_PROFILE_V2, VR_HOIST_PROFILE_V3, VR_HOIST_PROFILE_V4},
    {VR_TELESCOPE_PROFILE_V1, VR_TELESCOPE_PROFILE_V2, VR_TELESCOPE_PROFILE_V3, VR_TELESCOPE_PROFILE_V4}};

/* The slave's initialize_model builds the profiles (Profile.__post_init__ checks each,
 * in PROFILE_UNITS order) and CraneControllerParameters (its check). */
static int read_parameters(Parameters *p, const double *v, FmuContext *ctx)
{
    for (int c = 0; c < PROFILES; c++) {
        Profile *pr = &p->profiles[c];
        for (int k = 0; k < POINTS; k++)
            pr->times[k] = v[PROFILE_T[c][k]], pr->values[k] = v[PROFILE_V[c][k]];
        for (int k = 0; k + 1 < POINTS; k++)
            if (pr->times[k + 1] - pr->times[k] < 0.0) {
                char t[POINTS][FMU_NUMBER_TEXT];
                for (int i = 0; i < POINTS; i++)
                    fmu_repr(pr->times[i], t[i]);
                fmu_why(ctx, "ValueError: profile times must be non-decreasing, got [%s, %s, %s, %s]", t[0], t[1],
                        t[2], t[3]);
                return 0;
            }
    }
    p->luff_output_mode = (int)v[VR_LUFF_OUTPUT_MODE];
    p->luff_kp = v[VR_LUFF_KP];
    p->luff_ki = v[VR_LUFF_KI];
    p->luff_max_speed = v[VR_LUFF_MAX_SPEED];
    p->slew_kp = v[VR_SLEW_KP];
    p->slew_max_acceleration = v[VR_SLEW_MAX_ACCELERATION];
    p->limiter_enabled = v[VR_LIMITER_ENABLED] != 0.0;
    p->limiter_threshold_fraction = v[VR_LIMITER_THRESHOLD_FRACTION];
    p->limiter_ramp_time = v[VR_LIMITER_RAMP_TIME];
    p->limiter_dynamic_allowance = v[VR_LIMITER_DYNAMIC_ALLOWANCE];
    p->limiter_release_margin = v[VR_LIMITER_RELEASE_MARGIN];
    p->limiter_release_filter_time = v[VR_LIMITER_RELEASE_FILTER_TIME];
    /* CraneControllerParameters.check */
    if (p->luff_output_mode != VALVE_COMMAND && p->luff_output_mode != SPEED_COMMAND) {
        fmu_why(ctx, "ValueError: luff output mode must be 1 (valve) or 2 (speed), got %d", p->luff_output_mode);
        return 0;
    }
    if (p->limiter_release_filter_time <= 0.0) {
        fmu_why(ctx, "ValueError: the limiter release filter time must be positive");
        return 0;
    }
    if (p->limiter_dynamic_allowance < 0.0 || p->limiter_release_margin < 0.0) {
        fmu_why(ctx, "ValueError: limiter allowance and release margin must not be negative");
        return 0;
    }
    if (p->limiter_ramp_time <= 0.0 || p->luff_max_speed <= 0.0 || p->slew_max_acceleration <= 0.0) {
        fmu_why(ctx, "ValueError: ramp time, max speed and max acceleration must be positive");
        return 0;
    }
    return 1;
}

static int limiter_is_active(const Parameters *p, const double supports[4], int latched, double filtered)
{
    double trip = p->limiter_threshold_fraction + p->limiter_dynamic_allowance;
    double f = support_fraction(supports);
    if (!p->limiter_enabled)
        return 0;
    if (latched && !isnan(filtered))
        return f < trip || filtered < trip + p->limiter_release_margin;
    return f < trip;
}

/* CraneController.update and the slave's _update: new state, outputs into v */
static void update(CraneController *m, double *v, double time, double step_size)
{
    const Parameters *p = &m->p;
    double integral = m->state[0], factor = m->state[1], slew_cmd = m->state[2], latched = m->state[3],
           filtered = m->state[4];
    double supports[4] = {v[VR_S0_FORCE], v[VR_S1_FORCE], v[VR_S2_FORCE], v[VR_S3_FORCE]};
    double luff_angle = v[VR_LUFF_ANGLE], slew_rate = v[VR_SLEW_RATE];
    double f = support_fraction(supports);
    if (isnan(filtered))
        /* seeded by the first real step: the zero-length update at start-up sees the
         * inputs before the crane's outputs have arrived */
        filtered = step_size > 0.0 ? f : NAN;
    else
        filtered += (f - filtered) * py_min(step_size / p->limiter_release_filter_time, 1.0);
    int active = limiter_is_active(p, supports, latched > 0.5, filtered);
    double rate = step_size / p->limiter_ramp_time;
    factor = active ? py_max(factor - rate, 0.0) : py_min(factor + rate, 1.0);

    double hoist = profile_at(&p->profiles[HOIST], time);
    double telescope = profile_at(&p->profiles[TELESCOPE], time);
    if (hoist > 0.0)
        hoist *= factor;
    if (telescope > 0.0)
        telescope *= factor;

    double reference = profile_at(&p->profiles[LUFF], time);
    double error = reference - luff_angle;
    double limit = p->luff_output_mode == VALVE_COMMAND ? 1.0 : p->luff_max_speed;
    double raw = p->luff_kp * error + p->luff_ki * integral;
    double command = py_min(py_max(raw, -limit), limit);
    int blocked = command < 0.0 && factor < 1.0;
    if (command < 0.0)
        command *= factor;
    int saturated_same_way = (raw > limit && error > 0.0) || (raw < -limit && error < 0.0);
    if (!(saturated_same_way || blocked))
        integral += error * step_size;

    double slew_ref = profile_at(&p->profiles[SLEW], time);
    double target = slew_ref + p->slew_kp * (slew_ref - slew_rate);
    double dmax = p->slew_max_acceleration * step_size;
    slew_cmd += py_min(py_max(target - slew_cmd, -dmax), dmax);

    double valve = p->luff_output_mode == VALVE_COMMAND ? command : 0.0;
    double luff_speed = p->luff_output_mode == SPEED_COMMAND ? command : 0.0;
    v[VR_HOIST_SPEED_CMD] = hoist;
    v[VR_LUFF_SPEED_CMD] = luff_speed;
    v[VR_SLEW_SPEED_CMD] = slew_cmd;
    v[VR_TELESCOPE_SPEED_CMD] = telescope;
    v[VR_VALVE_COMMAND] = valve;
    v[VR_LIMITER_ACTIVE] = active ? 1.0 : 0.0;
    v[VR_LIMITER_FACTOR] = factor;
    v[VR_LIMITER_MIN_SUPPORT_FRACTION] = support_fraction(supports);
    v[VR_LUFF_ANGLE_REFERENCE] = reference;
    m->state[0] = integral, m->state[1] = factor, m->state[2] = slew_cmd, m->state[3] = active ? 1.0 : 0.0;
    m->state[4] = filtered;
}

/* ---- hooks ------------------------------------------------------------------------- */

static FmuResult initialize(void *model, FmuContext *ctx)
{
    CraneController *m = model;
    if (!read_parameters(&m->p, ctx->values, ctx))
        return FMU_ERROR;
    /* initial_state: integrator empty, limiter open, slew command at its profile start */
    m->state[0] = 0.0, m->state[1] = 1.0, m->state[2] = profile_at(&m->p.profiles[SLEW], -INFINITY);
    m->state[3] = 0.0, m->state[4] = NAN;
    update(m, ctx->values, ctx->time, 0.0);     /* outputs at the start time */
    return FMU_OK;
}

static FmuResult do_step(void *model, FmuContext *ctx, double t, double h)
{
    update(model, ctx->values, t, h);
    return FMU_OK;
}

static size_t state_size(const void *model)
{
    (void)model;
    return 5;
}

static void get_state(const void *model, double *state)
{
    memcpy(state, ((const CraneController *)model)->state, 5 * sizeof *state);
}

static FmuResult set_state(void *model, FmuContext *ctx, const double *state, size_t n)
{
    CraneController *m = model;
    if (n != 5) {
        fmu_why(ctx, "ValueError: model state has %lu numbers, expected 5", (unsigned long)n);
        return FMU_ERROR;
    }
    /* the filtered support fraction (last) is NaN until the limiter first trips */
    for (size_t i = 0; i < n; i++)
        if (i + 1 < n ? !isfinite(state[i]) : isinf(state[i])) {
            fmu_why(ctx, "ValueError: model state holds non-finite numbers");
            return FMU_ERROR;
        }
    memcpy(m->state, state, 5 * sizeof *state);
    return FMU_OK;
}

static const FmuVariable variables[FMU_N_VARIABLES] = {FMU_VARIABLE_TABLE};

const FmuModel fmu_model = {
    .identifier = FMU_MODEL_IDENTIFIER,
    .guid = FMU_GUID,
    .state_identity = FMU_STATE_IDENTITY,
    .n_variables = FMU_N_VARIABLES,
    .variables = variables,
    .instance_size = sizeof(CraneController),
    .initialize = initialize,
    .do_step = do_step,
    .state_size = state_size,
    .get_state = get_state,
    .set_state = set_state,
};
