/* Evaluation of the table form (ehspcs_rt_table.h): loops over static index arrays. */
#include "ehspcs_rt_table.h"

double ehspcs_rt_form(const ehspcs_rt_forms *forms, int f, const double *x, const double *u, const double *d)
{
    const int *terms = forms->terms;
    const int x_end = forms->x_end[f], u_end = forms->u_end[f], end = forms->start[f + 1];
    double sum = 0.0;
    int k = forms->start[f];
    for (; k < x_end; ++k) {
        sum += d[terms[2 * k]] * x[terms[2 * k + 1]];
    }
    for (; k < u_end; ++k) {
        sum += d[terms[2 * k]] * u[terms[2 * k + 1]];
    }
    for (; k < end; ++k) {
        sum += d[terms[2 * k]];
    }
    return sum;
}

void ehspcs_rt_rows_evaluate(const ehspcs_rt_rows *rows, const ehspcs_rt_forms *forms, const double *x, const double *u,
                             const double *d, double *out)
{
    const int *products = rows->products, *start = rows->product_start;
    int r, k;
    for (r = 0; r < rows->count; ++r) {
        double sum = rows->linear[r] >= 0 ? ehspcs_rt_form(forms, rows->linear[r], x, u, d) : 0.0;
        for (k = start ? start[r] : 0; k < (start ? start[r + 1] : 0); ++k) {
            sum += d[products[3 * k]] * ehspcs_rt_form(forms, products[3 * k + 1], x, u, d)
                   * ehspcs_rt_form(forms, products[3 * k + 2], x, u, d);
        }
        out[rows->target ? rows->target[r] : r] = sum;
    }
}
