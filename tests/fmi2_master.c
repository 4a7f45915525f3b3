/* A minimal FMI 2.0 Co-Simulation master for the tests: dlopen()s an unzipped FMU's binary and runs a
 * script of FMI calls given on the command line, printing one line per call ("<call> <status> [values]")
 * on stdout and every log message on stderr ("LOG <instance> <status> <category> <message>").
 *
 *   fmi2_master UNZIPDIR MODEL_IDENTIFIER GUID COMMAND...
 *
 * Commands (value references are numbers; the instance is the last one created, or @K):
 *   fmu UNZIPDIR MODEL_IDENTIFIER GUID (load another FMU: the next instances are its; @K switches back)
 *   inst NAME | instquiet NAME (loggingOn = false) | @K | setup T0 | setupstop T0 T1 | setuptol T0 TOL | enter | exit | term | reset | free | unload
 *   setr VR X | seti VR N | setb VR 0/1 | sets VR TEXT | getr VR | geti VR | getb VR | gets VR
 *   step H (from the instance's time) | stepat T H | run N H VR (N steps, printing "x T VALUE")
 *   runv N H VR,VR,... (N steps, printing "v T VALUE VALUE ..." of the Reals VR,... after each)
 *   getstate | setstate | freestate | ser | deser | deserhex HEX | gstatus K | grstatus K | gistatus K
 *   gbstatus K | gsstatus K | debug 0/1 [CATEGORY]
 *   cancel | setrd VR | getrd VR | dirder VR VR2 (the functions this FMU does not support)
 *   time LABEL (prints "time LABEL SECONDS", a monotonic clock) | bench N H VR (as run, printing only
 *   "bench STATUS SECONDS" for the N steps with one fmi2GetReal each)
 */
#ifdef _WIN32 /* the same master for binaries/win64 (mingw-w64; run under wine in the tests) */
#include <stdio.h>
#include <windows.h>
#define RTLD_NOW 0
#define RTLD_LOCAL 0
static void *dlopen(const char *p, int f) { (void)f; return (void *)LoadLibraryA(p); }
static void *dlsym(void *h, const char *n) { return (void *)GetProcAddress((HMODULE)h, n); }
static int dlclose(void *h) { return FreeLibrary((HMODULE)h) ? 0 : 1; }
static const char *dlerror(void) { static char b[64]; snprintf(b, sizeof b, "error %lu", GetLastError()); return b; }
#define PLATFORM_DIR "win64"
#define LIB_EXT "dll"
#define URI_PREFIX "file:///" /* file:///C:/... */
#else
#include <dlfcn.h>
#define PLATFORM_DIR "linux64"
#define LIB_EXT "so"
#define URI_PREFIX "file://"
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2.h"

static const char *STATUS[] = {"ok", "warning", "discard", "error", "fatal", "pending"};

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "LOG %s %s %s ", name ? name : "?", status <= fmi2Pending ? STATUS[status] : "?",
            category ? category : "?");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

#define F(name) static name##_t *p_##name
typedef fmi2Component fmi2Instantiate_t(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                        fmi2Boolean, fmi2Boolean);
typedef void fmi2FreeInstance_t(fmi2Component);
typedef fmi2Status fmi2SetupExperiment_t(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status fmi2Simple_t(fmi2Component);
typedef fmi2Status fmi2SetReal_t(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
typedef fmi2Status fmi2SetInteger_t(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
typedef fmi2Status fmi2SetString_t(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
typedef fmi2Status fmi2GetReal_t(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status fmi2GetInteger_t(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
typedef fmi2Status fmi2GetString_t(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
typedef fmi2Status fmi2DoStep_t(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status fmi2GetFMUstate_t(fmi2Component, fmi2FMUstate *);
typedef fmi2Status fmi2SetFMUstate_t(fmi2Component, fmi2FMUstate);
typedef fmi2Status fmi2SerializedFMUstateSize_t(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status fmi2SerializeFMUstate_t(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
typedef fmi2Status fmi2DeSerializeFMUstate_t(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
typedef fmi2Status fmi2GetStatus_t(fmi2Component, const fmi2StatusKind, fmi2Status *);
typedef fmi2Status fmi2GetRealStatus_t(fmi2Component, const fmi2StatusKind, fmi2Real *);
typedef fmi2Status fmi2GetIntegerStatus_t(fmi2Component, const fmi2StatusKind, fmi2Integer *);
typedef fmi2Status fmi2GetStringStatus_t(fmi2Component, const fmi2StatusKind, fmi2String *);
typedef fmi2Status fmi2RealDer_t(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], fmi2Real[]);
typedef fmi2Status fmi2DirDer_t(fmi2Component, const fmi2ValueReference[], size_t, const fmi2ValueReference[], size_t,
                                const fmi2Real[], fmi2Real[]);
typedef fmi2Status fmi2SetDebugLogging_t(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);

static void *lib;
static void *sym(const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        printf("missing %s\n", name);
        exit(3);
    }
    return p;
}

#define MAXI 1024
static fmi2Component inst[MAXI];
static double tnow[MAXI];
static void *inst_lib[MAXI]; /* the binary of each instance (command fmu loads another FMU) */
static int ninst = 0, cur = -1;

static void put(const char *cmd, fmi2Status s) { printf("%s %s\n", cmd, s <= fmi2Pending ? STATUS[s] : "?"); }

static double now(void) {
    struct timespec ts;
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    ts.tv_sec = (time_t)(c.QuadPart / f.QuadPart);
    ts.tv_nsec = (long)((c.QuadPart % f.QuadPart) * 1000000000LL / f.QuadPart);
#else
    clock_gettime(CLOCK_MONOTONIC, &ts);
#endif
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int hexval(char c) { return c <= '9' ? c - '0' : (c | 32) - 'a' + 10; }

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: fmi2_master UNZIPDIR MODEL_IDENTIFIER GUID COMMAND...\n");
        return 2;
    }
    char path[4096], uri[4200];
    const char *guid = argv[3];
    snprintf(path, sizeof path, "%s/binaries/" PLATFORM_DIR "/%s." LIB_EXT, argv[1], argv[2]);
    snprintf(uri, sizeof uri, URI_PREFIX "%s/resources", argv[1]);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    fmi2Instantiate_t *instantiate;
    fmi2FreeInstance_t *freeinst;
    fmi2SetupExperiment_t *setup;
    fmi2Simple_t *enter, *exitinit, *term, *reset;
    fmi2SetReal_t *setr;
    fmi2SetInteger_t *seti, *setb;
    fmi2SetString_t *sets;
    fmi2GetReal_t *getr;
    fmi2GetInteger_t *geti, *getb;
    fmi2GetString_t *gets;
    fmi2DoStep_t *dostep;
    fmi2GetFMUstate_t *getstate, *freestate;
    fmi2SetFMUstate_t *setstate;
    fmi2SerializedFMUstateSize_t *sersize;
    fmi2SerializeFMUstate_t *ser;
    fmi2DeSerializeFMUstate_t *deser;
    fmi2GetStatus_t *gstatus;
    fmi2GetRealStatus_t *grstatus;
    fmi2GetIntegerStatus_t *gistatus, *gbstatus;
    fmi2GetStringStatus_t *gsstatus;
    fmi2SetDebugLogging_t *debug;
    fmi2Simple_t *cancel;
    fmi2RealDer_t *setrd, *getrd;
    fmi2DirDer_t *dirder;
#define RESOLVE() do { instantiate = sym("fmi2Instantiate"); freeinst = sym("fmi2FreeInstance"); setup = sym("fmi2SetupExperiment"); enter = sym("fmi2EnterInitializationMode"); exitinit = sym("fmi2ExitInitializationMode"); term = sym("fmi2Terminate"); reset = sym("fmi2Reset"); setr = sym("fmi2SetReal"); seti = sym("fmi2SetInteger"); setb = sym("fmi2SetBoolean"); sets = sym("fmi2SetString"); getr = sym("fmi2GetReal"); geti = sym("fmi2GetInteger"); getb = sym("fmi2GetBoolean"); gets = sym("fmi2GetString"); dostep = sym("fmi2DoStep"); getstate = sym("fmi2GetFMUstate"); freestate = sym("fmi2FreeFMUstate"); setstate = sym("fmi2SetFMUstate"); sersize = sym("fmi2SerializedFMUstateSize"); ser = sym("fmi2SerializeFMUstate"); deser = sym("fmi2DeSerializeFMUstate"); gstatus = sym("fmi2GetStatus"); grstatus = sym("fmi2GetRealStatus"); gistatus = sym("fmi2GetIntegerStatus"); gbstatus = sym("fmi2GetBooleanStatus"); gsstatus = sym("fmi2GetStringStatus"); debug = sym("fmi2SetDebugLogging"); cancel = sym("fmi2CancelStep"); setrd = sym("fmi2SetRealInputDerivatives"); getrd = sym("fmi2GetRealOutputDerivatives"); dirder = sym("fmi2GetDirectionalDerivative"); } while (0)
    RESOLVE();
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2FMUstate state = NULL;
    char *blob = NULL;
    size_t blob_n = 0;
    for (int i = 4; i < argc; i++) {
        const char *c = argv[i];
        fmi2Component C = cur >= 0 ? inst[cur] : NULL;
        fmi2Status s = fmi2OK;
        if (!strcmp(c, "inst") || !strcmp(c, "instquiet")) {
            if (ninst == MAXI) return 4;
            inst[ninst] = instantiate(argv[++i], fmi2CoSimulation, guid, uri, &cb, fmi2False,
                                      c[4] == 'q' ? fmi2False : fmi2True);
            inst_lib[ninst] = lib;
            tnow[ninst] = 0.0;
            printf("inst %d %s\n", ninst, inst[ninst] ? "ok" : "null");
            cur = ninst++;
        } else if (c[0] == '@') {
            cur = atoi(c + 1);
            if (inst_lib[cur] && inst_lib[cur] != lib) {
                lib = inst_lib[cur];
                RESOLVE();
            }
        } else if (!strcmp(c, "uri")) { /* the next instances get this fmuResourceLocation, as given */
            snprintf(uri, sizeof uri, "%s", argv[++i]);
        } else if (!strcmp(c, "fmu")) { /* a second FMU in this process: later instances are its */
            snprintf(path, sizeof path, "%s/binaries/" PLATFORM_DIR "/%s." LIB_EXT, argv[i + 1], argv[i + 2]);
            snprintf(uri, sizeof uri, URI_PREFIX "%s/resources", argv[i + 1]);
            guid = argv[i + 3];
            i += 3;
            lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
            if (!lib) {
                printf("dlopen failed: %s\n", dlerror());
                return 3;
            }
            RESOLVE();
            printf("fmu ok\n");
        } else if (!strcmp(c, "setup")) {
            tnow[cur] = atof(argv[++i]);
            put(c, setup(C, fmi2False, 0.0, tnow[cur], fmi2False, 0.0));
        } else if (!strcmp(c, "setuptol")) {
            tnow[cur] = atof(argv[++i]);
            double tol = atof(argv[++i]);
            put(c, setup(C, fmi2True, tol, tnow[cur], fmi2False, 0.0));
        } else if (!strcmp(c, "setupstop")) {
            tnow[cur] = atof(argv[++i]);
            double t1 = atof(argv[++i]);
            put(c, setup(C, fmi2False, 0.0, tnow[cur], fmi2True, t1));
        } else if (!strcmp(c, "enter")) {
            put(c, enter(C));
        } else if (!strcmp(c, "exit")) {
            put(c, exitinit(C));
        } else if (!strcmp(c, "term")) {
            put(c, term(C));
        } else if (!strcmp(c, "reset")) {
            s = reset(C);
            tnow[cur] = 0.0;
            put(c, s);
        } else if (!strcmp(c, "free")) {
            freeinst(C);
            inst[cur] = NULL;
            printf("free done\n");
        } else if (!strcmp(c, "unload")) {
            printf("unload %d\n", dlclose(lib));
            lib = NULL;
        } else if (!strcmp(c, "setr") || !strcmp(c, "seti") || !strcmp(c, "setb") || !strcmp(c, "sets")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            const char *v = argv[++i];
            if (c[3] == 'r') {
                double x = strtod(v, NULL);
                s = setr(C, &vr, 1, &x);
            } else if (c[3] == 'i' || c[3] == 'b') {
                int x = atoi(v);
                s = (c[3] == 'i' ? seti : setb)(C, &vr, 1, &x);
            } else {
                s = sets(C, &vr, 1, &v);
            }
            put(c, s);
        } else if (!strcmp(c, "getr")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            double x = 0;
            s = getr(C, &vr, 1, &x);
            printf("getr %s %.17g\n", STATUS[s], x);
        } else if (!strcmp(c, "geti") || !strcmp(c, "getb")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            int x = 0;
            s = (c[3] == 'i' ? geti : getb)(C, &vr, 1, &x);
            printf("%s %s %d\n", c, STATUS[s], x);
        } else if (!strcmp(c, "gets")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            fmi2String x = NULL;
            s = gets(C, &vr, 1, &x);
            printf("gets %s %s\n", STATUS[s], x ? x : "(null)");
        } else if (!strcmp(c, "step")) {
            double h = atof(argv[++i]);
            s = dostep(C, tnow[cur], h, fmi2True);
            if (s <= fmi2Warning) tnow[cur] += h;
            put(c, s);
        } else if (!strcmp(c, "stepat")) {
            double t = atof(argv[++i]), h = atof(argv[++i]);
            s = dostep(C, t, h, fmi2True);
            if (s <= fmi2Warning) tnow[cur] = t + h;
            put(c, s);
        } else if (!strcmp(c, "run")) {
            long n = atol(argv[++i]);
            double h = atof(argv[++i]);
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            for (long k = 0; k < n; k++) {
                s = dostep(C, tnow[cur], h, fmi2True);
                if (s != fmi2OK) break;
                tnow[cur] = tnow[cur] + h;
                double x;
                s = getr(C, &vr, 1, &x);
                if (s != fmi2OK) break;
                printf("x %.17g %.17g\n", tnow[cur], x);
            }
            put(c, s);
        } else if (!strcmp(c, "runv")) {
            long n = atol(argv[++i]);
            double h = atof(argv[++i]);
            fmi2ValueReference vrs[64];
            size_t nv = 0;
            for (char *p = argv[++i]; *p && nv < 64;) {
                vrs[nv++] = (fmi2ValueReference)strtoul(p, &p, 10);
                if (*p == ',') p++;
            }
            double xs[64];
            for (long k = 0; k < n; k++) {
                s = dostep(C, tnow[cur], h, fmi2True);
                if (s != fmi2OK) break;
                tnow[cur] = tnow[cur] + h;
                s = getr(C, vrs, nv, xs);
                if (s != fmi2OK) break;
                printf("v %.17g", tnow[cur]);
                for (size_t q = 0; q < nv; q++) printf(" %.17g", xs[q]);
                printf("\n");
            }
            put(c, s);
        } else if (!strcmp(c, "bench")) {
            long n = atol(argv[++i]);
            double h = atof(argv[++i]), x = 0.0, t0 = now();
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            for (long k = 0; k < n && s == fmi2OK; k++) {
                s = dostep(C, tnow[cur], h, fmi2True);
                tnow[cur] = tnow[cur] + h;
                if (s == fmi2OK) s = getr(C, &vr, 1, &x);
            }
            printf("bench %s %.9f %.17g\n", STATUS[s], now() - t0, x);
        } else if (!strcmp(c, "cancel")) {
            put(c, cancel(C));
        } else if (!strcmp(c, "setrd") || !strcmp(c, "getrd")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            int order = 1;
            double v = 0.0;
            put(c, (c[0] == 's' ? setrd : getrd)(C, &vr, 1, &order, &v));
        } else if (!strcmp(c, "dirder")) {
            fmi2ValueReference u = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            fmi2ValueReference k = (fmi2ValueReference)strtoul(argv[++i], NULL, 10);
            double dk = 1.0, du = 0.0;
            put(c, dirder(C, &u, 1, &k, 1, &dk, &du));
        } else if (!strcmp(c, "time")) {
            printf("time %s %.9f\n", argv[++i], now());
        } else if (!strcmp(c, "getstate")) {
            put(c, getstate(C, &state));
        } else if (!strcmp(c, "setstate")) {
            put(c, setstate(C, state));
        } else if (!strcmp(c, "freestate")) {
            put(c, freestate(C, &state));
        } else if (!strcmp(c, "ser")) {
            s = sersize(C, state, &blob_n);
            if (s == fmi2OK) {
                free(blob);
                blob = malloc(blob_n);
                s = ser(C, state, blob, blob_n);
            }
            printf("ser %s %zu\n", STATUS[s], blob_n);
        } else if (!strcmp(c, "deser")) {
            fmi2FMUstate st = NULL;
            s = deser(C, blob, blob_n, &st);
            if (s == fmi2OK) {
                if (state) freestate(C, &state);
                state = st;
            }
            put(c, s);
        } else if (!strcmp(c, "deserhex")) {
            const char *h = argv[++i];
            size_t n = strlen(h) / 2;
            char *b = malloc(n + 1);
            for (size_t k = 0; k < n; k++) b[k] = (char)(hexval(h[2 * k]) * 16 + hexval(h[2 * k + 1]));
            fmi2FMUstate st = NULL;
            s = deser(C, b, n, &st);
            free(b);
            put(c, s);
        } else if (!strcmp(c, "gstatus")) {
            fmi2Status v = fmi2OK;
            s = gstatus(C, (fmi2StatusKind)atoi(argv[++i]), &v);
            printf("gstatus %s %s\n", STATUS[s], v <= fmi2Pending ? STATUS[v] : "?");
        } else if (!strcmp(c, "grstatus")) {
            double v = -1;
            s = grstatus(C, (fmi2StatusKind)atoi(argv[++i]), &v);
            printf("grstatus %s %.17g\n", STATUS[s], v);
        } else if (!strcmp(c, "gistatus") || !strcmp(c, "gbstatus")) {
            int v = -1;
            s = (c[1] == 'i' ? gistatus : gbstatus)(C, (fmi2StatusKind)atoi(argv[++i]), &v);
            printf("%s %s %d\n", c, STATUS[s], v);
        } else if (!strcmp(c, "gsstatus")) {
            fmi2String v = NULL;
            s = gsstatus(C, (fmi2StatusKind)atoi(argv[++i]), &v);
            printf("gsstatus %s\n", STATUS[s]);
        } else if (!strcmp(c, "debug")) {
            int on = atoi(argv[++i]);
            if (i + 1 < argc && argv[i + 1][0] == 'l') {
                fmi2String cat = argv[++i];
                s = debug(C, on, 1, &cat);
            } else {
                s = debug(C, on, 0, NULL);
            }
            put(c, s);
        } else {
            printf("unknown command %s\n", c);
            return 2;
        }
        fflush(stdout);
    }
    free(blob);
    return 0;
}
