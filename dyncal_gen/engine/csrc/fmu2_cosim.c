/* fmu2_cosim.c - FMI 2.0 Co-Simulation interface of the virtual engine (engine_model.c).
 * Value references: inputs from VR_INPUT0, outputs from VR_OUTPUT0, parameters from VR_PARAM0,
 * in the orders of engine_config.h (which the model description lists the same way). */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "engine_model.h"

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEPPING, ST_TERMINATED, ST_ERROR } phase_t;

typedef struct {
    engine_t model;
    phase_t phase;
    fmi2CallbackFunctions cb;
    char name[64];
    int outputs_stale;   /* inputs changed since the outputs were computed */
} instance_t;

static void log_error(instance_t *c, const char *msg)
{
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "error", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging)
{
    instance_t *c;
    (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    if (guid == NULL || strcmp(guid, ENGINE_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "GUID does not match this binary");
        return NULL;
    }
    c = (instance_t *)calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    if (functions) c->cb = *functions;
    strncpy(c->name, name ? name : "engine", sizeof c->name - 1);
    engine_set_defaults(&c->model);
    c->phase = ST_INSTANTIATED;
    c->outputs_stale = 1;
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real tStop)
{
    (void)tolDef; (void)tol; (void)stopDef; (void)tStop;
    ((instance_t *)c)->model.time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ((instance_t *)c)->phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    instance_t *ci = (instance_t *)c;
    if (engine_initialize(&ci->model) != 0) {
        log_error(ci, "a transport delay is longer than its delay line (nox_delay / h_max too large)");
        ci->phase = ST_ERROR;
        return fmi2Error;
    }
    ci->outputs_stale = 0;
    ci->phase = ST_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ((instance_t *)c)->phase = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    instance_t *ci = (instance_t *)c;
    double t0 = 0.0;
    memset(&ci->model, 0, sizeof ci->model);
    engine_set_defaults(&ci->model);
    ci->model.time = t0;
    ci->phase = ST_INSTANTIATED;
    ci->outputs_stale = 1;
    return fmi2OK;
}

/* ---- variable access ---- */

static fmi2Real *variable(instance_t *c, fmi2ValueReference vr, int *writable)
{
    if (vr - VR_INPUT0 < (fmi2ValueReference)N_INPUTS) {   /* unsigned: also rejects vr < VR_INPUT0 */
        *writable = 1;
        return &c->model.u[vr - VR_INPUT0];
    }
    if (vr >= VR_OUTPUT0 && vr < VR_OUTPUT0 + N_OUTPUTS) {
        *writable = 0;
        return &c->model.y[vr - VR_OUTPUT0];
    }
    if (vr >= VR_PARAM0 && vr < VR_PARAM0 + EP_COUNT) {
        /* parameters are fixed once initialisation is over */
        *writable = c->phase == ST_INSTANTIATED || c->phase == ST_INIT;
        return &c->model.p[vr - VR_PARAM0];
    }
    return NULL;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    instance_t *ci = (instance_t *)c;
    size_t i;
    int writable;
    if (ci->outputs_stale && ci->phase == ST_STEPPING) {
        engine_update_outputs(&ci->model);
        ci->outputs_stale = 0;
    }
    for (i = 0; i < nvr; i++) {
        fmi2Real *v = variable(ci, vr[i], &writable);
        if (v == NULL) { log_error(ci, "unknown value reference"); return fmi2Error; }
        value[i] = *v;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    instance_t *ci = (instance_t *)c;
    size_t i;
    int writable;
    for (i = 0; i < nvr; i++) {
        fmi2Real *v = variable(ci, vr[i], &writable);
        if (v == NULL || !writable) { log_error(ci, "value reference not settable now"); return fmi2Error; }
        *v = value[i];
    }
    ci->outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }

/* ---- state serialisation and derivatives: not supported (capability flags say so) ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }

/* ---- co-simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{ (void)c; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{ (void)c; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    instance_t *ci = (instance_t *)c;
    (void)t; (void)noSetPrior;
    if (ci->phase != ST_STEPPING) { log_error(ci, "doStep outside step mode"); return fmi2Error; }
    if (h <= 0.0) { log_error(ci, "communication step must be positive"); return fmi2Error; }
    if (engine_step(&ci->model, h) != 0) {
        log_error(ci, "engine state became non-finite");
        ci->phase = ST_ERROR;
        return fmi2Error;
    }
    ci->outputs_stale = 0;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s == fmi2LastSuccessfulTime) { *v = ((instance_t *)c)->model.time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
