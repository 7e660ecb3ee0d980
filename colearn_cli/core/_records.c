/* The frozen records' constructor in C (the optional compiled build: colearn_cli/compiled.py,
 * setup.py; core/records.py's fast_init).
 *
 * fast_init gives each hot frozen, slotted dataclass a `__new__` that fills its slots; from the
 * sources that is a generated Python function (a frame, an object of a twin class, one store a
 * field and a `__class__` assignment), some 2.5 k instructions a record, and an episode builds
 * about 55. `record_new(cls, names, defaults, factories)` is the same `__new__` as one C call:
 * it allocates the record (the class's own tp_alloc) and writes each field into its slot (the
 * offsets of the class's own member descriptors), the arguments bound as Python binds them
 * (positional, then by keyword, then the field's default or its default factory). The record is
 * what the Python `__new__` makes: the same class, the same field values; its __init__ is
 * object's, which leaves them as they are.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    PyTypeObject *cls;   /* the record class (subclasses have the same slots first) */
    PyObject *names;     /* tuple of the fields' names, in order */
    PyObject *defaults;  /* tuple: the default of each field, or NULL-like None marker */
    PyObject *factories; /* tuple: the default factory of each field, or None */
    PyObject *missing;   /* the marker for "no default" (dataclasses.MISSING) */
    Py_ssize_t n;
    Py_ssize_t *offsets;
} RecordNew;

static void RecordNew_dealloc(RecordNew *self) {
    PyObject_GC_UnTrack(self);
    Py_CLEAR(self->cls);
    Py_CLEAR(self->names);
    Py_CLEAR(self->defaults);
    Py_CLEAR(self->factories);
    Py_CLEAR(self->missing);
    PyMem_Free(self->offsets);
    PyObject_GC_Del(self);
}

static int RecordNew_traverse(RecordNew *self, visitproc visit, void *arg) {
    Py_VISIT(self->cls);
    Py_VISIT(self->names);
    Py_VISIT(self->defaults);
    Py_VISIT(self->factories);
    Py_VISIT(self->missing);
    return 0;
}

static int RecordNew_clear(RecordNew *self) {
    Py_CLEAR(self->cls);
    Py_CLEAR(self->names);
    Py_CLEAR(self->defaults);
    Py_CLEAR(self->factories);
    Py_CLEAR(self->missing);
    return 0;
}

/* __new__(cls, *args, **kwargs) as a vectorcall: args[0] is the class being instantiated */
static PyObject *RecordNew_call(RecordNew *self, PyObject *const *args, size_t nargsf,
                                PyObject *kwnames) {
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    Py_ssize_t nkw = kwnames == NULL ? 0 : PyTuple_GET_SIZE(kwnames);
    Py_ssize_t n = self->n, i, k;
    if (self->cls == NULL) {
        PyErr_SetString(PyExc_TypeError, "record constructor without a class");
        return NULL;
    }
    if (nargs < 1 || !PyType_Check(args[0]) ||
        !PyType_IsSubtype((PyTypeObject *)args[0], self->cls)) {
        PyErr_Format(PyExc_TypeError, "%s.__new__(X): X is not a subtype of %s",
                     self->cls->tp_name, self->cls->tp_name);
        return NULL;
    }
    PyTypeObject *type = (PyTypeObject *)args[0];
    args++;
    nargs--;
    if (nargs > n) {
        PyErr_Format(PyExc_TypeError, "%s() takes %zd positional arguments but %zd were given",
                     self->cls->tp_name, n, nargs);
        return NULL;
    }
    /* every keyword must name a field not given by position */
    for (k = 0; k < nkw; k++) {
        PyObject *key = PyTuple_GET_ITEM(kwnames, k);
        for (i = 0; i < n; i++) {
            int eq = PyObject_RichCompareBool(key, PyTuple_GET_ITEM(self->names, i), Py_EQ);
            if (eq < 0) return NULL;
            if (eq) break;
        }
        if (i == n) {
            PyErr_Format(PyExc_TypeError, "%s() got an unexpected keyword argument '%U'",
                         self->cls->tp_name, key);
            return NULL;
        }
        if (i < nargs) {
            PyErr_Format(PyExc_TypeError, "%s() got multiple values for argument '%U'",
                         self->cls->tp_name, key);
            return NULL;
        }
    }
    PyObject *obj = type->tp_alloc(type, 0);
    if (obj == NULL) return NULL;
    for (i = 0; i < n; i++) {
        PyObject *value = NULL;
        if (i < nargs) {
            value = Py_NewRef(args[i]);
        } else {
            PyObject *name = PyTuple_GET_ITEM(self->names, i);
            for (k = 0; k < nkw; k++) {
                PyObject *key = PyTuple_GET_ITEM(kwnames, k);
                int eq = key == name ? 1 : PyObject_RichCompareBool(key, name, Py_EQ);
                if (eq < 0) goto fail;
                if (eq) {
                    value = Py_NewRef(args[nargs + k]);
                    break;
                }
            }
            if (value == NULL) {
                PyObject *factory = PyTuple_GET_ITEM(self->factories, i);
                PyObject *dflt = PyTuple_GET_ITEM(self->defaults, i);
                if (factory != Py_None) {
                    value = PyObject_CallNoArgs(factory);
                    if (value == NULL) goto fail;
                } else if (dflt != self->missing) {
                    value = Py_NewRef(dflt);
                } else {
                    PyErr_Format(PyExc_TypeError,
                                 "%s.__new__() missing 1 required positional argument: '%U'",
                                 self->cls->tp_name, name);
                    goto fail;
                }
            }
        }
        PyObject **slot = (PyObject **)((char *)obj + self->offsets[i]);
        Py_XSETREF(*slot, value);
    }
    return obj;
fail:
    Py_DECREF(obj);
    return NULL;
}

static PyTypeObject RecordNewType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "colearn_cli.core._records.RecordNew",
    .tp_doc = "a frozen record's __new__ in C (core/records.py: fast_init)",
    .tp_basicsize = sizeof(RecordNew),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_vectorcall_offset = offsetof(RecordNew, vectorcall),
    .tp_call = PyVectorcall_Call,
    .tp_dealloc = (destructor)RecordNew_dealloc,
    .tp_traverse = (traverseproc)RecordNew_traverse,
    .tp_clear = (inquiry)RecordNew_clear,
};

/* record_new(cls, names, defaults, factories, missing): the __new__ of a fast_init record */
static PyObject *record_new(PyObject *module, PyObject *args) {
    PyObject *cls, *names, *defaults, *factories, *missing;
    if (!PyArg_ParseTuple(args, "O!O!O!O!O:record_new", &PyType_Type, &cls, &PyTuple_Type,
                          &names, &PyTuple_Type, &defaults, &PyTuple_Type, &factories,
                          &missing))
        return NULL;
    Py_ssize_t n = PyTuple_GET_SIZE(names), i;
    if (PyTuple_GET_SIZE(defaults) != n || PyTuple_GET_SIZE(factories) != n) {
        PyErr_SetString(PyExc_ValueError, "names, defaults and factories differ in length");
        return NULL;
    }
    Py_ssize_t *offsets = PyMem_Calloc(n ? n : 1, sizeof(Py_ssize_t));
    if (offsets == NULL) return PyErr_NoMemory();
    for (i = 0; i < n; i++) {
        PyObject *name = PyTuple_GET_ITEM(names, i);
        PyObject *descr = PyDict_GetItemWithError(((PyTypeObject *)cls)->tp_dict, name);
        if (descr == NULL || !Py_IS_TYPE(descr, &PyMemberDescr_Type)) {
            PyMem_Free(offsets);
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_TypeError, "%R is not a slot of %R", name, cls);
            return NULL;
        }
        PyMemberDef *member = ((PyMemberDescrObject *)descr)->d_member;
        if (member->type != T_OBJECT_EX || (member->flags & READONLY)) {
            PyMem_Free(offsets);
            PyErr_Format(PyExc_TypeError, "%R of %R is not a plain object slot", name, cls);
            return NULL;
        }
        offsets[i] = member->offset;
    }
    RecordNew *self = PyObject_GC_New(RecordNew, &RecordNewType);
    if (self == NULL) {
        PyMem_Free(offsets);
        return NULL;
    }
    self->vectorcall = (vectorcallfunc)RecordNew_call;
    self->cls = (PyTypeObject *)Py_NewRef(cls);
    self->names = Py_NewRef(names);
    self->defaults = Py_NewRef(defaults);
    self->factories = Py_NewRef(factories);
    self->missing = Py_NewRef(missing);
    self->n = n;
    self->offsets = offsets;
    PyObject_GC_Track(self);
    return (PyObject *)self;
}

static PyMethodDef module_methods[] = {
    {"record_new", record_new, METH_VARARGS,
     "record_new(cls, names, defaults, factories, missing): a fast_init record's __new__"},
    {NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "colearn_cli.core._records",
    "The frozen records' __new__ in C (core/records.py: fast_init).", -1, module_methods,
};

PyMODINIT_FUNC PyInit__records(void) {
    if (PyType_Ready(&RecordNewType) < 0) return NULL;
    return PyModule_Create(&module_def);
}
