/* Fuzzy equivalent sliding-mode control and PI (docs/controller.md).
 * SMC: an observer of the reduced model gives the acceleration a and the
 * model error d from the measured velocity and the applied voltage;
 * s = e'' + 2 lambda e' + lambda^2 e = -a - 2 lambda v + lambda^2 e;
 * U = U_eq + K(s, ds/dt) sat(s/phi) / b, U_eq making ds/dt = 0 on the
 * reduced model.  Both laws: the voltage then limited to the window that
 * keeps the current within +-i_max at the next sample (the window closing
 * over the last speed_band below +-omega_max), and to +-u_max. */
#include "ehspcs_rt_control.h"

/* (The law's sample, ehspcs_rt_control_sample, and its helpers are static inline in the header.) */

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

double ehspcs_rt_control_law(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                             ehspcs_rt_controller_state *state, const ehspcs_rt_measurement *m)
{
    return ehspcs_rt_control_sample(c, inverse, state, m);
}
