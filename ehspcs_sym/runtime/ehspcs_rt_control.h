/* Position controllers of docs/controller.md: the fuzzy equivalent
 * sliding-mode controller (SMC) and a PI baseline, one sample at a time.
 * The law reads only what a drive measures (ehspcs_rt_measurement); the
 * acceleration comes from an observer of the reduced model. */
#ifndef ehspcs_rt_control_h_
#define ehspcs_rt_control_h_

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { ehspcs_rt_CONTROL_SMC = 0, ehspcs_rt_CONTROL_PI = 1 };

/* Controller settings (docs/controller.md). */
typedef struct {
    int kind;                          /* ehspcs_rt_CONTROL_SMC or ehspcs_rt_CONTROL_PI */
    double h;                          /* sample time [s] */
    double u_max;                      /* voltage limit [V] */
    double lambda, a0, a1, a2, b, b_load;  /* sliding surface; reduced model x''' = -a2 x'' - a1 x' - a0 x + b U + b_load F */
    double u_rest, x_rest;             /* the operating point: the reduced model is in deviations from it */
    double phi, k0, gain_small, gain_medium, gain_big, rate_scale;  /* boundary layer and fuzzy switching gain */
    double kp, ki;                     /* PI baseline */
    double observer_phi[9];            /* z_k = Phi z_k-1 + Gamma (U_k-1, F_k-1, x_k, v_k), z = (v, a, d), row-major */
    double observer_gamma[12];
    int current_limit;                 /* 1: keep |i| <= i_max at the next sample */
    double i_max, current_alpha, current_gain, current_emf;  /* i_k+1 = alpha i_k + gain (U - emf omega) */
    int speed_limit;                   /* 1: the current window closes over the last speed_band below omega_max */
    double omega_max, speed_band;      /* [rad/s] */
} ehspcs_rt_controller;

/* What the drive measures at one sample. */
typedef struct {
    double e;      /* position error x_ref - x [m] */
    double x;      /* piston position [m] */
    double v;      /* piston velocity [m/s] */
    double i;      /* motor current [A] (read only with the current limit) */
    double omega;  /* motor speed [rad/s] (idem) */
    double load;   /* load force [N] */
} ehspcs_rt_measurement;

/* What the controller carries from one sample to the next (zero it to start). */
typedef struct {
    double integral;  /* PI: integral of the error */
    double s;         /* SMC: the sliding variable of the last sample */
    double s_prev;
    double z[3];      /* SMC: observed velocity, acceleration, model error */
    double u_prev, load_prev;  /* the voltage applied and the load over the last interval */
    int started;      /* 0 before the first sample */
} ehspcs_rt_controller_state;

/* Reciprocals and products of the settings, computed once per run (divisions would dominate a
 * sample): 1/h, 1/phi, 1/b, 1/(phi^2 rate_scale), 1/current_gain, 1/speed_band, and the
 * coefficients of the SMC's surface and equivalent control. */
typedef struct {
    double h, phi, b, rate, current_gain, speed_band;
    double two_lambda, lambda_sq;      /* 2 lambda, lambda^2 */
    double accel_gain, speed_gain;     /* a2 - 2 lambda, a1 - lambda^2 */
    double rate_step;                  /* rate / h: the rule input s (s - s_prev) rate_step */
    double switching[3];               /* k0 / b (small, medium - small, big - 2 medium + small) */
    double switching_nan;              /* k0 medium / b (the gain when the rules are not finite) */
} ehspcs_rt_controller_inverse;

void ehspcs_rt_controller_prepare(const ehspcs_rt_controller *c, ehspcs_rt_controller_inverse *inverse);

/* K(s, ds/dt): four fuzzy rules, weighted-average (Sugeno) defuzzification. */
double ehspcs_rt_fuzzy_gain(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                            double s, double s_rate);

/* One sample: the voltage to hold over the next interval, within the current
 * window and +-u_max. */
double ehspcs_rt_control_law(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                             ehspcs_rt_controller_state *state, const ehspcs_rt_measurement *m);

/* The law itself, static inline: ehspcs_rt_control_law is a call of ehspcs_rt_control_sample,
 * and a loop compiled with this header (the generated closed loop) holds the controller's
 * state in registers and schedules the law together with the plant's step, instead of handing
 * the measurement and the state over through memory across a call. */

/* The saturations in two one-sided steps (each a single min or max instruction, no branch); a
 * NaN passes through both, so a law that is not finite stays so. */
static inline double ehspcs_rt_clamp(double value, double limit)
{
    const double upper = value > limit ? limit : value;
    return upper < -limit ? -limit : upper;
}

static inline double ehspcs_rt_ramp(double value)
{
    const double upper = value > 1.0 ? 1.0 : value;
    return upper < 0.0 ? 0.0 : upper;
}

/* The voltage window: the current at the next sample (speed frozen) within +-i_max, tapered to 0
 * over the last speed_band below +-omega_max, then +-u_max. */
static inline double ehspcs_rt_limit(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                                     const ehspcs_rt_measurement *m, double u)
{
    if (c->current_limit) {
        const double emf = c->current_emf * m->omega;
        double i_high = c->i_max, i_low = -c->i_max, high, low;
        if (c->speed_limit) {
            i_high *= ehspcs_rt_ramp((c->omega_max - m->omega) * inverse->speed_band);
            i_low *= ehspcs_rt_ramp((c->omega_max + m->omega) * inverse->speed_band);
        }
        high = (i_high - c->current_alpha * m->i) * inverse->current_gain + emf;
        low = (i_low - c->current_alpha * m->i) * inverse->current_gain + emf;
        u = u > high ? high : (u < low ? low : u);
    }
    return ehspcs_rt_clamp(u, c->u_max);
}

/* z_k = Phi z_k-1 + Gamma (U_k-1, F_k-1, x_k, v_k); z = (v, 0, 0) at the first sample.  Each row
 * is summed in the order z, then the inputs, written out so that the rows run side by side and
 * the terms of the old state and input (known before the sample) go first. */
static inline void ehspcs_rt_observe(const ehspcs_rt_controller *c, ehspcs_rt_controller_state *state, double x, double v)
{
    const double *phi = c->observer_phi, *gamma = c->observer_gamma;
    const double z0 = state->z[0], z1 = state->z[1], z2 = state->z[2];
    const double in0 = state->u_prev - c->u_rest, in1 = state->load_prev, in2 = x - c->x_rest, in3 = v;
    if (!state->started) {
        state->z[0] = v;
        state->z[1] = 0.0;
        state->z[2] = 0.0;
        return;
    }
    state->z[0] = phi[0] * z0 + phi[1] * z1 + phi[2] * z2 + gamma[0] * in0 + gamma[1] * in1 + gamma[2] * in2 + gamma[3] * in3;
    state->z[1] = phi[3] * z0 + phi[4] * z1 + phi[5] * z2 + gamma[4] * in0 + gamma[5] * in1 + gamma[6] * in2 + gamma[7] * in3;
    state->z[2] = phi[6] * z0 + phi[7] * z1 + phi[8] * z2 + gamma[8] * in0 + gamma[9] * in1 + gamma[10] * in2 + gamma[11] * in3;
}

/* One sample of the law (see ehspcs_rt_control_law). */
static inline double ehspcs_rt_control_sample(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                                               ehspcs_rt_controller_state *state, const ehspcs_rt_measurement *m)
{
    const double e = m->e, v = m->v;
    double u;
    if (c->kind == ehspcs_rt_CONTROL_PI) {
        const double raw = c->u_rest + c->kp * e + c->ki * state->integral;
        u = ehspcs_rt_limit(c, inverse, m, raw);
        if (raw == u || (raw - u) * e < 0.0) {
            state->integral += e * c->h; /* no integration while a limit holds the output back (anti-windup) */
        }
    } else {
        /* The same law in a form with a shorter chain of operations from the measurement to U
         * (equal to within rounding): the fuzzy gain of ehspcs_rt_fuzzy_gain expanded in its
         * two rule inputs, K / k0 = small + large (medium - small) + leaving ((medium - small)
         * + large (big - 2 medium + small)), and 1/b distributed over the equivalent control
         * and the switching term. */
        double a, s, equivalent, large, leaving, gain;
        ehspcs_rt_observe(c, state, m->x, v);
        a = state->z[1];
        s = -a - inverse->two_lambda * v + inverse->lambda_sq * e;
        equivalent = c->u_rest + (inverse->accel_gain * a + inverse->speed_gain * v + c->a0 * (m->x - c->x_rest)
                                  - c->b_load * m->load - state->z[2]) * inverse->b;
        large = ehspcs_rt_ramp(fabs(s) * inverse->phi);
        leaving = ehspcs_rt_ramp(0.5 + (state->started ? s * (s - state->s_prev) * inverse->rate_step : 0.0));
        gain = (inverse->switching[0] + large * inverse->switching[1])
               + leaving * (inverse->switching[1] + large * inverse->switching[2]);
        u = equivalent + (gain == gain ? gain : inverse->switching_nan) * ehspcs_rt_clamp(s * inverse->phi, 1.0);
        u = ehspcs_rt_limit(c, inverse, m, u);
        state->s_prev = s;
        state->s = s;
    }
    state->started = 1;
    state->u_prev = u;
    state->load_prev = m->load;
    return u;
}

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_control_h_ */
