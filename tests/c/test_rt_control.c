/* The controllers' rules, worked out by hand from docs/controller.md. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "ehspcs_rt_control.h"

static ehspcs_rt_measurement measured(double e, double x, double v, double i, double omega, double load)
{
    ehspcs_rt_measurement m;
    m.e = e;
    m.x = x;
    m.v = v;
    m.i = i;
    m.omega = omega;
    m.load = load;
    return m;
}

int main(void)
{
    ehspcs_rt_controller c;
    ehspcs_rt_controller_inverse inverse;
    ehspcs_rt_controller_state state;
    ehspcs_rt_measurement m;
    double u, s;
    memset(&c, 0, sizeof c);
    memset(&state, 0, sizeof state);
    c.kind = ehspcs_rt_CONTROL_SMC; c.h = 1e-4; c.u_max = 380.0;
    c.lambda = 20.0; c.a1 = 7.388; c.a2 = 5.720; c.b = 0.0803; c.b_load = -0.023;
    c.phi = 0.3; c.k0 = 18.0; c.gain_small = 0.6; c.gain_medium = 1.0; c.gain_big = 1.6; c.rate_scale = 60.0;
    c.kp = 200.0; c.ki = 2.0;
    c.observer_phi[0] = c.observer_phi[4] = c.observer_phi[8] = 1.0; /* an observer that keeps its estimate ... */
    c.observer_gamma[4 * 1 + 0] = 1e-4;                              /* ... and adds 1e-4 (U - u_rest) to a */
    ehspcs_rt_controller_prepare(&c, &inverse);

    /* on the surface and still: half "leaving", all "zero": k0 (0.5 medium + 0.5 small) */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 0.0, 0.0), 18.0 * 0.8, 1e-15);
    /* far away and leaving fast: all "large", all "leaving": k0 big */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 1.0, 1e6), 18.0 * 1.6, 1e-15);
    /* far away and approaching fast: k0 medium */
    CHECK_CLOSE(ehspcs_rt_fuzzy_gain(&c, &inverse, 1.0, -1e6), 18.0, 1e-15);

    /* SMC, first sample: the observer starts at (v, 0, 0); e = 1e-3, v = 0, no load:
     * s = lambda^2 e = 0.4 (outside the layer), gain k0 (0.5 big + 0.5 medium) = 23.4,
     * u = 23.4 * sat(0.4/0.3) / b = 23.4 / 0.0803 = 291.4... V (inside the limit) */
    m = measured(1e-3, -1e-3, 0.0, 0.0, 0.0, 0.0);
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    s = 400.0 * 1e-3;
    CHECK_CLOSE(state.s, s, 1e-15);
    CHECK_CLOSE(u, 18.0 * 1.3 / 0.0803, 1e-12);
    CHECK(state.started == 1);
    CHECK_CLOSE(state.u_prev, u, 0.0);
    /* second sample: the observer adds 1e-4 * 291.4 = 0.02914 m/s^2 to a (the applied voltage, not the
     * plant's acceleration); s = -a = -0.02914 from e = 0; U_eq = (a2 - 2 lambda) a / b */
    m = measured(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    {
        const double a = 1e-4 * u, s2 = -a, rate = (s2 - s) * 1e4;
        const double large = fabs(s2) / 0.3, leaving = fmax(0.0, fmin(1.0, 0.5 + s2 * rate / (0.09 * 60.0)));
        const double gain = 18.0 * (large * leaving * 1.6 + large * (1 - leaving) * 1.0 + (1 - large) * leaving * 1.0
                                    + (1 - large) * (1 - leaving) * 0.6);
        const double expected = ((5.720 - 40.0) * a + gain * s2 / 0.3) / 0.0803;
        u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
        CHECK_CLOSE(state.z[1], a, 1e-15);
        CHECK(fabs(expected) < 380.0);
        CHECK_CLOSE(u, expected, 1e-12);
    }

    /* PI: u = u_rest + kp e + ki integral; the integral grows by e h while no limit holds it back */
    c.kind = ehspcs_rt_CONTROL_PI;
    c.u_rest = 10.0;
    memset(&state, 0, sizeof state);
    m = measured(0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK_CLOSE(u, 110.0, 1e-15);
    CHECK_CLOSE(state.integral, 0.5e-4, 1e-15);
    m.e = 10.0; /* 2010 V asked, saturated */
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK(u == 380.0);
    CHECK_CLOSE(state.integral, 0.5e-4, 1e-15); /* anti-windup: no integration */
    m.e = -10.0;
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK(u == -380.0);

    /* current limit: i+ = 0.9 i + 0.04 (U - 0.2 omega); at i = 5 A, omega = 100 rad/s the window
     * for |i+| <= 10 A is U in [(-10 - 4.5)/0.04 + 20, (10 - 4.5)/0.04 + 20] = [-342.5, 157.5] V */
    c.current_limit = 1; c.i_max = 10.0; c.current_alpha = 0.9; c.current_gain = 0.04; c.current_emf = 0.2;
    ehspcs_rt_controller_prepare(&c, &inverse);
    memset(&state, 0, sizeof state);
    m = measured(10.0, 0.0, 0.0, 5.0, 100.0, 0.0);
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK_CLOSE(u, 157.5, 1e-12);
    CHECK(state.integral == 0.0); /* held back by the current limit: no integration either */
    m.e = -10.0;
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK_CLOSE(u, -342.5, 1e-12);
    /* speed limit 100 rad/s, band 5: at 97.5 rad/s the upper current is halved to 5 A:
     * U <= (5 - 0.9 * 5)/0.04 + 0.2 * 97.5 = 32 V; the lower side is untouched */
    c.speed_limit = 1; c.omega_max = 100.0; c.speed_band = 5.0;
    ehspcs_rt_controller_prepare(&c, &inverse);
    m = measured(10.0, 0.0, 0.0, 5.0, 97.5, 0.0);
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK_CLOSE(u, 32.0, 1e-12);
    m.e = -10.0;
    u = ehspcs_rt_control_law(&c, &inverse, &state, &m);
    CHECK_CLOSE(u, (-10.0 - 4.5) / 0.04 + 19.5, 1e-12);
    return check_report("control");
}
