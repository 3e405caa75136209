/* One step of the 3-stage Radau IIA method (order 5, L-stable) with Newton
 * iterations, for dx/dt = f(x, u, p) with the input u held over the step. */
#ifndef ehspcs_rt_radau_h_
#define ehspcs_rt_radau_h_

#ifdef __cplusplus
extern "C" {
#endif

/* out = f(x, u, params): the right-hand side (n) or its Jacobian df/dx (n*n, row-major). */
typedef void (*ehspcs_rt_vector_function)(const double *x, const double *u, const void *params, double *out);

/* The system a step advances. */
typedef struct {
    int n;                                  /* number of states */
    int linear;                             /* 1: df/dx is constant, so the Newton matrix is factored once */
    ehspcs_rt_vector_function rhs;          /* f */
    ehspcs_rt_vector_function jacobian_x;   /* df/dx, row-major */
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
    double *J;       /* [n*n] df/dx */
    double *M;       /* [9*n*n] LU factors of I - h (A kron J) */
    int *pivot;      /* [3*n] */
    double *Z;       /* [3*n] stage increments */
    double *F;       /* [3*n] stage derivatives */
    double *R;       /* [3*n] Newton residual and correction */
    double *xs;      /* [n] a stage state */
    double *floor;   /* [n] the rounding level of a correction at the step's start (see ehspcs_rt_radau.c) */
} ehspcs_rt_radau_arrays;

/* Newton stops when every correction is below tolerance * (|Z| + |x|), or below the
 * rounding level of its own computation (a state at rest at 0). */
#define ehspcs_rt_RADAU_TOLERANCE 1e-10
#define ehspcs_rt_RADAU_MAX_ITERATIONS 10

/* Prepare for steps of size h (forgets any factors).  Returns ehspcs_rt_BAD_STEP
 * unless h is positive and finite (the state is then unusable for steps). */
int ehspcs_rt_radau_init(ehspcs_rt_radau_state *state, double h);

/* Advance x (n) by one step under the held input u (n_inputs).  Returns
 * ehspcs_rt_OK, or a negative status with x unchanged:
 * ehspcs_rt_NOT_FINITE (x or u not finite on entry, or the result not finite),
 * ehspcs_rt_NEWTON_FAILED, ehspcs_rt_SINGULAR, ehspcs_rt_BAD_STEP (not initialised). */
int ehspcs_rt_radau_step(const ehspcs_rt_radau_system *system, ehspcs_rt_radau_state *state,
                         const ehspcs_rt_radau_arrays *arrays, double *x, const double *u, int n_inputs);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_radau_h_ */
