/* hil.icd._framecodec: one frame's encode and decode on the hot path, in C, from the frame's table that
 * hil.icd.packing builds out of the DBC at first use (each field's bits, sign, scale, offset and ranges; the
 * CRC's table and the id's part of it). The arithmetic is cantools' own, operation for operation, in
 * IEEE doubles as CPython does it (built with -ffp-contract=off: no fused multiply-add), so the bytes and
 * the values, their types included, are cantools' to the bit. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#define FRAME_BYTES 8
#define COUNTER_SHIFT 52

typedef struct {
    PyObject *name;       /* the signal's name, the key of its value */
    int start, length;    /* little endian (Intel) bits start .. start + length - 1 */
    bool is_signed;
    bool is_integer;      /* the value an int: raw * scale + offset in integers, as cantools keeps ints */
    bool is_payload;      /* encoded from the caller's values and range-checked on decode (not E2E) */
    double scale, offset; /* physical = raw * scale + offset; raw = round((physical - offset) / scale) */
    long long integer_scale, integer_offset;
    double low, high;     /* the encode range; a decoded value is in range within low - slack .. high + slack */
    double decode_low, decode_high;
} Field;

typedef struct {
    PyObject_VAR_HEAD
    PyObject *name;    /* the frame's name, for _beyond's message */
    PyObject *beyond;  /* hil.icd.packing._beyond: a value outside its range refused, or clamped */
    PyObject *bad_crc; /* the very object hil.icd.packing.BAD_CRC */
    uint8_t crc_table[256];
    uint8_t crc_seed;  /* the CRC's state after the frame id's two bytes */
    Py_ssize_t count;
    Field fields[];
} Packer;

static uint8_t frame_crc(const Packer *packer, const uint8_t *data) {
    uint8_t crc = packer->crc_seed;
    for (int k = 0; k < FRAME_BYTES - 1; k++) crc = packer->crc_table[crc ^ data[k]];
    return crc ^ 0xFF;
}

static uint64_t mask(int length) { return length >= 64 ? ~0ULL : (1ULL << length) - 1; }

static int packer_traverse(Packer *self, visitproc visit, void *arg) {
    Py_VISIT(self->beyond); /* a function: its module can hold this packer */
    return 0;
}

static int packer_clear(Packer *self) {
    Py_CLEAR(self->beyond);
    return 0;
}

static void packer_dealloc(Packer *self) {
    PyObject_GC_UnTrack(self);
    packer_clear(self);
    Py_XDECREF(self->name);
    Py_XDECREF(self->bad_crc);
    for (Py_ssize_t k = 0; k < self->count; k++) Py_XDECREF(self->fields[k].name);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Packer(name, crc_seed, crc_table, fields, beyond, bad_crc); each field a tuple (name, start, length,
 * is_signed, is_integer, is_payload, scale, offset, low, high, decode_low, decode_high). */
static PyObject *packer_new(PyTypeObject *type, PyObject *args, PyObject *kwargs) {
    PyObject *name, *fields, *beyond, *bad_crc;
    int crc_seed;
    Py_buffer table;
    if (kwargs && PyDict_GET_SIZE(kwargs)) {
        PyErr_SetString(PyExc_TypeError, "Packer takes positional arguments only");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "Uiy*O!OU", &name, &crc_seed, &table, &PyTuple_Type, &fields, &beyond, &bad_crc))
        return NULL;
    if (table.len != 256) {
        PyBuffer_Release(&table);
        PyErr_SetString(PyExc_ValueError, "the CRC table has 256 entries");
        return NULL;
    }
    Py_ssize_t count = PyTuple_GET_SIZE(fields);
    Packer *self = (Packer *)type->tp_alloc(type, count);
    if (!self) {
        PyBuffer_Release(&table);
        return NULL;
    }
    memcpy(self->crc_table, table.buf, 256);
    PyBuffer_Release(&table);
    self->crc_seed = (uint8_t)crc_seed;
    Py_INCREF(name);
    self->name = name;
    Py_INCREF(beyond);
    self->beyond = beyond;
    Py_INCREF(bad_crc);
    self->bad_crc = bad_crc;
    for (Py_ssize_t k = 0; k < count; k++) {
        Field *f = &self->fields[k];
        int is_signed, is_integer, is_payload;
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(fields, k), "Uiipppdddddd", &f->name, &f->start, &f->length,
                              &is_signed, &is_integer, &is_payload, &f->scale, &f->offset, &f->low, &f->high,
                              &f->decode_low, &f->decode_high)) {
            Py_DECREF(self); /* frees the fields parsed so far (count), not this one: its name is borrowed */
            return NULL;
        }
        if (f->start < 0 || f->length < 1 || f->start + f->length > 64) {
            Py_DECREF(self);
            PyErr_SetString(PyExc_ValueError, "a field lies within the frame's 64 bits");
            return NULL;
        }
        Py_INCREF(f->name);
        self->count = k + 1;
        f->is_signed = is_signed, f->is_integer = is_integer, f->is_payload = is_payload;
        f->integer_scale = (long long)f->scale, f->integer_offset = (long long)f->offset;
    }
    return (PyObject *)self;
}

/* float(value), as the Python float() takes it: a float as it is, anything else converted. */
static int physical(PyObject *value, double *out) {
    if (PyFloat_CheckExact(value)) {
        *out = PyFloat_AS_DOUBLE(value);
        return 0;
    }
    PyObject *number = PyNumber_Float(value);
    if (!number) return -1;
    *out = PyFloat_AS_DOUBLE(number);
    Py_DECREF(number);
    return 0;
}

/* A value outside its range, through _beyond(frame, signal, value, low, high, clamp, clamped): it raises
 * cantools' EncodeError or returns the limit. */
static int beyond(Packer *self, const Field *f, double *value, PyObject *clamp, PyObject *clamped) {
    if (!self->beyond) {
        PyErr_SetString(PyExc_RuntimeError, "the frame's packer is being torn down");
        return -1;
    }
    PyObject *result = PyObject_CallFunction(self->beyond, "OOdddOO", self->name, f->name, *value, f->low, f->high,
                                             clamp, clamped);
    if (!result) return -1;
    int failed = physical(result, value);
    Py_DECREF(result);
    return failed;
}

/* encode(signals, counter, clamp, clamped): the frame's 8 bytes (a bytearray), its CRC last. */
static PyObject *packer_encode(Packer *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "encode(signals, counter, clamp, clamped)");
        return NULL;
    }
    long counter = PyLong_AsLong(args[1]);
    if (counter == -1 && PyErr_Occurred()) return NULL;
    if (counter < 0 || counter > 15) {
        PyErr_SetString(PyExc_ValueError, "the alive counter is 0-15");
        return NULL;
    }
    uint64_t word = (uint64_t)counter << COUNTER_SHIFT;
    for (Py_ssize_t k = 0; k < self->count; k++) {
        const Field *f = &self->fields[k];
        if (!f->is_payload) continue;
        PyObject *item = PyObject_GetItem(args[0], f->name);
        if (!item) return NULL;
        double value;
        int failed = physical(item, &value);
        Py_DECREF(item);
        if (failed) return NULL;
        if (!(f->low <= value && value <= f->high) && beyond(self, f, &value, args[2], args[3])) return NULL;
        int64_t raw = (int64_t)nearbyint((value - f->offset) / f->scale); /* cantools' round(), half to even */
        word |= ((uint64_t)raw & mask(f->length)) << f->start;
    }
    uint8_t data[FRAME_BYTES];
    for (int k = 0; k < FRAME_BYTES; k++) data[k] = (uint8_t)(word >> (8 * k));
    data[FRAME_BYTES - 1] = frame_crc(self, data);
    return PyByteArray_FromStringAndSize((const char *)data, FRAME_BYTES);
}

/* decode(data): every field's value by name (a dict), BAD_CRC, or "out of range: " and the signals. */
static PyObject *packer_decode(Packer *self, PyObject *data) {
    Py_buffer view;
    if (PyObject_GetBuffer(data, &view, PyBUF_SIMPLE)) return NULL;
    if (view.len != FRAME_BYTES) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_ValueError, "a frame's data is 8 bytes");
        return NULL;
    }
    uint8_t bytes[FRAME_BYTES];
    memcpy(bytes, view.buf, FRAME_BYTES);
    PyBuffer_Release(&view);
    if (bytes[FRAME_BYTES - 1] != frame_crc(self, bytes)) return Py_NewRef(self->bad_crc);
    uint64_t word = 0;
    for (int k = 0; k < FRAME_BYTES; k++) word |= (uint64_t)bytes[k] << (8 * k);
    PyObject *values = PyDict_New();
    if (!values) return NULL;
    PyObject *outside = NULL; /* the names of the values outside their range, if any */
    for (Py_ssize_t k = 0; k < self->count; k++) {
        const Field *f = &self->fields[k];
        uint64_t bits = (word >> f->start) & mask(f->length);
        int64_t raw = f->is_signed && f->length < 64 && (bits >> (f->length - 1)) & 1
                          ? (int64_t)bits - ((int64_t)1 << f->length) : (int64_t)bits;
        double number;
        PyObject *value;
        if (f->is_integer) {
            long long integer = raw * f->integer_scale + f->integer_offset;
            number = (double)integer;
            value = PyLong_FromLongLong(integer);
        } else {
            number = (double)raw * f->scale + f->offset;
            value = PyFloat_FromDouble(number);
        }
        if (!value || PyDict_SetItem(values, f->name, value)) {
            Py_XDECREF(value);
            goto fail;
        }
        Py_DECREF(value);
        if (f->is_payload && !(f->decode_low <= number && number <= f->decode_high)) {
            if (!outside && !(outside = PyList_New(0))) goto fail;
            if (PyList_Append(outside, f->name)) goto fail;
        }
    }
    if (!outside) return values;
    Py_DECREF(values);
    PyObject *separator = PyUnicode_FromString(", ");
    PyObject *names = separator ? PyUnicode_Join(separator, outside) : NULL;
    Py_XDECREF(separator);
    Py_DECREF(outside);
    if (!names) return NULL;
    PyObject *reason = PyUnicode_FromFormat("out of range: %U", names);
    Py_DECREF(names);
    return reason;
fail:
    Py_DECREF(values);
    Py_XDECREF(outside);
    return NULL;
}

static PyMethodDef packer_methods[] = {
    {"encode", (PyCFunction)(void (*)(void))packer_encode, METH_FASTCALL,
     "encode(signals, counter, clamp, clamped): the frame's 8 bytes, its alive counter and CRC in place."},
    {"decode", (PyCFunction)packer_decode, METH_O,
     "decode(data): every signal's value by name, BAD_CRC, or 'out of range: ' and the signals."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject PackerType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "hil.icd._framecodec.Packer",
    .tp_doc = "One frame's encode and decode, from its table.",
    .tp_basicsize = sizeof(Packer),
    .tp_itemsize = sizeof(Field),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_new = packer_new,
    .tp_dealloc = (destructor)packer_dealloc,
    .tp_traverse = (traverseproc)packer_traverse,
    .tp_clear = (inquiry)packer_clear,
    .tp_methods = packer_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, .m_name = "hil.icd._framecodec",
    .m_doc = "One frame's encode and decode on the hot path, from a table hil.icd.packing builds out of the DBC.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__framecodec(void) {
    if (PyType_Ready(&PackerType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    if (PyModule_AddObjectRef(m, "Packer", (PyObject *)&PackerType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
