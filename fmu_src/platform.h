/* What binding.c needs of the operating system, for linux64 (POSIX) and win64 (Win32, built with
 * mingw-w64): loading a library and its symbols, finding a Python already in the process, running a
 * candidate Python once and reading its output, the process environment, and a lock. */
#ifndef HGP_PLATFORM_H
#define HGP_PLATFORM_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* why hgp_run_capture stopped a program: err, in one line */
static void hgp_capture_stopped(const char *why, int timeout_ms, size_t max_bytes, char *err, size_t n) {
    if (why[0] == 't')
        snprintf(err, n, "its check did not finish within %d s, so it was stopped (a slow machine or file system: "
                 "set HBM_CORE_PYTHON_TIMEOUT to more seconds)", timeout_ms / 1000);
    else if (why[0] == 's')
        snprintf(err, n, "its check wrote more than %zu KiB (a Python writes a few KiB), so it was stopped: it is "
                 "not a Python", max_bytes / 1024);
    else
        snprintf(err, n, "out of memory reading its check");
}

#ifdef _WIN32
#include <windows.h>
#include <io.h>

#define HGP_PATH_LIST_SEP ';'
static const char *const HGP_PYTHON_NAMES[] = {"python3.exe", "python.exe", NULL};
#define HGP_ON_PATH "python3.exe or python.exe on PATH"
#define HGP_FIX_EXAMPLE "py -m venv %USERPROFILE%\\hbm-venv && %USERPROFILE%\\hbm-venv\\Scripts\\pip install numpy " \
    "scipy numba; HBM_CORE_PYTHON=%USERPROFILE%\\hbm-venv\\Scripts\\python.exe"
#define HGP_NOT_EXECUTABLE "no such file"

typedef SRWLOCK hgp_lock_t;
#define HGP_LOCK_INIT SRWLOCK_INIT
static void hgp_lock(hgp_lock_t *l) { AcquireSRWLockExclusive(l); }
static void hgp_unlock(hgp_lock_t *l) { ReleaseSRWLockExclusive(l); }

/* path: the versioned python3X.dll the check names (UTF-8: the check runs with -X utf8). Not python3.dll,
 * the stable ABI's forwarder: its exports are resolved by loading python3X.dll through the default search
 * order, which finds it only with the Python's folder on PATH. LOAD_WITH_ALTERED_SEARCH_PATH (an absolute
 * path) searches the DLL's own folder for its imports (vcruntime140.dll) instead of the host's; the
 * extension modules later import python3X.dll by name and get this one, already loaded. */
static void *hgp_load_global(const char *path, char *err, size_t n) {
    wchar_t wpath[4096];
    if (!MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, wpath, 4096)) {
        snprintf(err, n, "its path is not UTF-8 or too long (error %lu)", (unsigned long)GetLastError());
        return NULL;
    }
    HMODULE h = LoadLibraryExW(wpath, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (!h) snprintf(err, n, "LoadLibrary error %lu", (unsigned long)GetLastError());
    return (void *)h;
}
static void *hgp_sym(void *h, const char *name) { return (void *)GetProcAddress((HMODULE)h, name); }

/* this library stays loaded for the life of the process (the interpreter refers to its code) */
static void hgp_pin_self(void *addr) {
    HMODULE h;
    GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_PIN, (LPCSTR)addr, &h);
}

/* a CPython already loaded in this process (a Python host): 1 and the handle of its python3X.dll */
static int hgp_python_in_process(void **handle, char *path, size_t n) {
    for (int minor = 30; minor >= 0; minor--) {
        char name[32];
        snprintf(name, sizeof name, "python3%d.dll", minor);
        HMODULE h = GetModuleHandleA(name);
        if (h) {
            if (!GetModuleFileNameA(h, path, (DWORD)n)) snprintf(path, n, "%s", name);
            *handle = (void *)h;
            return 1;
        }
    }
    return 0;
}

static int hgp_is_file(const char *path) {
    DWORD a = GetFileAttributesA(path);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}

static int hgp_is_executable(const char *path) {
    DWORD a = GetFileAttributesA(path);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}

/* run `exe -E -X utf8 -` with script on its stdin; returns its stdout (malloc'd), or NULL with err saying why:
 * it could not be started, it ran longer than timeout_ms in all, or it wrote more than max_bytes (it is
 * stopped then: a hanging or flooding program is never waited for, nor buffered without bound) */
static char *hgp_run_capture(const char *exe, const char *script, int timeout_ms, size_t max_bytes, char *err,
                             size_t n) {
    SECURITY_ATTRIBUTES sa = {sizeof sa, NULL, TRUE};
    HANDLE out_r, out_w, in_r, in_w;
    if (!CreatePipe(&out_r, &out_w, &sa, 0) || !CreatePipe(&in_r, &in_w, &sa, 0)) {
        snprintf(err, n, "CreatePipe error %lu", (unsigned long)GetLastError());
        return NULL;
    }
    SetHandleInformation(out_r, HANDLE_FLAG_INHERIT, 0);
    SetHandleInformation(in_w, HANDLE_FLAG_INHERIT, 0);
    STARTUPINFOA si;
    memset(&si, 0, sizeof si);
    si.cb = sizeof si;
    si.dwFlags = STARTF_USESTDHANDLES;
    si.hStdInput = in_r;
    si.hStdOutput = out_w;
    si.hStdError = INVALID_HANDLE_VALUE;
    PROCESS_INFORMATION pi;
    char cmd[4400];
    snprintf(cmd, sizeof cmd, "\"%s\" -E -X utf8 -", exe);
    BOOL ok = CreateProcessA(exe, cmd, NULL, NULL, TRUE, CREATE_NO_WINDOW, NULL, NULL, &si, &pi);
    CloseHandle(out_w);
    CloseHandle(in_r);
    if (!ok) {
        snprintf(err, n, "cannot run it (CreateProcess error %lu)", (unsigned long)GetLastError());
        CloseHandle(out_r);
        CloseHandle(in_w);
        return NULL;
    }
    DWORD w;
    WriteFile(in_w, script, (DWORD)strlen(script), &w, NULL);
    CloseHandle(in_w);
    char *buf = calloc(1, 1);
    size_t len = 0;
    char chunk[4096];
    ULONGLONG deadline = GetTickCount64() + (ULONGLONG)timeout_ms;
    const char *stopped = NULL;
    for (;;) {
        /* ReadFile would block: wait for bytes (or the end) without passing the deadline */
        DWORD avail = 0;
        if (!PeekNamedPipe(out_r, NULL, 0, NULL, &avail, NULL)) break;   /* closed: the program ended */
        if (avail == 0) {
            if (GetTickCount64() >= deadline) { stopped = "time"; break; }
            Sleep(5);
            continue;
        }
        DWORD k;
        if (!ReadFile(out_r, chunk, avail < sizeof chunk ? avail : sizeof chunk, &k, NULL) || k == 0) break;
        if (len + k > max_bytes) { stopped = "size"; break; }
        char *nb = buf ? realloc(buf, len + k + 1) : NULL;
        if (!nb) { stopped = "memory"; break; }
        buf = nb;
        memcpy(buf + len, chunk, k);
        len += k;
        buf[len] = 0;
    }
    CloseHandle(out_r);
    if (stopped || WaitForSingleObject(pi.hProcess, 2000) != WAIT_OBJECT_0) TerminateProcess(pi.hProcess, 1);
    CloseHandle(pi.hProcess);
    CloseHandle(pi.hThread);
    if (stopped) {
        free(buf);
        hgp_capture_stopped(stopped, timeout_ms, max_bytes, err, n);
        return NULL;
    }
    return buf;
}

/* the environment: the OS's and the C runtimes' copies (python3X.dll reads the UCRT's) */
static void hgp_setenv(const char *name, const char *value) {
    SetEnvironmentVariableA(name, value);
    _putenv_s(name, value ? value : "");
    HMODULE ucrt = GetModuleHandleA("ucrtbase.dll");
    typedef int (*putenv_s_t)(const char *, const char *);
    putenv_s_t f = ucrt ? (putenv_s_t)(void (*)(void))GetProcAddress(ucrt, "_putenv_s") : NULL;
    if (f) f(name, value ? value : "");
}
#define hgp_unsetenv(name) hgp_setenv((name), NULL)
#define hgp_environ _environ

/* Ctrl-C: nothing to keep (the interpreter installs no handler with Py_InitializeEx(0)) */
typedef int hgp_sigint_t;
static void hgp_sigint_save(hgp_sigint_t *s) { (void)s; }
static void hgp_sigint_restore(const hgp_sigint_t *s) { (void)s; }

#else /* POSIX */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define HGP_PATH_LIST_SEP ':'
static const char *const HGP_PYTHON_NAMES[] = {"python3", NULL};
#define HGP_ON_PATH "python3 on PATH"
#define HGP_FIX_EXAMPLE "python3 -m venv ~/hbm-venv && ~/hbm-venv/bin/pip install numpy scipy numba; " \
    "HBM_CORE_PYTHON=~/hbm-venv/bin/python"
#define HGP_NOT_EXECUTABLE strerror(errno)

typedef pthread_mutex_t hgp_lock_t;
#define HGP_LOCK_INIT PTHREAD_MUTEX_INITIALIZER
static void hgp_lock(hgp_lock_t *l) { pthread_mutex_lock(l); }
static void hgp_unlock(hgp_lock_t *l) { pthread_mutex_unlock(l); }

/* RTLD_GLOBAL: extension modules (numpy) resolve the interpreter's symbols globally */
static void *hgp_load_global(const char *path, char *err, size_t n) {
    void *h = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
    if (!h) snprintf(err, n, "%s", dlerror());
    return h;
}
static void *hgp_sym(void *h, const char *name) { return dlsym(h, name); }

static void hgp_pin_self(void *addr) {
    Dl_info info;
    if (dladdr(addr, &info) && info.dli_fname) dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}

/* (RTLD_DEFAULT is NULL on glibc: hence the separate flag) */
static int hgp_python_in_process(void **handle, char *path, size_t n) {
    void *sym = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!sym) return 0;
    Dl_info info;
    snprintf(path, n, "%s", dladdr(sym, &info) && info.dli_fname ? info.dli_fname : "?");
    *handle = RTLD_DEFAULT;
    return 1;
}

static int hgp_is_executable(const char *path) { return access(path, X_OK) == 0; }

static long long hgp_now_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (long long)t.tv_sec * 1000 + t.tv_nsec / 1000000;
}

/* run `exe -E -X utf8 -c script`; returns its stdout (malloc'd), or NULL with err saying why: it could not
 * be started, it ran longer than timeout_ms in all (not per read: a program that writes a byte now and
 * then is stopped too), or it wrote more than max_bytes (a flood is never buffered without bound) */
static char *hgp_run_capture(const char *exe, const char *script, int timeout_ms, size_t max_bytes, char *err,
                             size_t n) {
    extern char **environ;
    int fd[2];
    if (pipe(fd) != 0) {
        snprintf(err, n, "pipe failed (%s)", strerror(errno));
        return NULL;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 1);
    posix_spawn_file_actions_addclose(&fa, fd[0]);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    char *argv[] = {(char *)exe, "-E", "-X", "utf8", "-c", (char *)script, NULL};
    pid_t pid;
    int rc = posix_spawn(&pid, exe, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(fd[1]);
    if (rc != 0) {
        close(fd[0]);
        snprintf(err, n, "cannot run it (%s)", strerror(rc));
        return NULL;
    }
    char *out = calloc(1, 1);
    size_t len = 0;
    char buf[4096];
    long long deadline = hgp_now_ms() + timeout_ms;
    const char *stopped = NULL;
    for (;;) {
        long long left = deadline - hgp_now_ms();
        if (left <= 0) { stopped = "time"; break; }
        struct pollfd pfd = {fd[0], POLLIN, 0};
        int r = poll(&pfd, 1, (int)left);
        if (r < 0 && errno == EINTR) continue;
        if (r == 0) { stopped = "time"; break; }
        if (r < 0) break;
        ssize_t k = read(fd[0], buf, sizeof buf);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) break;
        if (len + (size_t)k > max_bytes) { stopped = "size"; break; }
        char *nb = out ? realloc(out, len + (size_t)k + 1) : NULL;
        if (!nb) { stopped = "memory"; break; }
        out = nb;
        memcpy(out + len, buf, (size_t)k);
        len += (size_t)k;
        out[len] = 0;
    }
    close(fd[0]);
    if (stopped) kill(pid, SIGKILL);
    int wst = 0;
    while (waitpid(pid, &wst, 0) < 0 && errno == EINTR) {
    }
    if (stopped) {
        free(out);
        hgp_capture_stopped(stopped, timeout_ms, max_bytes, err, n);
        return NULL;
    }
    return out;
}

static int hgp_is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static void hgp_setenv(const char *name, const char *value) { setenv(name, value, 1); }
#define hgp_unsetenv(name) unsetenv(name)
extern char **environ;
#define hgp_environ environ

/* Python's signal module, when first imported (numpy, scipy and numba import it), installs its own
 * SIGINT handler where it finds SIG_DFL: a C host would then no longer stop on Ctrl-C. Keep the host's. */
typedef struct sigaction hgp_sigint_t;
static void hgp_sigint_save(hgp_sigint_t *s) { sigaction(SIGINT, NULL, s); }
static void hgp_sigint_restore(const hgp_sigint_t *s) { sigaction(SIGINT, s, NULL); }
#endif

#endif
