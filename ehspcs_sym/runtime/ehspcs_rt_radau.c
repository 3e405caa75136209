/* 3-stage Radau IIA (Hairer & Wanner, Solving ODEs II, Table IV.5.6), in
 * increments Z_s = x_s - x: solve Z = h (A kron I) F(x + Z) by simplified
 * Newton iterations on I - h (A kron J), J = df/dx at the step's start (once
 * more at the last iterate's end state where those do not converge); the
 * new state is x + Z_3 (the method is stiffly accurate, c_3 = 1).
 *
 * Dense (small models): the 3n x 3n Newton matrix itself.  Banded (large
 * models): the usual transformation (Hairer & Wanner, sec. IV.8, as in their
 * RADAU5).  With A^-1 = T Lambda T^-1, Lambda = [[g, 0, 0], [0, a, -b], [0, b, a]],
 * I - h (A kron J) = h (A kron I) (T kron I) (Lambda/h kron I - I kron J) (T^-1 kron I),
 * so M dZ = R is solved as W = (Lambda T^-1 kron I) R, then
 *   (g I - h J) w_1 = W_1                          (a real n x n system) and
 *   [[a I - h J, -b I], [b I, a I - h J]] (w_2, w_3) = (W_2, W_3)
 *                                                  (a real 2n x 2n one, the
 * complex system ((a + i b) I - h J)(w_2 + i w_3) = W_2 + i W_3 written in
 * real pairs), and dZ = (T kron I) w: two factorisations of the bandwidth of
 * J instead of one of three times its bandwidth and size. */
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

/* T (columns: a real eigenvector of A^-1 for g, and the real and imaginary parts of one for
 * a - i b, each scaled to a last entry 1; its last two columns are RADAU5's), S = Lambda T^-1,
 * and g, a, b: computed from the exact A at 40 digits (mpmath) and rounded to double. */
static const double ehspcs_rt_radau_t[3][3] = {
    { 0.09443876248897524, -0.1412552950209542, -0.030029194105147424 },
    { 0.2502131229653333, 0.20412935229379994, 0.3829421127572619 },
    { 1.0, 1.0, 0.0 },
};
static const double ehspcs_rt_radau_s[3][3] = {
    { 15.201485624927756, 1.192055789400528, 1.9039567605175602 },
    { -9.669512977505947, -8.724028436822335, 3.0960432394824395 },
    { -14.095132594995745, 5.895975725255405, -0.14412361975453447 },
};
static const double ehspcs_rt_radau_gamma = 3.637834252744496, ehspcs_rt_radau_alpha = 2.6810828736277523,
                    ehspcs_rt_radau_beta = 3.0504301992474105;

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

/* The bandwidths of the pair system: J's, doubled, and at least 1 for the 2 x 2 blocks. */
static int ehspcs_rt_radau_pair_band(int band)
{
    return 2 * band > 1 ? 2 * band : 1;
}

/* The banded factors: g I - h J (n x n, row position[i]) first, then the pair system
 * (2n x 2n, rows 2 position[i] and 2 position[i] + 1 for w_2 and w_3 of state i). */
static void ehspcs_rt_radau_banded(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays, double h)
{
    const int n = system->n, lower = system->layout.lower, upper = system->layout.upper;
    const int lower2 = ehspcs_rt_radau_pair_band(lower), upper2 = ehspcs_rt_radau_pair_band(upper);
    const int *position = system->layout.position;
    double *real = arrays->M, *pair = arrays->M + n * (2 * lower + upper + 1);
    int i, j, k;
    for (k = 0; k < n * (2 * lower + upper + 1) + 2 * n * (2 * lower2 + upper2 + 1); ++k) {
        arrays->M[k] = 0.0;
    }
    for (j = 0; j < n; ++j) {
        for (k = system->colptr[j]; k < system->colptr[j + 1]; ++k) {
            const int r = position[system->rowind[k]], c = position[j];
            const double entry = -h * arrays->J[k];
            real[ehspcs_rt_BAND_INDEX(r, c, lower, upper)] = entry;
            pair[ehspcs_rt_BAND_INDEX(2 * r, 2 * c, lower2, upper2)] = entry;
            pair[ehspcs_rt_BAND_INDEX(2 * r + 1, 2 * c + 1, lower2, upper2)] = entry;
        }
    }
    for (i = 0; i < n; ++i) {
        real[ehspcs_rt_BAND_INDEX(i, i, lower, upper)] += ehspcs_rt_radau_gamma;
        pair[ehspcs_rt_BAND_INDEX(2 * i, 2 * i, lower2, upper2)] += ehspcs_rt_radau_alpha;
        pair[ehspcs_rt_BAND_INDEX(2 * i + 1, 2 * i + 1, lower2, upper2)] += ehspcs_rt_radau_alpha;
        pair[ehspcs_rt_BAND_INDEX(2 * i, 2 * i + 1, lower2, upper2)] = -ehspcs_rt_radau_beta;
        pair[ehspcs_rt_BAND_INDEX(2 * i + 1, 2 * i, lower2, upper2)] = ehspcs_rt_radau_beta;
    }
}

static int ehspcs_rt_radau_banded_factor(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays)
{
    const int n = system->n, lower = system->layout.lower, upper = system->layout.upper;
    const int status = ehspcs_rt_band_factor(arrays->M, n, lower, upper, arrays->pivot);
    if (status != ehspcs_rt_OK) {
        return status;
    }
    return ehspcs_rt_band_factor(arrays->M + n * (2 * lower + upper + 1), 2 * n, ehspcs_rt_radau_pair_band(lower),
                                 ehspcs_rt_radau_pair_band(upper), arrays->pivot + n);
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
        status = ehspcs_rt_radau_banded_factor(system, arrays);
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

/* R <- M^-1 R with the factors, in the stage-major order of R (banded: through the
 * transformation, b holding W in the band order: w_1 at position[i], the pair at n + 2 position[i]). */
static void ehspcs_rt_radau_solve(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_arrays *arrays)
{
    const int n = system->n, lower = system->layout.lower, upper = system->layout.upper;
    const int *position = system->layout.position;
    const double (*t)[3] = ehspcs_rt_radau_t, (*s)[3] = ehspcs_rt_radau_s;
    double *R = arrays->R, *b = arrays->b;
    int i;
    if (!position) {
        ehspcs_rt_lu_solve(arrays->M, 3 * n, arrays->pivot, R);
        return;
    }
    for (i = 0; i < n; ++i) {
        const double r0 = R[i], r1 = R[n + i], r2 = R[2 * n + i];
        const int p = position[i];
        b[p] = s[0][0] * r0 + s[0][1] * r1 + s[0][2] * r2;
        b[n + 2 * p] = s[1][0] * r0 + s[1][1] * r1 + s[1][2] * r2;
        b[n + 2 * p + 1] = s[2][0] * r0 + s[2][1] * r1 + s[2][2] * r2;
    }
    ehspcs_rt_band_solve(arrays->M, n, lower, upper, arrays->pivot, b);
    ehspcs_rt_band_solve(arrays->M + n * (2 * lower + upper + 1), 2 * n, ehspcs_rt_radau_pair_band(lower),
                         ehspcs_rt_radau_pair_band(upper), arrays->pivot + n, b + n);
    for (i = 0; i < n; ++i) {
        const int p = position[i];
        const double w0 = b[p], w1 = b[n + 2 * p], w2 = b[n + 2 * p + 1];
        R[i] = t[0][0] * w0 + t[0][1] * w1 + t[0][2] * w2;
        R[n + i] = t[1][0] * w0 + t[1][1] * w1 + t[1][2] * w2;
        R[2 * n + i] = t[2][0] * w0 + t[2][1] * w1 + t[2][2] * w2;
    }
}

/* One Newton update: R = h (A kron I) F(x + Z) - Z, solved in place, Z += R.  On the first
 * (at_start: Z = 0) the three stage states x + 0 are the same numbers, so f is evaluated at the
 * first and copied to the others (the very values three calls would give).
 * Returns 1 when every correction is within the tolerance, 2 when not but every one is within the
 * stall tolerance (ehspcs_rt_radau.h), 0 otherwise (also for NaN). */
static int ehspcs_rt_radau_newton(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_state *state,
                                  const ehspcs_rt_radau_arrays *arrays, const double *x, const double *u, int at_start)
{
    const int n = system->n;
    int s, j, i, converged = 1, stalled = 1;
    for (s = 0; s < 3; ++s) {
        if (at_start && s > 0) {
            for (i = 0; i < n; ++i) {
                arrays->F[s * n + i] = arrays->F[i];
            }
            continue;
        }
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
            const double scale = fabs(Z[i]) + fabs(x[i]);
            const double bound = ehspcs_rt_RADAU_TOLERANCE * scale + arrays->floor[i];
            Z[i] += R[i];
            if (!(fabs(R[i]) <= bound)) {
                converged = 0;
            }
            if (!(fabs(R[i]) <= ehspcs_rt_RADAU_STALL_TOLERANCE * scale + ehspcs_rt_RADAU_STALL_FLOOR * arrays->floor[i])) {
                stalled = 0;
            }
        }
    }
    return converged ? 1 : 2 * stalled;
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

/* Up to max_iterations Newton updates of Z from its present value with the present factors; on
 * convergence x += Z_3 and ehspcs_rt_OK.  The first update of a step (Z = 0) evaluates f once. */
static int ehspcs_rt_radau_iterate(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                                   const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int max_iterations)
{
    const int n = system->n;
    int i, iteration, at_start = 1;
    for (i = 0; i < 3 * n; ++i) {
        if (arrays->Z[i] != 0.0) {
            at_start = 0;
            break;
        }
    }
    for (iteration = 1; iteration <= max_iterations; ++iteration) {
        const int converged = ehspcs_rt_radau_newton(system, state, arrays, x, u, at_start && iteration == 1);
        state->iterations = iteration;
        if (ehspcs_rt_first_non_finite(arrays->Z, 3 * n) >= 0) {
            return ehspcs_rt_NOT_FINITE;
        }
        /* the stall test only after the last iteration: a step the strict test takes is taken as before */
        if (converged == 1 || (converged == 2 && iteration == max_iterations) || system->linear) {
            for (i = 0; i < n; ++i) {
                x[i] += arrays->Z[2 * n + i];
            }
            return ehspcs_rt_OK;
        }
    }
    return ehspcs_rt_NEWTON_FAILED;
}

int ehspcs_rt_radau_step(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                         const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs)
{
    const int n = system->n;
    const int max_iterations = system->linear ? 1 : ehspcs_rt_RADAU_MAX_ITERATIONS;
    int i, status;
    if (!(state->h > 0.0) || !ehspcs_rt_is_finite(state->h)) {
        return ehspcs_rt_BAD_STEP;
    }
    if (ehspcs_rt_first_non_finite(x, n) >= 0 || ehspcs_rt_first_non_finite(u, n_inputs) >= 0) {
        return ehspcs_rt_NOT_FINITE;
    }
    if (!system->linear || !state->factored) {
        status = ehspcs_rt_radau_factor(system, state, arrays, x, u);
        if (status != ehspcs_rt_OK) {
            return status;
        }
    }
    for (i = 0; i < 3 * n; ++i) {
        arrays->Z[i] = 0.0;
    }
    ehspcs_rt_radau_floor(system, state, arrays, x); /* also for a linear step: callers compare results with it */
    status = ehspcs_rt_radau_iterate(system, state, arrays, x, u, max_iterations);
    if (status != ehspcs_rt_NEWTON_FAILED || system->linear) {
        return status;
    }
    /* Where J changes across the step the simplified iteration contracts only by how far J at the start
     * differs from J along it, however small h: a stuck friction F_c tanh(v / v_s) at v = 0 has the slope
     * F_c / v_s there and (1 - (F / F_c)^2) of it at the solution, so a load of F_c / 2 contracts by 1/4 an
     * iteration and 10 of them do not reach the tolerance at any h.  Once more, from the last iterate, with J
     * at its end state x + Z_3 (RADAU5 too recomputes J on slow convergence). */
    for (i = 0; i < n; ++i) {
        arrays->xs[i] = x[i] + arrays->Z[2 * n + i];
    }
    status = ehspcs_rt_radau_factor(system, state, arrays, arrays->xs, u);
    if (status != ehspcs_rt_OK) {
        return status;
    }
    return ehspcs_rt_radau_iterate(system, state, arrays, x, u, max_iterations);
}

/* The sample [0, h] from x in 2^depth equal steps of h / 2^depth, then (depth < MAX_HALVINGS)
 * each half of any such step that fails again in two; *steps counts the steps taken.  Returns
 * ehspcs_rt_OK, or the status of a step that fails at the deepest level (x then part-way). */
static int ehspcs_rt_radau_halves(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                                  const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs,
                                  double h, int depth, long *steps)
{
    int status, half;
    state->h = h;
    state->factored = 0; /* factors of another step size (a linear model's too) */
    status = ehspcs_rt_radau_step(system, state, arrays, x, u, n_inputs);
    if (status == ehspcs_rt_OK) {
        ++*steps;
        return status;
    }
    if (depth >= ehspcs_rt_RADAU_MAX_HALVINGS || status == ehspcs_rt_BAD_STEP) {
        return status;
    }
    for (half = 0; half < 2; ++half) { /* a failed step leaves x as it was: the half starts where the last ended */
        status = ehspcs_rt_radau_halves(system, state, arrays, x, u, n_inputs, 0.5 * h, depth + 1, steps);
        if (status != ehspcs_rt_OK) {
            return status;
        }
    }
    return ehspcs_rt_OK;
}

long ehspcs_rt_radau_sample(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                            const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs)
{
    const double h = state->h;
    long steps = 0;
    int status, i;
    if (!(h > 0.0) || !ehspcs_rt_is_finite(h)) {
        return ehspcs_rt_BAD_STEP;
    }
    status = ehspcs_rt_radau_step(system, state, arrays, x, u, n_inputs);
    if (status == ehspcs_rt_OK) {
        return 1;
    }
    if (status == ehspcs_rt_BAD_STEP || ehspcs_rt_first_non_finite(x, system->n) >= 0
        || ehspcs_rt_first_non_finite(u, n_inputs) >= 0) {
        return status;
    }
    for (i = 0; i < system->n; ++i) {
        arrays->start[i] = x[i];
    }
    status = ehspcs_rt_radau_halves(system, state, arrays, x, u, n_inputs, 0.5 * h, 1, &steps);
    if (status == ehspcs_rt_OK) {
        status = ehspcs_rt_radau_halves(system, state, arrays, x, u, n_inputs, 0.5 * h, 1, &steps);
    }
    state->h = h;
    state->factored = 0;
    if (status != ehspcs_rt_OK) {
        for (i = 0; i < system->n; ++i) {
            x[i] = arrays->start[i];
        }
        return status;
    }
    return steps;
}

/* d of the embedded estimate (Hairer & Wanner, sec. IV.8, eq. (8.20)): -(13 + 7 sqrt 6)/3, (-13 + 7 sqrt 6)/3, -1/3. */
static const double ehspcs_rt_radau_d[3] = { -10.048809399827414, 1.382142733160748, -0.3333333333333333 };

int ehspcs_rt_radau_error(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_state *state,
                          const ehspcs_rt_radau_arrays *arrays, const double *x0, const double *u, double *error)
{
    const int n = system->n, *position = system->layout.position;
    double *b = arrays->b;
    int i;
    if (!position || !state->factored || !(state->h > 0.0)) {
        return ehspcs_rt_BAD_STEP;
    }
    system->rhs(x0, u, system->params, arrays->xs);
    for (i = 0; i < n; ++i) {
        const double *Z = arrays->Z;
        b[position[i]] = state->h * arrays->xs[i] + ehspcs_rt_radau_d[0] * Z[i] + ehspcs_rt_radau_d[1] * Z[n + i]
                         + ehspcs_rt_radau_d[2] * Z[2 * n + i];
    }
    ehspcs_rt_band_solve(arrays->M, n, system->layout.lower, system->layout.upper, arrays->pivot, b);
    for (i = 0; i < n; ++i) {
        error[i] = b[position[i]];
    }
    return ehspcs_rt_OK;
}
