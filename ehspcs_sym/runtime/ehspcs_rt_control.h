/* Position controllers of docs/controller.md: the fuzzy equivalent
 * sliding-mode controller (SMC) and a PI baseline, one sample at a time.
 * The plant-specific part (outputs, acceleration) is computed by the caller. */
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
    double lambda, a1, a2, b, b_load;  /* sliding surface; reduced model x''' = -a2 x'' - a1 x' + b U + b_load F */
    double phi, k0, gain_small, gain_medium, gain_big, rate_scale;  /* boundary layer and fuzzy switching gain */
    double kp, ki;                     /* PI baseline */
} ehspcs_rt_controller;

/* What the controller carries from one sample to the next (zero it to start). */
typedef struct {
    double integral;  /* PI: integral of the error */
    double s;         /* SMC: the sliding variable of the last sample */
    double s_prev;
    int started;      /* 0 before the first sample */
} ehspcs_rt_controller_state;

/* Reciprocals of the settings, computed once per run (divisions would dominate a sample). */
typedef struct {
    double h, phi, b, rate;
} ehspcs_rt_controller_inverse;

void ehspcs_rt_controller_prepare(const ehspcs_rt_controller *c, ehspcs_rt_controller_inverse *inverse);

/* K(s, ds/dt): four fuzzy rules, weighted-average (Sugeno) defuzzification. */
double ehspcs_rt_fuzzy_gain(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                            double s, double s_rate);

/* One sample: the voltage to hold over the next interval, from the position
 * error e, the velocity v, the acceleration a = dv/dt (SMC only) and the load
 * force; saturated at +-u_max. */
double ehspcs_rt_control_law(const ehspcs_rt_controller *c, const ehspcs_rt_controller_inverse *inverse,
                             ehspcs_rt_controller_state *state, double e, double v, double a, double load);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_control_h_ */
