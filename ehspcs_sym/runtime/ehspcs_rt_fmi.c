/* Every fmi2 function of Model Exchange and Co-Simulation, for the model of
 * ehspcs_rt_fmi_the_model (see ehspcs_rt_fmi.h).  Compiled against the FMI 2.0
 * headers of the standard (fmi2Functions.h), taken from an installed copy.
 * Co-Simulation advances in sub-steps of at most max_step, each the model's
 * step (<prefix>_fmu.c: one error-controlled sample, <prefix>_advance).
 * Values that are not finite are refused where they enter (fmi2SetReal,
 * fmi2SetContinuousStates) and steps that fail say why.
 * Parameter values are checked as a set (FMI 2.0 lets an importer set them in
 * any order): until fmi2ExitInitializationMode they are only kept, and checked
 * there; after it, every fmi2SetReal call is applied whole, then checked, and
 * on a refusal none of its values is taken.  A refusal names the values set
 * and the rule of params_rule that failed.
 * An FMU state (fmi2GetFMUstate) keeps the parameter values with their status: the accepted ones, and
 * those set during initialisation and not yet checked.  fmi2SetFMUstate before
 * fmi2ExitInitializationMode restores them as they were (unchecked values are checked at the exit);
 * after it, the restored set is checked first, and on a refusal the current state is kept whole.
 * The build's checks (a hardly damped mode faster than the Co-Simulation's sub-steps, a smooth step narrower
 * than a run resolves) were done by ehspcs-gen fmu for the values it built the FMU with (the start values):
 * they need the model's eigenvalues and laws, which the FMU cannot compute.  So whenever the accepted
 * parameter values come to differ from those (at fmi2ExitInitializationMode, or at a later change), one
 * fmi2Warning (category logStatusWarning) names the changed parameters and the command that checks them.
 * Logging (FMI 2.0, 2.1.5): errors are always passed to the logger; warnings and other messages only with
 * logging on (fmi2Instantiate's loggingOn, fmi2SetDebugLogging) and their category enabled (no category
 * given: all of them). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_fmi.h"

typedef struct {
    const ehspcs_rt_fmi_model *model;
    fmi2CallbackFunctions functions;
    int logging;          /* debug logging on (fmi2Instantiate, fmi2SetDebugLogging) */
    int log_warnings;     /* category logStatusWarning enabled */
    int log_all;          /* category logAll enabled */
    double time;
    double workspace_h;   /* step size the workspace is prepared for, or -1 */
    void *params;
    void *accepted;       /* the last parameter values params_rule accepted (the defaults at first) */
    unsigned char *pending; /* [np]: set since accepted, not yet checked (before fmi2ExitInitializationMode) */
    int deferred;         /* 1 until fmi2ExitInitializationMode: parameter values are checked there */
    void *built;          /* the values the FMU was built with, for which ehspcs-gen fmu did its checks */
    void *warned;         /* the accepted values last warned about as differing from built */
    int warned_valid;     /* 1 once warned holds such values */
    double *x, *u, *dxdt, *y;
    void *workspace;
    int state_event;      /* 1 between fmi2EnterEventMode and fmi2EnterContinuousTimeMode (an event of the run, not
                           * the initial event iteration after fmi2ExitInitializationMode) */
    int exchange;         /* 1 for Model Exchange: f's signs of the switching functions frozen to mode between events */
    double *mode;         /* [nz]: the sign of each switching function, as the last event set it */
    double *z;            /* [nz]: the switching functions at the state (fmi2CompletedIntegratorStep) */
    int modes_set;        /* 0 until the first fmi2NewDiscreteStates (or fmi2ExitInitializationMode) sets mode */
} ehspcs_rt_fmi_instance;

typedef struct {
    void *params;
    void *accepted;         /* the instance's accepted values when the state was taken */
    unsigned char *pending; /* [np]: the values of params not checked yet (set during initialisation) */
    double *x, *u;
    double *mode;           /* [nz] */
    int modes_set;
    double time;
} ehspcs_rt_fmi_snapshot;

#define ehspcs_rt_MODEL (&ehspcs_rt_fmi_the_model)

long ehspcs_rt_fmi_substeps(double step, double max_step, long max_substeps)
{
    double count;
    if (!ehspcs_rt_is_finite(step) || !(step > 0.0) || !ehspcs_rt_is_finite(max_step) || !(max_step > 0.0)) {
        return -1;
    }
    count = ceil(step / max_step - 1e-9);
    if (count < 1.0) {
        count = 1.0;
    }
    if (!(count <= (double)max_substeps)) {
        return -1; /* compared as doubles, before any conversion, so nothing overflows */
    }
    return (long)count;
}

static void ehspcs_rt_fmi_log(ehspcs_rt_fmi_instance *m, fmi2Status status, const char *message)
{
    const int error = status == fmi2Error || status == fmi2Fatal;
    const int wanted = error || (m->logging && (status == fmi2Warning ? m->log_warnings || m->log_all : m->log_all));
    if (m->functions.logger && wanted) {
        m->functions.logger(m->functions.componentEnvironment, m->model->identifier, status,
                            error ? "logStatusError" : status == fmi2Warning ? "logStatusWarning" : "logAll", "%s", message);
    }
}

static size_t ehspcs_rt_fmi_count(int n)
{
    return n > 0 ? (size_t)n : 1;
}

static void ehspcs_rt_fmi_free(const fmi2CallbackFunctions *f, void *block)
{
    if (block) {
        f->freeMemory(block);
    }
}

static double *ehspcs_rt_fmi_parameter(void *params, size_t offset)
{
    return (double *)((char *)params + offset);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

/* The categories of modelDescription.xml's LogCategories: no category given enables them all (FMI 2.0,
 * fmi2SetDebugLogging); a name it does not list is refused and the categories are left as they were. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    int warnings = nCategories == 0, all = nCategories == 0;
    size_t i;
    for (i = 0; i < nCategories; ++i) {
        const char *name = categories ? categories[i] : NULL;
        if (name && strcmp(name, "logStatusWarning") == 0) {
            warnings = 1;
        } else if (name && strcmp(name, "logAll") == 0) {
            all = 1;
        } else if (!name || strcmp(name, "logStatusError") != 0) {
            char message[240];
            snprintf(message, sizeof message, "fmi2SetDebugLogging: unknown log category %.60s (the categories are "
                     "logStatusWarning, logStatusError and logAll)", name ? name : "(null)");
            ehspcs_rt_fmi_log(m, fmi2Error, message);
            return fmi2Error;
        }
    }
    m->logging = loggingOn;
    m->log_warnings = warnings;
    m->log_all = all;
    return fmi2OK;
}

static void ehspcs_rt_fmi_start(ehspcs_rt_fmi_instance *m)
{
    const ehspcs_rt_fmi_model *model = m->model;
    model->params_default(m->params);
    memcpy(m->accepted, m->params, model->params_size);
    memset(m->pending, 0, ehspcs_rt_fmi_count(model->np));
    m->deferred = 1;
    memcpy(m->built, m->params, model->params_size);
    m->warned_valid = 0;
    memset(m->x, 0, ehspcs_rt_fmi_count(model->nx) * sizeof(double));
    memset(m->u, 0, ehspcs_rt_fmi_count(model->nu) * sizeof(double));
    m->time = 0.0;
    m->workspace_h = -1.0;
    m->state_event = 0;
    memset(m->mode, 0, ehspcs_rt_fmi_count(model->nz) * sizeof(double));
    m->modes_set = 0;
}

/* fmi2FreeInstance's work, called directly: a call to an exported fmi2 function from inside the
 * library could bind to another FMU's in the process. */
static void ehspcs_rt_fmi_release(fmi2Component c)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (m) {
        const fmi2CallbackFunctions f = m->functions;
        ehspcs_rt_fmi_free(&f, m->params);
        ehspcs_rt_fmi_free(&f, m->accepted);
        ehspcs_rt_fmi_free(&f, m->pending);
        ehspcs_rt_fmi_free(&f, m->built);
        ehspcs_rt_fmi_free(&f, m->warned);
        ehspcs_rt_fmi_free(&f, m->x);
        ehspcs_rt_fmi_free(&f, m->u);
        ehspcs_rt_fmi_free(&f, m->dxdt);
        ehspcs_rt_fmi_free(&f, m->y);
        ehspcs_rt_fmi_free(&f, m->workspace);
        ehspcs_rt_fmi_free(&f, m->mode);
        ehspcs_rt_fmi_free(&f, m->z);
        f.freeMemory(m);
    }
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const ehspcs_rt_fmi_model *model = ehspcs_rt_MODEL;
    ehspcs_rt_fmi_instance *m;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) {
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, model->guid) != 0) {
        if (functions->logger) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", "GUID mismatch");
        }
        return NULL;
    }
    m = (ehspcs_rt_fmi_instance *)functions->allocateMemory(1, sizeof(ehspcs_rt_fmi_instance));
    if (!m) {
        return NULL;
    }
    m->model = model;
    m->functions = *functions;
    m->logging = loggingOn;
    m->log_warnings = 1;
    m->log_all = 1;
    m->params = functions->allocateMemory(1, model->params_size);
    m->accepted = functions->allocateMemory(1, model->params_size);
    m->pending = (unsigned char *)functions->allocateMemory(ehspcs_rt_fmi_count(model->np), 1);
    m->built = functions->allocateMemory(1, model->params_size);
    m->warned = functions->allocateMemory(1, model->params_size);
    m->x = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nx), sizeof(double));
    m->u = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nu), sizeof(double));
    m->dxdt = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nx), sizeof(double));
    m->y = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->ny), sizeof(double));
    m->workspace = functions->allocateMemory(1, model->workspace_size);
    m->mode = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nz), sizeof(double));
    m->z = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nz), sizeof(double));
    m->exchange = fmuType == fmi2ModelExchange;
    if (!m->params || !m->accepted || !m->pending || !m->built || !m->warned || !m->x || !m->u || !m->dxdt || !m->y || !m->workspace
        || !m->mode || !m->z) {
        ehspcs_rt_fmi_release(m);
        return NULL;
    }
    ehspcs_rt_fmi_start(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { ehspcs_rt_fmi_release(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!ehspcs_rt_is_finite(startTime)) {
        ehspcs_rt_fmi_log(m, fmi2Error, "fmi2SetupExperiment: the start time is not finite");
        return fmi2Error;
    }
    m->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

/* "Fc = -2, vs = 1e-50" for the struct entries marked in set (at most the room of text), and how many there are;
 * with built, each followed by " (built with 0.01)". */
/* value in the fewest significant digits (15, 16 or 17) that read back as it: 1.4 set as 1.4 prints "1.4", not
 * %.17g's "1.3999999999999999" (as Python's repr); out holds 32 characters. */
static void ehspcs_rt_fmi_shortest(double value, char *out)
{
    int digits;
    for (digits = 15; digits <= 17; ++digits) {
        snprintf(out, 32, "%.*g", digits, value);
        if (strtod(out, NULL) == value) {
            return;
        }
    }
}

static size_t ehspcs_rt_fmi_list(const ehspcs_rt_fmi_instance *m, const unsigned char *set, const void *built, char *text,
                                 size_t room)
{
    const ehspcs_rt_fmi_model *model = m->model;
    size_t count = 0, used = 0;
    int i;
    text[0] = '\0';
    for (i = 0; i < model->np; ++i) {
        if (set[i]) {
            const char *name = model->parameter_name(i);
            const double value = *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[i]);
            if (used + 130 < room) {
                char number[32];
                ehspcs_rt_fmi_shortest(value, number);
                used += (size_t)snprintf(text + used, room - used, "%s%.64s = %s", count ? ", " : "", name ? name : "?", number);
                if (built) {
                    ehspcs_rt_fmi_shortest(*ehspcs_rt_fmi_parameter((void *)built, model->parameter_offset[i]), number);
                    used += (size_t)snprintf(text + used, room - used, " (built with %s)", number);
                }
            } else if (used + 5 < room && text[used - 1] != '.') {
                used += (size_t)snprintf(text + used, room - used, ", ...");
            }
            ++count;
        }
    }
    return count;
}

/* One fmi2Warning when the accepted values differ from those the FMU was built with (and from the values last
 * warned about): ehspcs-gen fmu's checks of the Co-Simulation were done for the built values only. */
static void ehspcs_rt_fmi_warn_changed(ehspcs_rt_fmi_instance *m, const char *function)
{
    const ehspcs_rt_fmi_model *model = m->model;
    unsigned char changed[512];
    char values[700], command[400], message[1800];
    int i, n = 0, renewed = !m->warned_valid;
    size_t used = 0;
    memset(changed, 0, sizeof changed);
    for (i = 0; i < model->n_parameters; ++i) {
        const int k = model->parameter_index[i];
        const double value = *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[k]);
        if (value != *ehspcs_rt_fmi_parameter(m->built, model->parameter_offset[k])) {
            if (k < (int)sizeof changed) {
                changed[k] = 1;
            }
            ++n;
        }
        renewed = renewed || value != *ehspcs_rt_fmi_parameter(m->warned, model->parameter_offset[k]);
    }
    if (n == 0 || !renewed) {
        return;
    }
    memcpy(m->warned, m->params, model->params_size);
    m->warned_valid = 1;
    ehspcs_rt_fmi_list(m, changed, m->built, values, sizeof values);
    command[0] = '\0';
    for (i = 0; i < model->np && used + 100 < sizeof command; ++i) {
        if (i < (int)sizeof changed && changed[i]) {
            char number[32];
            ehspcs_rt_fmi_shortest(*ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[i]), number);
            used += (size_t)snprintf(command + used, sizeof command - used, " --set %.64s=%s", model->parameter_name(i), number);
        }
    }
    snprintf(message, sizeof message, "%.60s: parameter%s %s differ%s from the value%s this FMU was built with: the checks "
             "ehspcs-gen fmu made when it built it (a hardly damped mode far faster than the Co-Simulation's sub-steps, "
             "which their Radau steps damp out unseen, and a smooth step narrower than a run resolves) were done for "
             "the built values only, not for these; ehspcs-gen fmu MODEL%s checks them for the new ones",
             function, n > 1 ? "s" : "", values, n > 1 ? "" : "s", n > 1 ? "s" : "", command);
    ehspcs_rt_fmi_log(m, fmi2Warning, message);
}

/* Check the parameter struct with the values marked in set; on a refusal log it (for function, ending with note),
 * restore the accepted values and return fmi2Error; else accept them (update the derived coefficients) and, after
 * initialisation, warn if they differ from the built values (ehspcs_rt_fmi_warn_changed). */
static fmi2Status ehspcs_rt_fmi_check(ehspcs_rt_fmi_instance *m, const unsigned char *set, const char *function,
                                      const char *note)
{
    const ehspcs_rt_fmi_model *model = m->model;
    const int rule = model->params_rule(m->params);
    if (rule >= 0) {
        char values[600], message[1400];
        const char *text = model->params_rule_text(rule);
        const size_t count = ehspcs_rt_fmi_list(m, set, NULL, values, sizeof values);
        if (count == 0) { /* none was set: the values the FMU was built with, by the parameter the rule is charged to */
            const int charged = model->params_charged(m->params);
            const char *name = charged >= 0 ? model->parameter_name(charged) : NULL;
            if (name) {
                char number[32];
                ehspcs_rt_fmi_shortest(*ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[charged]), number);
                snprintf(values, sizeof values, "%.64s = %s", name, number);
            }
            snprintf(message, sizeof message, "%.60s: the start value%s%s%s is not usable: rule %d fails: %.400s",
                     function, name ? " of parameter " : "s", name ? values : "", name ? "" : " together", rule,
                     text ? text : "see the model's header");
        } else {
            snprintf(message, sizeof message, "%.60s: parameter%s %s %s not usable%s: rule %d fails: %.400s (%.200s)",
                     function, count > 1 ? "s" : "", values, count > 1 ? "are" : "is",
                     count > 1 ? " together" : "", rule, text ? text : "see the model's header",
                     note ? note : "none of these values was taken");
        }
        memcpy(m->params, m->accepted, model->params_size);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    model->params_update(m->params); /* no call may see the derived coefficients of the old values */
    memcpy(m->accepted, m->params, model->params_size);
    m->workspace_h = -1.0; /* the Newton matrix depends on the parameters */
    if (!m->deferred) {
        ehspcs_rt_fmi_warn_changed(m, function);
    }
    return fmi2OK;
}

/* dx/dt at the instance's state into m->dxdt: in Model Exchange with the signs of the switching functions frozen
 * to the modes the last event set (smooth between events, FMI 2.0 section 3.1), else f itself. */
static void ehspcs_rt_fmi_rates(ehspcs_rt_fmi_instance *m)
{
    const ehspcs_rt_fmi_model *model = m->model;
    if (m->exchange && model->nz > 0) {
        if (!m->modes_set) { /* before the initial event iteration: the modes of the start, decided there */
            (void)model->modes(m->params, m->x, m->u, m->mode, 1);
        }
        model->rhs_frozen(m->x, m->u, m->params, m->mode, m->dxdt);
    } else {
        model->rhs(m->x, m->u, m->params, m->dxdt);
    }
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    fmi2Status status = fmi2OK;
    if (m->deferred) {
        m->deferred = 0;
        status = ehspcs_rt_fmi_check(m, m->pending, "fmi2ExitInitializationMode", NULL);
        if (status != fmi2OK) {
            m->model->params_update(m->params); /* the accepted values' coefficients */
        }
        memset(m->pending, 0, ehspcs_rt_fmi_count(m->model->np));
    }
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    ehspcs_rt_fmi_start((ehspcs_rt_fmi_instance *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const ehspcs_rt_fmi_model *model = m->model;
    const size_t nx = (size_t)model->nx, nu = (size_t)model->nu, no = (size_t)model->n_outputs;
    size_t i;
    ehspcs_rt_fmi_rates(m);
    model->outputs(m->x, m->u, m->params, m->y);
    for (i = 0; i < nvr; ++i) {
        const size_t r = vr[i];
        if (r < nx) {
            value[i] = m->x[r];
        } else if (r < 2 * nx) {
            value[i] = m->dxdt[r - nx];
        } else if (r < 2 * nx + nu) {
            value[i] = m->u[r - 2 * nx];
        } else if (r < 2 * nx + nu + no) {
            value[i] = m->y[model->output_index[r - 2 * nx - nu]];
        } else if (r < 2 * nx + nu + no + (size_t)model->n_parameters) {
            value[i] = *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[model->parameter_index[r - 2 * nx - nu - no]]);
        } else {
            ehspcs_rt_fmi_log(m, fmi2Error, "fmi2GetReal: unknown value reference");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* The name of the variable of value reference r ("der(x)" written into room), or NULL for no variable. */
static const char *ehspcs_rt_fmi_variable_name(const ehspcs_rt_fmi_model *model, size_t r, char *room, size_t size)
{
    const size_t nx = (size_t)model->nx, nu = (size_t)model->nu, no = (size_t)model->n_outputs;
    const char *name = NULL;
    if (r < nx) {
        name = model->state_name((int)r);
    } else if (r < 2 * nx) {
        name = model->state_name((int)(r - nx));
        if (name) {
            snprintf(room, size, "der(%.64s)", name);
            name = room;
        }
    } else if (r < 2 * nx + nu) {
        name = model->input_name((int)(r - 2 * nx));
    } else if (r < 2 * nx + nu + no) {
        name = model->output_name(model->output_index[r - 2 * nx - nu]);
    } else if (r < 2 * nx + nu + no + (size_t)model->n_parameters) {
        name = model->parameter_name(model->parameter_index[r - 2 * nx - nu - no]);
    }
    return name;
}

/* A value that is not finite, logged with what it was for: a parameter by name (as an unusable one), else the
 * variable by name and value reference. */
static void ehspcs_rt_fmi_refuse_not_finite(ehspcs_rt_fmi_instance *m, size_t r, double value)
{
    const ehspcs_rt_fmi_model *model = m->model;
    const size_t first_parameter = 2 * (size_t)model->nx + (size_t)model->nu + (size_t)model->n_outputs;
    char room[80], message[240];
    const char *name = ehspcs_rt_fmi_variable_name(model, r, room, sizeof room);
    if (name && r >= first_parameter) {
        snprintf(message, sizeof message, "fmi2SetReal: parameter %.64s = %g is not usable: it is not finite", name, value);
    } else if (name) {
        snprintf(message, sizeof message, "fmi2SetReal: the value %g for %.70s (value reference %lu) is not finite",
                 value, name, (unsigned long)r);
    } else {
        snprintf(message, sizeof message, "fmi2SetReal: the value for value reference %lu is not finite", (unsigned long)r);
    }
    ehspcs_rt_fmi_log(m, fmi2Error, message);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const ehspcs_rt_fmi_model *model = m->model;
    const size_t nx = (size_t)model->nx, nu = (size_t)model->nu, no = (size_t)model->n_outputs;
    const size_t first_parameter = 2 * nx + nu + no, np = (size_t)model->n_parameters;
    int parameters = 0;
    size_t i;
    for (i = 0; i < nvr; ++i) { /* every value usable on its own, or none is taken */
        const size_t r = vr[i];
        if (!ehspcs_rt_is_finite(value[i])) {
            ehspcs_rt_fmi_refuse_not_finite(m, r, value[i]);
            return fmi2Error;
        }
        if (!(r < nx || (r >= 2 * nx && r < 2 * nx + nu) || (r >= first_parameter && r < first_parameter + np))) {
            ehspcs_rt_fmi_log(m, fmi2Error, "fmi2SetReal: value reference is not settable");
            return fmi2Error;
        }
        parameters |= r >= first_parameter;
    }
    if (parameters) { /* all the call's parameter values into the struct, then checked together */
        for (i = 0; i < nvr; ++i) {
            if (vr[i] >= first_parameter) {
                const int index = model->parameter_index[vr[i] - first_parameter];
                *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[index]) = value[i];
                m->pending[index] = 1; /* after fmi2ExitInitializationMode: this call's only */
            }
        }
        if (m->deferred) {
            model->params_update(m->params); /* checked at fmi2ExitInitializationMode */
            m->workspace_h = -1.0;
        } else {
            const fmi2Status status = ehspcs_rt_fmi_check(m, m->pending, "fmi2SetReal", NULL);
            memset(m->pending, 0, ehspcs_rt_fmi_count(model->np));
            if (status != fmi2OK) {
                return status;
            }
        }
    }
    for (i = 0; i < nvr; ++i) {
        const size_t r = vr[i];
        if (r < nx) {
            m->x[r] = value[i];
        } else if (r < first_parameter) {
            m->u[r - 2 * nx] = value[i];
        }
    }
    return fmi2OK;
}

static fmi2Status ehspcs_rt_fmi_none(fmi2Component c, size_t nvr, const char *message)
{
    if (nvr == 0) {
        return fmi2OK;
    }
    ehspcs_rt_fmi_log((ehspcs_rt_fmi_instance *)c, fmi2Error, message);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no Integer variables"); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no Boolean variables"); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no String variables"); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no Integer variables"); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no Boolean variables"); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ (void)vr; (void)value; return ehspcs_rt_fmi_none(c, nvr, "no String variables"); }

static void ehspcs_rt_fmi_free_snapshot(const fmi2CallbackFunctions *f, ehspcs_rt_fmi_snapshot *s)
{
    ehspcs_rt_fmi_free(f, s->params);
    ehspcs_rt_fmi_free(f, s->accepted);
    ehspcs_rt_fmi_free(f, s->pending);
    ehspcs_rt_fmi_free(f, s->x);
    ehspcs_rt_fmi_free(f, s->u);
    ehspcs_rt_fmi_free(f, s->mode);
    f->freeMemory(s);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const ehspcs_rt_fmi_model *model = m->model;
    const size_t nx = ehspcs_rt_fmi_count(model->nx), nu = ehspcs_rt_fmi_count(model->nu);
    ehspcs_rt_fmi_snapshot *s = (ehspcs_rt_fmi_snapshot *)*state;
    if (!s) {
        s = (ehspcs_rt_fmi_snapshot *)m->functions.allocateMemory(1, sizeof(ehspcs_rt_fmi_snapshot));
        if (!s) {
            return fmi2Error;
        }
        s->params = m->functions.allocateMemory(1, model->params_size);
        s->accepted = m->functions.allocateMemory(1, model->params_size);
        s->pending = (unsigned char *)m->functions.allocateMemory(ehspcs_rt_fmi_count(model->np), 1);
        s->x = (double *)m->functions.allocateMemory(nx, sizeof(double));
        s->u = (double *)m->functions.allocateMemory(nu, sizeof(double));
        s->mode = (double *)m->functions.allocateMemory(ehspcs_rt_fmi_count(model->nz), sizeof(double));
        if (!s->params || !s->accepted || !s->pending || !s->x || !s->u || !s->mode) {
            ehspcs_rt_fmi_free_snapshot(&m->functions, s);
            return fmi2Error;
        }
    }
    memcpy(s->params, m->params, model->params_size);
    memcpy(s->accepted, m->accepted, model->params_size);
    memcpy(s->pending, m->pending, ehspcs_rt_fmi_count(model->np));
    memcpy(s->x, m->x, nx * sizeof(double));
    memcpy(s->u, m->u, nu * sizeof(double));
    memcpy(s->mode, m->mode, ehspcs_rt_fmi_count(model->nz) * sizeof(double));
    s->modes_set = m->modes_set;
    s->time = m->time;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const ehspcs_rt_fmi_model *model = m->model;
    const ehspcs_rt_fmi_snapshot *s = (const ehspcs_rt_fmi_snapshot *)state;
    if (!s) {
        return fmi2Error;
    }
    memcpy(m->params, s->params, model->params_size);
    if (m->deferred) { /* as the state was: its unchecked values stay unchecked until fmi2ExitInitializationMode */
        memcpy(m->accepted, s->accepted, model->params_size);
        memcpy(m->pending, s->pending, ehspcs_rt_fmi_count(model->np));
        model->params_update(m->params);
    } else if (ehspcs_rt_fmi_check(m, s->pending, "fmi2SetFMUstate",
                                     "the state is not restored: it holds values set during initialisation, never checked")
               != fmi2OK) {
        return fmi2Error; /* the current parameters restored by the check; nothing else was touched */
    }
    memcpy(m->x, s->x, ehspcs_rt_fmi_count(model->nx) * sizeof(double));
    memcpy(m->u, s->u, ehspcs_rt_fmi_count(model->nu) * sizeof(double));
    memcpy(m->mode, s->mode, ehspcs_rt_fmi_count(model->nz) * sizeof(double));
    m->modes_set = s->modes_set;
    m->time = s->time;
    m->workspace_h = -1.0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (state && *state) {
        ehspcs_rt_fmi_free_snapshot(&m->functions, (ehspcs_rt_fmi_snapshot *)*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{ (void)state; (void)size; return ehspcs_rt_fmi_none(c, 1, "state serialization is not supported"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{ (void)state; (void)bytes; (void)size; return ehspcs_rt_fmi_none(c, 1, "state serialization is not supported"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{ (void)bytes; (void)size; (void)state; return ehspcs_rt_fmi_none(c, 1, "state serialization is not supported"); }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return ehspcs_rt_fmi_none(c, 1, "directional derivatives are not provided");
}

/* ---- Model Exchange ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    ((ehspcs_rt_fmi_instance *)c)->state_event = 1;
    return fmi2OK;
}

/* At every event (the initial event iteration too) the modes of the switching functions are set from the state
 * (model->modes).  Where a step law's function is at its switch (its indicator crossed since the last event, or is
 * exactly 0) and the rest of the model holds it at 0 from both sides, the law sticks there: the equations have no
 * solution beyond it (the law's force would chatter between its two values), so the run ends with the reason, as
 * fmi2DoStep's and ehspcs-gen simulate's do.  Any other event (an input's change, another indicator's crossing)
 * leaves a step law that is sliding alone.  Between events the right-hand side keeps the modes
 * (ehspcs_rt_fmi_rates), so the importer's integrator passes a switch smoothly and locates the crossing. */
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const char *why = m->model->nz > 0 ? m->model->modes(m->params, m->x, m->u, m->mode, !m->modes_set) : NULL;
    m->modes_set = 1;
    if (why != NULL) {
        char message[2048];
        snprintf(message, sizeof message, "fmi2NewDiscreteStates: the run sticks on a step law at t = %.17g: %s", m->time, why);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    ((ehspcs_rt_fmi_instance *)c)->state_event = 0;
    return fmi2OK;
}

/* An event is asked for where a switching function's sign is no longer its mode: an importer that stepped over the
 * crossing without locating it (no root finding) still lets the event set the modes (fmi2NewDiscreteStates). */
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    int j;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    if (m->exchange && m->modes_set && m->model->nz > 0) {
        m->model->event_indicators(m->x, m->u, m->params, m->z);
        for (j = 0; j < m->model->nz; ++j) {
            const double side = m->z[j] > 0.0 ? 1.0 : m->z[j] < 0.0 ? -1.0 : 0.0;
            if (side != m->mode[j]) {
                *enterEventMode = fmi2True;
            }
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    ((ehspcs_rt_fmi_instance *)c)->time = time;
    return fmi2OK;
}

static int ehspcs_rt_fmi_states_match(ehspcs_rt_fmi_instance *m, size_t nx, const char *function)
{
    if (nx != (size_t)m->model->nx) {
        char message[120];
        snprintf(message, sizeof message, "%.40s: wrong number of states", function);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (!ehspcs_rt_fmi_states_match(m, nx, "fmi2SetContinuousStates")) {
        return fmi2Error;
    }
    if (ehspcs_rt_first_non_finite(x, m->model->nx) >= 0) {
        ehspcs_rt_fmi_log(m, fmi2Error, "fmi2SetContinuousStates: a state is not finite");
        return fmi2Error;
    }
    memcpy(m->x, x, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (!ehspcs_rt_fmi_states_match(m, nx, "fmi2GetContinuousStates")) {
        return fmi2Error;
    }
    memcpy(x, m->x, nx * sizeof(double));
    return fmi2OK;
}

/* fmi2OK, or fmi2Error with a log line naming the first derivative (of dxdt) that is not finite: the state is
 * then beyond what the model's numbers hold, as Co-Simulation's step refuses it ("the result is not finite"). */
static fmi2Status ehspcs_rt_fmi_derivatives_finite(ehspcs_rt_fmi_instance *m, const char *function)
{
    const int k = ehspcs_rt_first_non_finite(m->dxdt, m->model->nx);
    if (k >= 0) {
        char message[300];
        const char *name = m->model->state_name(k);
        snprintf(message, sizeof message, "%s: the derivative der(%.64s) = %g is not finite at t = %.17g: the state is "
                 "beyond what the model's numbers hold", function, name ? name : "?", m->dxdt[k], m->time);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (!ehspcs_rt_fmi_states_match(m, nx, "fmi2GetDerivatives")) {
        return fmi2Error;
    }
    ehspcs_rt_fmi_rates(m);
    memcpy(derivatives, m->dxdt, nx * sizeof(double));
    return ehspcs_rt_fmi_derivatives_finite(m, "fmi2GetDerivatives");
}

/* The switching functions of the right-hand side (<prefix>_event_indicators): each changes sign where a law of a
 * state or input switches, so the importer locates the switch instead of stepping over it. */
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (ni != (size_t)m->model->nz) {
        char message[160];
        snprintf(message, sizeof message, "fmi2GetEventIndicators: the model has %d event indicators, asked for %lu",
                 m->model->nz, (unsigned long)ni);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    if (ni > 0) {
        m->model->event_indicators(m->x, m->u, m->params, eventIndicators);
    }
    return fmi2OK;
}

/* The nominals of modelDescription.xml: each state's typical magnitude, fixed when the FMU was built
 * (importers scale their absolute tolerances by them: atol_i = rtol * nominal_i). */
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (!ehspcs_rt_fmi_states_match(m, nx, "fmi2GetNominalsOfContinuousStates")) {
        return fmi2Error;
    }
    memcpy(x_nominal, m->model->state_nominal, nx * sizeof(double));
    return fmi2OK;
}

/* ---- Co-Simulation ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; return ehspcs_rt_fmi_none(c, 1, "input derivatives are not supported"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; return ehspcs_rt_fmi_none(c, 1, "output derivatives are not supported"); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    const ehspcs_rt_fmi_model *model = m->model;
    const long steps = ehspcs_rt_fmi_substeps(communicationStepSize, model->max_step, model->max_substeps);
    char message[2048];
    double h;
    long k;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (steps < 0 || !ehspcs_rt_is_finite(currentCommunicationPoint)) {
        snprintf(message, sizeof message, "fmi2DoStep: communication step %.17g at %.17g refused: it must be positive, finite and "
                "at most %ld sub-steps of %.17g s", communicationStepSize, currentCommunicationPoint,
                model->max_substeps, model->max_step);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - m->time) > 1e-9 * fmax(fabs(m->time), fabs(communicationStepSize))) {
        snprintf(message, sizeof message, "fmi2DoStep: the communication point %.17g is not the instance's time %.17g "
                 "(FMI 2.0: a step starts where the last one ended, or at the start time)", currentCommunicationPoint, m->time);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    h = communicationStepSize / (double)steps;
    if (h != m->workspace_h) {
        const int status = model->step_init(m->workspace, h);
        if (status != ehspcs_rt_OK) {
            ehspcs_rt_fmi_log(m, fmi2Error, "fmi2DoStep: the sub-step size is not usable");
            m->workspace_h = -1.0;
            return fmi2Error;
        }
        m->workspace_h = h;
    }
    for (k = 0; k < steps; ++k) {
        const int status = model->step(m->workspace, m->params, m->x, m->u);
        if (status != ehspcs_rt_OK) {
            const char *why = model->step_failure(m->params, m->x, m->u, h);
            double at = 0.0;
            const int stuck = why != NULL ? model->step_stick(m->workspace, m->params, m->x, m->u, &at) : -1;
            if (stuck > 0) {
                continue; /* nothing loads the law's flow at its stick: held at rest, as Model Exchange's event does */
            }
            if (stuck == 0) {
                snprintf(message, sizeof message, "fmi2DoStep: the run sticks on a step law at t = %.17g: %s",
                         currentCommunicationPoint + (double)k * h + at, why);
                ehspcs_rt_fmi_log(m, fmi2Error, message);
                m->workspace_h = -1.0;
                return fmi2Error;
            }
            snprintf(message, sizeof message, "fmi2DoStep: the step failed at t = %.17g: %s%s%s", currentCommunicationPoint + (double)k * h,
                    ehspcs_rt_status_text(status), why != NULL ? ": the run sticks on a step law: " : "", why != NULL ? why : "");
            ehspcs_rt_fmi_log(m, fmi2Error, message);
            m->workspace_h = -1.0;
            return fmi2Error;
        }
    }
    m->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s == fmi2LastSuccessfulTime) {
        *value = ((ehspcs_rt_fmi_instance *)c)->time;
        return fmi2OK;
    }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)c;
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
