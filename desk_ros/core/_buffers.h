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

#define MAX_BUFFERS 16

/* Buffers taken in order from a call's arguments; released together, on success or error. */
typedef struct {
    Py_buffer views[MAX_BUFFERS];
    int count;
} Buffers;

static inline void release(Buffers *b)
{
    for (int i = 0; i < b->count; i++)
        PyBuffer_Release(&b->views[i]);
    b->count = 0;
}

/* Take the next buffer: float64 or (integers) int64, writable or not; NULL on error. */
static inline Py_buffer *take_view(Buffers *b, PyObject *object, int writable, int integers,
                                   const char *name)
{
    if (b->count == MAX_BUFFERS) {
        PyErr_SetString(PyExc_SystemError, "too many buffers for one call");
        return NULL;
    }
    Py_buffer *view = &b->views[b->count];
    if (get_values(object, view, writable, integers, name) < 0)
        return NULL;
    b->count++;
    return view;
}

/* take_view's values, and their count in *length; NULL on error. */
static inline void *take(Buffers *b, PyObject *object, int writable, int integers,
                         const char *name, Py_ssize_t *length)
{
    Py_buffer *view = take_view(b, object, writable, integers, name);
    if (view == NULL)
        return NULL;
    *length = view->len / 8;
    return view->buf;
}

#endif
