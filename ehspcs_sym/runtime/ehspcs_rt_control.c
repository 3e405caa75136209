/* Fuzzy equivalent sliding-mode control and PI (docs/controller.md).
 * SMC: an observer of the reduced model gives the acceleration a and the
 * model error d from the measured velocity and the applied voltage;
 * s = e'' + 2 lambda e' + lambda^2 e = -a - 2 lambda v + lambda^2 e;
 * U = U_eq + K(s, ds/dt) sat(s/phi) / b, U_eq making ds/dt = 0 on the
 * reduced model.  Both laws: the voltage then limited to the window that
 * keeps the current within +-i_max at the next sample (the window closing
 * over the last speed_band below +-omega_max), and to +-u_max. */
#include <math.h>

#include "ehspcs_rt_control.h"

/* The saturations in two one-sided steps (each a single min or max instruction, no branch); a
 * NaN passes through both, so a law that is not finite stays so. */
static inline double ehspcs_rt_clamp(double value, double limit)
{
    const double upper = value > limit ? limit : value;
    return upper < -limit ? -limit : upper;
}

static inline double ehspcs_rt_ramp(double value)
{
    const double upper = value > 1.0 ? 1.0 : value;
    return upper < 0.0 ? 0.0 : upper;
}

void ehspcs_rt_controller_prepare(const ehspcs_rt_controller *c, ehspcs_rt_controller_inverse *inverse)
{
    inverse->h = 1.0 / c->h;
    inverse->phi = 1.0 / c->phi;
    inverse->b = 1.0 / c->b;
    inverse->rate = 1.0 / (c->phi * c->phi * c->rate_scale);
    inverse->current_gain = c->current_limit ? 1.0 / c->current_gain : 0.0;
    inverse->speed_band = c->speed_limit ? 1.0 / c->speed_band : 0.0;
    inverse->two_lambda = 2.0 * c->lambda;
    inverse->lambda_sq = c->lambda * c->lambda;
    inverse->accel_gain = c->a2 - 2.0 * c->lambda;
    inverse->speed_gain = c->a1 - c->lambda * c->lambda;
    inverse->rate_step = inverse->rate * inverse->h;
    inverse->switching[0] = c->k0 * c->gain_small * inverse->b;
    inverse->switching[1] = c->k0 * (c->gain_medium - c->gain_small) * inverse->b;
    inverse->switching[2] = c->k0 * (c->gain_big - 2.0 * c->gain_medium + c->gain_small) * inverse->b;
    inverse->switching_nan = c->k0 * c->gain_medium * inverse->b;
}

/* Rules on the size of s (zero or large against the boundary layer) and on
 * whether s moves away from the surface or towards it.  The four weights
 * (large or zero) x (leaving or approaching) sum to (large + zero)
 * (leaving + approaching) = 1, so the weighted average is the weighted sum
 * (no division); it is summed as large (leaving big + approaching medium) +
 * zero (leaving medium + approaching small). */
static inline double ehspcs_rt_gain(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                                     double s, double s_rate)
{
    const double large = ehspcs_rt_ramp(fabs(s) * inverse->phi), zero = 1.0 - large;
    const double leaving = ehspcs_rt_ramp(0.5 + s * s_rate * inverse->rate), approaching = 1.0 - leaving;
    const double sum = large * (leaving * c->gain_big + approaching * c->gain_medium)
                       + zero * (leaving * c->gain_medium + approaching * c->gain_small);
    return c->k0 * (sum == sum ? sum : c->gain_medium);
}

double ehspcs_rt_fuzzy_gain(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                            double s, double s_rate)
{
    return ehspcs_rt_gain(c, inverse, s, s_rate);
}

/* The voltage window: the current at the next sample (speed frozen) within +-i_max, tapered to 0
 * over the last speed_band below +-omega_max, then +-u_max. */
static inline double ehspcs_rt_limit(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                              const ehspcs_rt_measurement *m, double u)
{
    if (c->current_limit) {
        const double emf = c->current_emf * m->omega;
        double i_high = c->i_max, i_low = -c->i_max, high, low;
        if (c->speed_limit) {
            i_high *= ehspcs_rt_ramp((c->omega_max - m->omega) * inverse->speed_band);
            i_low *= ehspcs_rt_ramp((c->omega_max + m->omega) * inverse->speed_band);
        }
        high = (i_high - c->current_alpha * m->i) * inverse->current_gain + emf;
        low = (i_low - c->current_alpha * m->i) * inverse->current_gain + emf;
        u = u > high ? high : (u < low ? low : u);
    }
    return ehspcs_rt_clamp(u, c->u_max);
}

/* z_k = Phi z_k-1 + Gamma (U_k-1, F_k-1, x_k, v_k); z = (v, 0, 0) at the first sample.  Each row
 * is summed in the order z, then the inputs, written out so that the rows run side by side and
 * the terms of the old state and input (known before the sample) go first. */
static inline void ehspcs_rt_observe(const ehspcs_rt_controller *c, ehspcs_rt_controller_state *state, double x, double v)
{
    const double *phi = c->observer_phi, *gamma = c->observer_gamma;
    const double z0 = state->z[0], z1 = state->z[1], z2 = state->z[2];
    const double in0 = state->u_prev - c->u_rest, in1 = state->load_prev, in2 = x - c->x_rest, in3 = v;
    if (!state->started) {
        state->z[0] = v;
        state->z[1] = 0.0;
        state->z[2] = 0.0;
        return;
    }
    state->z[0] = phi[0] * z0 + phi[1] * z1 + phi[2] * z2 + gamma[0] * in0 + gamma[1] * in1 + gamma[2] * in2 + gamma[3] * in3;
    state->z[1] = phi[3] * z0 + phi[4] * z1 + phi[5] * z2 + gamma[4] * in0 + gamma[5] * in1 + gamma[6] * in2 + gamma[7] * in3;
    state->z[2] = phi[6] * z0 + phi[7] * z1 + phi[8] * z2 + gamma[8] * in0 + gamma[9] * in1 + gamma[10] * in2 + gamma[11] * in3;
}

double ehspcs_rt_control_law(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                             ehspcs_rt_controller_state *state, const ehspcs_rt_measurement *m)
{
    const double e = m->e, v = m->v;
    double u;
    if (c->kind == ehspcs_rt_CONTROL_PI) {
        const double raw = c->u_rest + c->kp * e + c->ki * state->integral;
        u = ehspcs_rt_limit(c, inverse, m, raw);
        if (raw == u || (raw - u) * e < 0.0) {
            state->integral += e * c->h; /* no integration while a limit holds the output back (anti-windup) */
        }
    } else {
        /* The same law in a form with a shorter chain of operations from the measurement to U
         * (equal to within rounding): the fuzzy gain of ehspcs_rt_fuzzy_gain expanded in its
         * two rule inputs, K / k0 = small + large (medium - small) + leaving ((medium - small)
         * + large (big - 2 medium + small)), and 1/b distributed over the equivalent control
         * and the switching term. */
        double a, s, equivalent, large, leaving, gain;
        ehspcs_rt_observe(c, state, m->x, v);
        a = state->z[1];
        s = -a - inverse->two_lambda * v + inverse->lambda_sq * e;
        equivalent = c->u_rest + (inverse->accel_gain * a + inverse->speed_gain * v + c->a0 * (m->x - c->x_rest)
                                  - c->b_load * m->load - state->z[2]) * inverse->b;
        large = ehspcs_rt_ramp(fabs(s) * inverse->phi);
        leaving = ehspcs_rt_ramp(0.5 + (state->started ? s * (s - state->s_prev) * inverse->rate_step : 0.0));
        gain = (inverse->switching[0] + large * inverse->switching[1])
               + leaving * (inverse->switching[1] + large * inverse->switching[2]);
        u = equivalent + (gain == gain ? gain : inverse->switching_nan) * ehspcs_rt_clamp(s * inverse->phi, 1.0);
        u = ehspcs_rt_limit(c, inverse, m, u);
        state->s_prev = s;
        state->s = s;
    }
    state->started = 1;
    state->u_prev = u;
    state->load_prev = m->load;
    return u;
}
