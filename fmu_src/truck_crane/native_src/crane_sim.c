/* CraneSimulator (truck_crane/simulator.py) on the native path, in C: the same steps
 * in the same order, so that a host without Python gets the Python model's numbers.
 *
 *   crane_sim.c                 simulator.py (CraneSimulator)
 *   crane_sim_initialize()      initialize
 *   build_damping()             _build_damping
 *   crane_sim_step()            step + _step_native
 *   hold_end_stops()            _hold_end_stops
 *   crane_sim_outputs()         outputs / outputs_finite (native path)
 *   crane_sim_get/set_state()   state_vector / set_state_vector + set_state
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include "crane_sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "crane_format.h"
#include "crane_input_index.h"
#include "crane_output_index.h"

/* simulator.DAMPING_CONFIG / DAMPING_REBUILD: rebuild the modal damping where slew, luff,
 * hook distance or boom length moved this far from its reference configuration */
static const int DAMPING_CONFIG[4] = {11, 12, 13, 15};

static const char *const INPUT_NAMES[CRANE_NU] = {CRANE_INPUT_NAMES};

const char *crane_sim_input_name(int i)
{
    return i >= 0 && i < CRANE_NU ? INPUT_NAMES[i] : "";
}

static void set_msg(char *msg, size_t n, const char *text)
{
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s", text);
}

crane_sim *crane_sim_new(const double *par, char *msg, size_t n)
{
    crane_sim *sim;
    set_msg(msg, n, "");
    if (par == NULL) {
        set_msg(msg, n, "crane_sim_new: no parameters");
        return NULL;
    }
    sim = calloc(1, sizeof *sim);
    if (sim == NULL) {
        set_msg(msg, n, "crane_sim_new: out of memory");
        return NULL;
    }
    sim->s = crane_model_new(par, msg, n);
    if (sim->s == NULL) {
        free(sim);
        return NULL;
    }
    {
        const crane_model *m = &sim->s->m;
        int k = 0;
        if (m->luff_mode == CRANE_FORCE) {
            sim->stop_i[k] = 12, sim->stop_lo[k] = m->lo[12], sim->stop_hi[k] = m->hi[12];
            k++;
        }
        if (m->tele_mode == CRANE_FORCE) {
            sim->stop_i[k] = 15, sim->stop_lo[k] = m->lo[15], sim->stop_hi[k] = m->hi[15];
            k++;
        }
        if (m->hoist_mode != CRANE_KINEMATIC) {
            sim->stop_i[k] = 13, sim->stop_lo[k] = m->rope_min, sim->stop_hi[k] = INFINITY;
            k++;
        }
        sim->n_stops = k;
    }
    return sim;
}

void crane_sim_free(crane_sim *sim)
{
    if (sim == NULL)
        return;
    crane_model_free(sim->s);
    free(sim);
}

static int build_damping(crane_sim *sim, const double *x, char *msg, size_t n)
{
    double x0[CRANE_NX];
    int i;
    static const double rebuild[4] = {CRANE_DAMPING_REBUILD_SLEW, CRANE_DAMPING_REBUILD_LUFF,
                                      CRANE_DAMPING_REBUILD_HOOK, CRANE_DAMPING_REBUILD_BOOM};
    memcpy(x0, x, sizeof x0);
    for (i = CRANE_NQ; i < 2 * CRANE_NQ; i++)
        x0[i] = 0.0;
    memset(sim->s->C_modal, 0, sizeof sim->s->C_modal);
    if (crane_modal_damping(sim->s, x0, msg, n) != 0)
        return 1;
    memcpy(sim->damping_ref, x0, sizeof x0);
    sim->damping_valid = 1;
    for (i = 0; i < 4; i++) {
        sim->box_lo[i] = x0[DAMPING_CONFIG[i]] - rebuild[i];
        sim->box_hi[i] = x0[DAMPING_CONFIG[i]] + rebuild[i];
    }
    sim->out_valid = 0;
    sim->info.reuse_valid = 0;
    return 0;
}

/* The Python exception a failed start raises (statics: EquilibriumError, or the
 * ParameterError of a rope length only the statics can judge; the eigenproblems of
 * modal damping and sub-step: numpy's LinAlgError), for the FMU's "Class: message". */
static int start_failed(crane_sim *sim, const char *error_class)
{
    sim->error_class = error_class;
    return 1;
}

static const char *statics_error(const char *msg)
{
    return msg != NULL && strncmp(msg, "parameter ", 10) == 0 ? "ParameterError" : "EquilibriumError";
}

int crane_sim_initialize(crane_sim *sim, double t0, char *msg, size_t n, char *warning, size_t wn)
{
    double u0[CRANE_NU], q8;
    crane_model *m;
    int lift_case;
    set_msg(warning, wn, "");
    if (sim == NULL) {
        set_msg(msg, n, "crane_sim_initialize: no simulator");
        return 1;
    }
    sim->error_class = "RuntimeError";
    m = &sim->s->m;
    memset(u0, 0, sizeof u0);
    if (crane_initial_state(sim->s, sim->x, u0, msg, n) != 0)
        return start_failed(sim, statics_error(msg));
    if (m->hoist_mode == CRANE_KINEMATIC) {     /* the rigid rope starts taut: l_w = q13 */
        sim->x[CRANE_I_LU] = sim->x[13];
        sim->x[CRANE_I_VW] = -sim->x[CRANE_NQ + 13];
    }
    lift_case = (int)sim->s->par[crane_param_index("load.lift_case")];
    if (lift_case == 4)
        q8 = sim->x[8];
    else if (crane_unloaded_q8(sim->s, &q8, msg, n) != 0)
        return start_failed(sim, statics_error(msg));
    m->q8_unloaded = q8;
    if (build_damping(sim, sim->x, msg, n) != 0)
        return start_failed(sim, "LinAlgError");
    if (crane_choose_sub_step(sim->s, sim->x, &sim->sub_step, sim->sub_step_cause,
                              sizeof sim->sub_step_cause, msg, n) != 0)
        return start_failed(sim, "LinAlgError");
    crane_sub_step_warning(sim->s, sim->sub_step, sim->sub_step_cause, warning, wn);
    if (m->hoist_mode == CRANE_FORCE)
        sim->u[CRANE_IN_hoist_force] = u0[CRANE_IN_hoist_force];
    sim->t = sim->t0 = t0;
    sim->tipped = 0;
    sim->out_valid = 0;
    sim->initialized = 1;
    return 0;
}

void crane_sim_set_inputs(crane_sim *sim, const double *u)
{
    if (sim == NULL || u == NULL)
        return;
    memcpy(sim->u, u, sizeof sim->u);
    sim->out_valid = 0;
}

static double mechanical_energy(crane_sim *sim)
{
    crane_diag d;
    double xdot[CRANE_NX];
    crane_evaluate(&sim->s->m, sim->x, sim->u, xdot, &d);
    return d.T + d.V;
}

/* Put a coordinate that went past its stop back on it with no speed into it (an
 * inelastic stop; the energy it takes is booked as dissipated). 1 if one moved. */
static int hold_end_stops(crane_sim *sim)
{
    double *x = sim->x, bound[CRANE_NSTOPS], e0;
    int lower[CRANE_NSTOPS], past[CRANE_NSTOPS], k, any = 0;
    static const char *names[CRANE_NQ] = {
        [12] = "luff angle", [13] = "hook (two-blocking: the hook block reached the boom head)",
        [15] = "boom length"};
    sim->stop_event[0] = '\0';
    for (k = 0; k < sim->n_stops; k++) {
        const double xi = x[sim->stop_i[k]];
        past[k] = !(sim->stop_lo[k] <= xi && xi <= sim->stop_hi[k]);
        lower[k] = xi < sim->stop_lo[k];
        bound[k] = lower[k] ? sim->stop_lo[k] : sim->stop_hi[k];
        any |= past[k];
    }
    if (any) {
        e0 = mechanical_energy(sim);
        for (k = 0; k < sim->n_stops; k++) {
            const int i = sim->stop_i[k];
            if (!past[k])
                continue;
            x[i] = bound[k];
            if ((x[CRANE_NQ + i] < 0.0) == lower[k])    /* no speed further into the stop */
                x[CRANE_NQ + i] = 0.0;
        }
        x[CRANE_I_ED] += e0 - mechanical_energy(sim);
        sim->out_valid = 0;
        if (!sim->at_stop) {
            size_t used = 0;
            for (k = 0; k < sim->n_stops; k++) {
                int w;
                if (!past[k])
                    continue;
                w = snprintf(sim->stop_event + used, sizeof sim->stop_event - used,
                             "%s%s at its %s end stop (%g)", used ? ", " : "", names[sim->stop_i[k]],
                             lower[k] ? "lower" : "upper", bound[k]);
                if (w < 0 || (size_t)w >= sizeof sim->stop_event - used)
                    break;
                used += (size_t)w;
            }
        }
    }
    sim->at_stop = 0;
    for (k = 0; k < sim->n_stops; k++) {
        const double xi = x[sim->stop_i[k]];
        if (fabs(xi - sim->stop_lo[k]) < 1e-9 || fabs(xi - sim->stop_hi[k]) < 1e-9)
            sim->at_stop = 1;
    }
    return any;
}

int crane_sim_step(crane_sim *sim, double h, char *msg, size_t n)
{
    char a[CRANE_REPR_MAX], b[CRANE_REPR_MAX];
    crane_model *m;
    int i, r;
    if (sim == NULL || !sim->initialized) {
        set_msg(msg, n, "the simulator is not initialized");
        return 1;
    }
    m = &sim->s->m;
    if (!(h > 0.0 && isfinite(h))) {
        snprintf(msg, n, "step size %s is not a positive finite number", crane_repr(h, a, sizeof a));
        return 1;
    }
    for (i = 0; i < 4; i++) {
        const double xi = sim->x[DAMPING_CONFIG[i]];
        if (!(sim->box_lo[i] <= xi && xi <= sim->box_hi[i])) {
            if (build_damping(sim, sim->x, msg, n) != 0)
                return 1;
            break;
        }
    }
    /* anti-two-block: with the hook block at the boom head, telescoping out is cut off */
    if (sim->at_stop && m->hoist_mode != CRANE_KINEMATIC && fabs(sim->x[13] - m->rope_min) < 1e-9
        && sim->u[CRANE_IN_telescope_speed_cmd] > 0.0) {
        sim->u[CRANE_IN_telescope_speed_cmd] = 0.0;
        sim->out_valid = 0;
    }
    r = crane_advance(m, sim->x, sim->u, h, sim->sub_step, sim->tipped, sim->out, &sim->info);
    if (r < 0) {
        if (r == CRANE_ADVANCE_BAD_INPUT) {
            snprintf(msg, n, "input %s = %s is not finite", INPUT_NAMES[sim->info.index],
                     crane_repr(sim->u[sim->info.index], a, sizeof a));
        } else if (r == CRANE_ADVANCE_NON_FINITE) {
            snprintf(msg, n, "the solution became non-finite in [%s, %s]", crane_repr(sim->t, a, sizeof a),
                     crane_repr(sim->t + h, b, sizeof b));
        } else {
            sim->tipped = 1;
            snprintf(msg, n, "the crane tipped over at t = %.3f s: support S%d lifted %.3f m (beyond "
                     "stability.max_lift = %s m, where the model's small-tilt chassis kinematics end); "
                     "state kept at t = %.3f s", sim->t + h, sim->info.index, sim->info.lift,
                     crane_repr(m->max_lift, a, sizeof a), sim->t);
        }
        /* crane_advance left x and out as they were; the outputs stay those of x */
        return 1;
    }
    sim->t += h;
    sim->tipped = (r & CRANE_ADVANCE_TIPPED) != 0;
    sim->out_valid = 1;
    sim->out_finite = !(r & CRANE_ADVANCE_OUTPUTS_NAN);
    if (sim->n_stops && hold_end_stops(sim))
        sim->out_valid = 0;
    else if (sim->at_stop)
        sim->out[CRANE_OUT_drive_at_end_stop] = 1.0;
    return 0;
}

const double *crane_sim_outputs(crane_sim *sim, int *finite)
{
    if (sim == NULL)
        return NULL;
    if (!sim->out_valid) {
        sim->out_finite = crane_outputs(&sim->s->m, sim->x, sim->u, sim->tipped, sim->out) == 1;
        if (sim->at_stop)
            sim->out[CRANE_OUT_drive_at_end_stop] = 1.0;
        sim->out_valid = 1;
    }
    if (finite != NULL)
        *finite = sim->out_finite;
    return sim->out;
}

void crane_sim_get_state(const crane_sim *sim, double *v)
{
    if (sim == NULL || v == NULL)
        return;
    v[0] = sim->t;
    v[1] = sim->tipped ? 1.0 : 0.0;
    v[2] = sim->sub_step;
    memcpy(v + 3, sim->x, sizeof sim->x);
    memcpy(v + 3 + CRANE_NX, sim->u, sizeof sim->u);
    memcpy(v + 3 + CRANE_NX + CRANE_NU, sim->damping_ref, sizeof sim->damping_ref);
}

int crane_sim_set_state(crane_sim *sim, const double *v, size_t nv, char *msg, size_t n)
{
    char a[CRANE_REPR_MAX], b[CRANE_REPR_MAX];
    const double *ref;
    size_t i;
    if (sim == NULL || (v == NULL && nv > 0)) {
        set_msg(msg, n, "crane state: no simulator or no numbers");
        return 1;
    }
    if (nv != CRANE_SIM_NSTATE) {
        snprintf(msg, n, "crane state has %zu numbers, expected %d", nv, CRANE_SIM_NSTATE);
        return 1;
    }
    for (i = 0; i < nv; i++) {
        if (!isfinite(v[i])) {
            set_msg(msg, n, "crane state holds non-finite numbers");
            return 1;
        }
    }
    if (v[1] != 0.0 && v[1] != 1.0) {
        snprintf(msg, n, "crane state: tipped flag %s is neither 0 nor 1", crane_repr(v[1], a, sizeof a));
        return 1;
    }
    if (sim->initialized && fabs(v[2] - sim->sub_step) > 1e-12 * sim->sub_step) {
        snprintf(msg, n, "crane state: sub-step %s s, these parameters give %s s",
                 crane_repr(v[2], a, sizeof a), crane_repr(sim->sub_step, b, sizeof b));
        return 1;
    }
    if (!(0.0 < v[2] && v[2] <= sim->s->m.max_step)) {
        snprintf(msg, n, "crane state: sub-step %s s outside (0, solver.max_step]", crane_repr(v[2], a, sizeof a));
        return 1;
    }
    ref = v + 3 + CRANE_NX + CRANE_NU;
    for (i = CRANE_NQ; i < 2 * CRANE_NQ; i++) {
        if (ref[i] != 0.0) {
            set_msg(msg, n, "crane state: the damping reference state has non-zero rates");
            return 1;
        }
    }
    /* set_state */
    sim->t = v[0];
    memcpy(sim->x, v + 3, sizeof sim->x);
    sim->tipped = v[1] != 0.0;
    memcpy(sim->u, v + 3 + CRANE_NX, sizeof sim->u);
    sim->sub_step = v[2];
    sim->out_valid = 0;
    for (i = 0; i < CRANE_NX; i++) {
        if (ref[i] != sim->damping_ref[i] || !sim->damping_valid)
            return build_damping(sim, ref, msg, n);
    }
    return 0;
}
