/* 3-stage Radau IIA (Hairer & Wanner, Solving ODEs II, Table IV.5.6), in
 * increments Z_s = x_s - x: solve Z = h (A kron I) F(x + Z) by simplified
 * Newton iterations on I - h (A kron J), J = df/dx at the step's start; the
 * new state is x + Z_3 (the method is stiffly accurate, c_3 = 1). */
#include <math.h>

#include "ehspcs_rt.h"
#include "ehspcs_rt_lu.h"
#include "ehspcs_rt_radau.h"

/* A of the tableau; c = ((4 - sqrt 6)/10, (4 + sqrt 6)/10, 1). */
static const double ehspcs_rt_radau_a[3][3] = {
    { 0.1968154772236604, -0.06553542585019839, 0.02377097434822015 },
    { 0.3944243147390873, 0.2920734116652285, -0.04154875212599793 },
    { 0.37640306270046725, 0.5124858261884216, 0.1111111111111111 },
};

int ehspcs_rt_radau_init(ehspcs_rt_radau_state *state, double h)
{
    state->factored = 0;
    state->iterations = 0;
    if (!(h > 0.0) || !ehspcs_rt_is_finite(h)) {
        state->h = 0.0;
        return ehspcs_rt_BAD_STEP;
    }
    state->h = h;
    return ehspcs_rt_OK;
}

/* M = I - h (A kron J), dense in the stage-major order. */
static void ehspcs_rt_radau_dense(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays, double h)
{
    const int n = system->n, size = 3 * system->n;
    int si, sj, i, j, k;
    for (k = 0; k < size * size; ++k) {
        arrays->M[k] = 0.0;
    }
    for (j = 0; j < n; ++j) {
        for (k = system->colptr[j]; k < system->colptr[j + 1]; ++k) {
            const int row = system->rowind[k];
            for (si = 0; si < 3; ++si) {
                for (sj = 0; sj < 3; ++sj) {
                    arrays->M[(si * n + row) * size + sj * n + j] = -h * ehspcs_rt_radau_a[si][sj] * arrays->J[k];
                }
            }
        }
    }
    for (i = 0; i < size; ++i) {
        arrays->M[i * size + i] += 1.0;
    }
}

/* M = I - h (A kron J), banded: row and column 3 position[i] + s. */
static void ehspcs_rt_radau_banded(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays, double h)
{
    const int n = system->n, size = 3 * system->n;
    const int lower = system->layout.lower, upper = system->layout.upper;
    const int *position = system->layout.position;
    int si, sj, i, j, k;
    for (k = 0; k < size * (2 * lower + upper + 1); ++k) {
        arrays->M[k] = 0.0;
    }
    for (j = 0; j < n; ++j) {
        for (k = system->colptr[j]; k < system->colptr[j + 1]; ++k) {
            const int row = system->rowind[k];
            for (si = 0; si < 3; ++si) {
                for (sj = 0; sj < 3; ++sj) {
                    arrays->M[ehspcs_rt_BAND_INDEX(3 * position[row] + si, 3 * position[j] + sj, lower, upper)] =
                        -h * ehspcs_rt_radau_a[si][sj] * arrays->J[k];
                }
            }
        }
    }
    for (i = 0; i < size; ++i) {
        arrays->M[ehspcs_rt_BAND_INDEX(i, i, lower, upper)] += 1.0;
    }
}

/* J = df/dx at (x, u), then M and its LU factors. */
static int ehspcs_rt_radau_factor(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                                  const ehspcs_rt_radau_arrays *arrays, const double *x, const double *u)
{
    const int size = 3 * system->n;
    int status;
    state->factored = 0;
    system->jacobian_x(x, u, system->params, arrays->J);
    if (system->layout.position) {
        ehspcs_rt_radau_banded(system, arrays, state->h);
        status = ehspcs_rt_band_factor(arrays->M, size, system->layout.lower, system->layout.upper, arrays->pivot);
    } else {
        ehspcs_rt_radau_dense(system, arrays, state->h);
        status = ehspcs_rt_lu_factor(arrays->M, size, arrays->pivot);
    }
    if (status == ehspcs_rt_NOT_FINITE) {
        status = ehspcs_rt_SINGULAR; /* a non-finite Jacobian cannot give a usable Newton matrix */
    }
    state->factored = status == ehspcs_rt_OK;
    return status;
}

/* R <- M^-1 R with the factors, in the stage-major order of R. */
static void ehspcs_rt_radau_solve(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays)
{
    const int n = system->n, size = 3 * system->n;
    const int *position = system->layout.position;
    int s, i;
    if (!position) {
        ehspcs_rt_lu_solve(arrays->M, size, arrays->pivot, arrays->R);
        return;
    }
    for (s = 0; s < 3; ++s) {
        for (i = 0; i < n; ++i) {
            arrays->b[3 * position[i] + s] = arrays->R[s * n + i];
        }
    }
    ehspcs_rt_band_solve(arrays->M, size, system->layout.lower, system->layout.upper, arrays->pivot, arrays->b);
    for (s = 0; s < 3; ++s) {
        for (i = 0; i < n; ++i) {
            arrays->R[s * n + i] = arrays->b[3 * position[i] + s];
        }
    }
}

/* One Newton update: R = h (A kron I) F(x + Z) - Z, solved in place, Z += R.
 * Returns 1 when every correction is within the tolerance (0 also for NaN). */
static int ehspcs_rt_radau_newton(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_state *state,
                                  const ehspcs_rt_radau_arrays *arrays, const double *x, const double *u)
{
    const int n = system->n;
    int s, j, i, converged = 1;
    for (s = 0; s < 3; ++s) {
        for (i = 0; i < n; ++i) {
            arrays->xs[i] = x[i] + arrays->Z[s * n + i];
        }
        system->rhs(arrays->xs, u, system->params, &arrays->F[s * n]);
    }
    for (s = 0; s < 3; ++s) {
        for (i = 0; i < n; ++i) {
            double sum = 0.0;
            for (j = 0; j < 3; ++j) {
                sum += ehspcs_rt_radau_a[s][j] * arrays->F[j * n + i];
            }
            arrays->R[s * n + i] = state->h * sum - arrays->Z[s * n + i];
        }
    }
    ehspcs_rt_radau_solve(system, arrays);
    for (s = 0; s < 3; ++s) { /* stage by stage: entry s*n + i belongs to state i */
        double *Z = &arrays->Z[s * n];
        const double *R = &arrays->R[s * n];
        for (i = 0; i < n; ++i) {
            const double bound = ehspcs_rt_RADAU_TOLERANCE * (fabs(Z[i]) + fabs(x[i])) + arrays->floor[i];
            Z[i] += R[i];
            if (!(fabs(R[i]) <= bound)) {
                converged = 0;
            }
        }
    }
    return converged;
}

/* The rounding level of a correction: f_i is a sum of terms of about sum_j |J_ij x_j|, so
 * it is computed to r_i = 16 eps h sum_j |J_ij x_j| (the stage increment's share), and
 * the coupling passes r on once more, h sum_j |J_ij| r_j.  A state at rest at 0 (a
 * momentum, a position) cannot be corrected below this, however long Newton runs. */
static void ehspcs_rt_radau_floor(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_state *state,
                                  const ehspcs_rt_radau_arrays *arrays, const double *x)
{
    const int n = system->n;
    int i, j, k;
    for (i = 0; i < n; ++i) {
        arrays->xs[i] = 0.0;
        arrays->floor[i] = 0.0;
    }
    for (j = 0; j < n; ++j) { /* column by column: each row still sums its terms in the order of j */
        for (k = system->colptr[j]; k < system->colptr[j + 1]; ++k) {
            arrays->xs[system->rowind[k]] += fabs(arrays->J[k] * x[j]);
        }
    }
    for (i = 0; i < n; ++i) {
        arrays->xs[i] = 16.0 * 2.220446049250313e-16 * state->h * arrays->xs[i];
    }
    for (j = 0; j < n; ++j) {
        for (k = system->colptr[j]; k < system->colptr[j + 1]; ++k) {
            arrays->floor[system->rowind[k]] += fabs(arrays->J[k]) * arrays->xs[j];
        }
    }
    for (i = 0; i < n; ++i) {
        arrays->floor[i] = arrays->xs[i] + state->h * arrays->floor[i] + 1e-300;
    }
}

int ehspcs_rt_radau_step(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                         const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs)
{
    const int n = system->n;
    const int max_iterations = system->linear ? 1 : ehspcs_rt_RADAU_MAX_ITERATIONS;
    int i, iteration;
    if (!(state->h > 0.0) || !ehspcs_rt_is_finite(state->h)) {
        return ehspcs_rt_BAD_STEP;
    }
    if (ehspcs_rt_first_non_finite(x, n) >= 0 || ehspcs_rt_first_non_finite(u, n_inputs) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    if (!system->linear || !state->factored) {
        const int status = ehspcs_rt_radau_factor(system, state, arrays, x, u);
        if (status != ehspcs_rt_OK) {
            return status;
        }
    }
    for (i = 0; i < 3 * n; ++i) {
        arrays->Z[i] = 0.0;
    }
    ehspcs_rt_radau_floor(system, state, arrays, x); /* also for a linear step: callers compare results with it */
    for (iteration = 1; iteration <= max_iterations; ++iteration) {
        const int converged = ehspcs_rt_radau_newton(system, state, arrays, x, u);
        state->iterations = iteration;
        if (ehspcs_rt_first_non_finite(arrays->Z, 3 * n) >= 0) {
            return ehspcs_rt_NOT_FINITE;
        }
        if (converged || system->linear) {
            for (i = 0; i < n; ++i) {
                x[i] += arrays->Z[2 * n + i];
            }
            return ehspcs_rt_OK;
        }
    }
    return ehspcs_rt_NEWTON_FAILED;
}
