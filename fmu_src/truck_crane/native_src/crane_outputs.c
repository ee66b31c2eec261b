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

#include "crane_step.h"

#define NQ CRANE_NQ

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
    r_load = d.r + 3 * 14;                /* generator 14: load centre (as simulator.py) */
    r_tip = d.r + 3 * 13;                 /* generator 13: boom tip */
    memcpy(o, q, NQ * sizeof(double));                   /* q[0..17] */
    memcpy(o + 18, qd, NQ * sizeof(double));             /* qd[0..17] */
    for (i = 0; i < 4; i++) {
        o[36 + i] = d.support[i];                         /* S{i}.force */
        o[40 + i] = flag(q[i] <= 0.0);                    /* S{i}.lifted */
    }
    s_min = min4_nan(d.support);
    o[44] = s_min;                                        /* stability.min_support_force */
    o[45] = s_min / (crane_carried_weight(m, d.on_ground, d.rope) / 4.0);   /* stability.margin */
    o[46] = flag(tipped);                                 /* stability.tipped */
    o[47] = d.rope;                                       /* rope.force */
    o[48] = flag(d.rope <= 0.0);                          /* rope.slack */
    for (i = 0; i < 3; i++) {
        o[49 + i] = r_load[i];                            /* load.x, y, z */
        o[53 + i] = r_tip[i];                             /* boom.tip.x, y, z */
    }
    o[52] = flag(d.on_ground);                            /* load.on_ground */
    o[56] = q[8] * q[15];                                 /* boom.deflection_vertical */
    o[57] = q[7] * q[15];                                 /* boom.deflection_horizontal */
    o[58] = q[14];                                        /* bearing.tilt */
    o[59] = m->bearing_stiffness * (q[14] + m->bearing_beta * qd[14]);   /* bearing.moment */
    o[60] = d.lc;                                         /* luff.cylinder_length */
    o[61] = d.dlc * qd[12];                               /* luff.cylinder_velocity */
    o[62] = d.drive[12] / d.dlc;                          /* luff.cylinder_force_required */
    o[63] = d.drive[11];                                  /* slew.drive_torque */
    o[64] = d.drive[12];                                  /* luff.drive_torque */
    o[65] = d.rope / m->falls;                            /* hoist.drive_force */
    o[66] = d.drive[15];                                  /* telescope.drive_force */
    o[67] = x[CRANE_I_LU];                                /* hoist.rope_unstretched */
    o[68] = flag(d.at_stop);                              /* drive.at_end_stop */
    o[69] = d.T;                                          /* energy.kinetic */
    o[70] = d.V;                                          /* energy.potential */
    o[71] = x[CRANE_I_ED];                                /* energy.dissipated */
    o[72] = x[CRANE_I_EI];                                /* energy.input */
    o[73] = q[8] - m->q8_unloaded;                        /* boom.dip_vertical_paper */
    for (i = 0; i < 4; i++)
        o[74 + i] = d.support[i] / m->pad_area;           /* S{i}.pressure */
    o[78] = flag(max4_nan(o + 74) > m->allowable_pressure);   /* ground.pressure_exceeded */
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
    for (i = 0; i < CRANE_NU; i++) {
        if (!isfinite(u[i])) {
            info->index = i;
            return CRANE_ADVANCE_BAD_INPUT;
        }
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
