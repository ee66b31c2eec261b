/* The crane simulator in C: truck_crane.simulator.CraneSimulator on the native path.
 *
 * initialize (static start, the paper's zero of q8, modal damping, sub-step), step
 * (damping rebuild, anti-two-block, crane_advance, end stops), outputs and the state
 * vector, with the Python simulator's messages. No FMI here: the standalone TruckCrane
 * FMU is a thin layer over this. One simulator per instance; no shared state.
 */
#ifndef CRANE_SIM_H
#define CRANE_SIM_H

#include <stddef.h>

#include "crane_build.h"

#define CRANE_SIM_MSG 512
#define CRANE_SIM_NSTATE (3 + 2 * CRANE_NX + CRANE_NU)   /* the name of input i (signals.INPUTS), "" outside 0..CRANE_NU-1 */
const char *crane_sim_input_name(int i);

/* CraneSimulator.state_vector */
#define CRANE_NSTOPS 3

typedef struct crane_sim {
    crane_model_store *s;
    double t, t0;
    double x[CRANE_NX], u[CRANE_NU], out[CRANE_NOUT];
    int initialized, tipped, out_valid, out_finite;
    double sub_step;
    char sub_step_cause[64];
    double damping_ref[CRANE_NX];
    int damping_valid;                 /* damping_ref holds a reference (not None) */
    double box_lo[4], box_hi[4];       /* damping_box: rebuild outside it */
    int n_stops, stop_i[CRANE_NSTOPS];
    double stop_lo[CRANE_NSTOPS], stop_hi[CRANE_NSTOPS];
    int at_stop;
    char stop_event[CRANE_SIM_MSG];    /* the stop that engaged in the last step, "" if none */
    crane_advance_info info;
    const char *error_class;           /* the Python exception of initialize's failure */
} crane_sim;

/* A simulator for the parameters par (crane_param_count() values). NULL with the
 * ParameterError's message in msg on bad parameters or no memory. */
crane_sim *crane_sim_new(const double *par, char *msg, size_t n);
void crane_sim_free(crane_sim *sim);

/* CraneSimulator.initialize(t0). 0, or 1 with the message and sim->error_class, the
 * class of the exception Python raises there. warning: "" or the sub-step's
 * warn_if_tiny text (the FMU logs it). */
int crane_sim_initialize(crane_sim *sim, double t0, char *msg, size_t n, char *warning, size_t wn);

/* CraneSimulator.set_inputs */
void crane_sim_set_inputs(crane_sim *sim, const double *u);

/* CraneSimulator.step(h): 0, or 1 with SimulationError's message (the state is kept). */
int crane_sim_step(crane_sim *sim, double h, char *msg, size_t n);

/* CraneSimulator.outputs(copy=False); *finite (may be NULL): outputs_finite(). */
const double *crane_sim_outputs(crane_sim *sim, int *finite);

/* the name of input i (signals.INPUTS), "" outside 0..CRANE_NU-1 */
const char *crane_sim_input_name(int i);

/* CraneSimulator.state_vector / set_state_vector (0, or 1 with ValueError's message) */
void crane_sim_get_state(const crane_sim *sim, double *v);
int crane_sim_set_state(crane_sim *sim, const double *v, size_t nv, char *msg, size_t n);

#endif
