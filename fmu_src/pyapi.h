/* The part of the CPython C API that binding.c uses, reached at run time through dlsym, so that one
 * binary runs under every CPython from 3.10 on without Python.h, without DT_NEEDED on libpython and
 * without a RUNPATH.
 *
 * Only functions that every CPython 3.10-3.13 exports are used, and only through their function form
 * (the Py_INCREF / PyTuple_GET_ITEM / PyUnicode_Check macros of Python.h read object layouts that differ
 * between versions and builds: here they are the functions Py_IncRef, PyTuple_GetItem and
 * PyObject_IsInstance with the exported type objects). All are in the stable ABI (Py_LIMITED_API
 * 3.10), which every Windows python3X.dll exports too (binding.c loads that one, not the forwarder
 * python3.dll: platform.h says why). */
#ifndef HGP_PYAPI_H
#define HGP_PYAPI_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "platform.h"

typedef struct _object PyObject;
typedef intptr_t Py_ssize_t;
typedef int PyGILState_STATE; /* an enum in CPython: int-sized */
typedef struct _ts PyThreadState;

/* X(return type, name, parameters): every function binding.c calls */
#define HGP_PY_FUNCTIONS(X)                                                                            \
    X(int, Py_IsInitialized, (void))                                                                   \
    X(const char *, Py_GetVersion, (void))                                                             \
    X(void, Py_InitializeEx, (int))                                                                    \
    X(void, Py_IncRef, (PyObject *))                                                                   \
    X(void, Py_DecRef, (PyObject *))                                                                   \
    X(PyGILState_STATE, PyGILState_Ensure, (void))                                                     \
    X(void, PyGILState_Release, (PyGILState_STATE))                                                    \
    X(PyThreadState *, PyEval_SaveThread, (void))                                                      \
    X(PyObject *, PyEval_GetBuiltins, (void))                                                          \
    X(PyObject *, Py_CompileString, (const char *, const char *, int))                                 \
    X(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *))                               \
    X(PyObject *, PyImport_ImportModule, (const char *))                                               \
    X(void, PyErr_Clear, (void))                                                                       \
    X(PyObject *, PyErr_Occurred, (void))                                                              \
    X(void, PyErr_SetString, (PyObject *, const char *))                                               \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                                      \
    X(void, PyErr_NormalizeException, (PyObject **, PyObject **, PyObject **))                         \
    X(int, PyException_SetTraceback, (PyObject *, PyObject *))                                         \
    X(void, PyErr_SetInterrupt, (void))                                                                \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                                  \
    X(PyObject *, PyObject_Call, (PyObject *, PyObject *, PyObject *))                                 \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *))                                       \
    X(PyObject *, PyObject_CallMethod, (PyObject *, const char *, const char *, ...))                  \
    X(PyObject *, PyObject_CallFunction, (PyObject *, const char *, ...))                              \
    X(PyObject *, Py_VaBuildValue, (const char *, va_list))                                            \
    X(PyObject *, PyObject_Str, (PyObject *))                                                          \
    X(int, PyObject_IsTrue, (PyObject *))                                                              \
    X(int, PyObject_IsInstance, (PyObject *, PyObject *))                                              \
    X(PyObject *, PyTuple_New, (Py_ssize_t))                                                           \
    X(Py_ssize_t, PyTuple_Size, (PyObject *))                                                          \
    X(PyObject *, PyTuple_GetItem, (PyObject *, Py_ssize_t))                                           \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *))                                      \
    X(PyObject *, PyList_New, (Py_ssize_t))                                                            \
    X(Py_ssize_t, PyList_Size, (PyObject *))                                                           \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t))                                            \
    X(int, PyList_Append, (PyObject *, PyObject *))                                                    \
    X(int, PyList_SetSlice, (PyObject *, Py_ssize_t, Py_ssize_t, PyObject *))                          \
    X(PyObject *, PySequence_Tuple, (PyObject *))                                                      \
    X(int, PySequence_Contains, (PyObject *, PyObject *))                                              \
    X(PyObject *, PyDict_New, (void))                                                                  \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))                               \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *))                                    \
    X(PyObject *, PyLong_FromLong, (long))                                                             \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                                            \
    X(long, PyLong_AsLong, (PyObject *))                                                               \
    X(void *, PyLong_AsVoidPtr, (PyObject *))                                                          \
    X(PyObject *, PyFloat_FromDouble, (double))                                                        \
    X(double, PyFloat_AsDouble, (PyObject *))                                                          \
    X(PyObject *, PyBool_FromLong, (long))                                                             \
    X(PyObject *, PyUnicode_FromString, (const char *))                                                \
    X(PyObject *, PyUnicode_DecodeUTF8, (const char *, Py_ssize_t, const char *))                      \
    X(PyObject *, PyUnicode_DecodeFSDefault, (const char *))                                           \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *))                               \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t))                               \
    X(char *, PyBytes_AsString, (PyObject *))                                                          \
    X(Py_ssize_t, PyBytes_Size, (PyObject *))

/* X(name of the exported object): type objects and singletons (their address is the object) */
#define HGP_PY_OBJECTS(X) X(PyUnicode_Type) X(PyList_Type) X(PyTuple_Type) X(PyBytes_Type) \
    X(_Py_NoneStruct) X(_Py_TrueStruct) X(_Py_FalseStruct)
/* X(name of the exported PyObject * variable) */
#define HGP_PY_POINTERS(X) X(PyExc_TypeError) X(PyExc_OverflowError)

#define HGP_FN_FIELD(ret, name, args) ret(*name) args;
#define HGP_OBJ_FIELD(name) PyObject *name;
typedef struct {
    HGP_PY_FUNCTIONS(HGP_FN_FIELD)
    HGP_PY_OBJECTS(HGP_OBJ_FIELD)
    HGP_PY_POINTERS(HGP_OBJ_FIELD)
} PyApi;

static PyApi hgp_py;

#define HGP_LOAD_FN(ret, name, args)                                       \
    *(void **)(&hgp_py.name) = hgp_sym(h, #name);                            \
    if (!hgp_py.name) return #name;
#define HGP_LOAD_OBJ(name)                                                 \
    hgp_py.name = (PyObject *)hgp_sym(h, #name);                             \
    if (!hgp_py.name) return #name;
#define HGP_LOAD_PTR(name)                                                 \
    {                                                                      \
        PyObject **p_ = (PyObject **)hgp_sym(h, #name);                      \
        if (!p_) return #name;                                             \
        hgp_py.name = *p_;                                                 \
    }
/* every function and object of the lists above from the handle: NULL, or the name of the first one missing */
static const char *hgp_load_api(void *h) {
    HGP_PY_FUNCTIONS(HGP_LOAD_FN)
    HGP_PY_OBJECTS(HGP_LOAD_OBJ)
    return NULL;
}
/* the exception variables (set once the interpreter runs) */
static const char *hgp_load_api_pointers(void *h) {
    HGP_PY_POINTERS(HGP_LOAD_PTR)
    return NULL;
}

/* the names binding.c uses, as in Python.h */
#define Py_IsInitialized hgp_py.Py_IsInitialized
#define Py_GetVersion hgp_py.Py_GetVersion
#define Py_InitializeEx hgp_py.Py_InitializeEx
#define PyGILState_Ensure hgp_py.PyGILState_Ensure
#define PyGILState_Release hgp_py.PyGILState_Release
#define PyEval_SaveThread hgp_py.PyEval_SaveThread
#define PyEval_GetBuiltins hgp_py.PyEval_GetBuiltins
#define Py_CompileString hgp_py.Py_CompileString
#define PyEval_EvalCode hgp_py.PyEval_EvalCode
#define PyImport_ImportModule hgp_py.PyImport_ImportModule
#define PyErr_Clear hgp_py.PyErr_Clear
#define PyErr_Occurred hgp_py.PyErr_Occurred
#define PyErr_SetString hgp_py.PyErr_SetString
#define PyErr_Fetch hgp_py.PyErr_Fetch
#define PyErr_NormalizeException hgp_py.PyErr_NormalizeException
#define PyException_SetTraceback hgp_py.PyException_SetTraceback
#define PyErr_SetInterrupt hgp_py.PyErr_SetInterrupt
#define PyObject_GetAttrString hgp_py.PyObject_GetAttrString
#define PyObject_Call hgp_py.PyObject_Call
#define PyObject_CallObject hgp_py.PyObject_CallObject
#define PyObject_CallMethod hgp_py.PyObject_CallMethod
#define PyObject_CallFunction hgp_py.PyObject_CallFunction
#define Py_VaBuildValue hgp_py.Py_VaBuildValue
#define PyObject_Str hgp_py.PyObject_Str
#define PyObject_IsTrue hgp_py.PyObject_IsTrue
#define PyTuple_New hgp_py.PyTuple_New
#define PyTuple_GetItem hgp_py.PyTuple_GetItem
#define PyTuple_Size hgp_py.PyTuple_Size
#define PyTuple_SetItem hgp_py.PyTuple_SetItem
#define PyList_Size hgp_py.PyList_Size
#define PyList_GetItem hgp_py.PyList_GetItem
#define PyBytes_Size hgp_py.PyBytes_Size
#define PyBytes_AsString hgp_py.PyBytes_AsString
#define PyList_New hgp_py.PyList_New
#define PyList_Append hgp_py.PyList_Append
#define PyList_SetSlice hgp_py.PyList_SetSlice
#define PySequence_Tuple hgp_py.PySequence_Tuple
#define PySequence_Contains hgp_py.PySequence_Contains
#define PyDict_New hgp_py.PyDict_New
#define PyDict_SetItemString hgp_py.PyDict_SetItemString
#define PyDict_GetItemString hgp_py.PyDict_GetItemString
#define PyLong_FromLong hgp_py.PyLong_FromLong
#define PyLong_FromUnsignedLong hgp_py.PyLong_FromUnsignedLong
#define PyLong_AsLong hgp_py.PyLong_AsLong
#define PyLong_AsVoidPtr hgp_py.PyLong_AsVoidPtr
#define PyFloat_FromDouble hgp_py.PyFloat_FromDouble
#define PyFloat_AsDouble hgp_py.PyFloat_AsDouble
#define PyBool_FromLong hgp_py.PyBool_FromLong
#define PyUnicode_FromString hgp_py.PyUnicode_FromString
#define PyUnicode_DecodeUTF8 hgp_py.PyUnicode_DecodeUTF8
#define PyUnicode_DecodeFSDefault hgp_py.PyUnicode_DecodeFSDefault
#define PyUnicode_AsUTF8(o) hgp_py.PyUnicode_AsUTF8AndSize((o), NULL)
#define PyBytes_FromStringAndSize hgp_py.PyBytes_FromStringAndSize

#define Py_file_input 257
#define Py_None (hgp_py._Py_NoneStruct)
#define Py_True (hgp_py._Py_TrueStruct)
#define Py_False (hgp_py._Py_FalseStruct)
#define PyExc_TypeError (hgp_py.PyExc_TypeError)
#define PyExc_OverflowError (hgp_py.PyExc_OverflowError)

/* the macros of Python.h, as calls of functions (Py_DecRef accepts NULL, as Py_XDECREF does) */
#define Py_INCREF(o) hgp_py.Py_IncRef((PyObject *)(o))
#define Py_XINCREF(o) hgp_py.Py_IncRef((PyObject *)(o))
#define Py_DECREF(o) hgp_py.Py_DecRef((PyObject *)(o))
#define Py_XDECREF(o) hgp_py.Py_DecRef((PyObject *)(o))
#define Py_CLEAR(op)                                  \
    do {                                              \
        PyObject *tmp_ = (PyObject *)(op);            \
        if (tmp_) {                                   \
            (op) = NULL;                              \
            hgp_py.Py_DecRef(tmp_);                   \
        }                                             \
    } while (0)
#define Py_XSETREF(dst, src)                          \
    do {                                              \
        PyObject *tmp_ = (PyObject *)(dst);           \
        (dst) = (src);                                \
        hgp_py.Py_DecRef(tmp_);                       \
    } while (0)
#define Py_RETURN_NONE return (hgp_py.Py_IncRef(Py_None), Py_None)
#define PyTuple_GET_ITEM(t, i) PyTuple_GetItem((t), (i))
#define PyTuple_GET_SIZE(t) PyTuple_Size(t)
#define PyTuple_SET_ITEM(t, i, o) PyTuple_SetItem((t), (i), (o))
#define PyList_GET_SIZE(l) PyList_Size(l)
#define PyList_GET_ITEM(l, i) PyList_GetItem((l), (i))
#define PyBytes_GET_SIZE(b) PyBytes_Size(b)
#define PyBytes_AS_STRING(b) PyBytes_AsString(b)
#define PyUnicode_Check(o) (hgp_py.PyObject_IsInstance((o), hgp_py.PyUnicode_Type) == 1)
#define PyList_Check(o) (hgp_py.PyObject_IsInstance((o), hgp_py.PyList_Type) == 1)
#define PyTuple_Check(o) (hgp_py.PyObject_IsInstance((o), hgp_py.PyTuple_Type) == 1)
#define PyBytes_Check(o) (hgp_py.PyObject_IsInstance((o), hgp_py.PyBytes_Type) == 1)

#endif
