/* Two small FMI 2.0 Co-Simulation FMUs of a driveline, in plain C (no Python, libc and libm only), in the
 * minimal shape of the Reference-FMUs: every variable a double in v[] at its value reference; the model
 * chosen at compile time.
 *
 *   -DMODEL_SHAFT    Shaft: a torsional spring-damper between flange a and flange b (angle and speed in
 *                    from each), torque out: tau = k (phi_a - phi_b - twist0) + d (w_a - w_b). Inputs are
 *                    taken as moving with their speed since they were set, so after a step the torque is
 *                    that of the angles advanced by the held speeds over the step. It also integrates the
 *                    dissipated energy d (w_a - w_b)^2 over each step (speeds held).
 *   -DMODEL_INERTIA  Inertia: J w' = T_drive(t) + tau_in - tau_out - (c0 + c1 w + c2 w^2), angle and speed out;
 *                    T_drive ramps linearly from T_drive0 at t = 0 to T_drive1 at t_ramp, then stays.
 *                    Integrated by RK4 in sub-steps of at most max_substep, with the works of the drive,
 *                    the load and the ports as quadratures.
 *
 * fmu_src/driveline.py declares the same variables (names, value references, causality) in the
 * modelDescription.xml it writes; hbm_core/timedomain/driveline.py integrates these equations with the
 * gear pair's in one right-hand side (the monolithic reference). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2.h"

#if defined(MODEL_SHAFT)
enum { PHI_A, W_A, PHI_B, W_B, TAU, K, D, TWIST0, SPRING_ENERGY, DISSIPATED, NV };
static const double START[NV] = {0, 0, 0, 0, 0, 1e4, 1.0, 0, 0, 0};
static const int IS_INPUT[NV] = {1, 1, 1, 1};
#define GUID "{6a1f3c52-3b0e-4d7e-9a59-5f0c2d7b1a01}"
#elif defined(MODEL_INERTIA)
enum { TAU_IN, TAU_OUT, PHI, W, J, PHI_START, W_START, T_DRIVE0, T_DRIVE1, T_RAMP, C0, C1, C2, MAX_SUBSTEP,
       WORK_DRIVE, WORK_LOAD, WORK_PORTS, KINETIC, T_DRIVE, NV };
static const double START[NV] = {0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0, 0, 1e-5, 0, 0, 0, 0, 0};
static const int IS_INPUT[NV] = {1, 1};
#define GUID "{6a1f3c52-3b0e-4d7e-9a59-5f0c2d7b1a02}"
#else
#error "define MODEL_SHAFT or MODEL_INERTIA"
#endif

typedef enum { INSTANTIATED, INIT, STEPPING, TERMINATED } Phase;

typedef struct {
    double v[NV];
    double time, t_set;      /* the current time; when the inputs were last set (Shaft) */
    Phase phase;
    fmi2CallbackFunctions cb;
    char name[64];
} Instance;

static void logmsg(Instance *c, fmi2Status s, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, s, "logStatusError", "%s", msg);
}

/* ------------------------------------------------------------------------------------------ models */
#if defined(MODEL_SHAFT)
static void outputs(Instance *c) {
    double *v = c->v, dw = v[W_A] - v[W_B];
    double twist = v[PHI_A] - v[PHI_B] + dw * (c->time - c->t_set) - v[TWIST0];
    v[TAU] = v[K] * twist + v[D] * dw;
    v[SPRING_ENERGY] = 0.5 * v[K] * twist * twist;
}
static int check(Instance *c) { return c->v[K] >= 0 && c->v[D] >= 0; }
static void start(Instance *c) { (void)c; }
static void step(Instance *c, double h) {
    double dw = c->v[W_A] - c->v[W_B];
    c->v[DISSIPATED] += c->v[D] * dw * dw * h;
    c->time += h;
}
#else
static double drive(const double *v, double t) {
    if (!(v[T_RAMP] > 0) || t >= v[T_RAMP]) return v[T_DRIVE1];
    return v[T_DRIVE0] + (v[T_DRIVE1] - v[T_DRIVE0]) * t / v[T_RAMP];
}
static void outputs(Instance *c) {
    c->v[KINETIC] = 0.5 * c->v[J] * c->v[W] * c->v[W];
    c->v[T_DRIVE] = drive(c->v, c->time);
}
static int check(Instance *c) { return c->v[J] > 0 && c->v[MAX_SUBSTEP] > 0; }
static void start(Instance *c) { c->v[PHI] = c->v[PHI_START]; c->v[W] = c->v[W_START]; }
/* y = (phi, w, work_drive, work_load, work_ports) */
static void rhs(const double *v, double t, const double *y, double *f) {
    double w = y[1], load = v[C0] + (v[C1] + v[C2] * w) * w, ports = v[TAU_IN] - v[TAU_OUT], td = drive(v, t);
    f[0] = w;
    f[1] = (td + ports - load) / v[J];
    f[2] = td * w;
    f[3] = load * w;
    f[4] = ports * w;
}
static void step(Instance *c, double h) {
    double *v = c->v, y[5] = {v[PHI], v[W], v[WORK_DRIVE], v[WORK_LOAD], v[WORK_PORTS]};
    int n = (int)ceil(h / v[MAX_SUBSTEP] - 1e-9), i, j;
    double dt = h / (n < 1 ? 1 : n), t = c->time, k1[5], k2[5], k3[5], k4[5], yt[5];
    for (i = 0; i < (n < 1 ? 1 : n); i++) {
        rhs(v, t, y, k1);
        for (j = 0; j < 5; j++) yt[j] = y[j] + 0.5 * dt * k1[j];
        rhs(v, t + 0.5 * dt, yt, k2);
        for (j = 0; j < 5; j++) yt[j] = y[j] + 0.5 * dt * k2[j];
        rhs(v, t + 0.5 * dt, yt, k3);
        for (j = 0; j < 5; j++) yt[j] = y[j] + dt * k3[j];
        rhs(v, t + dt, yt, k4);
        for (j = 0; j < 5; j++) y[j] += dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        t = c->time + (i + 1) * dt;
    }
    v[PHI] = y[0], v[W] = y[1], v[WORK_DRIVE] = y[2], v[WORK_LOAD] = y[3], v[WORK_PORTS] = y[4];
    c->time += h;
}
#endif

/* ------------------------------------------------------------------------------- FMI 2.0 functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Instance *c;
    (void)location, (void)visible, (void)logging;
    if (!cb || type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                                         "wrong GUID or not Co-Simulation");
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    memcpy(c->v, START, sizeof START);
    c->phase = INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c, (void)on, (void)n, (void)cat;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real tolerance, fmi2Real t0, fmi2Boolean stop,
                               fmi2Real t1) {
    Instance *m = (Instance *)c;
    (void)tol, (void)tolerance, (void)stop, (void)t1;
    m->time = m->t_set = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!check(m)) {
        logmsg(m, fmi2Error, "a parameter is out of its range (Shaft: k, d >= 0; Inertia: J, max_substep > 0)");
        return fmi2Error;
    }
    m->phase = INIT;
    start(m);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    start(m);
    m->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { ((Instance *)c)->phase = TERMINATED; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    memcpy(m->v, START, sizeof START);
    m->time = m->t_set = 0;
    m->phase = INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (m->phase != INSTANTIATED) outputs(m);
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi2Error;
        value[i] = m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV || !isfinite(value[i])) {
            logmsg(m, fmi2Error, "unknown value reference or a non-finite value");
            return fmi2Error;
        }
        if (m->phase == STEPPING && !IS_INPUT[vr[i]]) {
            logmsg(m, fmi2Error, "only inputs can be set after initialisation");
            return fmi2Error;
        }
        m->v[vr[i]] = value[i];
    }
    m->t_set = m->time;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *m = (Instance *)c;
    (void)noSetPrior;
    if (m->phase != STEPPING || !(h > 0) || fabs(t - m->time) > 1e-9 * (1 + fabs(t))) {
        logmsg(m, fmi2Error, "doStep: not initialised, a step size <= 0, or a time that is not the FMU's");
        return fmi2Error;
    }
    m->time = t;
    step(m, h);
    return fmi2OK;
}

/* nothing else: no Integer, Boolean or String variables, no FMU state, no derivatives */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c, (void)s, (void)n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c, (void)s, (void)b, (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c, (void)b, (void)n, (void)s;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)c, (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                       const fmi2Real v[]) {
    (void)c, (void)vr, (void)n, (void)o, (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c, (void)vr, (void)n, (void)o, (void)v;
    return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *s) {
    (void)c, (void)k, (void)s;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Instance *m = (Instance *)c;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c, (void)k, (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c, (void)k, (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c, (void)k, (void)v;
    return fmi2Discard;
}
