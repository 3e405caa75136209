/* The table form's evaluator against rows written out by hand (values exact in binary). */
#include "check.h"
#include "ehspcs_rt_table.h"

int main(void)
{
    /* d: coefficients; forms: f0 = 2 x0 - 3 x1, f1 = 0.5 u0 + 4, f2 = x1 */
    const double d[5] = { 2.0, -3.0, 0.5, 4.0, 1.0 };
    const int start[4] = { 0, 2, 4, 5 }, x_end[3] = { 2, 2, 5 }, u_end[3] = { 2, 3, 5 };
    const int terms[10] = { 0, 0, 1, 1, 2, 0, 3, 0, 4, 1 };
    const ehspcs_rt_forms forms = { start, x_end, u_end, terms };
    /* out[2] = f0; out[0] = f1 + d[0] f0 f2; out[1] = d[2] f2 f2 */
    const int target[3] = { 2, 0, 1 }, linear[3] = { 0, 1, -1 }, product_start[4] = { 0, 0, 1, 2 };
    const int products[6] = { 0, 0, 2, 2, 2, 2 };
    const ehspcs_rt_rows rows = { 3, target, linear, product_start, products };
    /* the same first row alone, in order (target NULL), without products (product_start NULL) */
    const ehspcs_rt_rows plain = { 1, NULL, linear, NULL, products };
    const double x[2] = { 1.5, -2.0 }, u[1] = { 3.0 };
    double out[3] = { 0.0, 0.0, 0.0 }, first[1] = { 7.0 };
    const double f0 = 2.0 * 1.5 - 3.0 * -2.0, f1 = 0.5 * 3.0 + 4.0, f2 = -2.0;

    CHECK(ehspcs_rt_form(&forms, 0, x, u, d) == f0);
    CHECK(ehspcs_rt_form(&forms, 1, x, u, d) == f1);
    CHECK(ehspcs_rt_form(&forms, 2, x, u, d) == f2);
    ehspcs_rt_rows_evaluate(&rows, &forms, x, u, d, out);
    CHECK(out[2] == f0);
    CHECK(out[0] == f1 + 2.0 * f0 * f2);
    CHECK(out[1] == 0.5 * f2 * f2);
    ehspcs_rt_rows_evaluate(&plain, &forms, x, u, d, first);
    CHECK(first[0] == f0);
    return check_report("table");
}
