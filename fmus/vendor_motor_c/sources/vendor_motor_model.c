/*
 * VendorMotor model equations (see vendor_motor_model.h and docs/fmus/vendor_motor_c.md).
 *
 *   u_term = clamp(u_cmd, -u_max, u_max)              (unless the current limiter acts)
 *   L_a di_a/dt = u_term - R_a i_a - k_e w_m,          w_m = n_gear w_out
 *            (L_a = 0: i_a = (u_term - k_e w_m) / R_a, algebraic in the present inputs)
 *   T_m    = k_t i_a
 *   T_f    = b_v w_m + T_c tanh(w_m / w_eps)
 *   T_sh   = T_m - T_f                                 (torque into the gearbox)
 *   T_out  = n_gear T_sh eta^s,  s = sign(T_sh) tanh(w_m / w_eps)
 *            (s -> +1 motor drives the load: eta n T_sh; s -> -1 load drives the motor: n T_sh / eta)
 */
#include "vendor_motor_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void vm_default_params(vm_params *p)
{
    p->R_a    = 18.0 / 79.0;     /* 18 V / 79 A stall current              */
    p->L_a    = 1.0e-4;          /* assumed                                */
    p->k_t    = 2.65 / 79.0;     /* 2.65 N.m stall torque / 79 A           */
    p->k_e    = 18.0 / 540.0;    /* 18 V / 540 rad/s no-load speed         */
    p->J_m    = 1.64e-5;         /* 164 g.cm2                              */
    p->b_v    = 0.01 / 540.0;    /* 10 mN.m friction at the no-load speed  */
    p->T_c    = 5.0e-3;          /* assumed                                */
    p->w_eps  = 0.5;             /* assumed                                */
    p->eta    = 0.9;             /* assumed                                */
    p->n_gear = 10.0;
    p->i_max  = 40.0;            /* assumed                                */
    p->u_max  = 18.0;
    p->i_a0   = 0.0;
}

static void append(char *msg, size_t n, size_t *used, const char *name, double value, const char *rule)
{
    int k;
    if (msg == NULL || n == 0 || *used >= n - 1) {
        return;
    }
    k = snprintf(msg + *used, n - *used, "%s%s = %.17g (%s)", *used ? "; " : "", name, value, rule);
    if (k > 0) {
        *used += (size_t)k;
        if (*used > n - 1) {
            *used = n - 1;
        }
    }
}

int vm_check_params(const vm_params *p, char *msg, size_t n)
{
    struct { const char *name; double value; int rule; } table[] = {
        /* rule: 0 > 0, 1 >= 0, 2 in (0, 1], 3 finite, |x| <= i_max */
        {"R_a", p->R_a, 0}, {"L_a", p->L_a, 1}, {"k_t", p->k_t, 0}, {"k_e", p->k_e, 0},
        {"J_m", p->J_m, 1}, {"b_v", p->b_v, 1}, {"T_c", p->T_c, 1}, {"w_eps", p->w_eps, 0},
        {"eta", p->eta, 2}, {"n_gear", p->n_gear, 0}, {"i_max", p->i_max, 0},
        {"u_max", p->u_max, 0}, {"i_a0", p->i_a0, 3},
    };
    size_t used = 0, k;
    int bad = 0;
    if (msg != NULL && n > 0) {
        msg[0] = '\0';
    }
    for (k = 0; k < sizeof(table) / sizeof(table[0]); k++) {
        double x = table[k].value;
        const char *rule = NULL;
        if (!isfinite(x)) {
            rule = "must be a finite number";
        } else if (table[k].rule == 0 && !(x > 0.0)) {
            rule = "must be > 0";
        } else if (table[k].rule == 1 && !(x >= 0.0)) {
            rule = "must be >= 0";
        } else if (table[k].rule == 2 && !(x > 0.0 && x <= 1.0)) {
            rule = "must be in (0, 1]";
        } else if (table[k].rule == 3 && isfinite(p->i_max) && fabs(x) > p->i_max) {
            rule = "must satisfy |i_a0| <= i_max";
        }
        if (rule != NULL) {
            bad++;
            append(msg, n, &used, table[k].name, x, rule);
        }
    }
    return bad;
}

double vm_reflected_inertia(const vm_params *p)
{
    return p->J_m * p->n_gear * p->n_gear;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static double sign(double x)
{
    return (x > 0.0) - (x < 0.0);
}

/* Terminal voltage the drive applies at current i_a: the clamped command, unless the current sits
 * on the limit and the command would push it further out; then the limiter lowers the voltage to
 * the value holding di/dt = 0 at the limit, within +-u_max. */
static double terminal_voltage(const vm_params *p, const vm_inputs *in, double i_a)
{
    const double w_m = p->n_gear * in->w_out;
    const double u_c = clamp(in->u_cmd, -p->u_max, p->u_max);
    if (fabs(i_a) >= p->i_max) {
        const double s = sign(i_a);
        if (s * (u_c - p->R_a * i_a - p->k_e * w_m) > 0.0) {
            return clamp(s * p->R_a * p->i_max + p->k_e * w_m, -p->u_max, p->u_max);
        }
    }
    return u_c;
}

void vm_outputs_at(const vm_params *p, const vm_inputs *in, double i_a, vm_outputs *out)
{
    const double w_m = p->n_gear * in->w_out;
    const double blend = tanh(w_m / p->w_eps);
    const double T_m = p->k_t * i_a;
    const double T_sh = T_m - p->b_v * w_m - p->T_c * blend;
    const double s = sign(T_sh) * blend;
    out->i_a = i_a;
    out->w_m = w_m;
    out->T_m = T_m;
    out->u_term = terminal_voltage(p, in, i_a);
    out->T_out = p->n_gear * T_sh * pow(p->eta, s);
}

/* Exact solution of L di/dt = u - R i - k_e w_m over h with u, w_m held; with L = 0 the circuit is
 * algebraic and the current is its steady value, whatever i0 and h. */
static double exact_current(const vm_params *p, double i0, double u, double w_m, double h)
{
    const double i_ss = (u - p->k_e * w_m) / p->R_a;
    if (p->L_a == 0.0) {
        return i_ss;
    }
    return i_ss + (i0 - i_ss) * exp(-h * p->R_a / p->L_a);
}

double vm_step_current(const vm_params *p, const vm_inputs *in, double i_a, double h, int *flags)
{
    const double w_m = p->n_gear * in->w_out;
    const double u_c = clamp(in->u_cmd, -p->u_max, p->u_max);
    double i1 = exact_current(p, i_a, u_c, w_m, h);
    int f = 0;
    if (fabs(i1) > p->i_max) {
        const double s = sign(i1);
        const double u_hold = s * p->R_a * p->i_max + p->k_e * w_m;
        if (s * u_hold >= -p->u_max) {
            /* The exponential is monotone between i_a and its asymptote: it reaches the limit inside
             * the step and the limiter holds it there with u_hold (exact for held inputs). */
            i1 = s * p->i_max;
            f |= VM_LIMITER_ACTIVE;
        } else {
            /* Back-driven beyond the drive's authority: even -s u_max cannot hold the limit. */
            i1 = exact_current(p, i_a, -s * p->u_max, w_m, h);
            f |= VM_LIMITER_ACTIVE;
            if (fabs(i1) > p->i_max) {
                f |= VM_LIMITER_EXCEEDED;
            }
        }
    }
    if (flags != NULL) {
        *flags = f;
    }
    return i1;
}
