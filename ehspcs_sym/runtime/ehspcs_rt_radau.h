/* One step of the 3-stage Radau IIA method (order 5, L-stable) with Newton
 * iterations, for dx/dt = f(x, u, p) with the input u held over the step. */
#ifndef ehspcs_rt_radau_h_
#define ehspcs_rt_radau_h_

#ifdef __cplusplus
extern "C" {
#endif

/* out = f(x, u, params): the right-hand side (n), or the values of df/dx (in the order
 * of its compressed-sparse-column pattern). */
typedef void (*ehspcs_rt_vector_function)(const double *x, const double *u, const void *params, double *out);

/* How the Newton matrix I - h (A kron J) (3n x 3n) is stored and factored.  Dense: the
 * stage-major order (row s*n + i for stage s, state i), 9 n^2 doubles.  Banded (position
 * not NULL): through the real/complex transformation of the stages (ehspcs_rt_radau.c),
 * two systems in the band order of the states, row position[i] for state i, which a
 * fill-reducing order (reverse Cuthill-McKee) keeps within `lower` sub- and `upper`
 * super-diagonals of J: g I - h J (n x n) and the pair system (2n x 2n, rows 2 position[i]
 * and 2 position[i] + 1, bandwidths 2 lower and 2 upper, at least 1), together
 * n (2 l + u + 1) + 2n (2 l2 + u2 + 1) doubles (ehspcs_rt_lu.h). */
typedef struct {
    const int *position;   /* NULL: dense; else the place of each state in the band order */
    int lower, upper;      /* bandwidths of J in that order (of the states) */
} ehspcs_rt_radau_newton_layout;

/* The system a step advances. */
typedef struct {
    int n;                                  /* number of states */
    int linear;                             /* 1: df/dx is constant, so the Newton matrix is factored once */
    ehspcs_rt_vector_function rhs;          /* f */
    ehspcs_rt_vector_function jacobian_x;   /* the values of df/dx on the pattern colptr/rowind */
    const int *colptr, *rowind;             /* the compressed-sparse-column pattern of df/dx */
    ehspcs_rt_radau_newton_layout layout;
    const void *params;                     /* handed to rhs and jacobian_x unchanged */
} ehspcs_rt_radau_system;

/* What a step carries to the next: the step size and whether the factors are usable. */
typedef struct {
    double h;        /* step size, set by ehspcs_rt_radau_init */
    int factored;    /* 1: M holds valid LU factors for h and the current parameters */
    int iterations;  /* Newton iterations of the last step */
} ehspcs_rt_radau_state;

/* Caller-owned arrays of a step for n states (sizes in brackets). */
typedef struct {
    double *J;       /* [non-zeros of df/dx] its values */
    double *M;       /* [9 n^2 dense; banded: see ehspcs_rt_radau_newton_layout] LU factors */
    int *pivot;      /* [3n] */
    double *Z;       /* [3n] stage increments */
    double *F;       /* [3n] stage derivatives */
    double *R;       /* [3n] Newton residual and correction */
    double *xs;      /* [n] a stage state */
    double *floor;   /* [n] the rounding level of a correction at the step's start (see ehspcs_rt_radau.c) */
    double *b;       /* [3n] banded only (else unused): the transformed correction in the band order */
    double *start;   /* [n] the state at the start of a sample (ehspcs_rt_radau_sample only) */
} ehspcs_rt_radau_arrays;

/* Newton stops when every correction is below tolerance * (|Z| + |x|), or below the
 * rounding level of its own computation (a state at rest at 0).  After the last iteration
 * the step is also taken when every correction is below the stall tolerance, in the same
 * scaled norm: STALL_TOLERANCE * (|Z| + |x|) + STALL_FLOOR * rounding level.  A right-hand
 * side summed from terms far larger than its value (a stop force against a motor torque)
 * rounds to more than the estimated level, and its corrections then stall there, alternating,
 * however long Newton runs (measured: 2.7e-16 on a momentum of 2e-6, a correction 1.3e-10 of
 * it): such a step is converged as far as doubles go; a smaller step would not help. */
#define ehspcs_rt_RADAU_TOLERANCE 1e-10
#define ehspcs_rt_RADAU_MAX_ITERATIONS 10
#define ehspcs_rt_RADAU_STALL_TOLERANCE 1e-8
#define ehspcs_rt_RADAU_STALL_FLOOR 1e3
/* Most halvings of a sample by ehspcs_rt_radau_sample: steps of h / 1024 at the finest. */
#define ehspcs_rt_RADAU_MAX_HALVINGS 10

/* Prepare for steps of size h (forgets any factors).  Returns ehspcs_rt_BAD_STEP
 * unless h is positive and finite (the state is then unusable for steps). */
int ehspcs_rt_radau_init(ehspcs_rt_radau_state *state, double h);

/* Advance x (n) by one step under the held input u (n_inputs).  Returns
 * ehspcs_rt_OK, or a negative status with x unchanged:
 * ehspcs_rt_NOT_FINITE (x or u not finite on entry, or the result not finite),
 * ehspcs_rt_NEWTON_FAILED, ehspcs_rt_SINGULAR, ehspcs_rt_BAD_STEP (not initialised). */
int ehspcs_rt_radau_step(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                         const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs);

/* Advance x (n) over one sample of state->h under the held input u, as stiff solvers do on a
 * failed step: one step of h; if it fails (Newton does not converge, or the Newton matrix is
 * singular, or the result is not finite), the sample again in two steps of h/2, and each of those
 * that fails in two of h/4, down to h / 2^MAX_HALVINGS, with df/dx evaluated again at the start of
 * every step.  A sample whose step of h succeeds gives exactly what ehspcs_rt_radau_step gives.
 * Returns the number of steps taken (1 without a failure), or a negative status with x unchanged
 * (also the statuses of ehspcs_rt_radau_step on entry).  state->h is h again afterwards, and
 * after a failure the factors are marked stale (a linear model is factored again). */
long ehspcs_rt_radau_sample(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                            const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs);

/* The embedded error estimate of the step just taken from x0 under u (Hairer & Wanner, Solving
 * ODEs II, sec. IV.8, eq. (8.20), as their RADAU5 without its second, filtered solve):
 *     error = (g I - h J)^-1 (h f(x0, u) + d1 Z1 + d2 Z2 + d3 Z3),
 * d = (-(13 + 7 sqrt 6)/3, (-13 + 7 sqrt 6)/3, -1/3), with the real factor g I - h J the banded
 * layout keeps (an O(h^4) estimate of the error of an embedded solution of lower order: larger
 * than the step's own error).  Returns ehspcs_rt_OK, or ehspcs_rt_BAD_STEP for the dense layout
 * (no real factor) or factors that are not valid. */
int ehspcs_rt_radau_error(const ehspcs_rt_radau_system *system, const ehspcs_rt_radau_state *state,
                          const ehspcs_rt_radau_arrays *arrays, const double *x0, const double *u, double *error);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_radau_h_ */
