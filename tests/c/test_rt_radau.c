/* The Radau IIA step against the exponential of a damped rotation, and its failures. */
#include <math.h>

#include "check.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_radau.h"

/* dx/dt = A x + B u with A = [[-sigma, omega], [-omega, -sigma]], B = (0, 1);
 * from x0 = (1, 0) with u = 0: x(t) = exp(-sigma t) (cos omega t, -sin omega t). */
typedef struct {
    double sigma, omega;
    int poison_jacobian; /* 1: the Jacobian is NaN */
    int wrong_jacobian;  /* 1: the Jacobian is reported as zero */
} rotation;

static void rotation_rhs(const double *x, const double *u, const void *params, double *dxdt)
{
    const rotation *r = (const rotation *)params;
    dxdt[0] = -r->sigma * x[0] + r->omega * x[1];
    dxdt[1] = -r->omega * x[0] - r->sigma * x[1] + u[0];
}

/* df/dx in compressed sparse columns: column 0 holds rows 0 and 1, column 1 too. */
static const int rotation_colptr[] = { 0, 2, 4 }, rotation_rowind[] = { 0, 1, 0, 1 };

static void rotation_jacobian(const double *x, const double *u, const void *params, double *J)
{
    const rotation *r = (const rotation *)params;
    (void)x;
    (void)u;
    J[0] = -r->sigma;
    J[1] = -r->omega;
    J[2] = r->omega;
    J[3] = -r->sigma;
    if (r->poison_jacobian) {
        J[1] = nan("");
    }
    if (r->wrong_jacobian) {
        J[0] = J[1] = J[2] = J[3] = 0.0;
    }
}

/* dx/dt = -x^3 (nonlinear): x(t) = x0 / sqrt(1 + 2 x0^2 t). */
static void cubic_rhs(const double *x, const double *u, const void *params, double *dxdt)
{
    (void)u;
    (void)params;
    dxdt[0] = -x[0] * x[0] * x[0];
}

static const int cubic_colptr[] = { 0, 1 }, cubic_rowind[] = { 0 };

static void cubic_jacobian(const double *x, const double *u, const void *params, double *J)
{
    (void)u;
    (void)params;
    J[0] = -3.0 * x[0] * x[0];
}

/* dx/dt = (offset - x) - offset: -x, rounded to the spacing of the doubles near offset (1e4: 1.8e-12),
 * far above the rounding level the step estimates from J x (16 eps h |x|).  From x = 1.19e-4 a step
 * of 0.1 cannot correct below about 7e-14 (6e-10 of x) against the strict bound of 1.2e-14:
 * Newton's corrections stall there, alternating (found by a scan over x; most x reach a fixed point). */
static void rounded_rhs(const double *x, const double *u, const void *params, double *dxdt)
{
    const double offset = *(const double *)params;
    (void)u;
    dxdt[0] = (offset - x[0]) - offset;
}

static void rounded_jacobian(const double *x, const double *u, const void *params, double *J)
{
    (void)x;
    (void)u;
    (void)params;
    J[0] = -1.0;
}

/* Room for the dense Newton matrix (36) or the banded systems of two states, J with 1 sub-
 * and 1 super-diagonal: 2 (2 + 1 + 1) + 4 (4 + 2 + 1) = 36 (96 leaves room to spare). */
typedef struct {
    double J[4], M[96], Z[6], F[6], R[6], xs[2], floor[2], b[6], start[2];
    int pivot[6];
} storage;

static const int identity_position[] = { 0, 1 }, swapped_position[] = { 1, 0 };

static ehspcs_rt_radau_arrays arrays_of(storage *s)
{
    ehspcs_rt_radau_arrays a;
    a.J = s->J;
    a.M = s->M;
    a.pivot = s->pivot;
    a.Z = s->Z;
    a.F = s->F;
    a.R = s->R;
    a.xs = s->xs;
    a.floor = s->floor;
    a.b = s->b;
    a.start = s->start;
    return a;
}

/* Error at t = 1 of the rotation stepped with h, with the Newton matrix dense
 * (position NULL) or banded in the order of position. */
static double rotation_error(int linear, double h, int *iterations, const int *position)
{
    static storage s;
    rotation r = { 2.0, 30.0, 0, 0 };
    ehspcs_rt_radau_system system = { 2, 0, rotation_rhs, rotation_jacobian, rotation_colptr, rotation_rowind, { NULL, 1, 1 }, 0 };
    ehspcs_rt_radau_state state;
    ehspcs_rt_radau_arrays a = arrays_of(&s);
    double x[2] = { 1.0, 0.0 }, u[1] = { 0.0 };
    const int steps = (int)(1.0 / h + 0.5);
    int k, ok = 1;
    system.linear = linear;
    system.layout.position = position;
    system.params = &r;
    CHECK(ehspcs_rt_radau_init(&state, h) == ehspcs_rt_OK);
    for (k = 0; k < steps; ++k) {
        ok = ok && ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_OK;
    }
    CHECK(ok);
    *iterations = state.iterations;
    return hypot(x[0] - exp(-2.0) * cos(30.0), x[1] + exp(-2.0) * sin(30.0));
}

static void exponential(int linear, const int *position)
{
    int iterations;
    const double coarse = rotation_error(linear, 4e-3, &iterations, position);
    const double fine = rotation_error(linear, 2e-3, &iterations, position);
    /* order 5: halving h divides the global error by about 2^5 = 32 */
    CHECK(fine < 1e-9);
    CHECK(coarse / fine > 25.0 && coarse / fine < 40.0);
    CHECK(linear ? iterations == 1 : iterations >= 2);
}

/* The banded Newton matrix solves the same equations as the dense one: equal steps to rounding. */
static void banded_equals_dense(void)
{
    int iterations;
    const double dense = rotation_error(1, 4e-3, &iterations, NULL);
    CHECK_CLOSE(rotation_error(1, 4e-3, &iterations, identity_position), dense, 1e-3 * dense);
    CHECK_CLOSE(rotation_error(1, 4e-3, &iterations, swapped_position), dense, 1e-3 * dense);
}

static void nonlinear(void)
{
    static storage s;
    ehspcs_rt_radau_system system = { 1, 0, cubic_rhs, cubic_jacobian, cubic_colptr, cubic_rowind, { NULL, 0, 0 }, 0 };
    ehspcs_rt_radau_state state;
    ehspcs_rt_radau_arrays a = arrays_of(&s);
    double x[1] = { 2.0 }, u[1] = { 0.0 };
    int k;
    CHECK(ehspcs_rt_radau_init(&state, 0.01) == ehspcs_rt_OK);
    for (k = 0; k < 100; ++k) {
        CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 0) == ehspcs_rt_OK);
    }
    CHECK_CLOSE(x[0], 2.0 / sqrt(1.0 + 8.0), 1e-9);
}

static void failures(void)
{
    static storage s;
    rotation r = { 2.0, 30.0, 0, 0 };
    ehspcs_rt_radau_system system = { 2, 1, rotation_rhs, rotation_jacobian, rotation_colptr, rotation_rowind, { NULL, 1, 1 }, 0 };
    ehspcs_rt_radau_state state;
    ehspcs_rt_radau_arrays a = arrays_of(&s);
    double x[2] = { 1.0, 0.0 }, u[1] = { 0.0 };
    system.params = &r;

    /* step sizes that are not positive finite numbers */
    CHECK(ehspcs_rt_radau_init(&state, 0.0) == ehspcs_rt_BAD_STEP);
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_BAD_STEP);
    CHECK(ehspcs_rt_radau_init(&state, -1e-3) == ehspcs_rt_BAD_STEP);
    CHECK(ehspcs_rt_radau_init(&state, nan("")) == ehspcs_rt_BAD_STEP);
    CHECK(ehspcs_rt_radau_init(&state, HUGE_VAL) == ehspcs_rt_BAD_STEP);

    /* a NaN or infinite state or input: refused, x untouched */
    CHECK(ehspcs_rt_radau_init(&state, 1e-3) == ehspcs_rt_OK);
    x[1] = nan("");
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_NOT_FINITE);
    CHECK(x[0] == 1.0 && x[1] != x[1]);
    x[1] = 0.0;
    u[0] = -HUGE_VAL;
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_NOT_FINITE);
    CHECK(x[0] == 1.0 && x[1] == 0.0);
    u[0] = 0.0;

    /* a Jacobian that is not finite (a parameter the functions cannot use): not finite, not "singular",
     * and the factors are never marked usable */
    r.poison_jacobian = 1;
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_NOT_FINITE);
    CHECK(state.factored == 0);
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_NOT_FINITE); /* tries again, fails again */
    CHECK(x[0] == 1.0 && x[1] == 0.0);
    r.poison_jacobian = 0;
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 1) == ehspcs_rt_OK);
    CHECK(state.factored == 1);

    /* a wrong (zero) Jacobian on a stiff system: simplified Newton diverges and says so */
    r.sigma = 1e4;
    r.wrong_jacobian = 1;
    system.linear = 0;
    x[0] = 1.0;
    x[1] = 0.0;
    CHECK(ehspcs_rt_radau_init(&state, 1.0) == ehspcs_rt_OK);
    {
        const int status = ehspcs_rt_radau_step(&system, &state, &a, x, u, 1);
        CHECK(status == ehspcs_rt_NEWTON_FAILED || status == ehspcs_rt_NOT_FINITE);
        CHECK(x[0] == 1.0 && x[1] == 0.0);
    }
}

/* Newton stalled at the rounding of its right-hand side is converged: the step is taken (it
 * failed, NEWTON_FAILED, before the stall test), and equals exp(-h) x to that rounding. */
static void stalled_newton(void)
{
    static storage s;
    const double offset = 1e4, x0 = 1.1937766417144368e-4, h = 0.1;
    ehspcs_rt_radau_system system = { 1, 0, rounded_rhs, rounded_jacobian, cubic_colptr, cubic_rowind, { NULL, 0, 0 }, 0 };
    ehspcs_rt_radau_state state;
    ehspcs_rt_radau_arrays a = arrays_of(&s);
    double x[1] = { x0 }, u[1] = { 0.0 };
    system.params = &offset;
    CHECK(ehspcs_rt_radau_init(&state, h) == ehspcs_rt_OK);
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, x, u, 0) == ehspcs_rt_OK);
    CHECK(state.iterations == ehspcs_rt_RADAU_MAX_ITERATIONS);
    CHECK_CLOSE(x[0], x0 * exp(-h), 2e-9 * x0);
}

/* A sample whose one step fails is taken in halves: dx/dt = -x^3 from 10 over 1 (Newton on the
 * Jacobian -300 of the start diverges), against x0 / sqrt(1 + 2 x0^2 t); a sample whose step
 * succeeds gives that step's very result; one that fails at every depth leaves x as it was. */
static void sample_in_halves(void)
{
    static storage s;
    ehspcs_rt_radau_system system = { 1, 0, cubic_rhs, cubic_jacobian, cubic_colptr, cubic_rowind, { NULL, 0, 0 }, 0 };
    ehspcs_rt_radau_state state;
    ehspcs_rt_radau_arrays a = arrays_of(&s);
    double x[1] = { 10.0 }, y[1] = { 10.0 }, u[1] = { 0.0 };
    long steps;
    CHECK(ehspcs_rt_radau_init(&state, 1.0) == ehspcs_rt_OK);
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, y, u, 0) != ehspcs_rt_OK);
    steps = ehspcs_rt_radau_sample(&system, &state, &a, x, u, 0);
    CHECK(steps > 2 && steps <= 1024);
    CHECK_CLOSE(x[0], 10.0 / sqrt(1.0 + 200.0), 1e-4); /* the first steps of h/2^k on x = 10: an error of 4e-5 */
    CHECK(state.h == 1.0 && state.factored == 0);

    x[0] = y[0] = 2.0;
    CHECK(ehspcs_rt_radau_init(&state, 0.01) == ehspcs_rt_OK);
    CHECK(ehspcs_rt_radau_step(&system, &state, &a, y, u, 0) == ehspcs_rt_OK);
    CHECK(ehspcs_rt_radau_sample(&system, &state, &a, x, u, 0) == 1);
    CHECK(x[0] == y[0]);

    {
        rotation r = { 1e4, 30.0, 0, 1 }; /* a zero Jacobian: simplified Newton diverges at h/1024 too */
        ehspcs_rt_radau_system wrong = { 2, 0, rotation_rhs, rotation_jacobian, rotation_colptr, rotation_rowind, { NULL, 1, 1 }, 0 };
        double z[2] = { 1.0, 0.0 }, v[1] = { 0.0 };
        wrong.params = &r;
        CHECK(ehspcs_rt_radau_init(&state, 1.0) == ehspcs_rt_OK);
        steps = ehspcs_rt_radau_sample(&wrong, &state, &a, z, v, 1);
        CHECK(steps == ehspcs_rt_NEWTON_FAILED || steps == ehspcs_rt_NOT_FINITE);
        CHECK(z[0] == 1.0 && z[1] == 0.0 && state.h == 1.0);
    }
}

int main(void)
{
    stalled_newton();
    sample_in_halves();
    exponential(1, NULL);
    exponential(0, NULL);
    exponential(1, swapped_position);
    exponential(0, identity_position);
    banded_equals_dense();
    nonlinear();
    failures();
    return check_report("radau");
}
