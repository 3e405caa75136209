/* Dense LU factorisation with partial pivoting, and the matching solve. */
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

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_lu_h_ */
