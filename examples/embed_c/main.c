/* Embedding the generated EHSPCS library: a position loop around the
 * generated plant, using only the files of generated/ehspcs/ (the library
 * ehspcs.{h,c} and the runtime it calls, ehspcs_rt*.{h,c}).
 *
 * The plant is advanced with the library's own stiff step (Radau IIA) at the
 * controller's sample time; the controller is a saturated PD law on the
 * piston position (a stand-in for the paper's sliding-mode controller).
 * Prints "t x v U" every 10 ms. */
#include <stdio.h>
#include <stdlib.h>

#include "ehspcs.h"

enum { X_PISTON = 9, P4_MOMENTUM = 6 };

int main(void)
{
    const double h = 1e-4, t_end = 2.0, t_step = 0.75, x_target = 3e-3;
    const double kp = 300.0, kd = 150.0, u_max = 380.0; /* V/m, V/(m/s): closed-loop poles near -2, -1.8 +/- 2.9j */
    ehspcs_params p;
    ehspcs_workspace *w = malloc(sizeof *w);
    double x[ehspcs_NX] = {0}, u[ehspcs_NU] = {0}, y[ehspcs_NY];
    long k, steps = (long)(t_end / h + 0.5);

    if (!w) {
        return 1;
    }
    ehspcs_params_default(&p); /* to change a value: set its field, then ehspcs_params_update(&p) */
    ehspcs_step_init(w, h);
    for (k = 0; k <= steps; ++k) {
        double t = k * h, x_ref = t >= t_step ? x_target : 0.0;
        ehspcs_outputs(x, u, &p, y); /* y = (v, x) */
        u[0] = kp * (x_ref - y[1]) - kd * y[0];
        u[0] = u[0] > u_max ? u_max : (u[0] < -u_max ? -u_max : u[0]);
        u[1] = 0.0; /* no load force */
        if (k % 100 == 0) {
            printf("%.4f %.9e %.9e %.6g\n", t, y[1], y[0], u[0]);
        }
        if (ehspcs_step(w, &p, x, u) != 0) {
            fprintf(stderr, "step failed at t = %g\n", t);
            free(w);
            return 2;
        }
    }
    free(w);
    return 0;
}
