/* Single draws of a numpy Generator through numpy's own C functions (the optional compiled
 * build: colearn_cli/compiled.py, setup.py; core/draws.py's `stream`).
 *
 * `Generator.random()`, `.standard_normal()` and `.exponential(scale)` for one value cost about
 * a microsecond each in argument handling, a dtype, the lock and the wrapping; a simulated
 * episode draws some 30. A Stream draws from the generator's own bit generator (its
 * `capsule`, the bitgen_t numpy's Generator itself uses) with the very functions the Generator
 * calls (random_standard_uniform, random_standard_normal, random_exponential of numpy's
 * libnpyrandom, which numpy ships for extensions to link): the same bits, the same arithmetic,
 * the same state afterwards, value for value. Any other attribute (integers, uniform, choice,
 * ...) is the generator's own, on the same bit generator. It takes no lock: a Stream and its
 * generator belong to one simulated participant, drawn from one thread.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "numpy/random/bitgen.h"
#include "numpy/random/distributions.h"

typedef struct {
    PyObject_HEAD
    bitgen_t *bitgen;
    PyObject *generator;
    PyObject *bit_generator;
    PyObject *capsule;
} Stream;

static void Stream_dealloc(Stream *self) {
    PyObject_GC_UnTrack(self);
    Py_CLEAR(self->generator);
    Py_CLEAR(self->bit_generator);
    Py_CLEAR(self->capsule);
    Py_TYPE(self)->tp_free((PyObject *)self);
}
static int Stream_traverse(Stream *self, visitproc visit, void *arg) {
    Py_VISIT(self->generator); Py_VISIT(self->bit_generator); Py_VISIT(self->capsule); return 0;
}
static int Stream_clear(Stream *self) {
    Py_CLEAR(self->generator);
    Py_CLEAR(self->bit_generator);
    Py_CLEAR(self->capsule);
    self->bitgen = NULL;
    return 0;
}

static int Stream_init(Stream *self, PyObject *args, PyObject *kw) {
    PyObject *gen;
    if (kw != NULL && PyDict_GET_SIZE(kw)) {
        PyErr_SetString(PyExc_TypeError, "Stream() takes no keyword arguments");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "O", &gen)) return -1;
    PyObject *bg = PyObject_GetAttrString(gen, "bit_generator");
    if (!bg) return -1;
    PyObject *cap = PyObject_GetAttrString(bg, "capsule");
    if (!cap) { Py_DECREF(bg); return -1; }
    bitgen_t *p = (bitgen_t *)PyCapsule_GetPointer(cap, "BitGenerator");
    if (!p) { Py_DECREF(bg); Py_DECREF(cap); return -1; }
    Py_INCREF(gen);
    Py_XSETREF(self->generator, gen);
    Py_XSETREF(self->bit_generator, bg);
    Py_XSETREF(self->capsule, cap);
    self->bitgen = p;
    return 0;
}
static PyObject *Stream_random(Stream *self, PyObject *unused) {
    if (self->bitgen == NULL) {
        PyErr_SetString(PyExc_ValueError, "Stream without a generator");
        return NULL;
    }
    return PyFloat_FromDouble(random_standard_uniform(self->bitgen));
}
static PyObject *Stream_standard_normal(Stream *self, PyObject *unused) {
    if (self->bitgen == NULL) {
        PyErr_SetString(PyExc_ValueError, "Stream without a generator");
        return NULL;
    }
    return PyFloat_FromDouble(random_standard_normal(self->bitgen));
}
static PyObject *Stream_exponential(Stream *self, PyObject *arg) {
    if (self->bitgen == NULL) {
        PyErr_SetString(PyExc_ValueError, "Stream without a generator");
        return NULL;
    }
    double scale = PyFloat_AsDouble(arg);
    if (scale == -1.0 && PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(random_exponential(self->bitgen, scale));
}
/* anything else: the generator's own (on the same bit generator) */
static PyObject *Stream_getattro(PyObject *self, PyObject *name) {
    PyObject *found = PyObject_GenericGetAttr(self, name);
    if (found != NULL || !PyErr_ExceptionMatches(PyExc_AttributeError)) return found;
    PyErr_Clear();
    return PyObject_GetAttr(((Stream *)self)->generator, name);
}

static PyMethodDef Stream_methods[] = {
    {"random", (PyCFunction)Stream_random, METH_NOARGS, "Generator.random()"},
    {"standard_normal", (PyCFunction)Stream_standard_normal, METH_NOARGS, "Generator.standard_normal()"},
    {"exponential", (PyCFunction)Stream_exponential, METH_O, "Generator.exponential(scale)"},
    {NULL}
};
static PyObject *Stream_get_bg(Stream *self, void *c) { Py_INCREF(self->bit_generator); return self->bit_generator; }
static PyObject *Stream_get_gen(Stream *self, void *c) { Py_INCREF(self->generator); return self->generator; }
static PyGetSetDef Stream_getset[] = {
    {"bit_generator", (getter)Stream_get_bg, NULL, NULL, NULL},
    {"generator", (getter)Stream_get_gen, NULL, NULL, NULL},
    {NULL}
};
static PyTypeObject StreamType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "colearn_cli.core._streams.Stream",
    .tp_doc = "Stream(generator): its random(), standard_normal(), exponential(scale) in C",
    .tp_getattro = Stream_getattro,
    .tp_basicsize = sizeof(Stream),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Stream_init,
    .tp_dealloc = (destructor)Stream_dealloc,
    .tp_traverse = (traverseproc)Stream_traverse,
    .tp_clear = (inquiry)Stream_clear,
    .tp_methods = Stream_methods,
    .tp_getset = Stream_getset,
};
static struct PyModuleDef mod = {PyModuleDef_HEAD_INIT, "colearn_cli.core._streams", "Single numpy Generator draws in C (core/draws.py: stream).", -1, NULL};
PyMODINIT_FUNC PyInit__streams(void) {
    if (PyType_Ready(&StreamType) < 0) return NULL;
    PyObject *m = PyModule_Create(&mod);
    if (!m) return NULL;
    Py_INCREF(&StreamType);
    PyModule_AddObject(m, "Stream", (PyObject *)&StreamType);
    return m;
}
