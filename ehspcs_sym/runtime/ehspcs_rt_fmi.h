/* FMI 2.0 Model Exchange and Co-Simulation for one generated model.
 *
 * ehspcs_rt_fmi.c defines every fmi2 function of both interfaces against the
 * model description below; the generated <prefix>_fmu.c defines that
 * description (ehspcs_rt_fmi_the_model) from the library's functions.
 * Variables, by value reference: the states, their derivatives, the inputs,
 * the outputs that are not states, the parameters the equations read. */
#ifndef ehspcs_rt_fmi_h_
#define ehspcs_rt_fmi_h_

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    const char *guid;                 /* must match modelDescription.xml */
    const char *identifier;           /* the model identifier, for log messages */
    int nx, nu, ny, np;               /* states, inputs, outputs of the library, parameters of its struct */
    int n_outputs;                    /* output variables of the FMU that are not states */
    const int *output_index;          /* [n_outputs]: the entry of y each of them is */
    int n_parameters;                 /* parameter variables of the FMU: those its equations read */
    const int *parameter_index;       /* [n_parameters]: the entry of the parameter struct each of them is */
    const size_t *parameter_offset;   /* [np]: offsetof each parameter in the parameter struct */
    size_t params_size;               /* sizeof the parameter struct */
    size_t workspace_size;            /* sizeof the step's workspace */
    double max_step;                  /* largest sub-step of fmi2DoStep */
    long max_substeps;                /* most sub-steps one fmi2DoStep may take */
    void (*params_default)(void *params);
    int (*params_rule)(const void *params);           /* number of the first rule the values break, or -1 */
    const char *(*params_rule_text)(int rule);        /* that rule's text, or NULL */
    void (*params_update)(void *params);              /* the derived coefficients of the values: after every change */
    int (*params_charged)(const void *params);        /* the struct entry the first broken rule is charged to, or -1 */
    const char *(*parameter_name)(int i);             /* of struct entry i */
    const char *(*state_name)(int i);
    const char *(*input_name)(int i);
    const char *(*output_name)(int i);                /* of entry i of y */
    void (*rhs)(const double *x, const double *u, const void *params, double *dxdt);
    void (*outputs)(const double *x, const double *u, const void *params, double *y);
    int (*step_init)(void *workspace, double h);      /* 0 or a negative ehspcs_rt status */
    int (*step)(void *workspace, const void *params, double *x, const double *u);
    const double *state_nominal;      /* [nx]: each state's nominal, as modelDescription.xml gives it */
    /* why a step of size h from x under u failed where the model can tell (a step law that sticks there), else NULL */
    const char *(*step_failure)(const void *params, const double *x, const double *u, double h);
    int nz;                           /* event indicators: the switching functions of f (modelDescription.xml) */
    void (*event_indicators)(const double *x, const double *u, const void *params, double *z);
    /* Model Exchange: f with the sign of each switching function j frozen to mode[j] (nz of them), smooth between events */
    void (*rhs_frozen)(const double *x, const double *u, const void *params, const double *mode, double *dxdt);
    /* the modes at an event from x under u: each switching function's sign, a step law's decided where its function
     * is at its switch (crossed since mode was set, or exactly 0; first: mode not set yet, only the latter); returns
     * why the run sticks there on a step law (mode then unchanged), else NULL */
    const char *(*modes)(const void *params, const double *x, const double *u, double *mode, int first);
    /* where a step of the workspace's h from x under u failed on a step law that sticks in it: *at the time into the
     * step at which the law's flow reaches 0; returns 1 + the law's index where nothing loads that flow there (x the
     * step's end, held at rest from *at), 0 where the load is within the law's bound (x at the stick), -1 where no
     * stick was located (x the step's start) */
    int (*step_stick)(void *workspace, const void *params, double *x, const double *u, double *at);
} ehspcs_rt_fmi_model;

/* The model of this FMU: defined once, by the generated <prefix>_fmu.c. */
extern const ehspcs_rt_fmi_model ehspcs_rt_fmi_the_model;

/* Sub-steps of at most max_step that make up a communication step of size step:
 * ceil(step / max_step) (a relative 1e-9 short of a whole number rounds down), at
 * least 1.  Returns -1 when step is not a positive finite number or needs more than
 * max_substeps sub-steps; never overflows. */
long ehspcs_rt_fmi_substeps(double step, double max_step, long max_substeps);

#ifdef __cplusplus
}
#endif

#endif /* ehspcs_rt_fmi_h_ */
