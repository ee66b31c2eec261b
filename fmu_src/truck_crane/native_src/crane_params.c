/* The parameter table and truck_crane.parameters.resolve_parameters' checks in C.
 *
 * The rows are generated (crane_params_table.h, from data/ad16.toml); the checks follow
 * resolve_parameters and _check_consistency in their order, and the messages are
 * ParameterError's byte for byte: "parameter NAME = VALUE is REASON", VALUE as Python's
 * repr of what the pythonfmu FMU passes in (Integer parameters as int, Real as float:
 * crane_format.c's crane_repr), the range bounds as Python's format(x, "g").
 */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1   /* C99 printf: correctly rounded digits, as glibc's */
#endif

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "crane_build.h"
#include "crane_format.h"
#define CRANE_PARAMS_TABLE_ROWS
#include "crane_params_table.h"

int crane_param_count(void) { return CRANE_NPAR; }

const crane_param_info *crane_param_table(void) { return crane_param_rows; }

int crane_param_index(const char *name)
{
    int i;
    if (name == NULL)
        return -1;
    for (i = 0; i < CRANE_NPAR; i++)
        if (strcmp(crane_param_rows[i].name, name) == 0)
            return i;
    return -1;
}

/* ---- Python's number formats ----------------------------------------------------- */
#define NUM_CHARS 400           /* room for any double as an integer (%.0f of 1e308) */

/* repr of the value as the pythonfmu FMU hands it to resolve_parameters: an Integer
 * parameter's whole value as int (int(x): no sign on zero), anything else as float. */
static void value_repr(double x, int is_integer, char *out, size_t n)
{
    if (is_integer && isfinite(x) && x == floor(x))
        snprintf(out, n, "%.0f", x + 0.0);
    else
        crane_repr(x, out, n);
}

/* format(x, "g"): C's %g, with Python's words for the non-finite */
static void format_g(double x, char *out, size_t n)
{
    if (isnan(x))
        snprintf(out, n, "nan");
    else if (isinf(x))
        snprintf(out, n, x < 0 ? "-inf" : "inf");
    else
        snprintf(out, n, "%g", x);
}

/* ---- ParameterError ----------------------------------------------------------------- */
static int param_error(int i, double value, const char *reason, char *msg, size_t n)
{
    char v[NUM_CHARS];
    if (msg != NULL && n > 0) {
        value_repr(value, crane_param_rows[i].is_integer, v, sizeof v);
        snprintf(msg, n, "parameter %s = %s is %s", crane_param_rows[i].name, v, reason);
    }
    return 1;
}

static int range_error(int i, double value, double lo, double hi, char *msg, size_t n)
{
    char a[NUM_CHARS], b[NUM_CHARS], reason[2 * NUM_CHARS + 40];
    format_g(lo, a, sizeof a);
    format_g(hi, b, sizeof b);
    snprintf(reason, sizeof reason, "outside the allowed range [%s, %s]", a, b);
    return param_error(i, value, reason, msg, n);
}

/* _check_range: the resolved value of parameter i within [lo, hi] */
static int check_range(const double *v, int i, double lo, double hi, char *msg, size_t n)
{
    if (!(lo <= v[i] && v[i] <= hi))
        return range_error(i, v[i], lo, hi, msg, n);
    return 0;
}

/* _check_consistency: ranges that depend on other parameters, in its order */
static int check_consistency(const double *v, char *msg, size_t n)
{
    if (check_range(v, CRANE_PAR_boom_length_max, v[CRANE_PAR_boom_length_min],
                    v[CRANE_PAR_boom_length_min] + 2 * v[CRANE_PAR_boom_section_length], msg, n)
        || check_range(v, CRANE_PAR_boom_length_start, v[CRANE_PAR_boom_length_min],
                       v[CRANE_PAR_boom_length_max], msg, n)
        || check_range(v, CRANE_PAR_luff_angle_start, v[CRANE_PAR_boom_angle_min],
                       v[CRANE_PAR_boom_angle_max], msg, n)
        || check_range(v, CRANE_PAR_boom_section_length, 0.5, v[CRANE_PAR_boom_length_min] - 0.3, msg, n)
        || check_range(v, CRANE_PAR_hoist_rope_length_start, 0.5, 100.0, msg, n))
        return 1;
    if (v[CRANE_PAR_support_mode] == 1 && v[CRANE_PAR_travel_mode] != 0 && v[CRANE_PAR_travel_mode] != 1)
        return range_error(CRANE_PAR_travel_mode, v[CRANE_PAR_travel_mode], 0, 1, msg, n);
    if (v[CRANE_PAR_hoist_mode] == 0 && v[CRANE_PAR_load_lift_case] != 1 && v[CRANE_PAR_load_lift_case] != 4)
        return param_error(CRANE_PAR_load_lift_case, v[CRANE_PAR_load_lift_case],
                           "not 1 (hanging) or 4 (impact load) with hoist.mode = 0 "
                           "(rigid rope); cases 2 and 3 start the load on the ground with "
                           "a set part or none of its weight in the rope, which the rigid "
                           "rope's start (taut, its force the constraint's) cannot give "
                           "(hoist.mode 1 or 2)", msg, n);
    if (v[CRANE_PAR_load_lift_case] == 2) {
        const double w = (v[CRANE_PAR_load_mass] + v[CRANE_PAR_load_hook_mass]) * v[CRANE_PAR_environment_gravity];
        return check_range(v, CRANE_PAR_load_initial_rope_force, 0.0, w, msg, n);
    }
    return 0;
}

int crane_params_check(const double *par, char *msg, size_t n)
{
    int i;
    if (msg != NULL && n > 0)
        msg[0] = '\0';
    if (par == NULL) {
        if (msg != NULL && n > 0)
            snprintf(msg, n, "no parameter values (NULL)");
        return 1;
    }
    /* resolve_parameters' loop: finite, integer, within [min, max], in table order */
    for (i = 0; i < CRANE_NPAR; i++) {
        const crane_param_info *p = &crane_param_rows[i];
        const double v = par[i];
        if (!isfinite(v))
            return range_error(i, v, p->min, p->max, msg, n);
        if (p->is_integer && v != floor(v))
            return param_error(i, v, "not an integer", msg, n);
        if (!(p->min <= v && v <= p->max))
            return range_error(i, v, p->min, p->max, msg, n);
    }
    return check_consistency(par, msg, n);
}
