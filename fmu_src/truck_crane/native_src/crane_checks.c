/* The checks before a communication step, in one place (crane_step.h: crane_check_step).
 *
 * crane_advance calls it for the step size and the inputs; the FMU shim's fast path
 * (crane_fmi/shim_src/fast_path.c, through a pointer: the shim does not link this
 * library) for the whole step, the time included. crane_fmi.slave_base makes the same
 * checks in Python, with its messages, on the same generated CRANE_STEP_TIME_TOLERANCE.
 */
#include <math.h>
#include <stddef.h>

#include "crane_step.h"

int crane_check_step(double t, double t_last, double h, int n_u, const double *u,
                     const double *lower, const double *upper, int *bad)
{
    int i;
    if (bad != NULL)
        *bad = -1;
    if (n_u < 0 || (n_u > 0 && u == NULL) || ((lower == NULL) != (upper == NULL)))
        return CRANE_CHECK_ARGUMENT;
    if (!(h > 0.0 && isfinite(h)))
        return CRANE_CHECK_STEP_SIZE;
    /* as Python's abs(t - t_last) <= tol * max(1.0, abs(t_last)): NaN anywhere fails
     * (fmax(1, NaN) is 1, as max(1.0, nan)) */
    if (!(fabs(t - t_last) <= CRANE_STEP_TIME_TOLERANCE * fmax(1.0, fabs(t_last))))
        return CRANE_CHECK_TIME;
    for (i = 0; i < n_u; i++) {
        /* NaN fails every comparison; infinities fail isfinite */
        if (!isfinite(u[i]) || (lower != NULL && !(lower[i] <= u[i] && u[i] <= upper[i]))) {
            if (bad != NULL)
                *bad = i;
            return CRANE_CHECK_INPUT;
        }
    }
    return CRANE_CHECK_OK;
}
