/* Position controllers of docs/controller.md: the fuzzy equivalent
 * sliding-mode controller (SMC) and a PI baseline, one sample at a time.
 * The law reads only what a drive measures (ehspcs_rt_measurement); the
 * acceleration comes from an observer of the reduced model. */
#ifndef ehspcs_rt_control_h_
#define ehspcs_rt_control_h_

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

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_control_h_ */
