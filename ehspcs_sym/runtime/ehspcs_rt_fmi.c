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
 * after it, the restored set is checked first, and on a refusal the current state is kept whole. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ehspcs_rt.h"
#include "ehspcs_rt_fmi.h"

typedef struct {
    const ehspcs_rt_fmi_model *model;
    fmi2CallbackFunctions functions;
    int logging;
    double time;
    double workspace_h;   /* step size the workspace is prepared for, or -1 */
    void *params;
    void *accepted;       /* the last parameter values params_rule accepted (the defaults at first) */
    unsigned char *pending; /* [np]: set since accepted, not yet checked (before fmi2ExitInitializationMode) */
    int deferred;         /* 1 until fmi2ExitInitializationMode: parameter values are checked there */
    double *x, *u, *dxdt, *y;
    void *workspace;
} ehspcs_rt_fmi_instance;

typedef struct {
    void *params;
    void *accepted;         /* the instance's accepted values when the state was taken */
    unsigned char *pending; /* [np]: the values of params not checked yet (set during initialisation) */
    double *x, *u;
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
    if (m->functions.logger && (m->logging || status != fmi2OK)) {
        m->functions.logger(m->functions.componentEnvironment, m->model->identifier, status,
                            status == fmi2OK ? "logAll" : "logStatusError", "%s", message);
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

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    ((ehspcs_rt_fmi_instance *)c)->logging = loggingOn;
    return fmi2OK;
}

static void ehspcs_rt_fmi_start(ehspcs_rt_fmi_instance *m)
{
    const ehspcs_rt_fmi_model *model = m->model;
    model->params_default(m->params);
    memcpy(m->accepted, m->params, model->params_size);
    memset(m->pending, 0, ehspcs_rt_fmi_count(model->np));
    m->deferred = 1;
    memset(m->x, 0, ehspcs_rt_fmi_count(model->nx) * sizeof(double));
    memset(m->u, 0, ehspcs_rt_fmi_count(model->nu) * sizeof(double));
    m->time = 0.0;
    m->workspace_h = -1.0;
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
        ehspcs_rt_fmi_free(&f, m->x);
        ehspcs_rt_fmi_free(&f, m->u);
        ehspcs_rt_fmi_free(&f, m->dxdt);
        ehspcs_rt_fmi_free(&f, m->y);
        ehspcs_rt_fmi_free(&f, m->workspace);
        f.freeMemory(m);
    }
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const ehspcs_rt_fmi_model *model = ehspcs_rt_MODEL;
    ehspcs_rt_fmi_instance *m;
    (void)fmuType;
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
    m->params = functions->allocateMemory(1, model->params_size);
    m->accepted = functions->allocateMemory(1, model->params_size);
    m->pending = (unsigned char *)functions->allocateMemory(ehspcs_rt_fmi_count(model->np), 1);
    m->x = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nx), sizeof(double));
    m->u = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nu), sizeof(double));
    m->dxdt = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->nx), sizeof(double));
    m->y = (double *)functions->allocateMemory(ehspcs_rt_fmi_count(model->ny), sizeof(double));
    m->workspace = functions->allocateMemory(1, model->workspace_size);
    if (!m->params || !m->accepted || !m->pending || !m->x || !m->u || !m->dxdt || !m->y || !m->workspace) {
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

/* "Fc = -2, vs = 1e-50" for the parameters marked in set (at most the room of text), and how many there are. */
static size_t ehspcs_rt_fmi_list(const ehspcs_rt_fmi_instance *m, const unsigned char *set, char *text, size_t room)
{
    const ehspcs_rt_fmi_model *model = m->model;
    size_t count = 0, used = 0;
    int i;
    text[0] = '\0';
    for (i = 0; i < model->np; ++i) {
        if (set[i]) {
            const char *name = model->parameter_name(i);
            const double value = *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[i]);
            if (used + 100 < room) {
                used += (size_t)snprintf(text + used, room - used, "%s%.64s = %.17g", count ? ", " : "", name ? name : "?", value);
            } else if (used + 5 < room && text[used - 1] != '.') {
                used += (size_t)snprintf(text + used, room - used, ", ...");
            }
            ++count;
        }
    }
    return count;
}

/* Check the parameter struct with the values marked in set; on a refusal log it (for function), restore the
 * accepted values and return fmi2Error; else accept them (update the derived coefficients). */
static fmi2Status ehspcs_rt_fmi_check(ehspcs_rt_fmi_instance *m, const unsigned char *set, const char *function)
{
    const ehspcs_rt_fmi_model *model = m->model;
    const int rule = model->params_rule(m->params);
    if (rule >= 0) {
        char values[600], message[1200];
        const char *text = model->params_rule_text(rule);
        const size_t count = ehspcs_rt_fmi_list(m, set, values, sizeof values);
        snprintf(message, sizeof message, "%s: parameter%s %s %s not usable%s: rule %d fails: %.400s (none of these values was taken)",
                 function, count > 1 ? "s" : "", count ? values : "values", count > 1 ? "are" : "is",
                 count > 1 ? " together" : "", rule, text ? text : "see the model's header");
        memcpy(m->params, m->accepted, model->params_size);
        ehspcs_rt_fmi_log(m, fmi2Error, message);
        return fmi2Error;
    }
    model->params_update(m->params); /* no call may see the derived coefficients of the old values */
    memcpy(m->accepted, m->params, model->params_size);
    m->workspace_h = -1.0; /* the Newton matrix depends on the parameters */
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    fmi2Status status = fmi2OK;
    if (m->deferred) {
        status = ehspcs_rt_fmi_check(m, m->pending, "fmi2ExitInitializationMode: the values set before it");
        if (status != fmi2OK) {
            m->model->params_update(m->params); /* the accepted values' coefficients */
        }
        memset(m->pending, 0, ehspcs_rt_fmi_count(m->model->np));
        m->deferred = 0;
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
    model->rhs(m->x, m->u, m->params, m->dxdt);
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
        } else if (r < 2 * nx + nu + no + (size_t)model->np) {
            value[i] = *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[r - 2 * nx - nu - no]);
        } else {
            ehspcs_rt_fmi_log(m, fmi2Error, "fmi2GetReal: unknown value reference");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* A value that is not finite, logged with what it was for: a parameter by name (as an unusable one), else the value reference. */
static void ehspcs_rt_fmi_refuse_not_finite(ehspcs_rt_fmi_instance *m, size_t r, double value)
{
    const ehspcs_rt_fmi_model *model = m->model;
    const size_t first_parameter = 2 * (size_t)model->nx + (size_t)model->nu + (size_t)model->n_outputs;
    const char *name = r >= first_parameter && r < first_parameter + (size_t)model->np
        ? model->parameter_name((int)(r - first_parameter)) : NULL;
    char message[160];
    if (name) {
        snprintf(message, sizeof message, "fmi2SetReal: parameter %.64s = %g is not usable: it is not finite", name, value);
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
    const size_t first_parameter = 2 * nx + nu + no, np = (size_t)model->np;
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
                const size_t index = vr[i] - first_parameter;
                *ehspcs_rt_fmi_parameter(m->params, model->parameter_offset[index]) = value[i];
                m->pending[index] = 1; /* after fmi2ExitInitializationMode: this call's only */
            }
        }
        if (m->deferred) {
            model->params_update(m->params); /* checked at fmi2ExitInitializationMode */
            m->workspace_h = -1.0;
        } else {
            const fmi2Status status = ehspcs_rt_fmi_check(m, m->pending, "fmi2SetReal");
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
        if (!s->params || !s->accepted || !s->pending || !s->x || !s->u) {
            ehspcs_rt_fmi_free_snapshot(&m->functions, s);
            return fmi2Error;
        }
    }
    memcpy(s->params, m->params, model->params_size);
    memcpy(s->accepted, m->accepted, model->params_size);
    memcpy(s->pending, m->pending, ehspcs_rt_fmi_count(model->np));
    memcpy(s->x, m->x, nx * sizeof(double));
    memcpy(s->u, m->u, nu * sizeof(double));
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
    } else if (ehspcs_rt_fmi_check(m, s->pending, "fmi2SetFMUstate (the state is not restored: it holds values set during initialisation, never checked)")
               != fmi2OK) {
        return fmi2Error; /* the current parameters restored by the check; nothing else was touched */
    }
    memcpy(m->x, s->x, ehspcs_rt_fmi_count(model->nx) * sizeof(double));
    memcpy(m->u, s->u, ehspcs_rt_fmi_count(model->nu) * sizeof(double));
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
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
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

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    ehspcs_rt_fmi_instance *m = (ehspcs_rt_fmi_instance *)c;
    if (!ehspcs_rt_fmi_states_match(m, nx, "fmi2GetDerivatives")) {
        return fmi2Error;
    }
    m->model->rhs(m->x, m->u, m->params, m->dxdt);
    memcpy(derivatives, m->dxdt, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{ (void)eventIndicators; return ehspcs_rt_fmi_none(c, ni, "no event indicators"); }

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    size_t i;
    (void)c;
    for (i = 0; i < nx; ++i) {
        x_nominal[i] = 1.0;
    }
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
    char message[1024];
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
            const char *why = model->step_failure(m->params, m->x, m->u);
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
