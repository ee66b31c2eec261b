/* The crane's start in C, for hosts without Python (the standalone TruckCrane FMU).
 *
 * Mirrors, in this order: truck_crane.parameters.resolve_parameters (crane_params.c),
 * CraneModel.__init__ (crane_build.c), statics.initial_state and
 * unloaded_static_state (crane_statics.c), modal_damping.modal_damping_matrix
 * (crane_damping.c) and substep.choose_sub_step (crane_substep.c). The Python model
 * is the reference; tests compare each function with its Python original.
 */
#ifndef CRANE_BUILD_H
#define CRANE_BUILD_H

#include <stddef.h>

#include "crane_step.h"

#define CRANE_NP 49            /* kinematic vector: generated P_NAMES */

/* One parameter of data/ad16.toml, in the table's order (crane_params.c, generated). */
typedef struct crane_param_info {
    const char *name;          /* structured FMU name, e.g. "boom.EI_vertical" */
    double value, min, max;    /* default and allowed range */
    int is_integer;
} crane_param_info;

/* A model with the arrays its struct points to. crane_model points into this block:
 * never copy it by value (crane_model_rebind after a memcpy). */
typedef struct crane_model_store {
    crane_model m;
    double p[CRANE_NP];
    double W[CRANE_NGEN * CRANE_NGEN];
    double M_chassis[CRANE_NQ * CRANE_NQ];
    double C_modal[CRANE_NQ * CRANE_NQ];
    double *par;               /* the resolved parameters, crane_param_count() values */
    /* CraneModel.drives_slack: a rigid rope gone slack frees q13 */
    int n_kin_slack, n_free_slack;
    int kin_slack[CRANE_NQ], free_slack[CRANE_NQ];
} crane_model_store;

/* ---- crane_params.c: the parameter table and resolve_parameters' checks ----------- */
/* CRANE_PAR_<group>_<key> parameter indices (CRANE_PAR_load_mass), CRANE_P_* kinematic
 * vector indices and the model constants: generated from the Python model */
#include "crane_params_table.h"
int crane_param_count(void);
const crane_param_info *crane_param_table(void);
int crane_param_index(const char *name);            /* -1 if unknown */
/* 0 if par (crane_param_count() values) passes resolve_parameters' checks (ranges,
 * integers, finiteness, the consistency checks); else 1 with ParameterError's message
 * ("parameter NAME = VALUE is ...") in msg (always NUL-terminated when n > 0). */
int crane_params_check(const double *par, char *msg, size_t n);

/* ---- crane_build.c: CraneModel.__init__ ------------------------------------------ */
/* A store for par (checked first; par is copied). Returns NULL with the message in msg
 * on bad parameters or no memory. Free with crane_model_free. */
crane_model_store *crane_model_new(const double *par, char *msg, size_t n);
void crane_model_free(crane_model_store *s);
void crane_model_rebind(crane_model_store *s);      /* the struct's pointers into s */
/* CraneModel.lead_length: the lead line's length tip -> winch drum at q */
double crane_lead_length(const crane_model *m, const double *q);
int crane_model_store_size(void);                  /* sizeof(crane_model_store), for ctypes twins */

/* ---- crane_statics.c / crane_damping.c / crane_substep.c -------------------------- */
/* statics.initial_state: x0 and the inputs it assumes (hoist force in force mode).
 * 0, or 1 with EquilibriumError's / ParameterError's message. */
int crane_initial_state(crane_model_store *s, double *x0, double *u0, char *msg, size_t n);
/* q8 of unloaded_static_state(model) (the paper's zero of q8). 0, or 1 with a message. */
int crane_unloaded_q8(const crane_model_store *s, double *q8, char *msg, size_t n);
/* modal_damping_matrix(model, x0) into s->C_modal (x0's rates are ignored). 0 or 1. */
int crane_modal_damping(crane_model_store *s, const double *x0, char *msg, size_t n);
/* substep.choose_sub_step: the sub-step and the parameter that limits it. 0 or 1. */
int crane_choose_sub_step(crane_model_store *s, const double *x0, double *h, char *cause,
                          size_t cause_n, char *msg, size_t n);
/* warn_if_tiny's text: 1 with the warning in msg if the sub-step h is below
 * substep.TINY, else 0 with msg "" (the FMU logs it; it may contain no '%'). */
int crane_sub_step_warning(const crane_model_store *s, double h, const char *cause, char *msg, size_t n);
/* linearize.rk4_step_limits for one eigenvalue re + i im (HUGE_VAL: never limits). */
double crane_rk4_step_limit(double re, double im);

#endif
