/* Communication steps of the TruckCrane FMU without a call into Python (Linux).
 *
 * Under pythonfmu every fmi2 call goes C++ -> Python -> ctypes -> the native step:
 * some 35 us per step of wrappers around a step of 15-45 us. After a step that Python
 * completed (or its initialization), the TruckCrane slave hands the shim a
 * FastPathSpec (crane_fmi/fast_path.py): its value array, the native stepper's buffers,
 * crane_advance and the scalars a step moves. The shim then answers fmi2SetReal of
 * inputs, fmi2GetReal, fmi2GetBoolean and fmi2DoStep itself, doing what Python's
 * do_step does -- the same checks and the same crane_advance call on the same buffers,
 * so the results are the same bits -- as long as nothing happens that Python handles:
 * an input outside its range, a step that fails, non-finite outputs, an end stop
 * reached, the modal damping matrix due for a rebuild, a step that does not start where
 * the last ended. Then the state before the step is put back and the step goes to
 * Python as before. Any call that goes to Python first hands the scalars back (the
 * spec's sync callback) and drops the spec; Python's next successful step attaches
 * again.
 */
#define _GNU_SOURCE
#include <math.h>
#include <string.h>

#include "fast_path.h"

/* The instance whose call is with Python in this thread: the one an attach is for. */
static __thread FastPath *current;

void fast_enter(FastPath *f) { current = f; }
void fast_leave(void) { current = NULL; }

static int spec_usable(const FastPathSpec *p)
{
    return p->abi == FAST_PATH_ABI && p->size == (int)sizeof *p && p->values && p->is_input && p->lower &&
           p->upper && p->model && p->x && p->u && p->out && p->info && p->advance && p->check && p->sync &&
           p->nx > 0 && p->nx <= FAST_MAX_NX && p->info_size > 0 && p->info_size <= FAST_MAX_INFO &&
           p->n_box >= 0 && p->n_box <= FAST_MAX_BOX && p->n_stops >= 0 && p->n_stops <= FAST_MAX_STOPS &&
           p->input_first >= 0 && p->n_inputs >= 0 && p->input_first + p->n_inputs <= p->n_values &&
           p->output_first >= 0 && p->n_outputs >= 0 && p->output_first + p->n_outputs <= p->n_values;
}

/* Called by the Python slave (ctypes) during its fmi2DoStep or
 * fmi2ExitInitializationMode; 1 if attached. The spec is copied. */
__attribute__((visibility("default"))) int truck_crane_fast_path_attach(const FastPathSpec *spec)
{
    FastPath *f = current;
    if (!f || !spec || !spec_usable(spec))
        return 0;
    f->spec = *spec;
    f->steps = 0;
    f->on = 1;
    return 1;
}

void fast_release(FastPath *f)
{
    if (!f->on)
        return;
    f->on = 0;
    if (f->steps) {
        long n = f->steps;
        f->steps = 0;
        f->spec.sync(f->spec.time, f->spec.sim_time, f->spec.tipped, n);
    }
}

void fast_drop(FastPath *f)
{
    f->on = 0;
    f->steps = 0;
}

/* Attached, and every reference within the value array (the shim checked them against
 * the model description; the array is the slave's, so check its length too). */
static int readable(const FastPath *f, const fmi2ValueReference vr[], size_t nvr)
{
    if (!f->on)
        return 0;
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= (unsigned)f->spec.n_values)
            return 0;
    return 1;
}

int fast_get_real(FastPath *f, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    if (!readable(f, vr, nvr))
        return 0;
    for (size_t i = 0; i < nvr; i++)
        value[i] = f->spec.values[vr[i]];
    return 1;
}

int fast_get_boolean(FastPath *f, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    if (!readable(f, vr, nvr))
        return 0;
    for (size_t i = 0; i < nvr; i++)        /* as Python's astype(bool): NaN is true */
        value[i] = f->spec.values[vr[i]] != 0.0;
    return 1;
}

/* Inputs within their range only (NaN fails the comparisons): anything else gets
 * Python's messages, saturation and refusals. Nothing is stored unless all are. */
int fast_set_real(FastPath *f, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    const FastPathSpec *p = &f->spec;
    if (!readable(f, vr, nvr))
        return 0;
    for (size_t i = 0; i < nvr; i++) {
        const unsigned r = vr[i];
        if (!p->is_input[r] || !(p->lower[r] <= value[i] && value[i] <= p->upper[r]))
            return 0;
    }
    for (size_t i = 0; i < nvr; i++)
        p->values[vr[i]] = value[i];
    return 1;
}

/* crane_fmi.slave_base.TableSlave._do_step, TruckCrane.advance and
 * truck_crane.simulator.CraneSimulator.step on the native path, for a step without
 * anything for Python to do. */
int fast_do_step(FastPath *f, fmi2Real t, fmi2Real h)
{
    FastPathSpec *p = &f->spec;
    double *x = p->x;
    int r, k;
    if (!f->on)
        return 0;
    /* crane_check_step: the slave's checks (time, step size) and the inputs in range */
    if (p->check(t, p->time, h, p->n_inputs, p->values + p->input_first, p->lower + p->input_first,
                 p->upper + p->input_first, NULL) != FAST_CHECK_OK)
        return 0;
    for (k = 0; k < p->n_box; k++) {      /* outside: Python rebuilds the damping matrix */
        const double xi = x[p->box_index[k]];
        if (!(p->box_lo[k] <= xi && xi <= p->box_hi[k]))
            return 0;
    }
    memcpy(p->u, p->values + p->input_first, (size_t)p->n_inputs * sizeof *p->u);
    memcpy(f->snap_x, x, (size_t)p->nx * sizeof *x);
    memcpy(f->snap_info, p->info, (size_t)p->info_size);
    r = p->advance(p->model, x, p->u, h, p->sub_step, p->tipped, p->out, p->info);
    if (r < 0 || (r & FAST_ADVANCE_OUTPUTS_NAN))
        goto to_python;
    for (k = 0; k < p->n_stops; k++) {    /* past or at a stop: Python holds it there */
        const double xi = x[p->stop_index[k]], lo = p->stop_lo[k], hi = p->stop_hi[k];
        if (!(lo <= xi && xi <= hi) || fabs(xi - lo) < 1e-9 || fabs(xi - hi) < 1e-9)
            goto to_python;
    }
    p->tipped = (r & FAST_ADVANCE_TIPPED) != 0;
    p->sim_time += h;
    memcpy(p->values + p->output_first, p->out, (size_t)p->n_outputs * sizeof *p->out);
    p->time = t + h;
    f->steps++;
    return 1;

to_python:                                /* as if this step had not been tried */
    memcpy(x, f->snap_x, (size_t)p->nx * sizeof *x);
    memcpy(p->info, f->snap_info, (size_t)p->info_size);
    return 0;
}
