/* Dense LU factorisation with partial pivoting (Golub & Van Loan, Matrix
 * Computations, Algorithm 3.4.1), in place, row-major. */
#include <math.h>

#include "ehspcs_rt.h"
#include "ehspcs_rt_lu.h"

int ehspcs_rt_lu_factor(double *a, int n, int *pivot)
{
    int i, j, k;
    if (ehspcs_rt_first_non_finite(a, n * n) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    for (k = 0; k < n; ++k) {
        int best = k;
        double big = fabs(a[k * n + k]);
        for (i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > big) {
                big = fabs(a[i * n + k]);
                best = i;
            }
        }
        if (!(big > 0.0) || !ehspcs_rt_is_finite(big)) {
            return ehspcs_rt_SINGULAR;
        }
        pivot[k] = best;
        if (best != k) {
            for (j = 0; j < n; ++j) {
                double swap = a[k * n + j];
                a[k * n + j] = a[best * n + j];
                a[best * n + j] = swap;
            }
        }
        for (i = k + 1; i < n; ++i) {
            double factor = a[i * n + k] / a[k * n + k];
            a[i * n + k] = factor;
            for (j = k + 1; j < n; ++j) {
                a[i * n + j] -= factor * a[k * n + j];
            }
        }
    }
    return ehspcs_rt_OK;
}

void ehspcs_rt_lu_solve(const double *lu, int n, const int *pivot, double *v)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        const int swap = pivot[i];
        if (swap != i) {
            const double value = v[i];
            v[i] = v[swap];
            v[swap] = value;
        }
    }
    for (i = 0; i < n; ++i) { /* L y = P b, L unit lower triangular */
        const double *row = &lu[i * n];
        double sum = v[i];
        for (j = 0; j < i; ++j) {
            sum -= row[j] * v[j];
        }
        v[i] = sum;
    }
    for (i = n - 1; i >= 0; --i) { /* U x = y */
        const double *row = &lu[i * n];
        double sum = v[i];
        for (j = i + 1; j < n; ++j) {
            sum -= row[j] * v[j];
        }
        v[i] = sum / row[i];
    }
}
