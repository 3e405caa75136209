/* x+ = Phi x + Gamma u (see ehspcs_rt_zoh.h). */
#include "ehspcs_rt.h"
#include "ehspcs_rt_zoh.h"

int ehspcs_rt_zoh_step(const double *phi, const double *gamma, int n, int m,
                       double *x, const double *u, double *scratch)
{
    int i, j;
    if (ehspcs_rt_first_non_finite(x, n) >= 0 || ehspcs_rt_first_non_finite(u, m) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    for (i = 0; i < n; ++i) {
        const double *phi_row = &phi[i * n], *gamma_row = &gamma[i * m];
        double sum = 0.0;
        for (j = 0; j < n; ++j) {
            sum += phi_row[j] * x[j];
        }
        for (j = 0; j < m; ++j) {
            sum += gamma_row[j] * u[j];
        }
        scratch[i] = sum;
    }
    if (ehspcs_rt_first_non_finite(scratch, n) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    for (i = 0; i < n; ++i) {
        x[i] = scratch[i];
    }
    return ehspcs_rt_OK;
}
