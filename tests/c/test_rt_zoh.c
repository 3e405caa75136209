/* The zero-order-hold transition against the analytic solution of a first-order lag. */
#include <math.h>

#include "check.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_zoh.h"

int main(void)
{
    /* dx/dt = -a x + b u, u constant: x(t) = b u / a + (x0 - b u / a) exp(-a t);
     * Phi = exp(-a h), Gamma = b (1 - exp(-a h)) / a. Two decoupled lags, two inputs. */
    const double a0 = 3.0, b0 = 2.0, a1 = 50.0, b1 = -4.0, h = 1e-3;
    const double phi[4] = { exp(-a0 * h), 0.0, 0.0, exp(-a1 * h) };
    const double gamma[4] = { b0 * (1.0 - exp(-a0 * h)) / a0, 0.0, 0.0, b1 * (1.0 - exp(-a1 * h)) / a1 };
    double x[2] = { 1.0, -0.5 }, u[2] = { 7.0, 0.25 }, scratch[2];
    const double huge_phi[1] = { 1e300 }, huge_gamma[1] = { 0.0 };
    double big[1] = { 1e300 }, none[1] = { 0.0 };
    int k;
    for (k = 0; k < 2000; ++k) {
        CHECK(ehspcs_rt_zoh_step(phi, gamma, 2, 2, x, u, scratch) == ehspcs_rt_OK);
    }
    CHECK_CLOSE(x[0], b0 * 7.0 / a0 + (1.0 - b0 * 7.0 / a0) * exp(-a0 * 2.0), 1e-12);
    CHECK_CLOSE(x[1], b1 * 0.25 / a1 + (-0.5 - b1 * 0.25 / a1) * exp(-a1 * 2.0), 1e-12);

    /* non-finite input, and a result that overflows: refused, x untouched */
    u[1] = nan("");
    CHECK(ehspcs_rt_zoh_step(phi, gamma, 2, 2, x, u, scratch) == ehspcs_rt_NOT_FINITE);
    CHECK(ehspcs_rt_first_non_finite(x, 2) == -1);
    CHECK(ehspcs_rt_zoh_step(huge_phi, huge_gamma, 1, 1, big, none, scratch) == ehspcs_rt_NOT_FINITE);
    CHECK(big[0] == 1e300 && !ehspcs_rt_is_finite(scratch[0]));
    return check_report("zoh");
}
