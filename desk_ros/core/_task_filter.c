/* Copyright 2026 The desk_ros authors
 * SPDX-License-Identifier: Apache-2.0
 *
 * The task decoder's forward filter (desk_ros.core.decoder.TaskDecoder) per frame in compiled
 * code: a frame's emission scores, the belief's prediction over a time step, and the update
 * by a frame; and the fixed-lag smoother's backward pass (desk_ros.core.confirmed). decoder.py
 * is the only caller and hands over arrays of the right sizes. The filter's arithmetic is
 * numpy's before it, in the same order, but exp and pow are the C library's (numpy may run
 * its own SIMD versions): equal to a few ulp, not to the bit. The backward pass sums only
 * the nonzero entries of each frame's step: equal to a dense matrix product to rounding.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "_buffers.h"

static int sizes_fit(int fits, const char *what)
{
    if (!fits)
        PyErr_Format(PyExc_ValueError, "%s: sizes do not fit", what);
    return fits;
}

/* The belief dt seconds later: each sub-state left at its rate, to the next stage or, from a
 * surgeme's last stage, to the next surgeme's first by the transition matrix. */
static void predicted(const double *belief, Py_ssize_t size, double dt, const double *rate,
                      const long long *inner, const long long *inner_next, Py_ssize_t n_inner,
                      const long long *first, const long long *last, Py_ssize_t classes,
                      const double *transitions, double *leave, double *out)
{
    for (Py_ssize_t i = 0; i < size; i++) {
        leave[i] = -expm1(-rate[i] * dt) * belief[i];
        out[i] = belief[i] - leave[i];
    }
    for (Py_ssize_t j = 0; j < n_inner; j++)
        out[inner_next[j]] += leave[inner[j]];
    for (Py_ssize_t to = 0; to < classes; to++) {
        double moved = 0.0;
        for (Py_ssize_t from = 0; from < classes; from++)
            moved += leave[last[from]] * transitions[from * classes + to];
        out[first[to]] += moved;
    }
}

static int indices_fit(const long long *indices, Py_ssize_t n, Py_ssize_t size)
{
    for (Py_ssize_t i = 0; i < n; i++)
        if (indices[i] < 0 || indices[i] >= size)
            return 0;
    return 1;
}

/* The structure every call names: rate, inner, inner_next, first, last, transitions. */
typedef struct {
    const double *rate, *transitions;
    const long long *inner, *inner_next, *first, *last;
    Py_ssize_t size, n_inner, classes;
} Chain;

static int take_chain(Buffers *b, PyObject *const objects[6], Chain *c)
{
    Py_ssize_t n_next, n_first, n_last, n_transitions;
    if (!(c->rate = take(b, objects[0], 0, 0, "rate", &c->size))
        || !(c->inner = take(b, objects[1], 0, 1, "inner", &c->n_inner))
        || !(c->inner_next = take(b, objects[2], 0, 1, "inner_next", &n_next))
        || !(c->first = take(b, objects[3], 0, 1, "first", &n_first))
        || !(c->last = take(b, objects[4], 0, 1, "last", &n_last))
        || !(c->transitions = take(b, objects[5], 0, 0, "transitions", &n_transitions)))
        return 0;
    c->classes = n_first;
    return sizes_fit(n_next == c->n_inner && n_last == n_first
                         && n_transitions == n_first * n_first && c->size > 0
                         && indices_fit(c->inner, c->n_inner, c->size)
                         && indices_fit(c->inner_next, c->n_inner, c->size)
                         && indices_fit(c->first, n_first, c->size)
                         && indices_fit(c->last, n_last, c->size),
                     "task filter");
}

/* predicted() with its scratch allocated here; 0 (MemoryError set) when there is none. */
static int predict_into(const double *belief, double dt, const Chain *c, double *out)
{
    double *leave = PyMem_Malloc(c->size * sizeof(double));
    if (leave == NULL) {
        PyErr_NoMemory();
        return 0;
    }
    predicted(belief, c->size, dt, c->rate, c->inner, c->inner_next, c->n_inner, c->first,
              c->last, c->classes, c->transitions, leave, out);
    PyMem_Free(leave);
    return 1;
}

/* belief <- belief * by, normalised; its sum per surgeme (owner) into surgemes. */
static void weigh(double *belief, const double *by, const Chain *c, const long long *owner,
                  double *surgemes)
{
    double total = 0.0;
    for (Py_ssize_t i = 0; i < c->size; i++) {
        belief[i] *= by[i];
        total += belief[i];
    }
    for (Py_ssize_t k = 0; k < c->classes; k++)
        surgemes[k] = 0.0;
    for (Py_ssize_t i = 0; i < c->size; i++) {
        belief[i] /= total;
        surgemes[owner[i]] += belief[i];
    }
}

PyDoc_STRVAR(predict_doc,
    "predict(belief, dt, rate, inner, inner_next, first, last, transitions, out)\n\n"
    "Write into out (sub-states,) the belief dt seconds later, before a frame is seen.");

static PyObject *predict(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *belief_o, *chain_o[6], *out_o;
    double dt;
    if (!PyArg_ParseTuple(args, "OdOOOOOOO", &belief_o, &dt, &chain_o[0], &chain_o[1],
                          &chain_o[2], &chain_o[3], &chain_o[4], &chain_o[5], &out_o))
        return NULL;
    Buffers b = {.count = 0};
    Chain c;
    Py_ssize_t n_belief, n_out;
    const double *belief = take(&b, belief_o, 0, 0, "belief", &n_belief);
    double *out = belief ? take(&b, out_o, 1, 0, "out", &n_out) : NULL;
    if (!out || !take_chain(&b, chain_o, &c)
        || !sizes_fit(n_belief == c.size && n_out == c.size, "predict")) {
        release(&b);
        return NULL;
    }
    int done = predict_into(belief, dt, &c, out);
    release(&b);
    if (!done)
        return NULL;
    Py_RETURN_NONE;
}

PyDoc_STRVAR(update_doc,
    "update(belief, start, dt, rate, inner, inner_next, first, last, transitions, owner,\n"
    "       emission, out, surgemes)\n\n"
    "One frame of the filter: the prior (start when belief is None, else belief predicted dt\n"
    "ahead) times the frame's emission scores, normalised, into out (sub-states,); its sum\n"
    "per surgeme (owner: each sub-state's surgeme) into surgemes.");

static PyObject *update(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *belief_o, *start_o, *chain_o[6], *owner_o, *emission_o, *out_o, *surgemes_o;
    double dt;
    if (!PyArg_ParseTuple(args, "OOdOOOOOOOOOO", &belief_o, &start_o, &dt, &chain_o[0],
                          &chain_o[1], &chain_o[2], &chain_o[3], &chain_o[4], &chain_o[5],
                          &owner_o, &emission_o, &out_o, &surgemes_o))
        return NULL;
    Buffers b = {.count = 0};
    Chain c;
    Py_ssize_t n_belief = 0, n_start, n_owner, n_emission, n_out, n_surgemes;
    const double *belief = NULL, *start, *emission;
    const long long *owner;
    double *out, *surgemes;
    int ok = belief_o == Py_None || (belief = take(&b, belief_o, 0, 0, "belief", &n_belief));
    ok = ok && (start = take(&b, start_o, 0, 0, "start", &n_start))
         && (owner = take(&b, owner_o, 0, 1, "owner", &n_owner))
         && (emission = take(&b, emission_o, 0, 0, "emission", &n_emission))
         && (out = take(&b, out_o, 1, 0, "out", &n_out))
         && (surgemes = take(&b, surgemes_o, 1, 0, "surgemes", &n_surgemes))
         && take_chain(&b, chain_o, &c)
         && sizes_fit((belief == NULL || n_belief == c.size) && n_start == c.size
                          && n_owner == c.size && n_emission == c.size && n_out == c.size
                          && n_surgemes == c.classes && indices_fit(owner, n_owner, c.classes),
                      "update");
    if (!ok) {
        release(&b);
        return NULL;
    }
    if (belief == NULL) {
        for (Py_ssize_t i = 0; i < c.size; i++)
            out[i] = start[i];
    } else if (!predict_into(belief, dt, &c, out)) {
        release(&b);
        return NULL;
    }
    weigh(out, emission, &c, owner, surgemes);
    release(&b);
    Py_RETURN_NONE;
}

PyDoc_STRVAR(likelihood_doc,
    "likelihood(probabilities, floor, weight, owner, emission, normalised) -> bool\n\n"
    "A frame's emission score per sub-state, (probability of its surgeme + floor) ** weight,\n"
    "into emission, and the probabilities divided by their sum into normalised. Probabilities\n"
    "that are not finite or sum to nothing say nothing: uniform (returns False).");

static PyObject *likelihood(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *probabilities_o, *owner_o, *emission_o, *normalised_o;
    double floor_, weight;
    if (!PyArg_ParseTuple(args, "OddOOO", &probabilities_o, &floor_, &weight, &owner_o,
                          &emission_o, &normalised_o))
        return NULL;
    Buffers b = {.count = 0};
    Py_ssize_t k, n_owner, n_emission, n_normalised;
    const double *p = take(&b, probabilities_o, 0, 0, "probabilities", &k);
    const long long *owner = p ? take(&b, owner_o, 0, 1, "owner", &n_owner) : NULL;
    double *emission = owner ? take(&b, emission_o, 1, 0, "emission", &n_emission) : NULL;
    double *normalised = emission ? take(&b, normalised_o, 1, 0, "normalised", &n_normalised)
                                  : NULL;
    if (!normalised || !sizes_fit(n_emission == n_owner && n_normalised == k && k > 0
                                      && indices_fit(owner, n_owner, k),
                                  "likelihood")) {
        release(&b);
        return NULL;
    }
    double total = 0.0;
    for (Py_ssize_t j = 0; j < k; j++)
        total += p[j];
    int informative = isfinite(total) && total > 0;
    for (Py_ssize_t j = 0; j < k; j++)
        normalised[j] = informative ? p[j] / total : 1.0 / (double)k;
    double uniform = pow(1.0 + floor_, weight);
    for (Py_ssize_t i = 0; i < n_owner; i++)
        emission[i] = informative ? pow(p[owner[i]] + floor_, weight) : uniform;
    release(&b);
    return PyBool_FromLong(informative);
}

/* The backward message of a frame followed by `steps` frames: from ones, each later frame
 * from the newest back applies its step, message[i] <- (1 - leave[i]) v[i] + leave[i] * (v at
 * where i goes when left), v = emission * message: the transpose of predicted(), the frame's
 * emission scores folded in. Sparse: each sub-state goes to one next stage or, from a
 * surgeme's last stage, to the surgemes' first. Rescaled to a largest value of 1 at each step
 * (only its direction matters). */
static void backward(const double *leave, const double *emission, Py_ssize_t steps,
                     const Chain *c, double *message, double *v)
{
    for (Py_ssize_t i = 0; i < c->size; i++)
        message[i] = 1.0;
    for (Py_ssize_t s = steps - 1; s >= 0; s--) {
        const double *l = leave + s * c->size, *e = emission + s * c->size;
        for (Py_ssize_t i = 0; i < c->size; i++) {
            v[i] = e[i] * message[i];
            message[i] = (1.0 - l[i]) * v[i];
        }
        for (Py_ssize_t j = 0; j < c->n_inner; j++)
            message[c->inner[j]] += l[c->inner[j]] * v[c->inner_next[j]];
        for (Py_ssize_t from = 0; from < c->classes; from++) {
            double onward = 0.0;
            for (Py_ssize_t to = 0; to < c->classes; to++)
                onward += c->transitions[from * c->classes + to] * v[c->first[to]];
            message[c->last[from]] += l[c->last[from]] * onward;
        }
        double largest = 0.0;
        for (Py_ssize_t i = 0; i < c->size; i++)
            largest = message[i] > largest ? message[i] : largest;
        if (largest > 0.0)
            for (Py_ssize_t i = 0; i < c->size; i++)
                message[i] /= largest;
    }
}

PyDoc_STRVAR(smooth_doc,
    "smooth(forward, leave, emission, rate, inner, inner_next, first, last, transitions,\n"
    "       owner, surgemes)\n\n"
    "A frame's smoothed surgeme probabilities into surgemes: its forward belief (sub-states,)\n"
    "times the backward message of the frames after it, oldest first, each given by a row of\n"
    "leave (the chance each sub-state is left over the frame's time step) and of emission\n"
    "(its scores), both (frames, sub-states); normalised, summed per surgeme (owner).");

static PyObject *smooth(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *forward_o, *leave_o, *emission_o, *chain_o[6], *owner_o, *surgemes_o;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOO", &forward_o, &leave_o, &emission_o, &chain_o[0],
                          &chain_o[1], &chain_o[2], &chain_o[3], &chain_o[4], &chain_o[5],
                          &owner_o, &surgemes_o))
        return NULL;
    Buffers b = {.count = 0};
    Chain c;
    Py_ssize_t n_forward, n_leave, n_emission, n_owner, n_surgemes;
    const double *forward, *leave, *emission;
    const long long *owner;
    double *surgemes;
    int ok = (forward = take(&b, forward_o, 0, 0, "forward", &n_forward))
             && (leave = take(&b, leave_o, 0, 0, "leave", &n_leave))
             && (emission = take(&b, emission_o, 0, 0, "emission", &n_emission))
             && take_chain(&b, chain_o, &c)
             && (owner = take(&b, owner_o, 0, 1, "owner", &n_owner))
             && (surgemes = take(&b, surgemes_o, 1, 0, "surgemes", &n_surgemes))
             && sizes_fit(n_forward == c.size && n_leave == n_emission
                              && n_leave % c.size == 0 && n_owner == c.size
                              && n_surgemes == c.classes && indices_fit(owner, n_owner, c.classes),
                          "smooth");
    double *message = ok ? PyMem_Malloc(2 * c.size * sizeof(double)) : NULL;
    if (ok && message == NULL)
        PyErr_NoMemory();
    if (message == NULL) {
        release(&b);
        return NULL;
    }
    backward(leave, emission, n_leave / c.size, &c, message, message + c.size);
    weigh(message, forward, &c, owner, surgemes);
    PyMem_Free(message);
    release(&b);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"predict", predict, METH_VARARGS, predict_doc},
    {"update", update, METH_VARARGS, update_doc},
    {"likelihood", likelihood, METH_VARARGS, likelihood_doc},
    {"smooth", smooth, METH_VARARGS, smooth_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_task_filter",
    "The task decoder per frame: emission scores, prediction, update; the smoother's backward.",
    -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__task_filter(void) { return PyModule_Create(&module); }
