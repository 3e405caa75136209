/* Evaluation of the table form (ehspcs_rt_table.h): loops over static index arrays. */
#include <stddef.h>

#include "ehspcs_rt_table.h"

static double ehspcs_rt_form_value(const ehspcs_rt_forms *forms, int f, const double *x, const double *u, const double *d)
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

double ehspcs_rt_form(const ehspcs_rt_forms *forms, int f, const double *x, const double *u, const double *d)
{
    return ehspcs_rt_form_value(forms, f, x, u, d);
}

void ehspcs_rt_rows_evaluate(const ehspcs_rt_rows *rows, const ehspcs_rt_forms *forms, const double *x, const double *u,
                             const double *d, double *out)
{
    const int *products = rows->products, *start = rows->product_start, *linear = rows->linear;
    int r, k;
    if (start == NULL && rows->target == NULL) { /* affine rows in order (a linear right-hand side): the plain loop */
        for (r = 0; r < rows->count; ++r) {
            out[r] = linear[r] >= 0 ? ehspcs_rt_form_value(forms, linear[r], x, u, d) : 0.0;
        }
        return;
    }
    for (r = 0; r < rows->count; ++r) {
        double sum = linear[r] >= 0 ? ehspcs_rt_form_value(forms, linear[r], x, u, d) : 0.0;
        for (k = start ? start[r] : 0; k < (start ? start[r + 1] : 0); ++k) {
            sum += d[products[3 * k]] * ehspcs_rt_form_value(forms, products[3 * k + 1], x, u, d)
                   * ehspcs_rt_form_value(forms, products[3 * k + 2], x, u, d);
        }
        out[rows->target ? rows->target[r] : r] = sum;
    }
}
