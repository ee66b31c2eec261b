/* CraneModel.__init__ in C: the model store (struct crane_model and the arrays it
 * points to) for one resolved parameter set.
 *
 * Which C function mirrors which Python (tests/test_native_build_model.py compares the
 * store field by field with the struct native.NativeStepper fills from a CraneModel):
 *
 *     kinematic_vector()      model.kinematic_vector
 *     upper_moment_matrix()   model.upper_moment_matrix (upper_bodies inlined)
 *     chassis_mass_matrix()   CraneModel.M_chassis (J^T diag(m) J of the chassis kernel)
 *     total_mass()            parameters.total_mass (Python 3.11's sum: left to right)
 *     start_lead_length()     CraneModel.lead_length(start_coordinates())
 *     set_drives()            CraneModel.drives and drives_slack
 *     crane_model_new()       CraneModel.__init__ and NativeStepper.__init__'s struct
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "crane_build.h"
#include "crane_params_table.h"

/* the generated kernels (generated/crane_eom.c) */
void crane_generators(const double *q, const double *qd, const double *p, double *r, double *J, double *gam);
void crane_chassis(const double *q, const double *p, double *m, double *r, double *J);
void crane_point_masses(const double *p, double *m);

/* the table and the model were generated for the sizes crane_step.h and crane_build.h use */
typedef char crane_check_np[(CRANE_NP_NAMES == CRANE_NP) ? 1 : -1];
typedef char crane_check_nq[(CRANE_MODEL_NQ == CRANE_NQ) ? 1 : -1];
typedef char crane_check_ngen[(CRANE_MODEL_NGEN == CRANE_NGEN) ? 1 : -1];
typedef char crane_check_points[(CRANE_NPOINT_MASSES == CRANE_NGEN - 4) ? 1 : -1];

#define NQ CRANE_NQ
#define NG CRANE_NGEN
#define V(name) (v[CRANE_PAR_##name])

int crane_model_store_size(void) { return (int)sizeof(crane_model_store); }

/* ---- the upper structure: (mass, centre, own second moments) of model.upper_bodies */
typedef struct upper_body {
    double m, c[3], theta[3];
} upper_body;

static void upper_bodies(const double *v, upper_body b[4])
{
    const double cw = V(counterweight_mass);
    int a;
    memset(b, 0, 4 * sizeof *b);
    b[0].m = V(upper_cab_mass);
    b[0].c[0] = V(upper_cab_x), b[0].c[1] = V(upper_cab_y), b[0].c[2] = V(upper_cab_z);
    b[1].m = V(upper_drive_mass);
    b[1].c[0] = V(upper_drive_x), b[1].c[1] = V(upper_drive_y), b[1].c[2] = V(upper_drive_z);
    b[2].m = V(upper_stand_mass);
    b[2].c[0] = V(upper_stand_x), b[2].c[1] = 0.0, b[2].c[2] = V(upper_stand_z);
    b[3].m = cw;
    b[3].c[0] = V(counterweight_x), b[3].c[1] = 0.0, b[3].c[2] = V(counterweight_z);
    for (a = 0; a < 3; a++)     /* cw * size**2 / 12 */
        b[3].theta[a] = cw * pow(v[CRANE_PAR_counterweight_size_x + a], 2.0) / 12;
}

/* W (4x4, row-major in a 4-wide block of the NG x NG matrix) over [origin, e1, e2, e3] */
static void upper_moment_matrix(const double *v, double *W)
{
    upper_body b[4];
    int k, i, j;
    upper_bodies(v, b);
    for (k = 0; k < 4; k++) {
        const double c1[4] = {1.0, b[k].c[0], b[k].c[1], b[k].c[2]};
        for (i = 0; i < 4; i++)             /* W += m * outer(c1, c1) */
            for (j = 0; j < 4; j++)
                W[i * NG + j] += b[k].m * (c1[i] * c1[j]);
        for (i = 1; i < 4; i++)             /* W[1:, 1:] += diag(theta) */
            for (j = 1; j < 4; j++)
                W[i * NG + j] += (i == j) ? b[k].theta[i - 1] : 0.0;
    }
}

static void kinematic_vector(const double *v, double *p)
{
    const int tyres = V(support_mode) == 1;
    upper_body b[4];
    double m_u = 0.0, s_u[3] = {0.0, 0.0, 0.0};
    int k, a;
    upper_bodies(v, b);
    for (k = 0; k < 4; k++) {               /* sum(m), sum(m * c): left to right */
        m_u += b[k].m;
        for (a = 0; a < 3; a++)
            s_u[a] += b[k].m * b[k].c[a];
    }
    p[CRANE_P_xF] = tyres ? V(support_tyre_front_x) : V(support_outrigger_front_x);
    p[CRANE_P_xR] = tyres ? V(support_tyre_rear_x) : V(support_outrigger_rear_x);
    p[CRANE_P_bY] = (tyres ? V(support_tyre_track) : V(support_outrigger_span)) / 2;
    p[CRANE_P_h_ch] = V(chassis_height);
    p[CRANE_P_x_t] = V(turntable_x);
    p[CRANE_P_h_t] = V(turntable_height);
    p[CRANE_P_x_f] = V(boom_foot_x);
    p[CRANE_P_z_f] = V(boom_foot_z);
    p[CRANE_P_L0] = V(boom_length_min);
    p[CRANE_P_l_sec] = V(boom_section_length);
    p[CRANE_P_gap_mid] = CRANE_GAP_MID;
    p[CRANE_P_m_base] = V(boom_base_mass);
    p[CRANE_P_m_mid] = V(boom_middle_mass);
    p[CRANE_P_m_fly] = V(boom_fly_mass);
    p[CRANE_P_m_head] = V(boom_head_mass);
    p[CRANE_P_m_hook] = V(load_hook_mass);
    p[CRANE_P_m_u] = m_u;
    p[CRANE_P_s_ux] = s_u[0];
    p[CRANE_P_s_uy] = s_u[1];
    p[CRANE_P_s_uz] = s_u[2];
    p[CRANE_P_m_FB] = V(chassis_front_beam_mass);
    p[CRANE_P_m_RB] = V(chassis_rear_beam_mass);
    p[CRANE_P_m_LB] = V(chassis_long_beam_mass);
    p[CRANE_P_m_out] = V(outrigger_mass);
    p[CRANE_P_m_cab] = V(chassis_cab_mass);
    p[CRANE_P_x_cab] = V(chassis_cab_x);
    p[CRANE_P_y_cab] = V(chassis_cab_y);
    p[CRANE_P_z_cab] = V(chassis_cab_z);
    p[CRANE_P_m_cd] = V(chassis_drive_mass);
    p[CRANE_P_x_cd] = V(chassis_drive_x);
    p[CRANE_P_y_cd] = V(chassis_drive_y);
    p[CRANE_P_z_cd] = V(chassis_drive_z);
    p[CRANE_P_EI_F] = V(chassis_front_beam_EI);
    p[CRANE_P_EI_R] = V(chassis_rear_beam_EI);
    p[CRANE_P_EI_L] = V(chassis_long_beam_EI);
    p[CRANE_P_k_tor] = V(chassis_torsion_stiffness);
    p[CRANE_P_c14] = V(bearing_stiffness);
    p[CRANE_P_EI_v] = V(boom_EI_vertical);
    p[CRANE_P_EI_h] = V(boom_EI_horizontal);
    p[CRANE_P_g] = V(environment_gravity);
    p[CRANE_P_x_A] = V(luff_cylinder_base_x);
    p[CRANE_P_z_A] = V(luff_cylinder_base_z);
    p[CRANE_P_s_B] = V(luff_cylinder_boom_s);
    p[CRANE_P_d_B] = V(luff_cylinder_boom_d);
    p[CRANE_P_beta_ch] = V(chassis_damping_beta);
    p[CRANE_P_beta_b] = V(boom_damping_beta);
    p[CRANE_P_beta_14] = V(bearing_damping_beta);
    p[CRANE_P_c_cyl] = V(luff_cylinder_damping);
    p[CRANE_P_m_load] = V(load_mass);
}

/* M_chassis = J^T diag(m) J of the chassis points at q = 0 (their Jacobians are
 * constant); summed over the points' rows in order (numpy's matmul sums in its own
 * order: the two agree to rounding, not to the bit). */
static int chassis_mass_matrix(const double *p, double *M)
{
    const int rows = 3 * CRANE_NCHASSIS;
    double q[NQ], m[CRANE_NCHASSIS], r[3 * CRANE_NCHASSIS], *J;
    int i, j, k;
    J = malloc(sizeof(double) * (size_t)rows * NQ);
    if (J == NULL)
        return 1;
    memset(q, 0, sizeof q);
    crane_chassis(q, p, m, r, J);
    for (i = 0; i < NQ; i++)
        for (j = 0; j < NQ; j++) {
            double s = 0.0;
            for (k = 0; k < rows; k++)
                s += J[k * NQ + i] * (m[k / 3] * J[k * NQ + j]);
            M[i * NQ + j] = s;
        }
    free(J);
    return 0;
}

/* parameters.total_mass: crane, hook and load [kg], summed left to right as Python
 * 3.11's sum() does (3.12's compensated sum may differ in the last bit) */
static double total_mass(const double *v)
{
    static const int names[] = {
        CRANE_PAR_outrigger_mass, CRANE_PAR_outrigger_mass, CRANE_PAR_outrigger_mass,
        CRANE_PAR_outrigger_mass, CRANE_PAR_chassis_front_beam_mass, CRANE_PAR_chassis_rear_beam_mass,
        CRANE_PAR_chassis_long_beam_mass, CRANE_PAR_chassis_cab_mass, CRANE_PAR_chassis_drive_mass,
        CRANE_PAR_upper_cab_mass, CRANE_PAR_upper_drive_mass, CRANE_PAR_upper_stand_mass,
        CRANE_PAR_counterweight_mass, CRANE_PAR_boom_base_mass, CRANE_PAR_boom_middle_mass,
        CRANE_PAR_boom_fly_mass, CRANE_PAR_boom_head_mass, CRANE_PAR_load_mass, CRANE_PAR_load_hook_mass};
    double s = 0.0;
    size_t k;
    for (k = 0; k < sizeof names / sizeof names[0]; k++)
        s += v[names[k]];
    return s;
}

/* CraneModel.lead_length: tip -> winch drum at q (the arithmetic of crane_step.c's
 * model_lead); crane_statics.c uses it too */
double crane_lead_length(const crane_model *m, const double *q)
{
    double qd[NQ], r[3 * NG], J[3 * NG * NQ], gam[3 * NG], dv[3];
    const double *dr = m->drum;
    int i;
    memset(qd, 0, sizeof qd);
    crane_generators(q, qd, m->p, r, J, gam);
    for (i = 0; i < 3; i++)
        dv[i] = r[3 * m->g_origin + i] + (r[3 * 1 + i] * dr[0] + r[3 * 2 + i] * dr[1] + r[3 * 3 + i] * dr[2]) -
                r[3 * m->g_tip + i];
    return sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]);
}

/* CraneModel.lead_length(start_coordinates()): the drives at their start parameters
 * and no deformation */
static double start_lead_length(const crane_model *m, const double *v)
{
    double q[NQ];
    memset(q, 0, sizeof q);
    q[11] = V(slew_angle_start);
    q[12] = V(luff_angle_start);
    q[15] = V(boom_length_start);
    q[13] = V(hoist_rope_length_start);
    return crane_lead_length(m, q);
}

/* CraneModel.drives (kin, free_ of the struct) and drives_slack (the store's) */
static void set_drives(crane_model_store *s, const double *v)
{
    crane_model *m = &s->m;
    int is_kin[NQ] = {0}, i;
    if (V(slew_mode) == CRANE_KINEMATIC)
        is_kin[11] = 1;
    if (V(luff_mode) == CRANE_KINEMATIC)
        is_kin[12] = 1;
    if (V(telescope_mode) == CRANE_KINEMATIC)
        is_kin[15] = 1;
    if (m->hoist_mode == CRANE_KINEMATIC)
        is_kin[13] = 1;
    if (!m->tyres || V(travel_mode) == CRANE_KINEMATIC)
        is_kin[16] = is_kin[17] = 1;        /* on outriggers the carrier is anchored */
    m->n_kin = m->n_free = s->n_kin_slack = s->n_free_slack = 0;
    for (i = 0; i < NQ; i++) {
        if (is_kin[i])
            m->kin[m->n_kin++] = i;
        else
            m->free_[m->n_free++] = i;
        /* a rigid rope gone slack: q13 leaves the winch's constraint */
        if (is_kin[i] && i != 13)
            s->kin_slack[s->n_kin_slack++] = i;
        else
            s->free_slack[s->n_free_slack++] = i;
    }
}

void crane_model_rebind(crane_model_store *s)
{
    if (s == NULL)
        return;
    s->m.p = s->p;
    s->m.W = s->W;
    s->m.M_chassis = s->M_chassis;
    s->m.C_modal = s->C_modal;
}

static int build(crane_model_store *s)
{
    crane_model *m = &s->m;
    const double *v = s->par;
    int i;
    crane_model_rebind(s);
    kinematic_vector(v, s->p);
    if (chassis_mass_matrix(s->p, s->M_chassis))
        return 1;
    upper_moment_matrix(v, s->W);
    {
        double pm[CRANE_NPOINT_MASSES];
        crane_point_masses(s->p, pm);
        for (i = 0; i < CRANE_NPOINT_MASSES; i++)
            s->W[(4 + i) * NG + 4 + i] = pm[i];
    }
    m->tyres = V(support_mode) == 1;
    if (m->tyres) {
        m->k_sup = V(tyre_stiffness);
        m->c_sup = V(tyre_damping);
    } else {        /* ground and outrigger in series */
        const double kg = V(ground_stiffness), ko = V(outrigger_stiffness);
        m->k_sup = 1.0 / (1.0 / kg + 1.0 / ko);
        m->c_sup = pow(m->k_sup, 2.0) * (V(ground_damping) / pow(kg, 2.0) + V(outrigger_damping) / pow(ko, 2.0));
    }
    m->m_hook_load = V(load_mass) + V(load_hook_mass);
    m->weight = total_mass(v) * V(environment_gravity);
    m->weight_hook_load = m->m_hook_load * V(environment_gravity);
    m->weight_self = m->weight - m->weight_hook_load;
    m->hoist_mode = (int)V(hoist_mode);
    m->falls = (int)V(hoist_falls);
    m->drum[0] = V(hoist_drum_x);
    m->drum[1] = V(hoist_drum_y);
    m->drum[2] = V(hoist_drum_z);
    m->ground_contact_z = V(load_ground_level) + V(load_centre_height);
    m->g_origin = CRANE_G_ORIGIN;
    m->g_tip = CRANE_G_TIP;
    m->g_load = CRANE_G_LOAD;
    m->g_boom_mid = CRANE_G_BOOM_MID;
    m->lead_ref = 0.0;
    m->lead_ref = start_lead_length(m, v);
    set_drives(s, v);
    m->tau = V(drive_time_constant);
    /* CraneModel.limits and .accel (the other coordinates stay 0) */
    m->lo[11] = -HUGE_VAL, m->hi[11] = HUGE_VAL;
    m->lo[12] = V(boom_angle_min), m->hi[12] = V(boom_angle_max);
    m->lo[13] = CRANE_ROPE_MIN, m->hi[13] = CRANE_ROPE_MAX;
    m->lo[15] = V(boom_length_min), m->hi[15] = V(boom_length_max);
    m->lo[16] = m->lo[17] = -HUGE_VAL;
    m->hi[16] = m->hi[17] = HUGE_VAL;
    m->accel[11] = V(slew_max_accel);
    m->accel[12] = V(luff_max_accel);
    m->accel[13] = V(hoist_max_accel);
    m->accel[15] = V(telescope_max_accel);
    m->accel[16] = m->accel[17] = V(travel_max_accel);
    /* the rest of NativeStepper.__init__'s struct: the fields that are one parameter
     * each come from layout.py (generated), the others from here */
    CRANE_FILL_PARAMETERS(m, s->par);
    m->rope_min = CRANE_ROPE_MIN;
    m->rope_max = CRANE_ROPE_MAX;
    m->wind_cos = cos(V(wind_direction));
    m->wind_sin = sin(V(wind_direction));
    m->eps_rot = CRANE_EPS_ROT;
    m->eps_lin = CRANE_EPS_LIN;
    m->eps_slide = CRANE_EPS_SLIDE;
    m->damping_ramp = CRANE_DAMPING_RAMP;
    m->q8_unloaded = 0.0;               /* set by the FMU after the statics */
    m->pad_area = m->tyres ? V(support_pad_area_tyre) : V(support_pad_area_outrigger);
    return 0;
}

crane_model_store *crane_model_new(const double *par, char *msg, size_t n)
{
    crane_model_store *s;
    double *v;
    int i;
    if (crane_params_check(par, msg, n))
        return NULL;
    /* one block: the store, then its parameters (crane_model_free frees both) */
    s = calloc(1, sizeof *s + sizeof(double) * CRANE_NPAR);
    if (s == NULL) {
        if (msg != NULL && n > 0)
            snprintf(msg, n, "out of memory for the crane model");
        return NULL;
    }
    v = (double *)(s + 1);
    for (i = 0; i < CRANE_NPAR; i++)    /* resolve_parameters' values: ints without a sign on 0 */
        v[i] = crane_param_table()[i].is_integer ? par[i] + 0.0 : par[i];
    s->par = v;
    if (build(s)) {
        free(s);
        if (msg != NULL && n > 0)
            snprintf(msg, n, "out of memory for the crane model");
        return NULL;
    }
    return s;
}

void crane_model_free(crane_model_store *s)
{
    free(s);
}
