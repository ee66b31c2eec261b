/* Output vector and whole communication step of the truck crane in C.
 *
 * crane_outputs() mirrors CraneSimulator._compute_outputs (simulator.py) entry by
 * entry, in the layout of signals.OUTPUTS; crane_advance() mirrors the checks of
 * CraneSimulator.step around the RK4 loop (crane_step), so that the FMU's
 * communication step is one native call. Same arithmetic order as the Python code:
 * the two agree bit for bit (tests/test_native_outputs.py).
 */
#include <math.h>
#include <string.h>

#include "crane_output_index.h"
#include "crane_step.h"

#define NQ CRANE_NQ

/* the families this file copies and loops over have the sizes it assumes */
typedef char crane_assert_q_family[CRANE_OUT_q_N == NQ && CRANE_OUT_qd_N == NQ ? 1 : -1];
typedef char crane_assert_support_families[CRANE_OUT_S_force_N == 4 && CRANE_OUT_S_lifted_N == 4
                                           && CRANE_OUT_S_pressure_N == 4 ? 1 : -1];

/* simulator.SIDES: front, rear, left, right support pairs */
static const int SIDES[4][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}};

int crane_advance_info_size(void) { return (int)sizeof(crane_advance_info); }

double crane_carried_weight(const crane_model *m, int on_ground, double f_rope)
{
    double f;
    if (!on_ground)
        return m->weight_self + m->weight_hook_load;
    f = f_rope > 0.0 ? f_rope : 0.0;
    return m->weight_self + (f < m->weight_hook_load ? f : m->weight_hook_load);
}

/* numpy's min of four values: NaN if any is NaN */
static double min4_nan(const double *s)
{
    double v = s[0];
    int i;
    for (i = 0; i < 4; i++) {
        if (isnan(s[i]))
            return s[i];
        if (s[i] < v)
            v = s[i];
    }
    return v;
}

/* numpy's max of four values: NaN if any is NaN */
static double max4_nan(const double *s)
{
    double v = s[0];
    int i;
    for (i = 0; i < 4; i++) {
        if (isnan(s[i]))
            return s[i];
        if (s[i] > v)
            v = s[i];
    }
    return v;
}

static double flag(int b) { return b ? 1.0 : 0.0; }

/* crane_outputs, also returning the evaluation x' = f(x, u) it comes from and whether
 * its mass matrix was singular. */
static int outputs_and_rhs(const crane_model *m, const double *x, const double *u, int tipped,
                           double *o, double *xdot, int *singular)
{
    const double *q = x, *qd = x + NQ;
    const double *r_load, *r_tip;
    double s_min;
    crane_diag d;
    int i;

    *singular = crane_evaluate(m, x, u, xdot, &d);   /* singular M: NaN drive forces, caught below */
    r_load = d.r + 3 * m->g_load;         /* load centre (simulator.py: generator 14) */
    r_tip = d.r + 3 * m->g_tip;           /* boom tip (generator 13) */
    memcpy(o + CRANE_OUT_q(0), q, NQ * sizeof(double));
    memcpy(o + CRANE_OUT_qd(0), qd, NQ * sizeof(double));
    for (i = 0; i < 4; i++) {
        o[CRANE_OUT_S_force(i)] = d.support[i];
        o[CRANE_OUT_S_lifted(i)] = flag(q[i] <= 0.0);
    }
    s_min = min4_nan(d.support);
    o[CRANE_OUT_stability_min_support_force] = s_min;
    o[CRANE_OUT_stability_margin] = s_min / (crane_carried_weight(m, d.on_ground, d.rope) / 4.0);
    o[CRANE_OUT_stability_tipped] = flag(tipped);
    o[CRANE_OUT_rope_force] = d.rope;
    o[CRANE_OUT_rope_slack] = flag(d.rope <= 0.0);
    o[CRANE_OUT_load_x] = r_load[0];
    o[CRANE_OUT_load_y] = r_load[1];
    o[CRANE_OUT_load_z] = r_load[2];
    o[CRANE_OUT_load_on_ground] = flag(d.on_ground);
    o[CRANE_OUT_boom_tip_x] = r_tip[0];
    o[CRANE_OUT_boom_tip_y] = r_tip[1];
    o[CRANE_OUT_boom_tip_z] = r_tip[2];
    o[CRANE_OUT_boom_deflection_vertical] = q[8] * q[15];
    o[CRANE_OUT_boom_deflection_horizontal] = q[7] * q[15];
    o[CRANE_OUT_bearing_tilt] = q[14];
    o[CRANE_OUT_bearing_moment] = m->bearing_stiffness * (q[14] + m->bearing_beta * qd[14]);
    o[CRANE_OUT_luff_cylinder_length] = d.lc;
    o[CRANE_OUT_luff_cylinder_velocity] = d.dlc * qd[12];
    o[CRANE_OUT_luff_cylinder_force_required] = d.drive[12] / d.dlc;
    o[CRANE_OUT_slew_drive_torque] = d.drive[11];
    o[CRANE_OUT_luff_drive_torque] = d.drive[12];
    o[CRANE_OUT_hoist_drive_force] = d.rope / m->falls;
    o[CRANE_OUT_telescope_drive_force] = d.drive[15];
    o[CRANE_OUT_hoist_rope_unstretched] = x[CRANE_I_LU];
    o[CRANE_OUT_drive_at_end_stop] = flag(d.at_stop);
    o[CRANE_OUT_energy_kinetic] = d.T;
    o[CRANE_OUT_energy_potential] = d.V;
    o[CRANE_OUT_energy_dissipated] = x[CRANE_I_ED];
    o[CRANE_OUT_energy_input] = x[CRANE_I_EI];
    o[CRANE_OUT_boom_dip_vertical_paper] = q[8] - m->q8_unloaded;
    for (i = 0; i < 4; i++)
        o[CRANE_OUT_S_pressure(i)] = d.support[i] / m->pad_area;
    o[CRANE_OUT_ground_pressure_exceeded] = flag(max4_nan(o + CRANE_OUT_S_pressure(0)) > m->allowable_pressure);
    for (i = 0; i < CRANE_NOUT; i++)
        if (!isfinite(o[i]))
            return 0;
    return 1;
}

int crane_outputs(const crane_model *m, const double *x, const double *u, int tipped, double *o)
{
    double xdot[CRANE_NX];
    int singular;
    return outputs_and_rhs(m, x, u, tipped, o, xdot, &singular);
}

int crane_advance(const crane_model *m, double *x, const double *u, double h, double sub_step,
                  int tipped, double *o, crane_advance_info *info)
{
    double xn[CRANE_NX], q_min;
    int i, n, i_min;
    crane_advance_info scratch;
    int finite, singular;

    if (info == NULL) {
        info = &scratch;
        scratch.reuse_valid = 0;
    }
    info->reused = 0;
    info->lift = 0.0;
    info->index = -1;
    info->n_sub = 0;
    if (m == NULL || x == NULL || u == NULL || o == NULL)
        return CRANE_ADVANCE_BAD_INPUT;      /* info->index -1: an argument is missing */
    /* the step's checks but the time, which the caller keeps */
    switch (crane_check_step(0.0, 0.0, h, CRANE_NU, u, NULL, NULL, &info->index)) {
    case CRANE_CHECK_OK:
        break;
    case CRANE_CHECK_STEP_SIZE:
        return CRANE_ADVANCE_BAD_STEP;
    default:
        return CRANE_ADVANCE_BAD_INPUT;
    }
    info->reused = info->reuse_valid && memcmp(info->reuse_x, x, sizeof info->reuse_x) == 0
                   && memcmp(info->reuse_u, u, sizeof info->reuse_u) == 0;
    n = crane_step_from(m, x, u, h, sub_step, info->reused ? info->reuse_xdot : NULL, xn);
    info->n_sub = n;
    for (i = 0; i < CRANE_NX; i++)
        if (!isfinite(xn[i]))
            return CRANE_ADVANCE_NON_FINITE;
    /* lift = -x[:4].min(), i = argmin (first of equal values) */
    q_min = xn[0];
    i_min = 0;
    for (i = 1; i < 4; i++) {
        if (xn[i] < q_min) {
            q_min = xn[i];
            i_min = i;
        }
    }
    info->lift = -q_min;
    info->index = i_min;
    if (-q_min > m->max_lift)
        return CRANE_ADVANCE_LIFT;
    memcpy(x, xn, sizeof xn);
    if (!tipped) {
        for (i = 0; i < 4; i++) {
            const double la = -xn[SIDES[i][0]], lb = -xn[SIDES[i][1]];
            if (la > m->tip_lift && lb > m->tip_lift) {
                tipped = 1;
                break;
            }
        }
    }
    finite = outputs_and_rhs(m, x, u, tipped, o, info->reuse_xdot, &singular);
    info->reuse_valid = !singular;
    memcpy(info->reuse_x, x, sizeof info->reuse_x);
    memcpy(info->reuse_u, u, sizeof info->reuse_u);
    return (tipped ? CRANE_ADVANCE_TIPPED : 0) | (finite ? 0 : CRANE_ADVANCE_OUTPUTS_NAN);
}
