/* The fixed-step algorithms' time loop in C, over FMUs' own fmi2DoStep, fmi2GetReal and
 * fmi2SetReal: the calls of cosim/master/algorithms.py (jacobi_step, gauss_seidel_step) and the
 * recording of cosim/master/execution.py, call for call, without a Python frame per call.
 * Loaded by cosim/master/native.py, which documents the layout of tvc_slave. */
#include <math.h>
#include <stddef.h>

typedef int (*do_step_fn)(void *component, double t, double h, int no_prior_state);
typedef int (*get_real_fn)(void *component, const unsigned int *refs, size_t n, double *values);
typedef int (*set_real_fn)(void *component, const unsigned int *refs, size_t n, const double *values);

typedef struct {
    void *component;
    do_step_fn do_step;
    get_real_fn get_real;
    set_real_fn set_real;
    const unsigned int *output_refs;
    size_t n_outputs;
    size_t output_offset;          /* where its outputs start in a row of every slave's outputs */
    const unsigned int *input_refs;
    size_t n_inputs;
    const size_t *input_sources;   /* per connected input: the position of its source in a row */
    double *input_values;          /* n_inputs: the values last set */
} tvc_slave;

enum { CALL_DO_STEP = 0, CALL_GET_REAL = 1, CALL_SET_REAL = 2, NOT_FINITE = 3 };
enum { FMI2_WARNING = 1 };

typedef struct {
    int slave;        /* the slave whose call failed (index into slaves), or -1 */
    int call;         /* CALL_* or NOT_FINITE */
    int status;       /* the fmi2Status of the failed call */
    size_t position;  /* NOT_FINITE: the position in the row of the first non-finite output */
} tvc_failure;

static int set_inputs(const tvc_slave *s, const double *latest)
{
    if (s->n_inputs == 0)
        return 0;
    for (size_t i = 0; i < s->n_inputs; ++i)
        s->input_values[i] = latest[s->input_sources[i]];
    return s->set_real(s->component, s->input_refs, s->n_inputs, s->input_values);
}

static int get_outputs(const tvc_slave *s, double *latest)
{
    return s->get_real(s->component, s->output_refs, s->n_outputs, latest + s->output_offset);
}

/* Steps first .. first + count - 1 of h [s] from t0 [s]: step k goes from t0 + k h. After each
 * step the row of every output (``width`` values, in slave order) is copied to rows. ``latest``
 * holds the newest outputs on entry and on return. Returns the number of steps completed and
 * recorded; fewer than count when a call returned a status above fmi2Warning or an output was not
 * finite, which ``failure`` then describes (a non-finite row is not recorded). */
#define FAIL(slave_, call_) do { *failure = (tvc_failure){(slave_), (call_), status, 0}; return j; } while (0)

long tvc_run_steps(int gauss_seidel, const tvc_slave *slaves, int n_slaves, double t0, double h,
                   long first, long count, double *latest, size_t width, double *rows, tvc_failure *failure)
{
    failure->slave = -1;
    for (long j = 0; j < count; ++j) {
        const double t = t0 + (double)(first + j) * h;
        int status;
        for (int n = 0; n < n_slaves; ++n) {
            if (gauss_seidel && (status = set_inputs(&slaves[n], latest)) > FMI2_WARNING)
                FAIL(n, CALL_SET_REAL);
            if ((status = slaves[n].do_step(slaves[n].component, t, h, 0)) > FMI2_WARNING)
                FAIL(n, CALL_DO_STEP);
            if (gauss_seidel && (status = get_outputs(&slaves[n], latest)) > FMI2_WARNING)
                FAIL(n, CALL_GET_REAL);
        }
        if (!gauss_seidel) {
            for (int n = 0; n < n_slaves; ++n)
                if ((status = get_outputs(&slaves[n], latest)) > FMI2_WARNING)
                    FAIL(n, CALL_GET_REAL);
            for (int n = 0; n < n_slaves; ++n)
                if ((status = set_inputs(&slaves[n], latest)) > FMI2_WARNING)
                    FAIL(n, CALL_SET_REAL);
        }
        double *row = rows + (size_t)j * width;
        for (size_t i = 0; i < width; ++i) {
            if (!isfinite(latest[i])) {
                *failure = (tvc_failure){-1, NOT_FINITE, 0, i};
                return j;
            }
            row[i] = latest[i];
        }
    }
    return count;
}
