/* Fuzzy equivalent sliding-mode control and PI (docs/controller.md).
 * SMC: s = e'' + 2 lambda e' + lambda^2 e with e' = -v, e'' = -a for a
 * piecewise-constant command; U = U_eq + K(s, ds/dt) sat(s/phi) / b, U_eq
 * making ds/dt = 0 on the reduced model. */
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

double ehspcs_rt_control_law(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                             ehspcs_rt_controller_state *state, double e, double v, double a, double load)
{
    double u;
    if (c->kind == ehspcs_rt_CONTROL_PI) {
        u = c->kp * e + c->ki * state->integral;
        if (fabs(u) < c->u_max || u * e < 0.0) {
            state->integral += e * c->h; /* no integration while saturated further (anti-windup) */
        }
    } else {
        const double s = -a - 2.0 * c->lambda * v + c->lambda * c->lambda * e;
        const double s_rate = state->started ? (s - state->s_prev) * inverse->h : 0.0;
        u = ((c->a2 - 2.0 * c->lambda) * a + (c->a1 - c->lambda * c->lambda) * v - c->b_load * load
             + ehspcs_rt_fuzzy_gain(c, inverse, s, s_rate) * ehspcs_rt_clamp(s * inverse->phi, 1.0)) * inverse->b;
        state->s_prev = s;
        state->s = s;
    }
    state->started = 1;
    return ehspcs_rt_clamp(u, c->u_max);
}
