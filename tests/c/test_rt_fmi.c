/* The FMI glue on a model written here: dx/dt = -a x + u, stepped by explicit Euler
 * (the glue is under test, not the integrator). */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fmi2Functions.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_fmi.h"

typedef struct { double a, minus_a; } lag_params; /* minus_a: derived, written by lag_update only */
typedef struct { double h; } lag_workspace;

static void lag_update(void *p) { ((lag_params *)p)->minus_a = -((lag_params *)p)->a; }
static void lag_default(void *p) { ((lag_params *)p)->a = 2.0; lag_update(p); }
static int lag_rule(const void *p) { return ((const lag_params *)p)->a > 0.0 ? -1 : 0; }
static const char *lag_rule_text(int rule) { return rule == 0 ? "a must be positive; charged to a" : NULL; }
static const char *lag_name(int i) { return i == 0 ? "a" : NULL; }
static int lag_charged(const void *p) { return lag_rule(p) >= 0 ? 0 : -1; }
static const char *lag_state_name(int i) { return i == 0 ? "x" : NULL; }
static const char *lag_input_name(int i) { return i == 0 ? "u" : NULL; }
static const char *lag_output_name(int i) { return i == 0 ? "y" : NULL; }

static void lag_rhs(const double *x, const double *u, const void *p, double *dxdt)
{
    dxdt[0] = ((const lag_params *)p)->minus_a * x[0] + u[0];
}

static void lag_outputs(const double *x, const double *u, const void *p, double *y)
{
    (void)u;
    (void)p;
    y[0] = x[0];
}

static int lag_init(void *w, double h)
{
    ((lag_workspace *)w)->h = h;
    return ehspcs_rt_OK;
}

static int lag_step(void *w, const void *p, double *x, const double *u)
{
    double dxdt;
    lag_rhs(x, u, p, &dxdt);
    x[0] += ((lag_workspace *)w)->h * dxdt;
    return ehspcs_rt_is_finite(x[0]) ? ehspcs_rt_OK : ehspcs_rt_NOT_FINITE;
}

/* why a step failed, as a model with a step law that sticks tells it (the glue appends it to the status) */
static const char *lag_step_failure(const void *p, const double *x, const double *u, double h)
{
    (void)x;
    (void)u;
    (void)h;
    return ((const lag_params *)p)->a > 1e299 ? "the lag's own reason" : NULL;
}

/* the lag's one switching function: its state against its input (as a sign(x - u) law's would be) */
static void lag_event_indicators(const double *x, const double *u, const void *p, double *z)
{
    (void)p;
    z[0] = x[0] - u[0];
}

/* Model Exchange's right-hand side with the sign of the switching function frozen to mode[0]: the lag's own plus
 * 10 mode[0] (as a law 10 sign(x - u) would add), so which mode the glue hands it shows in the derivative */
static void lag_rhs_frozen(const double *x, const double *u, const void *p, const double *mode, double *dxdt)
{
    dxdt[0] = ((const lag_params *)p)->minus_a * x[0] + u[0] + 10.0 * mode[0];
}

/* the modes at an event: the switching function's sign; a = 1e299 or more "sticks" (mode unchanged) */
static const char *lag_modes(const void *p, const double *x, const double *u, double *mode, int first)
{
    double z;
    (void)first;
    if (((const lag_params *)p)->a >= 1e299) {
        return "the lag's own stick";
    }
    lag_event_indicators(x, u, p, &z);
    mode[0] = z > 0.0 ? 1.0 : z < 0.0 ? -1.0 : 0.0;
    return NULL;
}

/* where a failed step sticks: never located here (-1), so the glue says the failure with lag_step_failure's reason */
static int lag_step_stick(void *w, const void *p, double *x, const double *u, double *at)
{
    (void)w;
    (void)p;
    (void)x;
    (void)u;
    *at = 0.0;
    return -1;
}

static const int no_outputs[] = { -1 };
static const size_t offsets[] = { offsetof(lag_params, a) };
static const double nominals[] = { 2.5e-9 };
static const int parameter_index[] = { 0 };

const ehspcs_rt_fmi_model ehspcs_rt_fmi_the_model = {
    "{lag}", "lag", 1, 1, 1, 1, 0, no_outputs, 1, parameter_index, offsets, sizeof(lag_params), sizeof(lag_workspace),
    1e-4, 1000L, lag_default, lag_rule, lag_rule_text, lag_update, lag_charged, lag_name, lag_state_name, lag_input_name,
    lag_output_name, lag_rhs, lag_outputs, lag_init, lag_step, nominals, lag_step_failure, 1, lag_event_indicators,
    lag_rhs_frozen, lag_modes, lag_step_stick,
};

static char last_message[2000];
static fmi2Status last_status;
static int messages;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    (void)name;
    (void)category;
    last_status = status;
    ++messages;
    va_start(args, message);
    vsnprintf(last_message, sizeof last_message, message, args);
    va_end(args);
}

int main(void)
{
    const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };
    const fmi2ValueReference vr_x = 0, vr_u = 2, vr_a = 3;
    fmi2Component c;
    double value, x;
    int k;

    /* sub-step counts: whole multiples stay whole, nothing overflows, the limit holds */
    CHECK(ehspcs_rt_fmi_substeps(3e-4, 1e-4, 1000) == 3); /* 3e-4 / 1e-4 = 2.9999999999999996 */
    CHECK(ehspcs_rt_fmi_substeps(2.5e-4, 1e-4, 1000) == 3);
    CHECK(ehspcs_rt_fmi_substeps(1e-9, 1e-4, 1000) == 1);
    CHECK(ehspcs_rt_fmi_substeps(0.1, 1e-4, 1000) == 1000);
    CHECK(ehspcs_rt_fmi_substeps(0.1 + 1e-4, 1e-4, 1000) == -1);
    CHECK(ehspcs_rt_fmi_substeps(1e300, 1e-4, 2147483647L) == -1);
    CHECK(ehspcs_rt_fmi_substeps(nan(""), 1e-4, 1000) == -1);
    CHECK(ehspcs_rt_fmi_substeps(HUGE_VAL, 1e-4, 1000) == -1);
    CHECK(ehspcs_rt_fmi_substeps(-1e-3, 1e-4, 1000) == -1);
    CHECK(ehspcs_rt_fmi_substeps(0.0, 1e-4, 1000) == -1);

    CHECK(fmi2Instantiate("t", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);
    c = fmi2Instantiate("t", fmi2CoSimulation, "{lag}", "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    if (!c) {
        return check_report("fmi");
    }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 1.0) == fmi2OK);

    /* the nominals are the model's (were 1.0 for every state); a wrong count is refused */
    value = 0.0;
    CHECK(fmi2GetNominalsOfContinuousStates(c, &value, 1) == fmi2OK && value == 2.5e-9);
    CHECK(fmi2GetNominalsOfContinuousStates(c, &value, 2) == fmi2Error);

    /* the event indicators are the model's switching functions at the instance's state and input; a wrong
     * count is refused, naming both counts */
    value = 7.0;
    CHECK(fmi2GetEventIndicators(c, &value, 1) == fmi2OK && value == 0.0);
    CHECK(fmi2GetEventIndicators(c, &value, 0) == fmi2Error);
    CHECK(strstr(last_message, "the model has 1 event indicators, asked for 0") != NULL);

    /* before fmi2ExitInitializationMode parameter values are kept unchecked (any order of setting works) and
     * checked there: a = 0 then a = 3 passes, a = 0 left is refused there, naming it, and the defaults restored */
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    value = 0.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error);
    CHECK(strstr(last_message, "fmi2ExitInitializationMode") != NULL && strstr(last_message, "parameter a = 0 is not usable") != NULL);
    CHECK(strstr(last_message, "a must be positive") != NULL);
    CHECK(fmi2GetReal(c, &vr_a, 1, &value) == fmi2OK && value == 2.0);
    CHECK(fmi2Reset(c) == fmi2OK);
    value = 0.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
    value = 3.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    CHECK(fmi2GetReal(c, &vr_a, 1, &value) == fmi2OK && value == 3.0);
    value = 2.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);

    /* after it, an unusable parameter is refused, logged by name with its rule, and the old value kept; a call
     * is taken whole or not at all: the state set with the refused value is not taken either */
    value = 0.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2Error);
    CHECK(strstr(last_message, "parameter a = 0 is not usable: rule 0 fails: a must be positive") != NULL);
    CHECK(fmi2GetReal(c, &vr_a, 1, &value) == fmi2OK && value == 2.0);
    {
        const fmi2ValueReference both[] = { vr_x, vr_a };
        const double values[] = { 5.0, -1.0 };
        CHECK(fmi2SetReal(c, both, 2, values) == fmi2Error);
        CHECK(fmi2GetReal(c, &vr_x, 1, &value) == fmi2OK && value == 0.0);
        CHECK(fmi2GetReal(c, &vr_a, 1, &value) == fmi2OK && value == 2.0);
    }
    value = nan("");
    CHECK(fmi2SetReal(c, &vr_u, 1, &value) == fmi2Error);
    CHECK(strstr(last_message, "the value nan for u (value reference 2) is not finite") != NULL);
    /* a parameter that is not finite is logged by name too, and the old value kept */
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2Error);
    CHECK(strstr(last_message, "parameter a = nan is not usable") != NULL);
    CHECK(fmi2GetReal(c, &vr_a, 1, &value) == fmi2OK && value == 2.0);

    /* a communication step of 2.5e-4 is three Euler sub-steps of 2.5e-4/3 */
    value = 1.0;
    CHECK(fmi2SetReal(c, &vr_u, 1, &value) == fmi2OK);
    CHECK(fmi2DoStep(c, 0.0, 2.5e-4, fmi2True) == fmi2OK);
    x = 0.0;
    for (k = 0; k < 3; ++k) {
        x += 2.5e-4 / 3.0 * (-2.0 * x + 1.0);
    }
    CHECK(fmi2GetReal(c, &vr_x, 1, &value) == fmi2OK);
    CHECK_CLOSE(value, x, 1e-15);

    /* unusable communication steps: refused, logged, the state untouched */
    CHECK(fmi2DoStep(c, 2.5e-4, nan(""), fmi2True) == fmi2Error);
    CHECK(strstr(last_message, "refused") != NULL);
    CHECK(fmi2DoStep(c, 2.5e-4, -1e-4, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 2.5e-4, HUGE_VAL, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 2.5e-4, 1.0, fmi2True) == fmi2Error); /* 10^4 sub-steps, more than the 1000 allowed */
    CHECK(fmi2DoStep(c, nan(""), 1e-4, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 0.0, 1e-4, fmi2True) == fmi2Error); /* not the instance's time, 2.5e-4 */
    CHECK(strstr(last_message, "the communication point 0 is not the instance's time 0.00025") != NULL);
    CHECK(fmi2GetReal(c, &vr_x, 1, &value) == fmi2OK);
    CHECK_CLOSE(value, x, 1e-15);

    /* a parameter that differs from the built value (a = 2) is warned of, once, with logging on (a = 3 was
     * set with it off: nothing said); its category can be switched off */
    messages = 0;
    value = 3.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 0);
    CHECK(fmi2SetDebugLogging(c, fmi2True, 0, NULL) == fmi2OK);
    value = 4.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 1 && last_status == fmi2Warning);
    CHECK(strstr(last_message, "fmi2SetReal: parameter a = 4 (built with 2) differs") != NULL);
    CHECK(strstr(last_message, "ehspcs-gen fmu MODEL --set a=4 checks them") != NULL);
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 1); /* the same values: said once */
    /* each value in the fewest digits that read back as it: 1.4, not %.17g's 1.3999999999999999; 0.1 + 0.2 needs 17 */
    value = 1.4;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 2);
    CHECK(strstr(last_message, "parameter a = 1.4 (built with 2) differs") != NULL);
    CHECK(strstr(last_message, "ehspcs-gen fmu MODEL --set a=1.4 checks them") != NULL);
    value = 0.1 + 0.2;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 3);
    CHECK(strstr(last_message, "--set a=0.30000000000000004 checks them") != NULL);
    value = 4.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 4);
    {
        const fmi2String warnings_off[] = { "logStatusError" };
        const fmi2String unknown[] = { "logEverything" };
        CHECK(fmi2SetDebugLogging(c, fmi2True, 1, warnings_off) == fmi2OK);
        value = 5.0;
        CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK && messages == 4);
        CHECK(fmi2SetDebugLogging(c, fmi2True, 1, unknown) == fmi2Error && last_status == fmi2Error);
    }
    value = 2.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);

    /* Model Exchange: a derivative that is not finite is an error, named */
    value = 1e300;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
    {
        const double huge = 1e300;
        double derivative;
        CHECK(fmi2SetContinuousStates(c, &huge, 1) == fmi2OK);
        CHECK(fmi2GetDerivatives(c, &derivative, 1) == fmi2Error);
        CHECK(strstr(last_message, "fmi2GetDerivatives: the derivative der(x) = -inf is not finite") != NULL);
        CHECK(fmi2SetContinuousStates(c, &x, 1) == fmi2OK);
    }
    value = 2.0;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);

    /* a step whose result is not finite says so: -a x with a = 1e300, x = 1e300 overflows */
    value = 1e300;
    CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
    CHECK(fmi2SetReal(c, &vr_x, 1, &value) == fmi2OK);
    CHECK(fmi2DoStep(c, 2.5e-4, 1e-4, fmi2True) == fmi2Error);
    CHECK(strstr(last_message, "not finite") != NULL);
    CHECK(strstr(last_message, "not finite: the run sticks on a step law: the lag's own reason") != NULL);
    fmi2FreeInstance(c);

    /* Model Exchange keeps the mode the last event set between events (FMI 2.0: a discontinuity only at an event):
     * from x = 1, u = 0 the initial event iteration sets mode +1 (dx/dt = -2 + 10); past the switch (x = -1) the
     * derivative keeps it (2 + 10) and fmi2CompletedIntegratorStep asks for an event, whose fmi2NewDiscreteStates
     * sets -1 (2 - 10); a stick there is an error naming the reason.  Co-Simulation's f is the model's own. */
    c = fmi2Instantiate("me", fmi2ModelExchange, "{lag}", "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    if (c) {
        fmi2EventInfo info;
        fmi2Boolean enter = fmi2True, terminate = fmi2True;
        double derivative, state = 1.0;
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 1.0) == fmi2OK);
        CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
        CHECK(fmi2SetContinuousStates(c, &state, 1) == fmi2OK);
        CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
        CHECK(fmi2NewDiscreteStates(c, &info) == fmi2OK && info.newDiscreteStatesNeeded == fmi2False);
        CHECK(fmi2EnterContinuousTimeMode(c) == fmi2OK);
        CHECK(fmi2GetDerivatives(c, &derivative, 1) == fmi2OK && derivative == 8.0);
        CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &terminate) == fmi2OK && enter == fmi2False && terminate == fmi2False);
        state = -1.0;
        CHECK(fmi2SetContinuousStates(c, &state, 1) == fmi2OK);
        CHECK(fmi2GetDerivatives(c, &derivative, 1) == fmi2OK && derivative == 12.0);
        CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &terminate) == fmi2OK && enter == fmi2True);
        CHECK(fmi2EnterEventMode(c) == fmi2OK);
        CHECK(fmi2NewDiscreteStates(c, &info) == fmi2OK);
        CHECK(fmi2EnterContinuousTimeMode(c) == fmi2OK);
        CHECK(fmi2GetDerivatives(c, &derivative, 1) == fmi2OK && derivative == -8.0);
        CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &terminate) == fmi2OK && enter == fmi2False);
        value = 1e299;
        CHECK(fmi2SetReal(c, &vr_a, 1, &value) == fmi2OK);
        CHECK(fmi2EnterEventMode(c) == fmi2OK);
        CHECK(fmi2NewDiscreteStates(c, &info) == fmi2Error);
        CHECK(strstr(last_message, "fmi2NewDiscreteStates: the run sticks on a step law at t = 0: the lag's own stick") != NULL);
        fmi2FreeInstance(c);
    }
    c = fmi2Instantiate("cs", fmi2CoSimulation, "{lag}", "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    if (c) {
        double derivative, state = 1.0;
        const fmi2ValueReference vr_dx = 1;
        CHECK(fmi2SetContinuousStates(c, &state, 1) == fmi2OK);
        CHECK(fmi2GetReal(c, &vr_dx, 1, &derivative) == fmi2OK && derivative == -2.0);
        fmi2FreeInstance(c);
    }
    return check_report("fmi");
}
