/* LU factorisation with partial pivoting (Golub & Van Loan, Matrix
 * Computations, Algorithm 3.4.1), in place: dense row-major, and banded
 * column by column in LAPACK's layout (ehspcs_rt_lu.h). */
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

#define ehspcs_rt_AB(i, j) ab[ehspcs_rt_BAND_INDEX(i, j, lower, upper)]

int ehspcs_rt_band_factor(double *ab, int n, int lower, int upper, int *pivot)
{
    const int ld = 2 * lower + upper + 1, reach = lower + upper;
    int j, last = 0; /* last: the last column the interchanges so far have touched */
    if (ehspcs_rt_first_non_finite(ab, n * ld) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    for (j = 0; j < n; ++j) {
        const int below = lower < n - 1 - j ? lower : n - 1 - j;
        int t, c, best = 0;
        double big = fabs(ehspcs_rt_AB(j, j)), inverse;
        for (t = 1; t <= below; ++t) {
            if (fabs(ehspcs_rt_AB(j + t, j)) > big) {
                big = fabs(ehspcs_rt_AB(j + t, j));
                best = t;
            }
        }
        if (!(big > 0.0) || !ehspcs_rt_is_finite(big)) {
            return ehspcs_rt_SINGULAR;
        }
        pivot[j] = j + best;
        if (j + upper + best > last) {
            last = j + upper + best < n - 1 ? j + upper + best : n - 1;
        }
        if (best != 0) {
            for (c = j; c <= last; ++c) {
                const double swap = ehspcs_rt_AB(j, c);
                ehspcs_rt_AB(j, c) = ehspcs_rt_AB(j + best, c);
                ehspcs_rt_AB(j + best, c) = swap;
            }
        }
        inverse = 1.0 / ehspcs_rt_AB(j, j);
        ehspcs_rt_AB(j, j) = inverse; /* the solve multiplies by it; no later step reads U's diagonal */
        for (t = 1; t <= below; ++t) {
            ehspcs_rt_AB(j + t, j) *= inverse;
        }
        for (c = j + 1; c <= last && c <= j + reach; ++c) {
            const double factor = ehspcs_rt_AB(j, c);
            if (factor != 0.0) {
                for (t = 1; t <= below; ++t) {
                    ehspcs_rt_AB(j + t, c) -= ehspcs_rt_AB(j + t, j) * factor;
                }
            }
        }
    }
    return ehspcs_rt_OK;
}

void ehspcs_rt_band_solve(const double *ab, int n, int lower, int upper, const int *pivot, double *v)
{
    const int ld = 2 * lower + upper + 1, reach = lower + upper;
    int j, t;
    for (j = 0; j < n; ++j) { /* L y = P b, column by column: column j of L is col[1..below] */
        const int below = lower < n - 1 - j ? lower : n - 1 - j;
        const double *col = ab + (long)j * ld + reach;
        double vj;
        if (pivot[j] != j) {
            const double swap = v[j];
            v[j] = v[pivot[j]];
            v[pivot[j]] = swap;
        }
        vj = v[j];
        for (t = 1; t <= below; ++t) {
            v[j + t] -= col[t] * vj;
        }
    }
    for (j = n - 1; j >= 0; --j) { /* U x = y, U with lower + upper super-diagonals: entry (j - t, j) is col[-t] */
        const int above = reach < j ? reach : j;
        const double *col = ab + (long)j * ld + reach;
        const double vj = v[j] * col[0]; /* the factor holds the reciprocal of U's diagonal */
        v[j] = vj;
        for (t = 1; t <= above; ++t) {
            v[j - t] -= col[-t] * vj;
        }
    }
}

long ehspcs_rt_band_nonzeros(const double *ab, int n, int lower, int upper)
{
    const int ld = 2 * lower + upper + 1;
    long count = 0, k;
    for (k = 0; k < (long)n * ld; ++k) {
        count += ab[k] != 0.0;
    }
    return count;
}
