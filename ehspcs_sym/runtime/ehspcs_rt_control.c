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

static double ehspcs_rt_clamp(double value, double limit)
{
    return value > limit ? limit : (value < -limit ? -limit : value);
}

static double ehspcs_rt_ramp(double value)
{
    return value < 0.0 ? 0.0 : (value > 1.0 ? 1.0 : value);
}

void ehspcs_rt_controller_prepare(const ehspcs_rt_controller *c, ehspcs_rt_controller_inverse *inverse)
{
    inverse->h = 1.0 / c->h;
    inverse->phi = 1.0 / c->phi;
    inverse->b = 1.0 / c->b;
    inverse->rate = 1.0 / (c->phi * c->phi * c->rate_scale);
    inverse->current_gain = c->current_limit ? 1.0 / c->current_gain : 0.0;
    inverse->speed_band = c->speed_limit ? 1.0 / c->speed_band : 0.0;
}

/* Rules on the size of s (zero or large against the boundary layer) and on
 * whether s moves away from the surface or towards it. */
double ehspcs_rt_fuzzy_gain(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                            double s, double s_rate)
{
    const double large = ehspcs_rt_ramp(fabs(s) * inverse->phi), zero = 1.0 - large;
    const double leaving = ehspcs_rt_ramp(0.5 + s * s_rate * inverse->rate), approaching = 1.0 - leaving;
    double weight[4], gain[4], num = 0.0, den = 0.0;
    int i;
    weight[0] = large * leaving;      gain[0] = c->gain_big;
    weight[1] = large * approaching;  gain[1] = c->gain_medium;
    weight[2] = zero * leaving;       gain[2] = c->gain_medium;
    weight[3] = zero * approaching;   gain[3] = c->gain_small;
    for (i = 0; i < 4; ++i) {
        num += weight[i] * gain[i];
        den += weight[i];
    }
    return c->k0 * (den > 0.0 ? num / den : c->gain_medium);
}

/* The voltage window: the current at the next sample (speed frozen) within +-i_max, tapered to 0
 * over the last speed_band below +-omega_max, then +-u_max. */
static double ehspcs_rt_limit(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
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

/* z_k = Phi z_k-1 + Gamma (U_k-1, F_k-1, x_k, v_k); z = (v, 0, 0) at the first sample. */
static void ehspcs_rt_observe(const ehspcs_rt_controller *c, ehspcs_rt_controller_state *state, double x, double v)
{
    double in[4];
    double z[3];
    int r, k;
    in[0] = state->u_prev - c->u_rest;
    in[1] = state->load_prev;
    in[2] = x - c->x_rest;
    in[3] = v;
    if (!state->started) {
        state->z[0] = v;
        state->z[1] = 0.0;
        state->z[2] = 0.0;
        return;
    }
    for (r = 0; r < 3; ++r) {
        z[r] = 0.0;
        for (k = 0; k < 3; ++k) {
            z[r] += c->observer_phi[3 * r + k] * state->z[k];
        }
        for (k = 0; k < 4; ++k) {
            z[r] += c->observer_gamma[4 * r + k] * in[k];
        }
    }
    for (r = 0; r < 3; ++r) {
        state->z[r] = z[r];
    }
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
        double a, s, s_rate;
        ehspcs_rt_observe(c, state, m->x, v);
        a = state->z[1];
        s = -a - 2.0 * c->lambda * v + c->lambda * c->lambda * e;
        s_rate = state->started ? (s - state->s_prev) * inverse->h : 0.0;
        u = c->u_rest + ((c->a2 - 2.0 * c->lambda) * a + (c->a1 - c->lambda * c->lambda) * v + c->a0 * (m->x - c->x_rest)
             - c->b_load * m->load - state->z[2]
             + ehspcs_rt_fuzzy_gain(c, inverse, s, s_rate) * ehspcs_rt_clamp(s * inverse->phi, 1.0)) * inverse->b;
        u = ehspcs_rt_limit(c, inverse, m, u);
        state->s_prev = s;
        state->s = s;
    }
    state->started = 1;
    state->u_prev = u;
    state->load_prev = m->load;
    return u;
}
