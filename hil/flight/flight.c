/* SpacecraftFlight.fmu as an FMI 3.0 model (fmu_model.h) for the one FMI 3.0 glue: the flight computer as
 * an FMI-LS-BUS CAN network FMU (network abstraction, one bus terminal). Its body is the bench's Python
 * flight software (hil.flight.network_node), run in the importing process's own interpreter: the FMU is
 * loaded from Python (fmpy, or a co-simulation tool fmpy runs) and takes the interpreter's lock for each
 * call into it. Rx_Data is read in the discrete-state update, where a SYNC runs the control step; its
 * answer waits on Tx_Clock. A step only advances time. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

enum { VR_RX_DATA = 1001, VR_RX_CLOCK = 1002, VR_TX_DATA = 1003, VR_TX_CLOCK = 1004 };

struct FmuModel {
    PyObject *node;    /* hil.flight.network_node.FlightNetworkNode */
    PyObject *rx;      /* bytes: the Rx_Data last set */
    bool rx_clock;     /* Rx_Clock set active in this event mode */
    PyObject *queued;  /* bytes: operations waiting on Tx_Clock */
    PyObject *handed;  /* bytes: what was last handed out on Tx_Data, alive until the next hand-out */
};

const bool FMU_EVENT_MODE = true;
const char FMU_KIND[] = "the flight computer's: co-simulation, a bus terminal and the time only";

static const char *said(char *why, int why_size, const char *format, const char *detail) {
    snprintf(why, (size_t)why_size, format, detail);
    return why;
}

/* The Python exception just raised, said in `why` and cleared (the interpreter's lock held). */
static const char *python_failed(char *why, int why_size) {
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyObject *text = value ? PyObject_Str(value) : NULL;
    const char *message = text ? PyUnicode_AsUTF8(text) : NULL;
    snprintf(why, (size_t)why_size, "the flight software raised %s: %s",
             type ? ((PyTypeObject *)type)->tp_name : "an error", message ? message : "(no message)");
    Py_XDECREF(text);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
    PyErr_Clear();
    return why;
}

static void release(FmuModel *m) {
    Py_XDECREF(m->node);
    Py_XDECREF(m->rx);
    Py_XDECREF(m->queued);
    Py_XDECREF(m->handed);
    free(m);
}

FmuModel *fmu_new(const char *resource_path, char *why, int why_size) {
    if (!resource_path) {
        said(why, why_size, "%s", "needs a resource path (the scenario it flies is shipped there)");
        return NULL;
    }
    if (!Py_IsInitialized()) {
        said(why, why_size, "%s", "the flight software runs in the importer's Python interpreter: load this FMU "
                                  "from Python");
        return NULL;
    }
    FmuModel *m = calloc(1, sizeof(FmuModel));
    if (!m) return NULL;
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *module = PyImport_ImportModule("hil.flight.network_node");
    m->node = module ? PyObject_CallMethod(module, "FlightNetworkNode", "s", resource_path) : NULL;
    Py_XDECREF(module);
    m->queued = m->node ? PyBytes_FromStringAndSize(NULL, 0) : NULL;
    if (!m->node || !m->queued) {
        python_failed(why, why_size);
        release(m);
        m = NULL;
    }
    PyGILState_Release(lock);
    return m;
}

void fmu_free(FmuModel *m) {
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *closed = PyObject_CallMethod(m->node, "close", NULL);
    if (!closed) PyErr_Clear();
    Py_XDECREF(closed);
    release(m);
    PyGILState_Release(lock);
}

const char *fmu_reset(FmuModel *m, char *why, int why_size) {
    (void)m;
    return said(why, why_size, "%s", "the flight software is not reset: instantiate the FMU again");
}

const char *fmu_initialize(FmuModel *m, double time, char *why, int why_size) {
    (void)m, (void)time, (void)why, (void)why_size;
    return NULL;
}

const char *fmu_step(FmuModel *m, double t, double H, bool *lost, bool *event, char *why, int why_size) {
    (void)m, (void)t;
    *lost = *event = false;
    if (H > 0) return NULL;
    snprintf(why, (size_t)why_size, "communicationStepSize %g must be positive", H);
    return why;
}

void fmu_variable_name(unsigned vr, char *out, int size) {
    const char *name = vr == VR_RX_DATA ? "Rx_Data" : vr == VR_RX_CLOCK ? "Rx_Clock" : vr == VR_TX_DATA ? "Tx_Data"
                       : vr == VR_TX_CLOCK ? "Tx_Clock" : NULL;
    if (name) snprintf(out, (size_t)size, "%s", name);
    else snprintf(out, (size_t)size, "value reference %u", vr);
}

static const char *none(unsigned vr, const char *type, char *why, int why_size) {
    snprintf(why, (size_t)why_size, "no %s variable %u (the flight computer's FMU has the time and its bus "
             "terminal only)", type, vr);
    return why;
}

const char *fmu_get_float64(const FmuModel *m, unsigned vr, double *value, char *why, int why_size) {
    (void)m, (void)value;
    return none(vr, "Float64", why, why_size);
}

const char *fmu_set_float64(FmuModel *m, Phase phase, unsigned vr, double value, char *why, int why_size) {
    (void)m, (void)phase, (void)value;
    return none(vr, "settable Float64", why, why_size);
}

const char *fmu_get_int32(const FmuModel *m, unsigned vr, int *value, char *why, int why_size) {
    (void)m, (void)value;
    return none(vr, "Int32", why, why_size);
}

const char *fmu_set_int32(FmuModel *m, Phase phase, unsigned vr, int value, char *why, int why_size) {
    (void)m, (void)phase, (void)value;
    return none(vr, "Int32", why, why_size);
}

const char *fmu_get_boolean(const FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    (void)m, (void)value;
    return none(vr, "Boolean", why, why_size);
}

const char *fmu_get_clock(FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    if (vr != VR_TX_CLOCK) return said(why, why_size, "only Tx_Clock (%s) is an output clock", "1004");
    *value = PyBytes_GET_SIZE(m->queued) > 0;
    return NULL;
}

const char *fmu_set_clock(FmuModel *m, unsigned vr, bool value, char *why, int why_size) {
    if (vr != VR_RX_CLOCK) return said(why, why_size, "only Rx_Clock (%s) is an input clock", "1002");
    m->rx_clock = value;
    return NULL;
}

const char *fmu_get_binary(FmuModel *m, unsigned vr, const uint8_t **value, size_t *size, char *why, int why_size) {
    if (vr != VR_TX_DATA) return said(why, why_size, "only Tx_Data (%s) is a Binary output", "1003");
    PyGILState_STATE lock = PyGILState_Ensure();
    const char *bad = NULL;
    PyObject *empty = PyBytes_FromStringAndSize(NULL, 0);
    if (!empty) {
        bad = python_failed(why, why_size);
    } else {
        Py_XSETREF(m->handed, m->queued);
        m->queued = empty;
        *value = (const uint8_t *)PyBytes_AS_STRING(m->handed);
        *size = (size_t)PyBytes_GET_SIZE(m->handed);
    }
    PyGILState_Release(lock);
    return bad;
}

const char *fmu_set_binary(FmuModel *m, unsigned vr, const uint8_t *value, size_t size, char *why, int why_size) {
    if (vr != VR_RX_DATA) return said(why, why_size, "only Rx_Data (%s) is a Binary input", "1001");
    PyGILState_STATE lock = PyGILState_Ensure();
    Py_XSETREF(m->rx, PyBytes_FromStringAndSize((const char *)value, (Py_ssize_t)size));
    const char *bad = m->rx ? NULL : python_failed(why, why_size);
    PyGILState_Release(lock);
    return bad;
}

const char *fmu_update_discrete_states(FmuModel *m, char *why, int why_size) {
    if (!m->rx_clock || !m->rx) return NULL;
    m->rx_clock = false;
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *answer = PyObject_CallMethod(m->node, "receive", "O", m->rx);
    Py_CLEAR(m->rx);
    if (answer) PyBytes_Concat(&m->queued, answer);
    Py_XDECREF(answer);
    const char *bad = answer && m->queued ? NULL : python_failed(why, why_size);
    PyGILState_Release(lock);
    return bad;
}

void fmu_enter_step_mode(FmuModel *m) { m->rx_clock = false; }
