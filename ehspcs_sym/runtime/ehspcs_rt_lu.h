/* LU factorisation with partial pivoting, dense and banded, and the matching solves. */
#ifndef ehspcs_rt_lu_h_
#define ehspcs_rt_lu_h_

#ifdef __cplusplus
extern "C" {
#endif

/* Factor the n x n row-major matrix a in place, P a = L U (L unit lower
 * triangular below the diagonal, U on and above it); pivot[k] is the row
 * swapped with row k at step k.  Returns ehspcs_rt_OK, ehspcs_rt_NOT_FINITE
 * if a holds a NaN or an infinity, or ehspcs_rt_SINGULAR if a pivot is zero
 * or overflows.  On failure the contents of a are meaningless: never solve with them. */
int ehspcs_rt_lu_factor(double *a, int n, int *pivot);

/* Solve (P^-1 L U) v = b in place (v = b on entry) with factors from ehspcs_rt_lu_factor. */
void ehspcs_rt_lu_solve(const double *lu, int n, const int *pivot, double *v);

/* Banded storage of an n x n matrix with `lower` sub- and `upper` super-diagonals, column by
 * column (LAPACK's dgbtrf layout): entry (i, j), for j - upper <= i <= j + lower, is at
 * ab[(lower + upper + i - j) + j * ld] with ld = 2 * lower + upper + 1; the top `lower`
 * rows of each column hold the fill of the row interchanges (U has lower + upper
 * super-diagonals).  Zero the whole array (n * ld doubles) before writing the entries. */
#define ehspcs_rt_BAND_INDEX(i, j, lower, upper) ((lower) + (upper) + (i) - (j) + (j) * (2 * (lower) + (upper) + 1))

/* Factor the banded matrix in place (Golub & Van Loan, Algorithm 4.3.5 with partial
 * pivoting, as LAPACK's dgbtf2): P a = L U; pivot[k] is the row swapped with row k; the
 * diagonal holds the reciprocals of U's diagonal entries (the solve multiplies, it does not
 * divide).  Returns as ehspcs_rt_lu_factor.  Work n * lower * (lower + upper), storage n * ld. */
int ehspcs_rt_band_factor(double *ab, int n, int lower, int upper, int *pivot);

/* Solve with factors from ehspcs_rt_band_factor, in place (v = b on entry). */
void ehspcs_rt_band_solve(const double *ab, int n, int lower, int upper, const int *pivot, double *v);

/* Entries of the banded factors that are not zero: the fill of the factorisation. */
long ehspcs_rt_band_nonzeros(const double *ab, int n, int lower, int upper);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_lu_h_ */
