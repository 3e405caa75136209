/* x+ = Phi x + Gamma u (see ehspcs_rt_zoh.h). */
#include "ehspcs_rt.h"
#include "ehspcs_rt_zoh.h"

/* Row i of Phi x + Gamma u, summed in index order (x, then u). */
static double ehspcs_rt_zoh_row(const double *phi_row, const double *gamma_row, int n, int m,
                                const double *x, const double *u)
{
    double sum = 0.0;
    int j;
    for (j = 0; j < n; ++j) {
        sum += phi_row[j] * x[j];
    }
    for (j = 0; j < m; ++j) {
        sum += gamma_row[j] * u[j];
    }
    return sum;
}

int ehspcs_rt_zoh_step(const double *phi, const double *gamma, int n, int m,
                       double *x, const double *u, double *scratch)
{
    int i, j;
    /* four rows at a time: four independent sums in flight, each in the same order as one row alone */
    for (i = 0; i + 4 <= n; i += 4) {
        const double *p0 = &phi[i * n], *p1 = p0 + n, *p2 = p1 + n, *p3 = p2 + n;
        const double *g0 = &gamma[i * m], *g1 = g0 + m, *g2 = g1 + m, *g3 = g2 + m;
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (j = 0; j < n; ++j) {
            const double xj = x[j];
            s0 += p0[j] * xj;
            s1 += p1[j] * xj;
            s2 += p2[j] * xj;
            s3 += p3[j] * xj;
        }
        for (j = 0; j < m; ++j) {
            const double uj = u[j];
            s0 += g0[j] * uj;
            s1 += g1[j] * uj;
            s2 += g2[j] * uj;
            s3 += g3[j] * uj;
        }
        scratch[i] = s0;
        scratch[i + 1] = s1;
        scratch[i + 2] = s2;
        scratch[i + 3] = s3;
    }
    for (; i < n; ++i) {
        scratch[i] = ehspcs_rt_zoh_row(&phi[i * n], &gamma[i * m], n, m, x, u);
    }
    if (ehspcs_rt_first_non_finite(scratch, n) >= 0) {
        return ehspcs_rt_NOT_FINITE; /* a non-finite x or u always makes a non-finite result */
    }
    for (i = 0; i < n; ++i) {
        x[i] = scratch[i];
    }
    return ehspcs_rt_OK;
}
