/* Copyright 2026 The desk_ros authors
 * SPDX-License-Identifier: Apache-2.0
 *
 * The per-window arithmetic of desk_ros.core.features in compiled code: linear interpolation
 * of one arm's samples onto a window's time grid, and the calibration of resampled windows.
 * Each function does, value for value, the operations numpy did before it (same order, no
 * fused multiply-add), so its results are the same to the bit; features.py is its only caller
 * and checks shapes and types first. Plain C API and the buffer protocol: no numpy headers.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "_buffers.h"

/* numpy's maximum / minimum: a NaN on either side gives NaN */
static inline double at_least(double v, double floor_) { return (v >= floor_ || isnan(v)) ? v : floor_; }
static inline double at_most(double v, double ceiling) { return (v <= ceiling || isnan(v)) ? v : ceiling; }

/* Index of the first time greater than t (numpy.searchsorted(..., side='right')). */
static inline Py_ssize_t after(const double *time, Py_ssize_t n, double t)
{
    Py_ssize_t low = 0, high = n;
    while (low < high) {
        Py_ssize_t middle = low + (high - low) / 2;
        if (time[middle] <= t)
            low = middle + 1;
        else
            high = middle;
    }
    return low;
}

PyDoc_STRVAR(interpolate_doc,
    "interpolate(time, values, grid, horizon, out, first_channel)\n\n"
    "Write the samples (time (n,), values (n, c)) linearly interpolated at grid (rows, m) into\n"
    "out (rows, m, channels) at channels first_channel .. first_channel + c; horizon (rows,)\n"
    "or None: a sample later than its row's horizon counts as not yet received.");

static PyObject *interpolate(PyObject *self, PyObject *args)
{
    PyObject *time_o, *values_o, *grid_o, *horizon_o, *out_o;
    Py_ssize_t first;
    if (!PyArg_ParseTuple(args, "OOOOOn", &time_o, &values_o, &grid_o, &horizon_o, &out_o, &first))
        return NULL;
    Py_buffer tb, vb, gb, hb, ob;
    int have_horizon = horizon_o != Py_None, got = 0;
    if (get_doubles(time_o, &tb, 0, "time") < 0) goto fail;
    got = 1;
    if (get_doubles(values_o, &vb, 0, "values") < 0) goto fail;
    got = 2;
    if (get_doubles(grid_o, &gb, 0, "grid") < 0) goto fail;
    got = 3;
    if (have_horizon && get_doubles(horizon_o, &hb, 0, "horizon") < 0) goto fail;
    got = 4;
    if (get_doubles(out_o, &ob, 1, "out") < 0) goto fail;
    got = 5;

    Py_ssize_t n = tb.len / sizeof(double);
    Py_ssize_t points = gb.len / sizeof(double);
    if (n < 1 || vb.ndim != 2 || vb.shape[0] != n || ob.ndim != 3 || gb.ndim != 2) {
        PyErr_SetString(PyExc_ValueError, "interpolate: shapes do not fit");
        goto fail;
    }
    Py_ssize_t rows = gb.shape[0], m = gb.shape[1], c = vb.shape[1], channels = ob.shape[2];
    if (ob.shape[0] != rows || ob.shape[1] != m || first < 0 || first + c > channels
        || (have_horizon && hb.len / (Py_ssize_t)sizeof(double) != rows)) {
        PyErr_SetString(PyExc_ValueError, "interpolate: shapes do not fit");
        goto fail;
    }
    const double *time = tb.buf, *values = vb.buf, *grid = gb.buf;
    const double *horizon = have_horizon ? hb.buf : NULL;
    double *out = ob.buf;
    for (Py_ssize_t p = 0; p < points; p++) {
        double *target = out + p * channels + first;
        if (n == 1) {
            for (Py_ssize_t k = 0; k < c; k++)
                target[k] = values[k];
            continue;
        }
        double g = grid[p];
        Py_ssize_t upper = after(time, n, g);
        upper = upper < 1 ? 1 : (upper > n - 1 ? n - 1 : upper);
        Py_ssize_t lower = upper - 1;
        double t0 = time[lower], t1 = time[upper];
        double weight = g - t0;
        weight /= t1 - t0;
        weight = at_most(at_least(weight, 0.0), 1.0);
        if (horizon != NULL && t1 > horizon[p / m])
            weight = 0.0;
        const double *v0 = values + lower * c, *v1 = values + upper * c;
        for (Py_ssize_t k = 0; k < c; k++) {
            double v = v1[k] - v0[k];
            v *= weight;
            v += v0[k];
            target[k] = v;
        }
    }
    PyBuffer_Release(&ob);
    if (have_horizon) PyBuffer_Release(&hb);
    PyBuffer_Release(&gb);
    PyBuffer_Release(&vb);
    PyBuffer_Release(&tb);
    Py_RETURN_NONE;
fail:
    if (got >= 5) PyBuffer_Release(&ob);
    if (got >= 4 && have_horizon) PyBuffer_Release(&hb);
    if (got >= 3) PyBuffer_Release(&gb);
    if (got >= 2) PyBuffer_Release(&vb);
    if (got >= 1) PyBuffer_Release(&tb);
    return NULL;
}

/* numpy.remainder of doubles (npy_divmod's modulus): fmod, moved to the divisor's sign */
static inline double remainder_of(double a, double b)
{
    double mod = fmod(a, b);
    if (!b)
        return mod;
    if (mod) {
        if ((b < 0) != (mod < 0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

PyDoc_STRVAR(calibrate_doc,
    "calibrate(windows, angle_columns, angle_centres, position_columns, position_centres,\n"
    "          position_scales)\n\n"
    "In place on windows (..., channels): each angle column wrapped into its centre +- pi\n"
    "(centre + remainder(angle - centre + pi, 2 pi) - pi), each position column standardised\n"
    "((value - centre) / scale). Columns are int64 indices into the last axis.");

static PyObject *calibrate(PyObject *self, PyObject *args)
{
    PyObject *objects[6];
    if (!PyArg_ParseTuple(args, "OOOOOO", &objects[0], &objects[1], &objects[2], &objects[3],
                          &objects[4], &objects[5]))
        return NULL;
    static const char *names[6] = {"windows", "angle_columns", "angle_centres",
                                   "position_columns", "position_centres", "position_scales"};
    Py_buffer b[6];
    int got = 0;
    for (; got < 6; got++)
        if (get_values(objects[got], &b[got], got == 0, got == 1 || got == 3, names[got]) < 0)
            goto fail;
    Py_ssize_t channels = b[0].ndim ? b[0].shape[b[0].ndim - 1] : 0;
    Py_ssize_t angles = b[1].len / sizeof(double), positions = b[3].len / sizeof(double);
    if (channels == 0 || b[2].len != b[1].len || b[4].len != b[3].len || b[5].len != b[3].len) {
        PyErr_SetString(PyExc_ValueError, "calibrate: shapes do not fit");
        goto fail;
    }
    const long long *angle_columns = b[1].buf, *position_columns = b[3].buf;
    for (Py_ssize_t i = 0; i < angles; i++)
        if (!(angle_columns[i] >= 0 && angle_columns[i] < channels)) goto bad_column;
    for (Py_ssize_t i = 0; i < positions; i++)
        if (!(position_columns[i] >= 0 && position_columns[i] < channels)) goto bad_column;
    const double *angle_centres = b[2].buf, *position_centres = b[4].buf, *scales = b[5].buf;
    double *windows = b[0].buf;
    Py_ssize_t samples = b[0].len / sizeof(double) / channels;
    const double pi = 3.141592653589793, turn = 2 * 3.141592653589793;
    for (Py_ssize_t s = 0; s < samples; s++) {
        double *row = windows + s * channels;
        for (Py_ssize_t i = 0; i < angles; i++) {
            double *value = row + angle_columns[i];
            double centre = angle_centres[i];
            double shifted = remainder_of(*value - centre + pi, turn);
            *value = centre + shifted - pi;
        }
        for (Py_ssize_t i = 0; i < positions; i++) {
            double *value = row + position_columns[i];
            *value = (*value - position_centres[i]) / scales[i];
        }
    }
    for (int i = 0; i < 6; i++)
        PyBuffer_Release(&b[i]);
    Py_RETURN_NONE;
bad_column:
    PyErr_SetString(PyExc_ValueError, "calibrate: a column lies outside the channels");
fail:
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&b[i]);
    return NULL;
}

static PyMethodDef methods[] = {
    {"interpolate", interpolate, METH_VARARGS, interpolate_doc},
    {"calibrate", calibrate, METH_VARARGS, calibrate_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_windows",
    "Interpolation and calibration of windows, value for value as numpy computes them.", -1,
    methods,
};

PyMODINIT_FUNC PyInit__windows(void) { return PyModule_Create(&module); }
