/* LU with partial pivoting against solves known exactly. */
#include <float.h>
#include <math.h>

#include "check.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_lu.h"

int main(void)
{
    /* A zero leading entry forces a row swap; A x = b with x = (1, -2, 3, 0.5),
     * b worked out by hand: b_i = sum_j A_ij x_j. */
    double a[16] = {
        0.0, 2.0, 1.0, 4.0,
        3.0, 1.0, 0.0, -2.0,
        1.0, 0.0, 5.0, 1.0,
        2.0, -1.0, 1.0, 3.0,
    };
    double b[4] = { 1.0, 0.0, 16.5, 8.5 };
    const double x[4] = { 1.0, -2.0, 3.0, 0.5 };
    int pivot[5], i;
    double singular[9] = { 1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0 }; /* row 2 = 2 * row 1 */
    double with_nan[4] = { 1.0, 0.0, 0.0, 1.0 };
    double zero[1] = { 0.0 }, tiny[1] = { 1e-300 }, one_b[1] = { 2e-300 };

    /* the same system in banded storage: first with every diagonal (lower = upper = 3), then a
     * tridiagonal one whose zero leading entry forces an interchange that fills the band */
    {
        double ab[4 * (2 * 3 + 3 + 1)] = { 0 }, v[4];
        double tri[5 * (2 * 1 + 1 + 1)] = { 0 }, w[5] = { 2.0, 2.0, 0.0, 0.0, 0.0 };
        const double tri_x[5] = { 1.0, 1.0, 0.0, -1.0, 1.0 };
        int r, c;
        for (r = 0; r < 4; ++r) {
            v[r] = b[r];
            for (c = 0; c < 4; ++c) {
                ab[ehspcs_rt_BAND_INDEX(r, c, 3, 3)] = a[r * 4 + c];
            }
        }
        CHECK(ehspcs_rt_band_factor(ab, 4, 3, 3, pivot) == ehspcs_rt_OK);
        CHECK(pivot[0] == 1);
        ehspcs_rt_band_solve(ab, 4, 3, 3, pivot, v);
        for (i = 0; i < 4; ++i) {
            CHECK_CLOSE(v[i], x[i], 1e-14);
        }
        /* [[0 2 . . .] [1 1 1 . .] [. 1 1 1 .] [. . 1 1 1] [. . . 1 1]] x = w, x worked out by hand */
        tri[ehspcs_rt_BAND_INDEX(0, 1, 1, 1)] = 2.0;
        for (r = 1; r < 5; ++r) {
            tri[ehspcs_rt_BAND_INDEX(r, r - 1, 1, 1)] = 1.0;
            tri[ehspcs_rt_BAND_INDEX(r, r, 1, 1)] = 1.0;
            if (r < 4) {
                tri[ehspcs_rt_BAND_INDEX(r, r + 1, 1, 1)] = 1.0;
            }
        }
        CHECK(ehspcs_rt_band_factor(tri, 5, 1, 1, pivot) == ehspcs_rt_OK);
        CHECK(pivot[0] == 1);
        ehspcs_rt_band_solve(tri, 5, 1, 1, pivot, w);
        for (i = 0; i < 5; ++i) {
            CHECK_CLOSE(w[i], tri_x[i], 1e-14);
        }
        CHECK(ehspcs_rt_band_nonzeros(tri, 5, 1, 1) == 11); /* U: 9, L: 2 (scipy.linalg.lu of the same matrix) */
    }

    CHECK(ehspcs_rt_lu_factor(a, 4, pivot) == ehspcs_rt_OK);
    CHECK(pivot[0] == 1); /* |3| is the largest entry of column 0 */
    ehspcs_rt_lu_solve(a, 4, pivot, b);
    for (i = 0; i < 4; ++i) {
        CHECK_CLOSE(b[i], x[i], 1e-14);
    }

    CHECK(ehspcs_rt_lu_factor(singular, 3, pivot) == ehspcs_rt_SINGULAR);
    CHECK(ehspcs_rt_lu_factor(zero, 1, pivot) == ehspcs_rt_SINGULAR);
    with_nan[1] = nan("");
    CHECK(ehspcs_rt_lu_factor(with_nan, 2, pivot) == ehspcs_rt_NOT_FINITE);
    with_nan[1] = HUGE_VAL;
    CHECK(ehspcs_rt_lu_factor(with_nan, 2, pivot) == ehspcs_rt_NOT_FINITE);

    /* a tiny but non-zero pivot is still a valid factorisation */
    CHECK(ehspcs_rt_lu_factor(tiny, 1, pivot) == ehspcs_rt_OK);
    ehspcs_rt_lu_solve(tiny, 1, pivot, one_b);
    CHECK_CLOSE(one_b[0], 2.0, 1e-15);

    CHECK(ehspcs_rt_first_non_finite(x, 4) == -1);
    CHECK(!ehspcs_rt_is_finite(nan("")) && !ehspcs_rt_is_finite(-HUGE_VAL) && ehspcs_rt_is_finite(DBL_MAX));
    return check_report("lu");
}
