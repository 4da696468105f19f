/* Shortest paths on an 8-connected grid: the kernel behind objsearch.utility.geodesic_distance.
 *
 * It stands in for scipy.sparse.csgraph (connected_components + dijkstra over the graph that
 * utility._grid_graph builds), and must give the same float64 field bit for bit. It does: a
 * node's final distance is the minimum over its neighbours u of fl(d(u) + w(u, v)), the same
 * IEEE additions scipy makes (`v.val + csr_weights[j]`), and with positive weights that minimum
 * does not depend on the order in which equal distances leave the heap. The two weights are
 * passed in, computed by Python exactly as _grid_graph computes them.
 *
 * Buffers only (no numpy headers): grids are C-contiguous, one byte per cell (numpy bool or
 * uint8), distances float64, labels int32.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const int DR[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
static const int DC[8] = {-1, 0, 1, -1, 1, -1, 0, 1};

static int byte_format(const Py_buffer *b) {
    const char *f = b->format ? b->format : "B";
    if (*f == '@' || *f == '=' || *f == '<' || *f == '>' || *f == '!') f++;
    return b->itemsize == 1 && (strcmp(f, "?") == 0 || strcmp(f, "B") == 0 || strcmp(f, "b") == 0);
}

/* A read-only byte grid of h * w cells; returns 0 and sets an exception when it is not one. */
static int get_grid(PyObject *obj, Py_buffer *b, Py_ssize_t h, Py_ssize_t w, const char *what) {
    if (PyObject_GetBuffer(obj, b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return 0;
    if (!byte_format(b) || b->len != h * w) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd x %zd C-contiguous bytes (bool or uint8), got %zd items of format '%s'",
                     what, h, w, b->len / (b->itemsize ? b->itemsize : 1), b->format ? b->format : "B");
        PyBuffer_Release(b);
        return 0;
    }
    return 1;
}

static int get_out(PyObject *obj, Py_buffer *b, Py_ssize_t n, const char *fmt, Py_ssize_t itemsize, const char *what) {
    if (PyObject_GetBuffer(obj, b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) return 0;
    const char *f = b->format ? b->format : "B";
    if (*f == '@' || *f == '=' || *f == '<') f++;
    /* a 4-byte int is 'l' where C's long has 4 bytes (Windows) */
    int same = strcmp(f, fmt) == 0 || (strcmp(fmt, "i") == 0 && strcmp(f, "l") == 0);
    if (!same || b->itemsize != itemsize || b->len != n * itemsize) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd writable C-contiguous items of format '%s', got %zd bytes of format '%s'",
                     what, n, fmt, b->len, b->format ? b->format : "B");
        PyBuffer_Release(b);
        return 0;
    }
    return 1;
}

static int check_shape(Py_ssize_t h, Py_ssize_t w) {
    if (h <= 0 || w <= 0 || h > INT32_MAX / w) {
        PyErr_Format(PyExc_ValueError, "grid shape must be positive and under 2**31 cells, got %zd x %zd", h, w);
        return 0;
    }
    return 1;
}

PyDoc_STRVAR(components_doc,
"components(passable, h, w, labels) -> list of (r0, r1, c0, c1)\n\n"
"8-connected components of the passable cells of an h x w byte grid: labels (h * w int32, written)\n"
"gets each passable cell's component (numbered in row-major order of their first cell), -1 elsewhere;\n"
"returns each component's bounding box, rows r0 <= r < r1 and columns c0 <= c < c1.");

static PyObject *components(PyObject *self, PyObject *args) {
    PyObject *pobj, *lobj;
    Py_ssize_t h, w;
    if (!PyArg_ParseTuple(args, "OnnO", &pobj, &h, &w, &lobj)) return NULL;
    if (!check_shape(h, w)) return NULL;
    Py_buffer pb, lb;
    if (!get_grid(pobj, &pb, h, w, "passable")) return NULL;
    if (!get_out(lobj, &lb, h * w, "i", 4, "labels")) { PyBuffer_Release(&pb); return NULL; }
    const unsigned char *pass = pb.buf;
    int32_t *lab = lb.buf;
    Py_ssize_t n = h * w;
    int32_t *stack = malloc((size_t)(n ? n : 1) * sizeof(int32_t));
    PyObject *boxes = PyList_New(0);
    if (!stack || !boxes) {
        free(stack); Py_XDECREF(boxes);
        PyBuffer_Release(&pb); PyBuffer_Release(&lb);
        return PyErr_NoMemory();
    }
    for (Py_ssize_t i = 0; i < n; i++) lab[i] = -1;
    int32_t count = 0;
    for (Py_ssize_t seed = 0; seed < n; seed++) {
        if (!pass[seed] || lab[seed] >= 0) continue;
        Py_ssize_t top = 0, r0 = h, r1 = -1, c0 = w, c1 = -1;
        stack[top++] = (int32_t)seed;
        lab[seed] = count;
        while (top) {  /* labelled on push: each cell enters the stack once */
            int32_t v = stack[--top];
            Py_ssize_t r = v / w, c = v % w;
            if (r < r0) r0 = r;
            if (r > r1) r1 = r;
            if (c < c0) c0 = c;
            if (c > c1) c1 = c;
            for (int k = 0; k < 8; k++) {
                Py_ssize_t rr = r + DR[k], cc = c + DC[k];
                if (rr < 0 || rr >= h || cc < 0 || cc >= w) continue;
                Py_ssize_t u = rr * w + cc;
                if (pass[u] && lab[u] < 0) { lab[u] = count; stack[top++] = (int32_t)u; }
            }
        }
        PyObject *box = Py_BuildValue("(nnnn)", r0, r1 + 1, c0, c1 + 1);
        if (!box || PyList_Append(boxes, box) < 0) {
            Py_XDECREF(box); Py_DECREF(boxes); free(stack);
            PyBuffer_Release(&pb); PyBuffer_Release(&lb);
            return NULL;
        }
        Py_DECREF(box);
        count++;
    }
    free(stack);
    PyBuffer_Release(&pb);
    PyBuffer_Release(&lb);
    return boxes;
}

/* A growable list of cells: one bucket of the queue below. */
typedef struct { int32_t *a; Py_ssize_t n, cap; } Bucket;

static int bucket_push(Bucket *b, int32_t v) {
    if (b->n == b->cap) {
        Py_ssize_t cap = b->cap ? 2 * b->cap : 256;
        int32_t *a = realloc(b->a, (size_t)cap * sizeof(int32_t));
        if (!a) return 0;
        b->a = a; b->cap = cap;
    }
    b->a[b->n++] = v;
    return 1;
}

PyDoc_STRVAR(dijkstra_doc,
"dijkstra(passable, h, w, row, col, step, diagonal, out) -> int\n\n"
"Shortest 8-connected path lengths from (row, col) over the passable cells of an h x w byte grid\n"
"(the start counts as passable): out (h * w float64, written) gets each reached cell's length, inf\n"
"elsewhere; a straight step costs `step`, a diagonal one `diagonal`. Returns the number of cells reached.");

/* Dijkstra with a bucket queue instead of a heap (Dial's, with buckets narrower than a step):
 * bucket k holds the cells whose tentative distance d has floor(d / (m / 2)) == k, m the smaller
 * step cost. Two cells of one bucket differ by less than m, so neither can lower the other's
 * distance through an edge (every edge costs >= m): a bucket's cells can be settled in any order,
 * and the distances are those of the heap's order (the float sums are the same; floor(fl(d * c))
 * is monotone in d, so a cell never goes to a bucket before the one being emptied). Each cell is
 * pushed at most once per neighbour, so the work is linear in the cells reached, with no log. A
 * push lands at most ceil(2 max/min) + 1 buckets ahead: the buckets are a ring of that many. */
static PyObject *dijkstra(PyObject *self, PyObject *args) {
    PyObject *pobj, *oobj;
    Py_ssize_t h, w, sr, sc;
    double step, diag;
    if (!PyArg_ParseTuple(args, "OnnnnddO", &pobj, &h, &w, &sr, &sc, &step, &diag, &oobj)) return NULL;
    if (!check_shape(h, w)) return NULL;
    if (sr < 0 || sr >= h || sc < 0 || sc >= w) {
        PyErr_Format(PyExc_ValueError, "start (%zd, %zd) lies outside the %zd x %zd grid", sr, sc, h, w);
        return NULL;
    }
    double lo = step < diag ? step : diag, hi = step < diag ? diag : step;
    if (!(lo > 0) || !(hi / lo < 1e6) || isinf(hi)) {
        PyErr_SetString(PyExc_ValueError, "step costs must be finite, > 0 and within a factor 1e6 of each other");
        return NULL;
    }
    Py_buffer pb, ob;
    if (!get_grid(pobj, &pb, h, w, "passable")) return NULL;
    if (!get_out(oobj, &ob, h * w, "d", 8, "out")) { PyBuffer_Release(&pb); return NULL; }
    const unsigned char *pass = pb.buf;
    double *dist = ob.buf;
    Py_ssize_t n = h * w, reached = 0;
    const double per_bucket = 2.0 / lo;
    Py_ssize_t ring = 2;
    while (ring < (Py_ssize_t)ceil(hi * per_bucket) + 2) ring *= 2;
    unsigned char *done = calloc((size_t)n, 1);
    Bucket *buckets = calloc((size_t)ring, sizeof(Bucket));
    int ok = done && buckets;
    for (Py_ssize_t i = 0; i < n; i++) dist[i] = INFINITY;
    Py_ssize_t s = sr * w + sc, pending = 0, offset[8];
    double cost[8];
    for (int j = 0; j < 8; j++) {
        offset[j] = DR[j] * w + DC[j];
        cost[j] = (DR[j] != 0 && DC[j] != 0) ? diag : step;
    }
    if (ok) { dist[s] = 0.0; ok = bucket_push(&buckets[0], (int32_t)s); pending = 1; }
    Py_BEGIN_ALLOW_THREADS
    for (long long k = 0; ok && pending; k++) {
        Bucket *b = &buckets[k & (ring - 1)];
        while (ok && b->n) {
            int32_t v = b->a[--b->n];
            pending--;
            if (done[v]) continue;  /* an older entry of a cell settled from a lower bucket */
            done[v] = 1;
            reached++;
            double dv = dist[v];
            Py_ssize_t r = v / w, c = v % w;
            int inside = r > 0 && r < h - 1 && c > 0 && c < w - 1;  /* no bounds to check */
            for (int j = 0; j < 8; j++) {
                if (!inside) {
                    Py_ssize_t rr = r + DR[j], cc = c + DC[j];
                    if (rr < 0 || rr >= h || cc < 0 || cc >= w) continue;
                }
                Py_ssize_t u = v + offset[j];
                if (!pass[u] || done[u]) continue;
                double d = dv + cost[j];
                if (d < dist[u]) {
                    dist[u] = d;
                    long long ku = (long long)(d * per_bucket);
                    if (ku < k) ku = k;  /* cannot happen (d > dv); kept so a cell is never lost */
                    if (!bucket_push(&buckets[ku & (ring - 1)], (int32_t)u)) { ok = 0; break; }
                    pending++;
                }
            }
        }
    }
    Py_END_ALLOW_THREADS
    if (buckets)
        for (Py_ssize_t i = 0; i < ring; i++) free(buckets[i].a);
    free(buckets);
    free(done);
    PyBuffer_Release(&pb);
    PyBuffer_Release(&ob);
    if (!ok) return PyErr_NoMemory();
    return PyLong_FromSsize_t(reached);
}

static PyMethodDef methods[] = {
    {"components", components, METH_VARARGS, components_doc},
    {"dijkstra", dijkstra, METH_VARARGS, dijkstra_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "gridpath",
    "8-connected grid shortest paths, bit-identical to scipy.sparse.csgraph's (objsearch.utility.geodesic_distance).",
    -1, methods,
};

PyMODINIT_FUNC PyInit_gridpath(void) { return PyModule_Create(&module); }
