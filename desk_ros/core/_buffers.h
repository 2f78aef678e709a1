/* Copyright 2026 The desk_ros authors
 * SPDX-License-Identifier: Apache-2.0
 *
 * Buffers of the compiled modules' arguments: C-contiguous arrays of 8-byte values.
 */
#ifndef DESK_ROS_BUFFERS_H
#define DESK_ROS_BUFFERS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

/* A C-contiguous buffer of 8-byte values: doubles, or (integers) int64 indices. */
static inline int get_values(PyObject *object, Py_buffer *view, int writable, int integers,
                      const char *name)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(object, view, flags) < 0)
        return -1;
    const char *format = view->format == NULL ? "" : view->format;
    int fits = view->itemsize == 8 && (integers ? (strcmp(format, "l") == 0 || strcmp(format, "q") == 0)
                                                : strcmp(format, "d") == 0);
    if (!fits) {
        PyErr_Format(PyExc_TypeError, "%s must hold %s values", name, integers ? "int64" : "float64");
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static inline int get_doubles(PyObject *object, Py_buffer *view, int writable, const char *name)
{
    return get_values(object, view, writable, 0, name);
}

#endif
