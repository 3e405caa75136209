/* The controllers' rules, worked out by hand from docs/controller.md. */
#include <math.h>

#include "check.h"
#include "ehspcs_rt_control.h"

int main(void)
{
    ehspcs_rt_controller c = { ehspcs_rt_CONTROL_SMC, 1e-4, 380.0, 20.0, 7.388, 5.720, 0.0803, -0.023,
                               0.3, 18.0, 0.6, 1.0, 1.6, 60.0, 200.0, 2.0 };
    ehspcs_rt_controller_inverse inverse;
    ehspcs_rt_controller_state state = { 0.0, 0.0, 0.0, 0 };
    double u, s;
    ehspcs_rt_controller_prepare(&c, &inverse);

    /* on the surface and still: half "leaving", all "zero": k0 (0.5 medium + 0.5 small) */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 0.0, 0.0), 18.0 * 0.8, 1e-15);
    /* far away and leaving fast: all "large", all "leaving": k0 big */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 1.0, 1e6), 18.0 * 1.6, 1e-15);
    /* far away and approaching fast: k0 medium */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 1.0, -1e6), 18.0, 1e-15);

    /* SMC, first sample (no rate yet): e = 1e-3, v = 0, a = 0, no load:
     * s = lambda^2 e = 0.4 (outside the layer), gain k0 (0.5 big + 0.5 medium) = 23.4,
     * u = 23.4 * sat(0.4/0.3) / b = 23.4 / 0.0803 = 291.4... V (inside the limit) */
    u = ehspcs_rt_control_law(&c, &inverse, &state, 1e-3, 0.0, 0.0, 0.0);
    s = 400.0 * 1e-3;
    CHECK_CLOSE(state.s, s, 1e-15);
    CHECK_CLOSE(u, 18.0 * 1.3 / 0.0803, 1e-12);
    CHECK(state.started == 1);
    /* a strong deceleration asks (a2 - 2 lambda) a / b = 4269 V: saturated at u_max */
    u = ehspcs_rt_control_law(&c, &inverse, &state, 0.0, 0.0, -10.0, 0.0);
    CHECK(u == 380.0);

    /* PI: u = kp e + ki integral; the integral grows by e h while not saturated further */
    c.kind = ehspcs_rt_CONTROL_PI;
    state.integral = 0.0;
    u = ehspcs_rt_control_law(&c, &inverse, &state, 0.5, 0.0, 0.0, 0.0);
    CHECK_CLOSE(u, 100.0, 1e-15);
    CHECK_CLOSE(state.integral, 0.5e-4, 1e-15);
    u = ehspcs_rt_control_law(&c, &inverse, &state, 10.0, 0.0, 0.0, 0.0); /* 2000 V asked, saturated */
    CHECK(u == 380.0);
    CHECK_CLOSE(state.integral, 0.5e-4, 1e-15); /* anti-windup: no integration */
    u = ehspcs_rt_control_law(&c, &inverse, &state, -10.0, 0.0, 0.0, 0.0);
    CHECK(u == -380.0);
    return check_report("control");
}
