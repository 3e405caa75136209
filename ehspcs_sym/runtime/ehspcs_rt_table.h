/* The table form of the generated functions of a large model: rows that are affine
 * forms of the states and inputs, or sums of products of two such forms, evaluated
 * by loops over static index arrays (ehspcs_sym/codegen/tables.py writes them).
 *
 * A form is sum_k d[c_k] v_k: its terms are (coefficient index, column) pairs, the
 * coefficients d[] the derived coefficients of the parameter struct (computed once
 * per parameter change).  A row is out[target] = form(linear) + sum_k d[c_k]
 * form(a_k) form(b_k); it covers a linear right-hand side or Jacobian entry
 * (one form), a bond power e*f and a stored energy q^2/(2C) (one product). */
#ifndef ehspcs_rt_table_h_
#define ehspcs_rt_table_h_

#ifdef __cplusplus
extern "C" {
#endif

/* Affine forms of x and u.  The terms of form f are terms[2k], terms[2k+1] for
 * start[f] <= k < start[f+1]: first those on states (k < x_end[f], column in x),
 * then those on inputs (k < u_end[f], column in u), then constants (column unused). */
typedef struct {
    const int *start;   /* [forms + 1] */
    const int *x_end;   /* [forms] */
    const int *u_end;   /* [forms] */
    const int *terms;   /* [2 * terms] (coefficient index, column) */
} ehspcs_rt_forms;

/* Rows of one function: out[target[r]] = form(linear[r]) (0 if linear[r] < 0)
 * + sum over products[3k..3k+2] = (c, a, b) for product_start[r] <= k < product_start[r+1]
 * of d[c] * form(a) * form(b).  target NULL: row r is out[r]; product_start NULL: no products. */
typedef struct {
    int count;
    const int *target;         /* [count] or NULL */
    const int *linear;         /* [count] */
    const int *product_start;  /* [count + 1] or NULL */
    const int *products;       /* [3 * products] */
} ehspcs_rt_rows;

/* The value of form f at (x, u) with coefficients d. */
double ehspcs_rt_form(const ehspcs_rt_forms *forms, int f, const double *x, const double *u, const double *d);

/* Write every row of rows into out (only the entries rows->target names). */
void ehspcs_rt_rows_evaluate(const ehspcs_rt_rows *rows, const ehspcs_rt_forms *forms, const double *x, const double *u,
                             const double *d, double *out);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_table_h_ */
