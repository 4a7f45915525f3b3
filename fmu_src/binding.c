/* The FMU's binary: an FMI 2.0 Co-Simulation binding that embeds CPython and drives the Python
 * slave (fmu_src.slave.GearPairSlave, written against pythonfmu's Fmi2Slave).
 *
 * What is here, and only this (no model knowledge): the FMI 2.0 state machine and its status rules
 * (modelled on the Reference-FMUs' fmi2Functions.c), logging, the Python interpreter (started once per
 * process, or joined when the host already runs one, as in fmpy), and the translation of FMI calls
 * into calls of the Python half of the binding (resources/hgp_runtime.py). The slave signals status
 * by raising an exception with an ``fmi_status`` attribute; anything else it raises is an internal
 * error (fmi2Error with the traceback logged). Nothing a user can cause returns fmi2Fatal.
 *
 * The hot calls (fmi2DoStep and the getters/setters of inputs and outputs) can run without Python:
 * the slave may offer compiled entry points (numba cfuncs of the same code the Python path runs) and
 * a context; they return a negative code for anything they do not handle, and the call then goes to
 * Python, which handles it (and logs why).
 *
 * Python is never finalised: Py_FinalizeEx with numpy loaded crashes in many hosts, and an
 * interpreter cannot be re-initialised after it anyway. This library pins itself (RTLD_NODELETE) so
 * that the interpreter's memory never refers to unmapped code after the host unloads the FMU.
 *
 * The binary is the same for every FMU and every Python (built once, at install, without Python.h:
 * pyapi.h); what is particular to one FMU (its GUID, the Python that built it) is in the small text
 * file resources/hgp_binding.txt, written by fmu_src/build.py. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "fmi2.h"
#include "pyapi.h"

/* ------------------------------------------------------------------------------------------ states */
enum {
    S_INSTANTIATED = 1 << 0,
    S_INIT = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3, /* the last fmi2DoStep returned fmi2Discard (state rolled back: retry allowed) */
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5,       /* a call returned fmi2Error: reset, free, read, or restore a saved state */
};
#define S_ANY (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_STEPPING (S_STEP_COMPLETE | S_STEP_FAILED)

static const char *state_name(int s) {
    switch (s) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INIT: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed (after fmi2Discard)";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error (after fmi2Error: call fmi2Reset or fmi2FreeInstance)";
    default: return "?";
    }
}

/* native entry points offered by the slave (numba cfuncs); ctx is theirs */
typedef int (*native_step_t)(void *ctx, double t, double h);
typedef int (*native_get_real_t)(void *ctx, const unsigned int *vr, int64_t n, double *value);
typedef int (*native_set_real_t)(void *ctx, const unsigned int *vr, int64_t n, const double *value);
typedef int (*native_get_int_t)(void *ctx, const unsigned int *vr, int64_t n, int *value);

#define STATE_MAGIC 0x48475053u /* "HGPS" */

typedef struct Instance Instance;

typedef struct {
    unsigned int magic;
    Instance *owner;
    PyObject *obj; /* the slave's state (opaque) */
    PyObject *blob; /* bytes, once serialized */
} State;

struct Instance {
    int state;
    char *name;
    fmi2CallbackFunctions cb;
    int logging_on;
    int n_categories;   /* -1: all categories */
    char **categories;
    PyObject *py;       /* the Python half's Instance */
    PyObject *log_queue;
    PyObject *m_do_step, *m_get_real, *m_set_real, *m_get_integer, *m_set_integer, *m_get_boolean,
        *m_set_boolean, *m_get_string, *m_set_string;
    PyObject *strings;  /* the values returned by the last fmi2GetString (kept alive until the next call) */
    /* native path */
    PyObject *native_keep;
    void *native_ctx;
    native_step_t n_step;
    native_get_real_t n_get_real;
    native_set_real_t n_set_real;
    native_get_int_t n_get_int;
    /* co-simulation bookkeeping */
    double start_time;
    double last_successful_time;
    int stop_time_defined; /* fmi2SetupExperiment's stopTime: a step past it is fmi2Error (FMI 2.0, 2.1.6) */
    double stop_time;
    fmi2Status last_step_status;
};

/* -------------------------------------------------------------------------------------- logging */
static int category_enabled(Instance *S, const char *cat) {
    if (S->n_categories < 0) return 1;
    for (int i = 0; i < S->n_categories; i++)
        if (strcmp(S->categories[i], cat) == 0 || strcmp(S->categories[i], "logAll") == 0) return 1;
    return 0;
}

/* Messages with a status other than OK are always passed on (so that a host without debug logging still
 * sees why a call failed); OK messages only with logging on and their category enabled. The logger takes
 * a format string: '%' is doubled. */
static void log_raw(Instance *S, fmi2Status status, const char *category, const char *msg) {
    if (!S->cb.logger) return;
    if (status == fmi2OK && (!S->logging_on || !category_enabled(S, category))) return;
    size_t n = 0;
    for (const char *p = msg; *p; p++) n += (*p == '%') ? 2 : 1;
    char stackbuf[1024];
    char *buf = n < sizeof stackbuf ? stackbuf : malloc(n + 1);
    if (!buf) return;
    char *q = buf;
    for (const char *p = msg; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = 0;
    S->cb.logger(S->cb.componentEnvironment, S->name, status, category, buf);
    if (buf != stackbuf) free(buf);
}

static void logf_(Instance *S, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_raw(S, status, category, buf);
}

#define log_error(S, ...) logf_(S, fmi2Error, "logStatusError", __VA_ARGS__)

/* pass the slave's queued log messages (pythonfmu LogMsg: status, category, msg) to the logger */
/* Pass the slave's queued messages to the logger; returns fmi2Warning if one of them was a warning (the
 * status of the call that logged it, FMI 2.0 2.1.3), else fmi2OK. */
static fmi2Status flush_log(Instance *S) {
    PyObject *q = S->log_queue;
    if (!q || !PyList_Check(q)) return fmi2OK;
    Py_ssize_t n = PyList_GET_SIZE(q);
    if (n == 0) return fmi2OK;
    fmi2Status worst = fmi2OK;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *m = PyList_GET_ITEM(q, i);
        PyObject *st = PyObject_GetAttrString(m, "status");
        PyObject *cat = PyObject_GetAttrString(m, "category");
        PyObject *msg = PyObject_GetAttrString(m, "msg");
        long status = st ? PyLong_AsLong(st) : 0;
        if (status < 0 || status > 4) status = fmi2OK;
        const char *c = (cat && PyUnicode_Check(cat)) ? PyUnicode_AsUTF8(cat) : NULL;
        PyObject *smsg = msg ? PyObject_Str(msg) : NULL;
        const char *s = smsg ? PyUnicode_AsUTF8(smsg) : NULL;
        PyErr_Clear();
        log_raw(S, (fmi2Status)status, c ? c : "logAll", s ? s : "(unprintable log message)");
        if (status == fmi2Warning) worst = fmi2Warning;
        Py_XDECREF(st);
        Py_XDECREF(cat);
        Py_XDECREF(msg);
        Py_XDECREF(smsg);
    }
    PyList_SetSlice(q, 0, n, NULL);
    PyErr_Clear();
    return worst;
}

/* a call that succeeded but logged a warning returns fmi2Warning */
static void merge_logged(Instance *S, fmi2Status *status) {
    if (flush_log(S) == fmi2Warning && *status < fmi2Warning) *status = fmi2Warning;
}

/* --------------------------------------------------------------------------------------- Python */
/* Which Python runs the slave, in this order; each candidate is checked before it is used:
 *   1. the host's own interpreter, when the process already runs one (fmpy; or another FMU of ours):
 *      found with dlsym(RTLD_DEFAULT, "Py_IsInitialized");
 *   2. HBM_CORE_PYTHON, the path of a python executable;
 *   3. the Python that built the FMU (resources/hgp_binding.txt), if it still exists;
 *   4. python3 on PATH.
 * A candidate executable is run once (-E -c CHECK): its version (>= 3.10), its libpython (a Python
 * without a shared libpython cannot be embedded), its home, its sys.path and site folders, and whether
 * numpy and scipy import (numba is optional: see runtime.py). The first that passes is loaded (dlopen of its libpython, RTLD_GLOBAL:
 * extension modules resolve the interpreter's symbols globally) and started; if none passes,
 * fmi2Instantiate returns NULL with one message that lists every candidate and why it was rejected. */
static int py_owned = 0;           /* we initialised the interpreter (C host) */
static PyObject *runtime = NULL;   /* the Python half (module) */
static char py_failure[6000] = ""; /* why Python could not be started or joined */
static char py_in_use[2400] = "";  /* the interpreter and libpython in use (logInit, each instance) */
static char py_passed_over[1600] = ""; /* HBM_CORE_PYTHON, when set and not used: why (a Warning, each instance) */
static hgp_lock_t py_lock = HGP_LOCK_INIT;
static int py_started = 0;
static int loaded_libpython = 0;   /* a candidate's libpython was loaded (the process cannot try another) */
static __thread int thread_registered = 0;

/* the sys.path and site folders of the chosen candidate, given to the runtime after initialisation */
static char *py_paths = NULL;
static char *py_sites = NULL;
static char py_exe[4096] = "";
static char py_prefix[4096] = "";
/* the PYTHON* variables of the host's environment, hidden while the interpreter starts */
static char **saved_env = NULL;
static int n_saved_env = 0;

static void pin_library(void) { hgp_pin_self((void *)&pin_library); }

/* file:///a%20b/resources -> /a b/resources (RFC 8089; also file:/path and file://localhost/path) */
static int uri_to_path(const char *uri, char *out, size_t n) {
    const char *p = uri;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "///", 3) == 0) p += 2;
        else if (strncmp(p, "//localhost/", 12) == 0) p += 11;
        else if (strncmp(p, "//", 2) == 0) return -1; /* another host */
    } else if (strstr(p, "://")) {
        return -1; /* http://, ftp://, ...: not a local folder (a plain path has no scheme) */
    }
    size_t k = 0;
    for (; *p && k + 1 < n; p++) {
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == 0) {
                out[k++] = (char)v;
                p += 2;
                continue;
            }
        }
        out[k++] = *p;
    }
    out[k] = 0;
#ifdef _WIN32
    if (out[0] == '/' && out[1] && out[2] == ':') memmove(out, out + 1, strlen(out)); /* /C:/x -> C:/x */
#endif
    return *p ? -1 : 0;
}

/* the value of key=... in the small text file resources/hgp_binding.txt written by the build */
static int binding_value(const char *resources, const char *key, char *out, size_t n) {
    char path[4200];
    snprintf(path, sizeof path, "%s/hgp_binding.txt", resources);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[4200];
    size_t kl = strlen(key);
    int found = -1;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (strncmp(line, key, kl) == 0 && line[kl] == '=') {
            snprintf(out, n, "%s", line + kl + 1);
            found = 0;
            break;
        }
    }
    fclose(f);
    return found;
}

typedef struct {
    const char *source;    /* "HBM_CORE_PYTHON", "the Python that built the FMU", "python3 on PATH" */
    char exe[4096];
    int ok;
    char why[700];
    char version[40];
    char libpython[4096];
    char home[8200];  /* PYTHONHOME: base_prefix, or base_prefix:base_exec_prefix */
    char prefix[4096];
    char executable[4096];
    char *paths; /* '\n'-separated */
    char *sites;
    char platlibdir[64];
} Candidate;

static const char *CHECK =
    "import sys, os\n"
    "print('version=%d.%d.%d' % sys.version_info[:3])\n"
    "if sys.version_info < (3, 10): raise SystemExit(0)\n"
    "import sysconfig, site\n"
    "cv = sysconfig.get_config_var\n"
    "if os.name == 'nt':\n"
    "    v = 'python%d%d.dll' % sys.version_info[:2]\n"
    "    libs = [os.path.join(sys.base_prefix, n) for n in (v, 'python3.dll')]\n"
    "    libs = [p for p in libs if os.path.isfile(p)]\n"
    "else:\n"
    "    libs = [os.path.join(cv('LIBDIR') or '', n) for n in (cv('INSTSONAME'), cv('LDLIBRARY')) if n]\n"
    "    libs = [p for p in libs if '.so' in os.path.basename(p) and os.path.isfile(p)]\n"
    "print('libpython=' + (os.path.realpath(libs[0]) if libs else ''))\n"
    "print('executable=' + sys.executable)\n"
    "print('platlibdir=' + getattr(sys, 'platlibdir', 'lib'))\n"
    "print('prefix=' + sys.prefix)\n"
    "h = sys.base_prefix\n"
    "print('home=' + (h if sys.base_exec_prefix == h else h + ':' + sys.base_exec_prefix))\n"
    "for p in sys.path[1:]: print('path=' + p)\n"
    "s = site.getsitepackages() + ([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])\n"
    "for p in s: print('site=' + p)\n"
    "sys.stdout.flush()\n"
    "for m in ('numpy', 'scipy'):\n"
    "    try:\n"
    "        v = getattr(__import__(m), '__version__', '?')\n"
    "    except BaseException as e:\n"
    "        v = '!' + (type(e).__name__ + ': ' + str(e)).replace('\\n', ' ')[:200]\n"
    "    print(m + '=' + v)\n";
/* (numba is optional: the runtime imports it, and says so in a Warning when it cannot) */

static void append_line(char **buf, const char *s) {
    size_t a = *buf ? strlen(*buf) : 0, b = strlen(s);
    char *n = realloc(*buf, a + b + 2);
    if (!n) return;
    memcpy(n + a, s, b);
    n[a + b] = '\n';
    n[a + b + 1] = 0;
    *buf = n;
}

/* How long the check of one candidate may take in all [ms]: HBM_CORE_PYTHON_TIMEOUT seconds (1 ... 3600),
 * else 60 s (a cold start of numpy and scipy on a slow file system takes a few seconds) */
static int check_timeout_ms(void) {
    const char *e = getenv("HBM_CORE_PYTHON_TIMEOUT");
    char *end = NULL;
    double s = e && *e ? strtod(e, &end) : 0.0;
    if (!(e && *e && end && *end == 0 && s >= 1.0 && s <= 3600.0)) s = 60.0;
    return (int)(s * 1000.0);
}

/* the check's output is about 40 short lines; more than this is not a Python */
#define CHECK_MAX_BYTES ((size_t)1 << 20)

/* The standard library the interpreter will look for under PYTHONHOME (CPython's getpath landmarks): a
 * home without it makes Py_InitializeEx end the process ("Fatal Python error: init_fs_encoding"), so it
 * is looked for first. 1 if found; else 0 with the place looked at in where. */
static int stdlib_in_home(const Candidate *c, int major, int minor, char *where, size_t n) {
    char home[4096];
    snprintf(home, sizeof home, "%s", c->home);
#ifndef _WIN32
    home[strcspn(home, ":")] = 0;   /* base_prefix[:base_exec_prefix]: the library is under the first */
#endif
    char f[4400];
#ifdef _WIN32
    snprintf(f, sizeof f, "%s\\python%d%d.zip", home, major, minor);   /* the embeddable distribution */
    if (hgp_is_file(f)) return 1;
    snprintf(f, sizeof f, "%s\\Lib\\os.py", home);
    if (hgp_is_file(f)) return 1;
#else
    const char *libs[] = {c->platlibdir[0] ? c->platlibdir : "lib", "lib"};
    for (int i = 0; i < 2; i++) {
        snprintf(f, sizeof f, "%s/%s/python%d%d.zip", home, libs[i], major, minor);
        if (hgp_is_file(f)) return 1;
        snprintf(f, sizeof f, "%s/%s/python%d.%d/os.py", home, libs[i], major, minor);
        if (hgp_is_file(f)) return 1;
    }
#endif
    snprintf(where, n, "%s", f);
    return 0;
}

/* run the candidate once (a subprocess, HBM_CORE_PYTHON_TIMEOUT or 60 s at most) and judge it */
static void check_candidate(Candidate *c) {
    if (!hgp_is_executable(c->exe)) {
        snprintf(c->why, sizeof c->why, "not an executable file (%s)", HGP_NOT_EXECUTABLE);
        return;
    }
    char *out = hgp_run_capture(c->exe, CHECK, check_timeout_ms(), CHECK_MAX_BYTES, c->why, sizeof c->why);
    if (!out) return;
    char numpy[300] = "", scipy[300] = "";
    /* "\r\n" too: a Windows python.exe ends its lines so, and a '\r' left in a path breaks LoadLibrary */
    for (char *line = strtok(out, "\r\n"); line; line = strtok(NULL, "\r\n")) {
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = 0;
        const char *k = line, *v = eq + 1;
        if (!strcmp(k, "version")) snprintf(c->version, sizeof c->version, "%s", v);
        else if (!strcmp(k, "libpython")) snprintf(c->libpython, sizeof c->libpython, "%s", v);
        else if (!strcmp(k, "home")) snprintf(c->home, sizeof c->home, "%s", v);
        else if (!strcmp(k, "prefix")) snprintf(c->prefix, sizeof c->prefix, "%s", v);
        else if (!strcmp(k, "executable")) snprintf(c->executable, sizeof c->executable, "%s", v);
        else if (!strcmp(k, "platlibdir")) snprintf(c->platlibdir, sizeof c->platlibdir, "%s", v);
        else if (!strcmp(k, "path")) append_line(&c->paths, v);
        else if (!strcmp(k, "site")) append_line(&c->sites, v);
        else if (!strcmp(k, "numpy")) snprintf(numpy, sizeof numpy, "%s", v);
        else if (!strcmp(k, "scipy")) snprintf(scipy, sizeof scipy, "%s", v);
    }
    free(out);
    int major = 0, minor = 0;
    char where[4400] = "";
    if (!c->version[0] || sscanf(c->version, "%d.%d", &major, &minor) != 2) {
        snprintf(c->why, sizeof c->why, "it did not run as a Python");
    } else if (major != 3 || minor < 10) {
        snprintf(c->why, sizeof c->why, "Python %s is too old (3.10 or newer is needed)", c->version);
    } else if (!c->libpython[0]) {
        snprintf(c->why, sizeof c->why, "Python %s has no shared libpython (built without --enable-shared), so it "
                 "cannot be embedded", c->version);
    } else if (!numpy[0] || !scipy[0]) {
        snprintf(c->why, sizeof c->why, "Python %s: the check did not finish", c->version);
    } else if (numpy[0] == '!' || scipy[0] == '!') {
        snprintf(c->why, sizeof c->why, "Python %s cannot import %s (%.200s)", c->version,
                 numpy[0] == '!' ? "numpy" : "scipy", (numpy[0] == '!' ? numpy : scipy) + 1);
    } else if (!stdlib_in_home(c, major, minor, where, sizeof where)) {
        snprintf(c->why, sizeof c->why, "Python %s: its home %.300s holds no standard library (no %.300s), so its "
                 "interpreter cannot start", c->version, c->home, where);
    } else {
        c->ok = 1;
    }
}

/* PYTHON* variables of the host must not steer the interpreter (a PYTHONPATH of another Python's
 * packages would break numpy): they are hidden while it starts, and given back after */
static void hide_python_env(void) {
    int n = 0;
    for (char **e = hgp_environ; *e; e++)
        if (strncmp(*e, "PYTHON", 6) == 0) n++;
    saved_env = calloc((size_t)n + 1, sizeof(char *));
    if (!saved_env) return;
    for (char **e = hgp_environ; *e; e++)
        if (strncmp(*e, "PYTHON", 6) == 0 && n_saved_env < n) saved_env[n_saved_env++] = strdup(*e);
    for (int i = 0; i < n_saved_env; i++) {
        char name[256];
        size_t k = strcspn(saved_env[i], "=");
        snprintf(name, sizeof name, "%.*s", (int)k, saved_env[i]);
        hgp_unsetenv(name);
    }
}

static void restore_python_env(void) {
    hgp_unsetenv("PYTHONHOME");
    hgp_unsetenv("PYTHONNOUSERSITE");
    for (int i = 0; i < n_saved_env; i++) {
        char name[256];
        size_t k = strcspn(saved_env[i], "=");
        snprintf(name, sizeof name, "%.*s", (int)k, saved_env[i]);
        hgp_setenv(name, saved_env[i] + k + 1);
    }
}

/* Start the candidate's interpreter in this process.
 *
 * How the home is chosen, the same on every version 3.10-3.13: PyConfig would say it directly, but its
 * struct layout differs between versions (it is not in the stable ABI), and Py_SetPythonHome /
 * Py_SetPath are deprecated since 3.11. What every version reads, unchanged, is the environment at
 * Py_InitializeEx: PYTHONHOME=<base_prefix>[:<base_exec_prefix>] finds the standard library of exactly
 * this Python (not the build's, not the system's), and PYTHONNOUSERSITE keeps the user's site folder of
 * whatever Python out. The host's PYTHON* variables are hidden meanwhile and restored right after.
 * The venv (or user site) of the candidate is then added by the runtime from the sys.path and site
 * folders the check printed (site.addsitedir: .pth files, editable installs), so the embedded
 * interpreter sees what `<candidate> -c ...` sees. Py_InitializeEx(0): no signal handlers. */
static int start_candidate(Candidate *c) {
    char err[400] = "";
    void *h = hgp_load_global(c->libpython, err, sizeof err);
    if (!h) {
        snprintf(c->why, sizeof c->why, "cannot load its libpython %s (%s)", c->libpython, err);
        return -1;
    }
    loaded_libpython = 1;
    const char *missing = hgp_load_api(h);
    if (missing) {
        snprintf(c->why, sizeof c->why, "its libpython %s lacks %s", c->libpython, missing);
        return -1;
    }
    const char *v = Py_GetVersion();
    size_t vl = strlen(c->version);
    if (strncmp(v, c->version, vl) != 0 || (v[vl] != ' ' && v[vl] != 0 && v[vl] != '+')) {
        snprintf(c->why, sizeof c->why, "its libpython %s is Python %.20s, not %s", c->libpython, v, c->version);
        return -1;
    }
    hgp_sigint_t host_sigint;
    hgp_sigint_save(&host_sigint);
    hide_python_env();
    hgp_setenv("PYTHONHOME", c->home);
    hgp_setenv("PYTHONNOUSERSITE", "1");
    /* UTF-8 mode: in a C host the locale is often C (ASCII), and a Python in a folder with non-ASCII
     * characters would fail on its own paths (the check printed them in UTF-8: -X utf8). Py_InitializeEx
     * reads the legacy flag Py_UTF8Mode, not PYTHONUTF8. Not on Windows: its file names are Unicode
     * anyway, and UTF-8 mode there would change open()'s default encoding. */
#ifndef _WIN32
    int *utf8_mode = (int *)hgp_sym(h, "Py_UTF8Mode");
    if (utf8_mode) *utf8_mode = 1;
#endif
    Py_InitializeEx(0);
    restore_python_env();
    if (!Py_IsInitialized()) {
        snprintf(c->why, sizeof c->why, "its interpreter did not start (home %s)", c->home);
        return -1;
    }
    hgp_load_api_pointers(h);
    py_owned = 1;
    PyObject *sig = PyImport_ImportModule("signal");
    Py_XDECREF(sig);
    PyErr_Clear();
    hgp_sigint_restore(&host_sigint);
    snprintf(py_exe, sizeof py_exe, "%s", c->executable[0] ? c->executable : c->exe);
    snprintf(py_prefix, sizeof py_prefix, "%s", c->prefix);
    py_paths = c->paths;
    py_sites = c->sites;
    c->paths = c->sites = NULL;
    return 0;
}

/* Once per process (under py_lock): join or start a Python; on failure py_failure says why. */
static void start_python(const char *resources) {
    pin_library();
    char host_lib[4096];
    void *host = NULL;
    if (hgp_python_in_process(&host, host_lib, sizeof host_lib)) {
        /* a libpython is in the process already: it is the only one that can be used */
        const char *missing = hgp_load_api(host);
        if (missing) {
            snprintf(py_failure, sizeof py_failure, "the host process has a libpython without %s", missing);
            return;
        }
        int major = 0, minor = 0;
        sscanf(Py_GetVersion(), "%d.%d", &major, &minor);
        if (!Py_IsInitialized()) {
            snprintf(py_failure, sizeof py_failure, "the host process has loaded Python %.20s but not started it; "
                     "this FMU can only join a running interpreter or start its own in a process without one",
                     Py_GetVersion());
        } else if (major != 3 || minor < 10) {
            snprintf(py_failure, sizeof py_failure, "the host process runs Python %.20s; this FMU needs Python "
                     "3.10 or newer (run it in a host with a newer Python, or in a C host)", Py_GetVersion());
        } else {
            hgp_load_api_pointers(host);
            snprintf(py_in_use, sizeof py_in_use, "Python %.*s of the host process (libpython %s), joined",
                     (int)strcspn(Py_GetVersion(), " "), Py_GetVersion(), host_lib);
        }
        return;
    }
    Candidate cand[3];
    memset(cand, 0, sizeof cand);
    int n = 0;
    const char *env = getenv("HBM_CORE_PYTHON");
    if (env && *env) {
        cand[n].source = "HBM_CORE_PYTHON";
        snprintf(cand[n++].exe, sizeof cand[0].exe, "%s", env);
    }
    char built[4096];
    if (binding_value(resources, "python", built, sizeof built) == 0 && built[0]) {
        cand[n].source = "the Python that built the FMU";
        snprintf(cand[n++].exe, sizeof cand[0].exe, "%s", built);
    }
    /* python3 on PATH */
    const char *path = getenv("PATH");
    cand[n].source = HGP_ON_PATH;
    snprintf(cand[n].exe, sizeof cand[0].exe, "(none on PATH %.300s)", path ? path : "(unset)");
    for (const char *p = path; p && *p && cand[n].exe[0] == '(';) {
        size_t k = strcspn(p, (char[]){HGP_PATH_LIST_SEP, 0});
        for (int j = 0; HGP_PYTHON_NAMES[j]; j++) {
            char f[4096];
            snprintf(f, sizeof f, "%.*s/%s", (int)(k ? k : 1), k ? p : ".", HGP_PYTHON_NAMES[j]);
            if (hgp_is_executable(f)) {
                snprintf(cand[n].exe, sizeof cand[0].exe, "%s", f);
                break;
            }
        }
        p += k + (p[k] == HGP_PATH_LIST_SEP);
    }
    n++;
    for (int i = 0; i < n; i++) {
        Candidate *c = &cand[i];
        if (c->exe[0] == '(') {
            snprintf(c->why, sizeof c->why, "not found");
            continue;
        }
        check_candidate(c);
        if (c->ok && start_candidate(c) == 0) {
            snprintf(py_in_use, sizeof py_in_use, "Python %s (%s, from %s; libpython %s), started by the FMU",
                     c->version, c->exe, c->source, c->libpython);
            /* the user asked for HBM_CORE_PYTHON: running on another Python is said, with the reason */
            if (i > 0 && !strcmp(cand[0].source, "HBM_CORE_PYTHON"))
                snprintf(py_passed_over, sizeof py_passed_over, "HBM_CORE_PYTHON = %.600s is not used: %.700s; the "
                         "FMU runs on %.200s instead", cand[0].exe, cand[0].why, c->exe);
            break;
        }
        c->ok = 0;
        if (loaded_libpython) {
            /* a libpython was loaded and failed: the process cannot try another */
            n = i + 1;
            break;
        }
    }
    if (!py_in_use[0]) {
        size_t k = (size_t)snprintf(py_failure, sizeof py_failure, "no Python to run the FMU's slave was found; tried:");
        for (int i = 0; i < n && k < sizeof py_failure; i++)
            k += (size_t)snprintf(py_failure + k, sizeof py_failure - k, " (%d) %s: %s: %s;", i + 1, cand[i].source,
                                  cand[i].exe, cand[i].why);
        if (k < sizeof py_failure)
            snprintf(py_failure + k, sizeof py_failure - k,
                     " fix: set HBM_CORE_PYTHON to the python executable of an environment with Python >= 3.10 and "
                     "numpy and scipy (e.g. %s)", HGP_FIX_EXAMPLE);
    }
    for (int i = 0; i < n; i++) {
        free(cand[i].paths);
        free(cand[i].sites);
    }
}

/* A thread that calls for the first time gets a thread state it keeps (PyGILState_Ensure without the
 * matching Release), so later calls only take and drop the GIL instead of creating and destroying one. */
static PyGILState_STATE gil_enter(void) {
    if (!thread_registered) {
        thread_registered = 1;
        PyGILState_Ensure();
        PyEval_SaveThread();
    }
    return PyGILState_Ensure();
}
#define GIL_ENTER PyGILState_STATE gil_ = gil_enter()
#define GIL_LEAVE PyGILState_Release(gil_)

/* Runs once per FMU in the interpreter: the candidate's sys.path and site folders (when this binary
 * started the interpreter), the host's PYTHON* variables back into os.environ, then the runtime module
 * of this FMU, under a name unique to this build. */
static const char *BOOT =
    "def boot(path, name, exe, prefix, paths, sites, env):\n"
    "    import importlib.util, os, site, sys\n"
    "    path = os.fsdecode(path)\n"  /* the bytes on disk, whatever the filesystem encoding (ASCII in a C host) */
    "    if exe:\n"
    "        for p in paths.splitlines():\n"
    "            if p and p not in sys.path and os.path.isdir(p):\n"
    "                sys.path.append(p)\n"
    "        for p in sites.splitlines():\n"
    "            if os.path.isdir(p):\n"
    "                site.addsitedir(p)\n"
    "        sys.executable = exe\n"
    "        sys.prefix = sys.exec_prefix = prefix or sys.prefix\n"
    "        for k in ('PYTHONHOME', 'PYTHONNOUSERSITE'):\n"
    "            os.environ.pop(k, None)\n"
    "        os.environ.update(env)\n"
    "    m = sys.modules.get(name)\n"
    "    if m is None:\n"
    "        spec = importlib.util.spec_from_file_location(name, os.path.join(path, 'hgp_runtime.py'))\n"
    "        m = importlib.util.module_from_spec(spec)\n"
    "        sys.modules[name] = m\n"
    "        keep = sys.dont_write_bytecode\n"   /* no __pycache__ written into the FMU's resources/ */
    "        sys.dont_write_bytecode = True\n"
    "        try:\n"
    "            spec.loader.exec_module(m)\n"
    "        except BaseException:\n"
    "            del sys.modules[name]\n"
    "            raise\n"
    "        finally:\n"
    "            sys.dont_write_bytecode = keep\n"
    "    return m\n";

static int booted = 0; /* the interpreter-wide part of BOOT ran (once per process, by whichever FMU) */

/* the runtime module of the FMU whose resources are at path (imported once per process) */
static PyObject *load_runtime(const char *path, const char *module) {
    PyObject *g = PyDict_New();
    if (!g) return NULL;
    PyDict_SetItemString(g, "__builtins__", PyEval_GetBuiltins());
    PyObject *code = Py_CompileString(BOOT, "<hgp boot>", Py_file_input);
    PyObject *r = code ? PyEval_EvalCode(code, g, g) : NULL;
    Py_XDECREF(code);
    PyObject *res = NULL;
    if (r) {
        PyObject *env = PyDict_New();
        for (int i = 0; env && i < n_saved_env; i++) {
            size_t k = strcspn(saved_env[i], "=");
            char name[256];
            snprintf(name, sizeof name, "%.*s", (int)k, saved_env[i]);
            PyObject *v = PyUnicode_DecodeFSDefault(saved_env[i] + k + 1);
            if (v) PyDict_SetItemString(env, name, v);
            Py_XDECREF(v);
        }
        PyErr_Clear();
        PyObject *boot = PyDict_GetItemString(g, "boot");
        int first = py_owned && !booted;
        res = boot && env ? PyObject_CallFunction(boot, "ysssssO", path, module, first ? py_exe : "", py_prefix,
                                                  py_paths ? py_paths : "", py_sites ? py_sites : "", env)
                          : NULL;
        if (res) booted = 1;
        Py_XDECREF(env);
    }
    Py_XDECREF(r);
    Py_DECREF(g);
    return res;
}

/* Map the pending Python exception to a status and log it (the runtime formats it). */
static fmi2Status py_error(Instance *S, const char *fn) {
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (tb && value) PyException_SetTraceback(value, tb);
    if (S) flush_log(S);
    fmi2Status status = fmi2Error;
    int interrupted = 0;
    PyObject *d = runtime ? PyObject_CallMethod(runtime, "describe_exception", "sO", fn, value ? value : Py_None) : NULL;
    if (d && PyTuple_Check(d) && PyTuple_GET_SIZE(d) == 4) {
        long s = PyLong_AsLong(PyTuple_GET_ITEM(d, 0));
        const char *cat = PyUnicode_AsUTF8(PyTuple_GET_ITEM(d, 1));
        const char *msg = PyUnicode_AsUTF8(PyTuple_GET_ITEM(d, 2));
        interrupted = PyObject_IsTrue(PyTuple_GET_ITEM(d, 3)) == 1;
        /* Fatal is not ours to return: nothing here corrupts other instances */
        status = (s == fmi2Warning || s == fmi2Discard) ? (fmi2Status)s : fmi2Error;
        if (S) log_raw(S, status, cat ? cat : "logStatusError", msg ? msg : fn);
        PyErr_Clear();
    } else {  /* no runtime yet (loading it failed): the exception's own words */
        PyErr_Clear();
        PyObject *nm = type ? PyObject_GetAttrString(type, "__name__") : NULL;
        const char *tname = nm ? PyUnicode_AsUTF8(nm) : NULL;
        if (!tname) PyErr_Clear();
        PyObject *txt = value ? PyObject_Str(value) : NULL;
        const char *text = txt ? PyUnicode_AsUTF8(txt) : NULL;
        if (!text) PyErr_Clear();   /* e.g. a lone surrogate from an undecodable path */
        if (S) log_error(S, "%s: %s: %s", fn, tname ? tname : "error",
                         text ? text : "(the exception's text is not printable as UTF-8)");
        Py_XDECREF(txt);
        Py_XDECREF(nm);
    }
    Py_XDECREF(d);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    /* Ctrl-C in a Python host (fmpy): the call fails with fmi2Error, and the host sees the interrupt */
    if (interrupted && !py_owned) PyErr_SetInterrupt();
    return status;
}

/* call; NULL result -> *status set from the exception (the caller's status otherwise untouched) */
static PyObject *call(Instance *S, const char *fn, PyObject *callable, PyObject *const *args, size_t nargs,
                      fmi2Status *status) {
    PyObject *t = PyTuple_New((Py_ssize_t)nargs);
    for (size_t i = 0; t && i < nargs; i++) {
        Py_INCREF(args[i]);
        PyTuple_SET_ITEM(t, (Py_ssize_t)i, args[i]);
    }
    PyObject *r = t ? PyObject_CallObject(callable, t) : NULL;
    Py_XDECREF(t);
    if (!r) {
        fmi2Status s = py_error(S, fn);
        if (s > *status) *status = s;
        return NULL;
    }
    if (PyList_GET_SIZE(S->log_queue)) merge_logged(S, status);
    return r;
}

static PyObject *method(Instance *S, const char *name) { return PyObject_GetAttrString(S->py, name); }

/* call a method by name with a format (cold calls); returns a new reference or NULL */
static PyObject *call_method(Instance *S, const char *fn, fmi2Status *status, const char *name, const char *fmt, ...) {
    PyObject *m = method(S, name);
    PyObject *r = NULL;
    if (m) {
        va_list ap;
        va_start(ap, fmt);
        PyObject *args = fmt ? Py_VaBuildValue(fmt, ap) : PyTuple_New(0);
        va_end(ap);
        if (args && !PyTuple_Check(args)) {
            PyObject *t = PyTuple_New(1);
            if (t) PyTuple_SET_ITEM(t, 0, args);
            else Py_DECREF(args);
            args = t;
        }
        if (args) r = PyObject_Call(m, args, NULL);
        Py_XDECREF(args);
        Py_DECREF(m);
    }
    if (!r) {
        fmi2Status s = py_error(S, fn);
        if (s > *status) *status = s;
        return NULL;
    }
    merge_logged(S, status);
    return r;
}

/* refresh the native entry points (after any call that may (re)create the simulation) */
static void refresh_native(Instance *S) {
    Py_CLEAR(S->native_keep);
    S->native_ctx = NULL;
    S->n_step = NULL;
    S->n_get_real = NULL;
    S->n_set_real = NULL;
    S->n_get_int = NULL;
    PyObject *d = PyObject_CallMethod(S->py, "native", NULL);
    if (!d) {
        PyErr_Clear();
        return;
    }
    if (PyTuple_Check(d) && PyTuple_GET_SIZE(d) == 6) {
        void *p[5];
        int ok = 1;
        for (int i = 0; i < 5; i++) {
            p[i] = PyLong_AsVoidPtr(PyTuple_GET_ITEM(d, i));
            if (!p[i]) ok = 0;
        }
        if (ok && !PyErr_Occurred()) {
            S->n_step = (native_step_t)p[0];
            S->n_get_real = (native_get_real_t)p[1];
            S->n_set_real = (native_set_real_t)p[2];
            S->n_get_int = (native_get_int_t)p[3];
            S->native_ctx = p[4];
            S->native_keep = PyTuple_GET_ITEM(d, 5);
            Py_INCREF(S->native_keep);
        }
    }
    PyErr_Clear();
    Py_DECREF(d);
}

/* ------------------------------------------------------------------------------- function frame */
static int allowed(Instance *S, int mask, const char *fn) {
    if (S->state & mask) return 1;
    log_error(S, "%s: illegal call sequence: the instance is in state %s", fn, state_name(S->state));
    return 0;
}

/* the FMI rule (Reference-FMUs): fmi2Error puts the instance in the error state */
static fmi2Status finish(Instance *S, fmi2Status status) {
    if (status >= fmi2Error) S->state = S_ERROR;
    return status;
}

#define BEGIN(F, MASK)                                                   \
    Instance *S = (Instance *)c;                                         \
    if (!S) return fmi2Error;                                            \
    if (!allowed(S, (MASK), #F)) return finish(S, fmi2Error);           \
    fmi2Status status = fmi2OK

#define NOT_NULL(p, F)                                                                \
    do {                                                                              \
        if (!(p)) {                                                                   \
            log_error(S, "%s: argument %s must not be NULL", #F, #p);               \
            return finish(S, fmi2Error);                                              \
        }                                                                             \
    } while (0)

/* ------------------------------------------------------------------------------ FMI 2.0: common */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions) return NULL;
    Instance *S = calloc(1, sizeof(Instance));
    if (!S) return NULL;
    S->cb = *functions;
    S->name = strdup(instanceName ? instanceName : "");
    S->logging_on = loggingOn ? 1 : 0;
    S->n_categories = -1;
    S->state = S_INSTANTIATED;
    S->last_step_status = fmi2OK;
    const char *fail = NULL;
    char why[1400];
    char resources[4096] = "", guid[200] = "", module[300] = "";
    if (!instanceName || !*instanceName) fail = "fmi2Instantiate: instanceName must be a non-empty string";
    else if (fmuType != fmi2CoSimulation) fail = "fmi2Instantiate: this FMU implements Co-Simulation only (fmuType must be fmi2CoSimulation)";
    else if (!fmuResourceLocation || !*fmuResourceLocation)
        fail = "fmi2Instantiate: fmuResourceLocation is needed (the Python slave lives in resources/)";
    else if (uri_to_path(fmuResourceLocation, resources, sizeof resources) != 0) {
        snprintf(why, sizeof why, "fmi2Instantiate: fmuResourceLocation %.1000s is not a local file: URI",
                 fmuResourceLocation);
        fail = why;
    } else if (binding_value(resources, "guid", guid, sizeof guid) != 0) {
        snprintf(why, sizeof why, "fmi2Instantiate: %.1000s/hgp_binding.txt is missing or unreadable (is "
                 "fmuResourceLocation the FMU's resources folder?)", resources);
        fail = why;
    } else if (!fmuGUID || strcmp(fmuGUID, guid) != 0) {
        snprintf(why, sizeof why, "fmi2Instantiate: GUID %s does not match this FMU's %s (modelDescription.xml "
                 "and resources come from different builds)", fmuGUID ? fmuGUID : "(null)", guid);
        fail = why;
    }
    if (fail) {
        log_raw(S, fmi2Error, "logStatusError", fail);
        free(S->name);
        free(S);
        return NULL;
    }
    /* the runtime module's name: unique to this build (its GUID) */
    size_t mk = (size_t)snprintf(module, sizeof module, "hgp_runtime_");
    for (const char *g = guid; *g && mk + 1 < sizeof module; g++)
        if ((*g >= '0' && *g <= '9') || (*g >= 'a' && *g <= 'z') || (*g >= 'A' && *g <= 'Z')) module[mk++] = *g;
    module[mk] = 0;
    hgp_lock(&py_lock);
    if (!py_started) {
        start_python(resources);
        py_started = 1;
    }
    hgp_unlock(&py_lock);
    if (py_failure[0]) {
        logf_(S, fmi2Error, "logStatusError", "fmi2Instantiate: %s", py_failure);
        free(S->name);
        free(S);
        return NULL;
    }
    logf_(S, fmi2OK, "logInit", "fmi2Instantiate: %s", py_in_use);
    if (py_passed_over[0]) logf_(S, fmi2Warning, "logStatusWarning", "fmi2Instantiate: %s", py_passed_over);
    GIL_ENTER;
    if (!runtime) runtime = load_runtime(resources, module);
    if (!runtime) {
        py_error(S, "fmi2Instantiate (loading resources/hgp_runtime.py)");
        GIL_LEAVE;
        free(S->name);
        free(S);
        return NULL;
    }
    /* the one-time setup may compile the kernels (tens of seconds): say so, with the time it takes, before
     * it starts (runtime.setup_notice; '' when nothing is compiled) */
    {
        PyObject *note = PyObject_CallMethod(runtime, "setup_notice", "y", resources);
        const char *text = (note && PyUnicode_Check(note)) ? PyUnicode_AsUTF8(note) : NULL;
        if (text && text[0]) logf_(S, fmi2Warning, "logStatusWarning", "fmi2Instantiate: %s", text);
        Py_XDECREF(note);
        PyErr_Clear();
    }
    PyObject *py = PyObject_CallMethod(runtime, "instantiate", "syii", S->name, resources, visible ? 1 : 0,
                                       S->logging_on);
    if (!py) {
        py_error(S, "fmi2Instantiate");
        GIL_LEAVE;
        free(S->name);
        free(S);
        return NULL;
    }
    S->py = py;
    S->log_queue = PyObject_GetAttrString(py, "log_queue");
    S->m_do_step = method(S, "do_step");
    S->m_get_real = method(S, "get_real");
    S->m_set_real = method(S, "set_real");
    S->m_get_integer = method(S, "get_integer");
    S->m_set_integer = method(S, "set_integer");
    S->m_get_boolean = method(S, "get_boolean");
    S->m_set_boolean = method(S, "set_boolean");
    S->m_get_string = method(S, "get_string");
    S->m_set_string = method(S, "set_string");
    if (!S->log_queue || !PyList_Check(S->log_queue) || !S->m_do_step || !S->m_get_real || !S->m_set_real ||
        !S->m_get_integer || !S->m_set_integer || !S->m_get_boolean || !S->m_set_boolean || !S->m_get_string ||
        !S->m_set_string) {
        py_error(S, "fmi2Instantiate (the runtime's instance lacks a method)");
        GIL_LEAVE;
        fmi2FreeInstance(S);
        return NULL;
    }
    flush_log(S);
    GIL_LEAVE;
    return S;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *S = (Instance *)c;
    if (!S) return;
    if (S->py) {
        GIL_ENTER;
        PyObject *r = PyObject_CallMethod(S->py, "free", NULL);
        if (!r) PyErr_Clear();
        Py_XDECREF(r);
        Py_CLEAR(S->native_keep);
        Py_CLEAR(S->strings);
        Py_CLEAR(S->m_do_step);
        Py_CLEAR(S->m_get_real);
        Py_CLEAR(S->m_set_real);
        Py_CLEAR(S->m_get_integer);
        Py_CLEAR(S->m_set_integer);
        Py_CLEAR(S->m_get_boolean);
        Py_CLEAR(S->m_set_boolean);
        Py_CLEAR(S->m_get_string);
        Py_CLEAR(S->m_set_string);
        Py_CLEAR(S->log_queue);
        Py_CLEAR(S->py);
        GIL_LEAVE;
    }
    for (int i = 0; i < S->n_categories; i++) free(S->categories[i]);
    free(S->categories);
    free(S->name);
    free(S);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    BEGIN(fmi2SetDebugLogging, S_ANY);
    if (nCategories > 0) NOT_NULL(categories, fmi2SetDebugLogging);
    GIL_ENTER;
    PyObject *valid = PyObject_CallMethod(S->py, "log_categories", NULL);
    if (!valid) PyErr_Clear();
    for (size_t i = 0; i < nCategories && valid; i++) {
        PyObject *k = categories[i] ? PyUnicode_FromString(categories[i]) : NULL;
        int has = k ? PySequence_Contains(valid, k) : 0;
        Py_XDECREF(k);
        PyErr_Clear();
        if (has != 1) {
            log_error(S, "fmi2SetDebugLogging: unknown log category %s (see LogCategories in modelDescription.xml)",
                      categories[i] ? categories[i] : "(null)");
            status = fmi2Error;
            break;
        }
    }
    Py_XDECREF(valid);
    GIL_LEAVE;
    if (status != fmi2OK) return finish(S, status);
    for (int i = 0; i < S->n_categories; i++) free(S->categories[i]);
    free(S->categories);
    S->categories = NULL;
    S->logging_on = loggingOn ? 1 : 0;
    S->n_categories = nCategories ? (int)nCategories : -1;
    if (nCategories) {
        S->categories = calloc(nCategories, sizeof(char *));
        for (size_t i = 0; i < nCategories; i++) S->categories[i] = strdup(categories[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(fmi2SetupExperiment, S_INSTANTIATED);
    GIL_ENTER;
    PyObject *r = call_method(S, "fmi2SetupExperiment", &status, "setup_experiment", "(idddd)",
                              toleranceDefined ? 1 : 0, tolerance, startTime, stopTimeDefined ? 1.0 : 0.0, stopTime);
    Py_XDECREF(r);
    GIL_LEAVE;
    if (status <= fmi2Warning) {
        S->start_time = S->last_successful_time = startTime;
        S->stop_time_defined = stopTimeDefined ? 1 : 0;
        S->stop_time = stopTime;
    }
    return finish(S, status);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN(fmi2EnterInitializationMode, S_INSTANTIATED);
    GIL_ENTER;
    PyObject *r = call_method(S, "fmi2EnterInitializationMode", &status, "enter_initialization_mode", NULL);
    Py_XDECREF(r);
    GIL_LEAVE;
    if (status <= fmi2Warning) S->state = S_INIT;
    return finish(S, status);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN(fmi2ExitInitializationMode, S_INIT);
    GIL_ENTER;
    PyObject *r = call_method(S, "fmi2ExitInitializationMode", &status, "exit_initialization_mode", NULL);
    Py_XDECREF(r);
    if (status <= fmi2Warning) refresh_native(S);
    GIL_LEAVE;
    if (status <= fmi2Warning) {
        S->state = S_STEP_COMPLETE;
        S->last_successful_time = S->start_time;
    }
    return finish(S, status);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN(fmi2Terminate, S_STEPPING);
    GIL_ENTER;
    PyObject *r = call_method(S, "fmi2Terminate", &status, "terminate", NULL);
    Py_XDECREF(r);
    refresh_native(S);
    GIL_LEAVE;
    if (status <= fmi2Warning) S->state = S_TERMINATED;
    return finish(S, status);
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN(fmi2Reset, S_ANY);
    GIL_ENTER;
    PyObject *r = call_method(S, "fmi2Reset", &status, "reset", NULL);
    Py_XDECREF(r);
    refresh_native(S);
    GIL_LEAVE;
    if (status <= fmi2Warning) {
        S->state = S_INSTANTIATED;
        S->start_time = S->last_successful_time = 0.0;
        S->stop_time_defined = 0;
        S->last_step_status = fmi2OK;
    }
    return finish(S, status);
}

/* --------------------------------------------------------------------------- getters and setters */
#define GET_MASK (S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define SET_MASK (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED) /* inputs may be corrected to retry */

static PyObject *vr_tuple(const fmi2ValueReference vr[], size_t nvr) {
    PyObject *t = PyTuple_New((Py_ssize_t)nvr);
    if (!t) return NULL;
    for (size_t i = 0; i < nvr; i++) PyTuple_SET_ITEM(t, (Py_ssize_t)i, PyLong_FromUnsignedLong(vr[i]));
    return t;
}

/* get: the Python half returns a sequence of nvr values; conv copies one */
typedef int (*conv_t)(Instance *, PyObject *, void *, size_t);

static fmi2Status get_values(Instance *S, const char *fn, PyObject *m, const fmi2ValueReference vr[], size_t nvr,
                             void *value, conv_t conv) {
    fmi2Status status = fmi2OK;
    PyObject *t = vr_tuple(vr, nvr);
    if (!t) return py_error(S, fn);
    PyObject *r = call(S, fn, m, &t, 1, &status);
    Py_DECREF(t);
    if (!r) return status;
    PyObject *seq = PySequence_Tuple(r);
    if (!seq || PyTuple_GET_SIZE(seq) != (Py_ssize_t)nvr) {
        PyErr_Clear();
        log_error(S, "%s: internal error: the slave returned a wrong number of values", fn);
        Py_XDECREF(seq);
        Py_DECREF(r);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (conv(S, PyTuple_GET_ITEM(seq, (Py_ssize_t)i), value, i) < 0) {
            status = py_error(S, fn);
            break;
        }
    }
    Py_DECREF(seq);
    Py_DECREF(r);
    return status;
}

static int conv_real(Instance *S, PyObject *o, void *v, size_t i) {
    (void)S;
    double d = PyFloat_AsDouble(o);
    if (d == -1.0 && PyErr_Occurred()) return -1;
    ((fmi2Real *)v)[i] = d;
    return 0;
}
static int conv_int(Instance *S, PyObject *o, void *v, size_t i) {
    (void)S;
    long d = PyLong_AsLong(o);
    if (d == -1 && PyErr_Occurred()) return -1;
    if (d > INT32_MAX || d < INT32_MIN) {
        PyErr_SetString(PyExc_OverflowError, "an Integer value does not fit in 32 bits");
        return -1;
    }
    ((fmi2Integer *)v)[i] = (fmi2Integer)d;
    return 0;
}
static int conv_bool(Instance *S, PyObject *o, void *v, size_t i) {
    (void)S;
    int b = PyObject_IsTrue(o);
    if (b < 0) return -1;
    ((fmi2Boolean *)v)[i] = b ? fmi2True : fmi2False;
    return 0;
}
static int conv_str(Instance *S, PyObject *o, void *v, size_t i) {
    /* the UTF-8 buffer lives as long as S->strings holds the str */
    if (!PyUnicode_Check(o)) {
        PyErr_SetString(PyExc_TypeError, "a String value must be str");
        return -1;
    }
    const char *s = PyUnicode_AsUTF8(o);
    if (!s) return -1;
    if (PyList_Append(S->strings, o) < 0) return -1;
    ((fmi2String *)v)[i] = s;
    return 0;
}

#define GET_FUNCTION(F, T, METHOD, CONV, NATIVE, BEFORE)                                            \
    fmi2Status F(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) {             \
        BEGIN(F, GET_MASK);                                                                           \
        if (nvr == 0) return fmi2OK;                                                                  \
        NOT_NULL(vr, F);                                                                              \
        NOT_NULL(value, F);                                                                           \
        NATIVE;                                                                                       \
        GIL_ENTER;                                                                                    \
        BEFORE;                                                                                       \
        status = get_values(S, #F, S->METHOD, vr, nvr, value, CONV);                                 \
        GIL_LEAVE;                                                                                    \
        return finish(S, status);                                                                     \
    }

GET_FUNCTION(fmi2GetReal, fmi2Real, m_get_real, conv_real,
             if (S->n_get_real && S->n_get_real(S->native_ctx, vr, (int64_t)nvr, value) == 0) return fmi2OK, (void)0)
GET_FUNCTION(fmi2GetInteger, fmi2Integer, m_get_integer, conv_int,
             if (S->n_get_int && S->n_get_int(S->native_ctx, vr, (int64_t)nvr, value) == 0) return fmi2OK, (void)0)
GET_FUNCTION(fmi2GetBoolean, fmi2Boolean, m_get_boolean, conv_bool, (void)0, (void)0)
/* the strings of the last fmi2GetString stay alive until the next one */
GET_FUNCTION(fmi2GetString, fmi2String, m_get_string, conv_str, (void)0, Py_XSETREF(S->strings, PyList_New(0));
             if (!S->strings) { status = py_error(S, "fmi2GetString"); GIL_LEAVE; return finish(S, status); })

/* set: the values boxed one by one (box returns a new reference or NULL) */
typedef PyObject *(*box_t)(const void *values, size_t i);

static PyObject *box_real(const void *v, size_t i) { return PyFloat_FromDouble(((const fmi2Real *)v)[i]); }
static PyObject *box_int(const void *v, size_t i) { return PyLong_FromLong(((const fmi2Integer *)v)[i]); }
static PyObject *box_bool(const void *v, size_t i) { return PyBool_FromLong(((const fmi2Boolean *)v)[i]); }
static PyObject *box_str(const void *v, size_t i) {
    /* invalid UTF-8 becomes surrogate escapes; the slave reports it with the parameter's name; NULL -> None */
    const char *s = ((const fmi2String *)v)[i];
    if (!s) Py_RETURN_NONE;
    return PyUnicode_DecodeUTF8(s, (Py_ssize_t)strlen(s), "surrogateescape");
}

static fmi2Status set_values(Instance *S, const char *fn, PyObject *m, const fmi2ValueReference vr[], size_t nvr,
                             const void *value, box_t box) {
    fmi2Status status = fmi2OK;
    GIL_ENTER;
    PyObject *t = vr_tuple(vr, nvr);
    PyObject *v = PyTuple_New((Py_ssize_t)nvr);
    for (size_t i = 0; v && i < nvr; i++) {
        PyObject *o = box(value, i);
        if (!o) {
            Py_CLEAR(v);
            break;
        }
        PyTuple_SET_ITEM(v, (Py_ssize_t)i, o);
    }
    if (t && v) {
        PyObject *args[2] = {t, v};
        PyObject *r = call(S, fn, m, args, 2, &status);
        Py_XDECREF(r);
    } else {
        status = py_error(S, fn);
    }
    Py_XDECREF(t);
    Py_XDECREF(v);
    GIL_LEAVE;
    return status;
}

#define SET_FUNCTION(F, T, METHOD, BOX, NATIVE)                                                     \
    fmi2Status F(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const T value[]) {       \
        BEGIN(F, SET_MASK);                                                                           \
        if (nvr == 0) return fmi2OK;                                                                  \
        NOT_NULL(vr, F);                                                                              \
        NOT_NULL(value, F);                                                                           \
        NATIVE;                                                                                       \
        status = set_values(S, #F, S->METHOD, vr, nvr, value, BOX);                                  \
        return finish(S, status);                                                                     \
    }

SET_FUNCTION(fmi2SetReal, fmi2Real, m_set_real, box_real,
             if (S->n_set_real && S->n_set_real(S->native_ctx, vr, (int64_t)nvr, value) == 0) return fmi2OK)
SET_FUNCTION(fmi2SetInteger, fmi2Integer, m_set_integer, box_int, (void)0)
SET_FUNCTION(fmi2SetBoolean, fmi2Boolean, m_set_boolean, box_bool, (void)0)
SET_FUNCTION(fmi2SetString, fmi2String, m_set_string, box_str, (void)0)

/* ------------------------------------------------------------------------------------- FMU state */
static State *as_state(Instance *S, fmi2FMUstate p, const char *fn) {
    State *st = (State *)p;
    if (!st || st->magic != STATE_MAGIC) {
        log_error(S, "%s: the FMUstate is not one of this FMU's (NULL, freed, or from another FMU)", fn);
        return NULL;
    }
    return st;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2GetFMUstate, S_ANY);
    NOT_NULL(FMUstate, fmi2GetFMUstate);
    State *st = NULL;
    if (*FMUstate) {
        st = as_state(S, *FMUstate, "fmi2GetFMUstate");
        if (!st) return finish(S, fmi2Error);
    }
    GIL_ENTER;
    PyObject *obj = call_method(S, "fmi2GetFMUstate", &status, "get_state", NULL);
    if (obj) {
        if (!st) {
            st = calloc(1, sizeof(State));
            if (st) st->magic = STATE_MAGIC;
        }
        if (st) {
            Py_XSETREF(st->obj, obj);
            Py_CLEAR(st->blob);
            st->owner = S;
            *FMUstate = st;
        } else {
            Py_DECREF(obj);
            log_error(S, "fmi2GetFMUstate: out of memory");
            status = fmi2Error;
        }
    }
    GIL_LEAVE;
    return finish(S, status);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN(fmi2SetFMUstate, S_ANY);
    State *st = as_state(S, FMUstate, "fmi2SetFMUstate");
    if (!st) return finish(S, fmi2Error);
    GIL_ENTER;
    PyObject *mode = call_method(S, "fmi2SetFMUstate", &status, "set_state", "(O)", st->obj);
    if (mode) {
        /* the runtime returns the FMI state the restored instance is in */
        const char *m = PyUnicode_Check(mode) ? PyUnicode_AsUTF8(mode) : "";
        int ns = strcmp(m, "instantiated") == 0 ? S_INSTANTIATED
                 : strcmp(m, "initialization") == 0 ? S_INIT
                 : strcmp(m, "terminated") == 0 ? S_TERMINATED
                                                : S_STEP_COMPLETE;
        S->state = ns;
        Py_DECREF(mode);
        PyObject *t = PyObject_CallMethod(S->py, "time", NULL);
        if (t) S->last_successful_time = PyFloat_AsDouble(t);
        Py_XDECREF(t);
        PyErr_Clear();
    }
    refresh_native(S);
    GIL_LEAVE;
    return finish(S, status);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2FreeFMUstate, S_ANY);
    NOT_NULL(FMUstate, fmi2FreeFMUstate);
    if (!*FMUstate) return fmi2OK;
    State *st = as_state(S, *FMUstate, "fmi2FreeFMUstate");
    if (!st) return finish(S, fmi2Error);
    GIL_ENTER;
    Py_CLEAR(st->obj);
    Py_CLEAR(st->blob);
    GIL_LEAVE;
    st->magic = 0;
    free(st);
    *FMUstate = NULL;
    return status;
}

static fmi2Status blob_of(Instance *S, State *st, const char *fn) {
    fmi2Status status = fmi2OK;
    if (st->blob) return status;
    PyObject *b = call_method(S, fn, &status, "serialize", "(O)", st->obj);
    if (b && !PyBytes_Check(b)) {
        Py_DECREF(b);
        log_error(S, "%s: internal error: the serialized state is not bytes", fn);
        return fmi2Error;
    }
    st->blob = b;
    return status;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN(fmi2SerializedFMUstateSize, S_ANY);
    NOT_NULL(size, fmi2SerializedFMUstateSize);
    State *st = as_state(S, FMUstate, "fmi2SerializedFMUstateSize");
    if (!st) return finish(S, fmi2Error);
    GIL_ENTER;
    status = blob_of(S, st, "fmi2SerializedFMUstateSize");
    if (st->blob) *size = (size_t)PyBytes_GET_SIZE(st->blob);
    GIL_LEAVE;
    return finish(S, status);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN(fmi2SerializeFMUstate, S_ANY);
    NOT_NULL(serializedState, fmi2SerializeFMUstate);
    State *st = as_state(S, FMUstate, "fmi2SerializeFMUstate");
    if (!st) return finish(S, fmi2Error);
    GIL_ENTER;
    status = blob_of(S, st, "fmi2SerializeFMUstate");
    if (st->blob) {
        size_t n = (size_t)PyBytes_GET_SIZE(st->blob);
        if (size < n) {
            log_error(S, "fmi2SerializeFMUstate: size %zu is smaller than fmi2SerializedFMUstateSize's %zu", size, n);
            status = fmi2Error;
        } else {
            memcpy(serializedState, PyBytes_AS_STRING(st->blob), n);
        }
    }
    GIL_LEAVE;
    return finish(S, status);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2DeSerializeFMUstate, S_ANY);
    NOT_NULL(FMUstate, fmi2DeSerializeFMUstate);
    if (size > 0) NOT_NULL(serializedState, fmi2DeSerializeFMUstate);
    State *old = NULL;
    if (*FMUstate) {
        old = as_state(S, *FMUstate, "fmi2DeSerializeFMUstate");
        if (!old) return finish(S, fmi2Error);
    }
    GIL_ENTER;
    PyObject *b = PyBytes_FromStringAndSize(size ? serializedState : "", (Py_ssize_t)size);
    PyObject *obj = b ? call_method(S, "fmi2DeSerializeFMUstate", &status, "deserialize", "(O)", b) : NULL;
    if (!b) status = py_error(S, "fmi2DeSerializeFMUstate");
    if (obj) {
        State *st = old ? old : calloc(1, sizeof(State));
        if (st) {
            st->magic = STATE_MAGIC;
            st->owner = S;
            Py_XSETREF(st->obj, obj);
            Py_XSETREF(st->blob, b);
            b = NULL;
            *FMUstate = st;
        } else {
            Py_DECREF(obj);
            log_error(S, "fmi2DeSerializeFMUstate: out of memory");
            status = fmi2Error;
        }
    }
    Py_XDECREF(b);
    GIL_LEAVE;
    return finish(S, status);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    BEGIN(fmi2GetDirectionalDerivative, S_ANY);
    (void)status;
    log_error(S, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative is false)");
    return finish(S, fmi2Error);
}

/* ---------------------------------------------------------------------------- FMI 2.0: co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN(fmi2SetRealInputDerivatives, S_ANY);
    (void)status;
    log_error(S, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs is false: inputs are held "
                 "constant over a communication step)");
    return finish(S, fmi2Error);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN(fmi2GetRealOutputDerivatives, S_ANY);
    (void)status;
    log_error(S, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder is 0)");
    return finish(S, fmi2Error);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN(fmi2DoStep, S_STEPPING);
    /* FMI 2.0 2.1.6: with a defined stopTime, computing past it is fmi2Error (a master's accumulated time may
     * overshoot by round-off: 1e-9 relative is allowed) */
    if (S->stop_time_defined && currentCommunicationPoint + communicationStepSize >
                                    S->stop_time + 1e-9 * (fabs(S->stop_time) > 1.0 ? fabs(S->stop_time) : 1.0)) {
        log_error(S, "fmi2DoStep: the step from t = %.17g to %.17g goes past stopTime = %.17g (fmi2SetupExperiment)",
                  currentCommunicationPoint, currentCommunicationPoint + communicationStepSize, S->stop_time);
        return finish(S, fmi2Error);
    }
    /* native path: 0 = done, 1 = done and the slave has something to log, < 0 = not handled (Python decides) */
    int code = -1;
    if (S->n_step) code = S->n_step(S->native_ctx, currentCommunicationPoint, communicationStepSize);
    if (code != 0) {
        GIL_ENTER;
        if (code > 0) {
            PyObject *r = call_method(S, "fmi2DoStep", &status, "after_native_step", "(idd)", code,
                                      currentCommunicationPoint, communicationStepSize);
            Py_XDECREF(r);
        } else {
            PyObject *args[3];
            args[0] = PyFloat_FromDouble(currentCommunicationPoint);
            args[1] = PyFloat_FromDouble(communicationStepSize);
            args[2] = noSetFMUStatePriorToCurrentPoint ? Py_True : Py_False;
            PyObject *r = (args[0] && args[1]) ? call(S, "fmi2DoStep", S->m_do_step, args, 3, &status) : NULL;
            if (!args[0] || !args[1]) status = py_error(S, "fmi2DoStep");
            Py_XDECREF(args[0]);
            Py_XDECREF(args[1]);
            Py_XDECREF(r);
        }
        GIL_LEAVE;
    }
    S->last_step_status = status;
    if (status <= fmi2Warning) {
        S->state = S_STEP_COMPLETE;
        S->last_successful_time = currentCommunicationPoint + communicationStepSize;
    } else if (status == fmi2Discard) {
        S->state = S_STEP_FAILED;
    }
    return finish(S, status);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN(fmi2CancelStep, S_ANY);
    (void)status;
    log_error(S, "fmi2CancelStep: no step is pending (fmi2DoStep never returns fmi2Pending)");
    return finish(S, fmi2Error);
}

#define STATUS_MASK (S_STEPPING | S_TERMINATED | S_ERROR)

static fmi2Status status_kind_error(Instance *S, const char *fn, fmi2StatusKind s) {
    if ((int)s < (int)fmi2DoStepStatus || (int)s > (int)fmi2Terminated) {
        log_error(S, "%s: invalid fmi2StatusKind %d", fn, (int)s);
        return finish(S, fmi2Error);
    }
    static const char *names[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime", "fmi2Terminated"};
    static const char *types[] = {"fmi2GetStatus", "fmi2GetStringStatus", "fmi2GetRealStatus", "fmi2GetBooleanStatus"};
    /* a status this FMU cannot give: fmi2Discard, as FMI 2.0 says (not an error of the instance) */
    logf_(S, fmi2Discard, "logStatusDiscard", "%s: %s is not available here (it is answered by %s)", fn, names[s],
          types[s]);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN(fmi2GetStatus, STATUS_MASK);
    NOT_NULL(value, fmi2GetStatus);
    if (s != fmi2DoStepStatus) return status_kind_error(S, "fmi2GetStatus", s);
    /* no step is ever asynchronous: the status of the last fmi2DoStep */
    *value = S->last_step_status;
    return status;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(fmi2GetRealStatus, STATUS_MASK);
    NOT_NULL(value, fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime) return status_kind_error(S, "fmi2GetRealStatus", s);
    *value = S->last_successful_time;
    return status;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN(fmi2GetIntegerStatus, STATUS_MASK);
    NOT_NULL(value, fmi2GetIntegerStatus);
    (void)status;
    if ((int)s < (int)fmi2DoStepStatus || (int)s > (int)fmi2Terminated) return status_kind_error(S, "fmi2GetIntegerStatus", s);
    logf_(S, fmi2Discard, "logStatusDiscard", "fmi2GetIntegerStatus: FMI 2.0 defines no Integer status");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN(fmi2GetBooleanStatus, STATUS_MASK);
    NOT_NULL(value, fmi2GetBooleanStatus);
    if (s != fmi2Terminated) return status_kind_error(S, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the slave never asks to end the simulation */
    return status;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN(fmi2GetStringStatus, STATUS_MASK);
    NOT_NULL(value, fmi2GetStringStatus);
    (void)status;
    /* fmi2PendingStatus: only meaningful while a step is pending, which never happens */
    if (s == fmi2PendingStatus) {
        logf_(S, fmi2Discard, "logStatusDiscard", "fmi2GetStringStatus: no step is pending");
        return fmi2Discard;
    }
    return status_kind_error(S, "fmi2GetStringStatus", s);
}
