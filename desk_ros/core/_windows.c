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
    (void)self;
    PyObject *time_o, *values_o, *grid_o, *horizon_o, *out_o;
    Py_ssize_t first;
    if (!PyArg_ParseTuple(args, "OOOOOn", &time_o, &values_o, &grid_o, &horizon_o, &out_o, &first))
        return NULL;
    Buffers b = {.count = 0};
    Py_buffer *tb, *vb, *gb, *hb = NULL, *ob;
    if (!(tb = take_view(&b, time_o, 0, 0, "time")) || !(vb = take_view(&b, values_o, 0, 0, "values"))
        || !(gb = take_view(&b, grid_o, 0, 0, "grid"))
        || (horizon_o != Py_None && !(hb = take_view(&b, horizon_o, 0, 0, "horizon")))
        || !(ob = take_view(&b, out_o, 1, 0, "out"))) {
        release(&b);
        return NULL;
    }
    Py_ssize_t n = tb->len / sizeof(double);
    Py_ssize_t points = gb->len / sizeof(double);
    int fits = n >= 1 && vb->ndim == 2 && vb->shape[0] == n && ob->ndim == 3 && gb->ndim == 2;
    Py_ssize_t rows = fits ? gb->shape[0] : 0, m = fits ? gb->shape[1] : 0;
    Py_ssize_t c = fits ? vb->shape[1] : 0, channels = fits ? ob->shape[2] : 0;
    if (!fits || ob->shape[0] != rows || ob->shape[1] != m || first < 0 || first + c > channels
        || (hb != NULL && hb->len / (Py_ssize_t)sizeof(double) != rows)) {
        PyErr_SetString(PyExc_ValueError, "interpolate: shapes do not fit");
        release(&b);
        return NULL;
    }
    const double *time = tb->buf, *values = vb->buf, *grid = gb->buf;
    const double *horizon = hb != NULL ? hb->buf : NULL;
    double *out = ob->buf;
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
    release(&b);
    Py_RETURN_NONE;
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
    (void)self;
    PyObject *objects[6];
    if (!PyArg_ParseTuple(args, "OOOOOO", &objects[0], &objects[1], &objects[2], &objects[3],
                          &objects[4], &objects[5]))
        return NULL;
    static const char *names[6] = {"windows", "angle_columns", "angle_centres",
                                   "position_columns", "position_centres", "position_scales"};
    Buffers b = {.count = 0};
    Py_buffer *v[6];
    for (int i = 0; i < 6; i++)
        if (!(v[i] = take_view(&b, objects[i], i == 0, i == 1 || i == 3, names[i]))) {
            release(&b);
            return NULL;
        }
    Py_ssize_t channels = v[0]->ndim ? v[0]->shape[v[0]->ndim - 1] : 0;
    Py_ssize_t angles = v[1]->len / sizeof(double), positions = v[3]->len / sizeof(double);
    if (channels == 0 || v[2]->len != v[1]->len || v[4]->len != v[3]->len
        || v[5]->len != v[3]->len) {
        PyErr_SetString(PyExc_ValueError, "calibrate: shapes do not fit");
        release(&b);
        return NULL;
    }
    const long long *angle_columns = v[1]->buf, *position_columns = v[3]->buf;
    int inside = 1;
    for (Py_ssize_t i = 0; i < angles; i++)
        inside = inside && angle_columns[i] >= 0 && angle_columns[i] < channels;
    for (Py_ssize_t i = 0; i < positions; i++)
        inside = inside && position_columns[i] >= 0 && position_columns[i] < channels;
    if (!inside) {
        PyErr_SetString(PyExc_ValueError, "calibrate: a column lies outside the channels");
        release(&b);
        return NULL;
    }
    const double *angle_centres = v[2]->buf, *position_centres = v[4]->buf, *scales = v[5]->buf;
    double *windows = v[0]->buf;
    Py_ssize_t samples = v[0]->len / sizeof(double) / channels;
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
    release(&b);
    Py_RETURN_NONE;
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
