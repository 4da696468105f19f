/* What a viewpoint sees: the kernel behind objsearch.visibility.look (eq. 5-6 sums over A(V) and
 * each S(theta_q), with or without line of sight).
 *
 * numpy's look() makes ~10 passes over a chunk's (64 x |A|) arrays (index, two gathers, the
 * packed line of sight, mask, product, sum, two matrix products). Here each viewpoint walks its
 * line-of-sight tree once, in ring order, by visibility._walk_rings' rule (the origin is visible
 * and clear; a cell is visible when its parent is clear, and clear when it is visible and not
 * opaque), then reads its annulus once, group by group: a group is the cells that share a row of
 * sectors (16 for the Xtion's 8 overlapping segments), so a segment's sum is its groups' sums.
 *
 * Results against numpy's: counts are exact integers either way. A masked value is p * m with m
 * the 0/1 of "searchable and visible", the same multiply numpy makes. The sums are plain ones: a
 * group's cells with four interleaved accumulators, the groups then in order, into each segment
 * and into the annulus total. numpy adds in other orders (pairwise sums, a BLAS product whose
 * order depends on the CPU), so the sums agree to round-off only: tests/test_native_look.py
 * compares them within 1e-12 relative, and the search's choices do not depend on the last bits
 * (objsearch.utility.tie_key).
 *
 * Buffers only (no numpy headers), C-contiguous: codes uint8 (bit 0 searchable, bit 1 opaque,
 * Scene.codes), prob float64, offsets and indices int64, sectors uint8 (|A| x Q, 0/1). Every
 * table is checked before the loops, which then read within bounds without checks.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif

enum kind { BYTES, F64, I64 };
static const char *KIND_NAME[] = {"uint8", "float64", "int64"};

static int format_ok(const Py_buffer *b, enum kind k) {
    const char *f = b->format ? b->format : "B";
    if (*f == '@' || *f == '=' || *f == '<') f++;
    switch (k) {
    case BYTES: return b->itemsize == 1 && (!strcmp(f, "B") || !strcmp(f, "?"));
    case F64: return b->itemsize == 8 && !strcmp(f, "d");
    default: return b->itemsize == 8 && (!strcmp(f, "l") || !strcmp(f, "q"));
    }
}

/* A C-contiguous buffer of kind k with n items (n < 0: any number); None where optional. Returns 0
 * with an exception set when it is not one; b->obj is NULL where None was given. */
static int get(PyObject *obj, Py_buffer *b, enum kind k, Py_ssize_t n, int writable, int optional,
               const char *what) {
    b->obj = NULL;
    b->buf = NULL;
    b->len = 0;
    if (obj == Py_None && optional) return 1;
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, b, flags) < 0) {
        b->obj = NULL;
        return 0;
    }
    Py_ssize_t items = b->itemsize ? b->len / b->itemsize : 0;
    if (!format_ok(b, k) || (n >= 0 && items != n)) {
        if (n >= 0)
            PyErr_Format(PyExc_ValueError, "%s: expected %zd %s%s items, got %zd of format '%s'", what, n,
                         writable ? "writable " : "", KIND_NAME[k], items, b->format ? b->format : "B");
        else
            PyErr_Format(PyExc_ValueError, "%s: expected %s items, got format '%s'", what, KIND_NAME[k],
                         b->format ? b->format : "B");
        PyBuffer_Release(b);
        b->obj = NULL;
        return 0;
    }
    return 1;
}

static void release(Py_buffer *bufs, int n) {
    for (int i = 0; i < n; i++)
        if (bufs[i].obj) PyBuffer_Release(&bufs[i]);
}

PyDoc_STRVAR(look_doc,
"look(codes, prob, los_off, los_parent, los_ann, sectors, order, group_starts, origins, occlusion,\n"
"     n, seg_n, p_sum, seg_p)\n\n"
"For each of the B origins (flat indices into codes and prob, both of length L), over the |A|\n"
"annulus cells that are searchable (codes bit 0) and, with occlusion, in line of sight: n (B)\n"
"their count, seg_n (B x Q) the count in each segment (sectors, |A| x Q 0/1), p_sum (B) and\n"
"seg_p (B x Q) the sums of prob. The line-of-sight tree has S cells at origin + los_off, in ring\n"
"order, cell 0 the origin; los_parent[i] < i is each one's parent; los_ann (|A|, strictly\n"
"increasing) places the annulus cells in it. order (a permutation of the |A| cells) lists them\n"
"by group, group_starts (G + 1) bounds each group: cells with the same row of sectors, so that a\n"
"segment's sum is the sum of its groups' sums. Outputs are written, never read; an origin whose\n"
"stencil leaves [0, L) raises IndexError, malformed tables ValueError.");

/* The stencil as the loops read it: the line-of-sight tree (offset and parent of each cell, ring
 * order) and the annulus by group (offset, place in the tree). */
typedef struct {
    int32_t off, parent;
} Cell;

typedef struct {
    int32_t off, los;
} Ann;

typedef struct {
    const Cell *tree;
    const Ann *ann;
    const int64_t *starts;   /* G + 1: group g is ann[starts[g] .. starts[g + 1]) */
    const unsigned char *members;  /* G x Q: the segments group g is in */
    Py_ssize_t S, A, G, Q;
} Tables;

/* The walk down the tree, ring by ring (visibility._walk_rings): m[i] = 1 where cell i is visible
 * and searchable. Branch-free, and kept apart from the sums so that its few variables stay in
 * registers (a spilled byte reloaded as a word stalls every step). */
NOINLINE static void walk(const Tables *t, const unsigned char *restrict cd, unsigned char *restrict clear,
                 unsigned char *restrict m) {
    const Cell *restrict tree = t->tree;
    clear[0] = 1;
    m[0] = 0;
    for (Py_ssize_t i = 1; i < t->S; i++) {
        const unsigned c = cd[tree[i].off];
        const unsigned vis = clear[tree[i].parent];
        clear[i] = (unsigned char)(vis & ~(c >> 1) & 1u);
        m[i] = (unsigned char)(vis & c & 1u);
    }
}

/* One viewpoint's sums: each group's sum of p * w and count (four accumulators: independent
 * chains), then the segments' and the total. m is the walk's (occlusion) or NULL (every cell
 * visible: the mask is the searchable bit). */
NOINLINE static void sums(const Tables *t, const unsigned char *restrict cd, const double *restrict pr,
                 const unsigned char *restrict m, double *restrict p, double *restrict n,
                 double *restrict sn, double *restrict sp) {
    const Ann *restrict ann = t->ann;
    const Py_ssize_t Q = t->Q;
    int64_t total = 0;
    double p_total = 0.;
    for (Py_ssize_t q = 0; q < Q; q++) sn[q] = sp[q] = 0.;
    for (Py_ssize_t g = 0; g < t->G; g++) {
        double a0 = 0., a1 = 0., a2 = 0., a3 = 0.;
        int64_t count = 0, x = t->starts[g];
        const int64_t end = t->starts[g + 1];
#define CELL(e, acc)                                                  \
    do {                                                              \
        const unsigned w_ = m ? m[(e).los] : cd[(e).off] & 1u;        \
        acc += pr[(e).off] * (double)w_;                              \
        count += w_;                                                  \
    } while (0)
        for (; x + 4 <= end; x += 4) {
            CELL(ann[x], a0);
            CELL(ann[x + 1], a1);
            CELL(ann[x + 2], a2);
            CELL(ann[x + 3], a3);
        }
        for (; x < end; x++) CELL(ann[x], a0);
#undef CELL
        const double sum = (a0 + a1) + (a2 + a3);
        total += count;
        p_total += sum;
        for (Py_ssize_t q = 0; q < Q; q++)
            if (t->members[g * Q + q]) {
                sn[q] += (double)count;
                sp[q] += sum;
            }
    }
    *n = (double)total;
    *p = p_total;
}

static PyObject *look(PyObject *self, PyObject *args) {
    enum { CODES, PROB, LOS_OFF, LOS_PARENT, LOS_ANN, SECTORS, ORDER, STARTS, ORIGINS, N, SEG_N, P_SUM, SEG_P,
           NBUF };
    PyObject *o[NBUF];
    int occlusion;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOpOOOO", &o[CODES], &o[PROB], &o[LOS_OFF], &o[LOS_PARENT], &o[LOS_ANN],
                          &o[SECTORS], &o[ORDER], &o[STARTS], &o[ORIGINS], &occlusion, &o[N], &o[SEG_N], &o[P_SUM],
                          &o[SEG_P]))
        return NULL;
    Py_buffer b[NBUF];
    memset(b, 0, sizeof b);
    PyObject *result = NULL;
    Cell *tree = NULL;
    Ann *ann = NULL;
    int32_t *pos = NULL;
    unsigned char *clear = NULL, *mask = NULL, *members = NULL, *seen = NULL;
#define GET(i, k, n, w, opt, name) \
    if (!get(o[i], &b[i], k, n, w, opt, name)) goto done
    GET(CODES, BYTES, -1, 0, 0, "codes");
    const Py_ssize_t L = b[CODES].len;
    GET(PROB, F64, L, 0, 0, "prob");
    GET(LOS_OFF, I64, -1, 0, 0, "los_off");
    const Py_ssize_t S = b[LOS_OFF].len / 8;
    GET(LOS_PARENT, I64, S, 0, 0, "los_parent");
    GET(LOS_ANN, I64, -1, 0, 0, "los_ann");
    const Py_ssize_t A = b[LOS_ANN].len / 8;
    GET(SECTORS, BYTES, -1, 0, 0, "sectors");
    if (A == 0 || b[SECTORS].len % A) {
        PyErr_Format(PyExc_ValueError, "sectors: expected |A| x Q bytes for |A| = %zd annulus cells (at least one), got %zd",
                     A, b[SECTORS].len);
        goto done;
    }
    const Py_ssize_t Q = b[SECTORS].len / A;
    GET(ORDER, I64, A, 0, 0, "order");
    GET(STARTS, I64, -1, 0, 0, "group_starts");
    const Py_ssize_t G = b[STARTS].len / 8 - 1;
    GET(ORIGINS, I64, -1, 0, 0, "origins");
    const Py_ssize_t B = b[ORIGINS].len / 8;
    GET(N, F64, B, 1, 0, "n");
    GET(SEG_N, F64, B * Q, 1, 0, "seg_n");
    GET(P_SUM, F64, B, 1, 0, "p_sum");
    GET(SEG_P, F64, B * Q, 1, 0, "seg_p");
#undef GET
    const unsigned char *codes = b[CODES].buf, *sectors = b[SECTORS].buf;
    const double *prob = b[PROB].buf;
    const int64_t *los_off = b[LOS_OFF].buf, *los_parent = b[LOS_PARENT].buf, *los_ann = b[LOS_ANN].buf;
    const int64_t *order = b[ORDER].buf, *starts = b[STARTS].buf, *origins = b[ORIGINS].buf;
    double *out_n = b[N].buf, *out_sn = b[SEG_N].buf, *out_p = b[P_SUM].buf, *out_sp = b[SEG_P].buf;

    tree = malloc((size_t)(S ? S : 1) * sizeof *tree);
    ann = malloc((size_t)A * sizeof *ann);
    pos = malloc((size_t)A * sizeof *pos);
    clear = malloc((size_t)(S ? S : 1));
    mask = malloc((size_t)(S ? S : 1));
    seen = calloc((size_t)A, 1);
    members = malloc((size_t)(G > 0 ? G * Q : 1));
    if (!tree || !ann || !pos || !clear || !mask || !seen || !members) {
        PyErr_NoMemory();
        goto done;
    }
    if (S < 1 || S > INT32_MAX || los_off[0] != 0) {
        PyErr_SetString(PyExc_ValueError, "los_off: expected the origin (offset 0) first, under 2**31 cells");
        goto done;
    }
    int64_t lo = 0, hi = 0;
    for (Py_ssize_t i = 0; i < S; i++) {
        if (i && (los_parent[i] < 0 || los_parent[i] >= i)) {
            PyErr_Format(PyExc_ValueError, "los_parent[%zd] = %lld: parents must come first (ring order)", i,
                         (long long)los_parent[i]);
            goto done;
        }
        if (los_off[i] < INT32_MIN / 2 || los_off[i] > INT32_MAX / 2) {
            PyErr_Format(PyExc_ValueError, "los_off[%zd] = %lld: offsets must lie within +-2**30", i, (long long)los_off[i]);
            goto done;
        }
        if (los_off[i] < lo) lo = los_off[i];
        if (los_off[i] > hi) hi = los_off[i];
        tree[i].off = (int32_t)los_off[i];
        tree[i].parent = i ? (int32_t)los_parent[i] : 0;
    }
    for (Py_ssize_t j = 0; j < A; j++) {
        if (los_ann[j] < (j ? los_ann[j - 1] + 1 : 1) || los_ann[j] >= S) {
            PyErr_Format(PyExc_ValueError, "los_ann[%zd] = %lld: expected strictly increasing indices in [1, %zd)", j,
                         (long long)los_ann[j], S);
            goto done;
        }
        pos[j] = (int32_t)los_ann[j];
    }
    if (G < 0 || starts[0] != 0 || starts[G] != A) {
        PyErr_Format(PyExc_ValueError, "group_starts: expected 0 first and %zd last", A);
        goto done;
    }
    for (Py_ssize_t g = 0; g < G; g++) {
        if (starts[g + 1] <= starts[g]) {
            PyErr_Format(PyExc_ValueError, "group_starts[%zd]: groups must not be empty", g + 1);
            goto done;
        }
        for (int64_t x = starts[g]; x < starts[g + 1]; x++) {
            const int64_t j = order[x];
            if (j < 0 || j >= A || seen[j] || memcmp(sectors + j * Q, sectors + order[starts[g]] * Q, (size_t)Q)) {
                PyErr_Format(PyExc_ValueError, "order[%lld] = %lld: expected a permutation of the annulus whose "
                             "groups share their row of sectors", (long long)x, (long long)j);
                goto done;
            }
            seen[j] = 1;
            ann[x].off = tree[pos[j]].off;
            ann[x].los = pos[j];
        }
        memcpy(members + g * Q, sectors + order[starts[g]] * Q, (size_t)Q);
    }
    for (Py_ssize_t k = 0; k < B; k++)
        if (origins[k] < -lo || origins[k] >= L - hi) {
            PyErr_Format(PyExc_IndexError, "origins[%zd] = %lld: its stencil (offsets %lld..%lld) leaves the %zd cells",
                         k, (long long)origins[k], (long long)lo, (long long)hi, L);
            goto done;
        }

    const Tables t = {tree, ann, starts, members, S, A, G, Q};
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t k = 0; k < B; k++) {
        const unsigned char *cd = codes + origins[k];
        if (occlusion) walk(&t, cd, clear, mask);
        sums(&t, cd, prob + origins[k], occlusion ? mask : NULL, out_p + k, out_n + k, out_sn + k * Q,
             out_sp + k * Q);
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    free(tree);
    free(ann);
    free(pos);
    free(clear);
    free(mask);
    free(seen);
    free(members);
    release(b, NBUF);
    return result;
}

static PyMethodDef methods[] = {
    {"look", look, METH_VARARGS, look_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "look",
    "Sums of eq. (5)-(6) over each viewpoint's annulus and segments, with line of sight (objsearch.visibility.look).",
    -1, methods,
};

PyMODINIT_FUNC PyInit_look(void) { return PyModule_Create(&module); }
