/* Compiled inner loop of the granule fit (tracking/granule.py).

   Five functions, each the exact twin of a NumPy function in granule.py, which stays the
   reference (and is used where this module was not built):

   sample_rays _sample_rays_numpy(): the background-normalised region of interest sampled along
               the rays (bilinear, border replicated), read straight from the camera frame;
   ring_contrast _ring_contrast_numpy(): the inside/outside contrast of a fitted circle;
   edge_scan   the part of edge_points() after the sampling: levels, outermost half-level
               crossing per ray, the second pass for a whole outline, the film-surface cut;
   taubin      taubin_circle();
   refine      refine_circle() (Gauss-Newton with Tukey biweights, covariance).

   The float32 arithmetic of the NumPy code (the comparison with the level and the crossing's
   fraction, NumPy 2's promotion rules) is kept in float; the rest is double. Sums run in a
   different order than NumPy's pairwise sums and BLAS products, so results agree with the
   reference to rounding (tests/test_tracking/test_trk_native.py), not bit for bit.

   Arrays are passed through the buffer protocol (C-contiguous, dtype and length checked), so
   the module needs no NumPy headers. sample_rays, the longest call (a few microseconds per
   frame), releases the GIL while it computes on the buffers it holds: a video's decode-ahead
   thread (tracking/io/_opencv.py) needs the GIL once per frame, and a frame loop that never
   released it would starve that thread (measured: the tracker then waits for frames 4x longer). */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- buffers ------------------------------------------------------------------------ */

/* A C-contiguous buffer of `count` items of format `fmt` ("f", "d", "?", "q"/"l" for intp). */
static int get_buffer(PyObject *obj, Py_buffer *view, const char *fmt, Py_ssize_t itemsize,
                      Py_ssize_t count, int writable, const char *name);

/* get_buffer() into views[*got], counting it in *got (the views a function must release). */
static int add_buffer(PyObject *obj, Py_buffer *views, int *got, const char *fmt, Py_ssize_t itemsize,
                      Py_ssize_t count, int writable, const char *name)
{
    if (get_buffer(obj, &views[*got], fmt, itemsize, count, writable, name) < 0)
        return -1;
    (*got)++;
    return 0;
}

static int get_buffer(PyObject *obj, Py_buffer *view, const char *fmt, Py_ssize_t itemsize,
                      Py_ssize_t count, int writable, const char *name)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0)
        return -1;
    const char *f = view->format ? view->format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    int ok = *f != '\0' && view->itemsize == itemsize && strchr(fmt, *f) != NULL && f[1] == '\0';
    if (!ok || count < 0 || count > PY_SSIZE_T_MAX / itemsize || view->len != count * itemsize) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd contiguous items of format %s, got %zd bytes of '%s'",
                     name, count, fmt, view->len, view->format ? view->format : "B");
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* ---- order statistics ----------------------------------------------------------------- */

/* select_rank_TYPE(v, n, k): the element of rank k (0-based) of v[0..n), partially reordering
   v (Hoare's selection), in numpy.sort's order: NaN after every number. */
#define BEFORE(a, b) ((a) < (b) || ((b) != (b) && (a) == (a)))
#define SELECT_RANK(TYPE)                                                                       \
    static TYPE select_rank_##TYPE(TYPE *v, Py_ssize_t n, Py_ssize_t k)                        \
    {                                                                                           \
        Py_ssize_t lo = 0, hi = n - 1;                                                          \
        while (lo < hi) {                                                                       \
            TYPE pivot = v[lo + (hi - lo) / 2];                                                 \
            Py_ssize_t i = lo, j = hi;                                                          \
            while (i <= j) {                                                                    \
                while (BEFORE(v[i], pivot)) i++;                                                \
                while (BEFORE(pivot, v[j])) j--;                                                \
                if (i <= j) {                                                                   \
                    TYPE t = v[i]; v[i] = v[j]; v[j] = t;                                       \
                    i++; j--;                                                                   \
                }                                                                               \
            }                                                                                   \
            if (k <= j) hi = j;                                                                 \
            else if (k >= i) lo = i;                                                            \
            else return v[k];                                                                   \
        }                                                                                       \
        return v[k];                                                                            \
    }
SELECT_RANK(float)
SELECT_RANK(double)

/* fast_median(): the upper median, sorted[n // 2]. */
static double upper_median_f(float *v, Py_ssize_t n) { return (double)select_rank_float(v, n, n / 2); }
static double upper_median_d(double *v, Py_ssize_t n) { return select_rank_double(v, n, n / 2); }

/* ---- sample_rays ---------------------------------------------------------------------- */

/* Pixel (iy, ix) of the region, background-normalised as granule.FrameROI.image computes it:
   float32(float32(pixel) * inv_background) * inv_gain, each product rounded to float. */
#define NORMALISED(TYPE)                                                                        \
    static inline float normalised_##TYPE(const void *frame, const float *inv_bg, Py_ssize_t at, float gain) \
    {                                                                                           \
        float v = (float)((const TYPE *)frame)[at];                                             \
        if (inv_bg)                                                                             \
            v = v * inv_bg[at];                                                                 \
        return v * gain;                                                                        \
    }
typedef unsigned char u8;
typedef unsigned short u16;
NORMALISED(u8)
NORMALISED(u16)
NORMALISED(float)

/* The normalised frame at row y0 + fy, column x0 + fx (0 <= fy, fx <= 1; pixel (y0 + 1, x0 + 1)
   inside the frame): bilinear, as _sample_rays_numpy() computes it. kind: 1 uint8, 2 uint16,
   4 float32 frame. */
static inline float bilinear(const void *frame, int kind, const float *inv, float gain, Py_ssize_t frame_cols,
                             Py_ssize_t y0, Py_ssize_t x0, double fy, double fx)
{
    Py_ssize_t at = y0 * frame_cols + x0;
    float v00, v01, v10, v11;
    if (kind == 1) {
        v00 = normalised_u8(frame, inv, at, gain);
        v01 = normalised_u8(frame, inv, at + 1, gain);
        v10 = normalised_u8(frame, inv, at + frame_cols, gain);
        v11 = normalised_u8(frame, inv, at + frame_cols + 1, gain);
    } else if (kind == 2) {
        v00 = normalised_u16(frame, inv, at, gain);
        v01 = normalised_u16(frame, inv, at + 1, gain);
        v10 = normalised_u16(frame, inv, at + frame_cols, gain);
        v11 = normalised_u16(frame, inv, at + frame_cols + 1, gain);
    } else {
        v00 = normalised_float(frame, inv, at, gain);
        v01 = normalised_float(frame, inv, at + 1, gain);
        v10 = normalised_float(frame, inv, at + frame_cols, gain);
        v11 = normalised_float(frame, inv, at + frame_cols + 1, gain);
    }
    double top = (1.0 - fx) * v00 + fx * v01, bottom = (1.0 - fx) * v10 + fx * v11;
    return (float)((1.0 - fy) * top + fy * bottom);
}

/* The frame (C-contiguous uint8, uint16 or float32, frame_rows x frame_cols) into b[0] and the
   inverse background (float32, same size; unless o_inv is None) into b[1], counted in *got:
   the frame's kind for bilinear(), or 0 with a ValueError set. */
static int frame_buffers(PyObject *o_frame, PyObject *o_inv, Py_buffer *b, int *got, Py_ssize_t frame_rows,
                         Py_ssize_t frame_cols)
{
    Py_ssize_t n_px = frame_rows * frame_cols;
    if (PyObject_GetBuffer(o_frame, &b[0], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return 0;
    *got = 1;
    const char *f = b[0].format ? b[0].format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    int kind = (*f == 'B' && b[0].itemsize == 1) ? 1 : (*f == 'H' && b[0].itemsize == 2) ? 2
             : (*f == 'f' && b[0].itemsize == 4) ? 4 : 0;
    if (!kind || f[1] != '\0' || b[0].len != n_px * b[0].itemsize) {
        PyErr_Format(PyExc_ValueError, "frame: expected %zd x %zd contiguous uint8, uint16 or float32 px", frame_rows, frame_cols);
        return 0;
    }
    if (o_inv != Py_None && add_buffer(o_inv, b, got, "f", 4, n_px, 0, "inv_background") < 0)
        return 0;
    return kind;
}

static PyObject *sample_rays(PyObject *self, PyObject *args)
{
    PyObject *o_frame, *o_inv, *o_drow, *o_dcol, *o_radii, *o_out;
    Py_ssize_t frame_rows, frame_cols, r0, c0, h, w, n_rays, n_s;
    float gain;
    double cy, cx;
    if (!PyArg_ParseTuple(args, "OnnOfnnnnddOOOnnO", &o_frame, &frame_rows, &frame_cols, &o_inv, &gain, &r0, &c0,
                          &h, &w, &cy, &cx, &o_drow, &o_dcol, &o_radii, &n_rays, &n_s, &o_out))
        return NULL;
    if (h < 2 || w < 2 || r0 < 0 || c0 < 0 || frame_rows < h || frame_cols < w || r0 > frame_rows - h
        || c0 > frame_cols - w || frame_cols > PY_SSIZE_T_MAX / 4 / frame_rows || n_rays < 1 || n_s < 1
        || n_rays > PY_SSIZE_T_MAX / 4 / n_s) {
        PyErr_SetString(PyExc_ValueError, "sample_rays: the region must be at least 2 x 2 px and inside the frame");
        return NULL;
    }
    Py_buffer b[6];
    int got = 0;
    PyObject *result = NULL;
    int kind = frame_buffers(o_frame, o_inv, b, &got, frame_rows, frame_cols);
    if (!kind)
        goto done;
    int has_inv = o_inv != Py_None;
    int k = got;
    if (add_buffer(o_drow, b, &got, "d", 8, n_rays, 0, "d_row") < 0) goto done;
    if (add_buffer(o_dcol, b, &got, "d", 8, n_rays, 0, "d_col") < 0) goto done;
    if (add_buffer(o_radii, b, &got, "d", 8, n_s, 0, "radii") < 0) goto done;
    if (add_buffer(o_out, b, &got, "f", 4, n_rays * n_s, 1, "out") < 0) goto done;
    const void *frame = b[0].buf;
    const float *inv = has_inv ? b[1].buf : NULL;
    const double *d_row = b[k].buf, *d_col = b[k + 1].buf, *radii = b[k + 2].buf;
    float *out = b[k + 3].buf;
    Py_BEGIN_ALLOW_THREADS  /* see the module comment: the GIL for the decode-ahead thread */
    for (Py_ssize_t r = 0; r < n_rays; r++) {
        for (Py_ssize_t s = 0; s < n_s; s++) {
            /* _sample_rays_numpy(): region coordinates, clamped (border replicated), bilinear. */
            double y = cy + d_row[r] * radii[s], x = cx + d_col[r] * radii[s];
            /* NaN-safe: a NaN coordinate reads the region's first pixel (NumPy's twin is never
               given one: edge_points refuses a non-finite centre or radius). */
            y = !(y > 0.0) ? 0.0 : (y > (double)(h - 1) ? (double)(h - 1) : y);
            x = !(x > 0.0) ? 0.0 : (x > (double)(w - 1) ? (double)(w - 1) : x);
            Py_ssize_t y0 = (Py_ssize_t)y, x0 = (Py_ssize_t)x;
            y0 = y0 > h - 2 ? h - 2 : y0;
            x0 = x0 > w - 2 ? w - 2 : x0;
            out[r * n_s + s] = bilinear(frame, kind, inv, gain, frame_cols, r0 + y0, c0 + x0, y - (double)y0,
                                        x - (double)x0);
        }
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&b[i]);
    return result;
}

/* ---- ring_contrast -------------------------------------------------------------------- */

/* _ring_contrast_numpy(): the upper median of the normalised frame on the outermost ring minus
   that on the inner rings, over the samples inside the frame; NaN with fewer than min_in
   inner or min_out outer samples there. */
static PyObject *ring_contrast(PyObject *self, PyObject *args)
{
    PyObject *o_frame, *o_inv, *o_drow, *o_dcol, *o_radii;
    Py_ssize_t frame_rows, frame_cols, n_rays, n_r, min_in, min_out;
    float gain;
    double cy, cx;
    if (!PyArg_ParseTuple(args, "OnnOfddOOnOnnn", &o_frame, &frame_rows, &frame_cols, &o_inv, &gain, &cy, &cx,
                          &o_drow, &o_dcol, &n_rays, &o_radii, &n_r, &min_in, &min_out))
        return NULL;
    if (frame_rows < 2 || frame_cols < 2 || frame_cols > PY_SSIZE_T_MAX / 4 / frame_rows || n_rays < 1 || n_r < 2
        || n_rays > PY_SSIZE_T_MAX / 8 / n_r) {
        PyErr_SetString(PyExc_ValueError, "ring_contrast: a frame of at least 2 x 2 px and two rings are needed");
        return NULL;
    }
    Py_buffer b[5];
    int got = 0;
    PyObject *result = NULL;
    float *inner = NULL;
    int kind = frame_buffers(o_frame, o_inv, b, &got, frame_rows, frame_cols);
    if (!kind)
        goto done;
    int has_inv = o_inv != Py_None;
    int k = got;
    if (add_buffer(o_drow, b, &got, "d", 8, n_rays, 0, "d_row") < 0) goto done;
    if (add_buffer(o_dcol, b, &got, "d", 8, n_rays, 0, "d_col") < 0) goto done;
    if (add_buffer(o_radii, b, &got, "d", 8, n_r, 0, "radii") < 0) goto done;
    inner = malloc((size_t)(n_rays * n_r) * sizeof(float));
    if (!inner) {
        PyErr_NoMemory();
        goto done;
    }
    float *outer = inner + n_rays * (n_r - 1);
    const void *frame = b[0].buf;
    const float *inv = has_inv ? b[1].buf : NULL;
    const double *d_row = b[k].buf, *d_col = b[k + 1].buf, *radii = b[k + 2].buf;
    Py_ssize_t n_in = 0, n_out = 0;
    double top_row = (double)(frame_rows - 1), top_col = (double)(frame_cols - 1);
    for (Py_ssize_t r = 0; r < n_rays; r++) {
        for (Py_ssize_t s = 0; s < n_r; s++) {
            double y = cy + d_row[r] * radii[s], x = cx + d_col[r] * radii[s];
            if (!(y >= 0.0 && y <= top_row && x >= 0.0 && x <= top_col))
                continue;  /* outside the frame (or NaN): not used */
            Py_ssize_t y0 = (Py_ssize_t)y, x0 = (Py_ssize_t)x;
            y0 = y0 > frame_rows - 2 ? frame_rows - 2 : y0;
            x0 = x0 > frame_cols - 2 ? frame_cols - 2 : x0;
            float v = bilinear(frame, kind, inv, gain, frame_cols, y0, x0, y - (double)y0, x - (double)x0);
            if (s == n_r - 1)
                outer[n_out++] = v;
            else
                inner[n_in++] = v;
        }
    }
    double contrast = NAN;
    if (n_in >= min_in && n_out >= min_out && n_in > 0 && n_out > 0)
        contrast = upper_median_f(outer, n_out) - upper_median_f(inner, n_in);
    result = PyFloat_FromDouble(contrast);
done:
    free(inner);
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&b[i]);
    return result;
}

/* ---- edge_scan ------------------------------------------------------------------------ */

/* _crossings(): on each ray the last sample below the level, where the ray starts dark and
   ends bright; writes the rays (idx), the sample just inside (k) and the sub-sample radius. */
static Py_ssize_t crossings(const float *prof, Py_ssize_t n_rays, Py_ssize_t n_s, const unsigned char *inside,
                            const double *offsets, double radius, double step, double level,
                            Py_ssize_t *idx, Py_ssize_t *k_out, double *r_edge)
{
    const float lv = (float)level;
    const float tiny = (float)1e-6;
    Py_ssize_t m = 0;
    for (Py_ssize_t r = 0; r < n_rays; r++) {
        const float *p = prof + r * n_s;
        if (!inside[r] || !(p[0] < lv) || p[n_s - 1] < lv)
            continue;
        Py_ssize_t k = n_s - 2;
        while (!(p[k] < lv))
            k--;
        float d = p[k + 1] - p[k];
        float frac = (lv - p[k]) / ((d > tiny || d != d) ? d : tiny); /* np.maximum keeps NaN */
        idx[m] = r;
        k_out[m] = k;
        r_edge[m] = (radius + offsets[k]) + (double)frac * step;
        m++;
    }
    return m;
}

static PyObject *edge_scan(PyObject *self, PyObject *args)
{
    PyObject *o_prof, *o_inside, *o_drow, *o_dcol, *o_ids, *o_off, *o_rows, *o_cols, *o_out_ids;
    Py_ssize_t n_rays, n_s, k3, k4, kout;
    double radius, step, c_row, c_col, max_row, full_min;
    if (!PyArg_ParseTuple(args, "OnnOOOOOddddddnnnOOO", &o_prof, &n_rays, &n_s, &o_inside, &o_drow, &o_dcol,
                          &o_ids, &o_off, &radius, &step, &c_row, &c_col, &max_row, &full_min, &k3, &k4, &kout,
                          &o_rows, &o_cols, &o_out_ids))
        return NULL;
    if (n_rays < 1 || n_s < 2 || n_rays > PY_SSIZE_T_MAX / 8 / n_s) {
        PyErr_SetString(PyExc_ValueError, "edge_scan: need at least one ray of two samples");
        return NULL;
    }
    Py_buffer b[9];
    int got = 0;
    PyObject *result = NULL;
    Py_ssize_t *idx = NULL, *ks = NULL;
    double *r_edge = NULL;
    float *scratch = NULL;
    if (add_buffer(o_prof, b, &got, "f", 4, n_rays * n_s, 0, "prof") < 0) goto done;
    if (add_buffer(o_inside, b, &got, "?", 1, n_rays, 0, "inside") < 0) goto done;
    if (add_buffer(o_drow, b, &got, "d", 8, n_rays, 0, "d_row") < 0) goto done;
    if (add_buffer(o_dcol, b, &got, "d", 8, n_rays, 0, "d_col") < 0) goto done;
    if (add_buffer(o_ids, b, &got, "qln", sizeof(Py_ssize_t), n_rays, 0, "ray_ids") < 0) goto done;
    if (add_buffer(o_off, b, &got, "d", 8, n_s, 0, "offsets") < 0) goto done;
    if (add_buffer(o_rows, b, &got, "d", 8, n_rays, 1, "rows_out") < 0) goto done;
    if (add_buffer(o_cols, b, &got, "d", 8, n_rays, 1, "cols_out") < 0) goto done;
    if (add_buffer(o_out_ids, b, &got, "qln", sizeof(Py_ssize_t), n_rays, 1, "ids_out") < 0) goto done;

    const float *prof = b[0].buf;
    const unsigned char *inside = b[1].buf;
    const double *d_row = b[2].buf, *d_col = b[3].buf, *offsets = b[5].buf;
    const Py_ssize_t *ray_ids = b[4].buf;
    double *rows = b[6].buf, *cols = b[7].buf;
    Py_ssize_t *out_ids = b[8].buf;

    idx = malloc(n_rays * sizeof *idx);
    ks = malloc(n_rays * sizeof *ks);
    r_edge = malloc(n_rays * sizeof *r_edge);
    scratch = malloc(2 * n_rays * sizeof *scratch);
    if (!idx || !ks || !r_edge || !scratch) {
        PyErr_NoMemory();
        goto done;
    }
    /* First pass: the level halfway between the medians of the rays' inner and outer ends. */
    for (Py_ssize_t r = 0; r < n_rays; r++) {
        scratch[2 * r] = prof[r * n_s];
        scratch[2 * r + 1] = prof[r * n_s + 1];
    }
    double inner = upper_median_f(scratch, 2 * n_rays);
    for (Py_ssize_t r = 0; r < n_rays; r++) {
        scratch[2 * r] = prof[r * n_s + n_s - 2];
        scratch[2 * r + 1] = prof[r * n_s + n_s - 1];
    }
    double level = 0.5 * (inner + upper_median_f(scratch, 2 * n_rays));
    Py_ssize_t m = crossings(prof, n_rays, n_s, inside, offsets, radius, step, level, idx, ks, r_edge);
    int full = m > 0 && (double)m >= full_min;
    for (Py_ssize_t j = 0; full && j < m; j++)
        if (c_row + d_row[idx[j]] * r_edge[j] >= max_row)
            full = 0;
    if (full) {
        /* Second pass (whole outline): levels 3 px either side of the first crossings, the
           inner one extrapolated to the edge from 3 and 4 px inside. */
        double lv[3];
        Py_ssize_t back[3] = {k3, k4, kout};
        for (int q = 0; q < 3; q++) {
            for (Py_ssize_t j = 0; j < m; j++) {
                Py_ssize_t kk = q < 2 ? ks[j] - back[q] : ks[j] + 1 + back[q];
                kk = kk < 0 ? 0 : (kk > n_s - 1 ? n_s - 1 : kk);
                scratch[j] = prof[idx[j] * n_s + kk];
            }
            lv[q] = upper_median_f(scratch, m);
        }
        level = 0.5 * (lv[0] + 3.0 * (lv[0] - lv[1]) + lv[2]);
        m = crossings(prof, n_rays, n_s, inside, offsets, radius, step, level, idx, ks, r_edge);
    }
    Py_ssize_t n = 0;
    for (Py_ssize_t j = 0; j < m; j++) {
        double row = c_row + d_row[idx[j]] * r_edge[j];
        if (row < max_row) {
            rows[n] = row;
            cols[n] = c_col + d_col[idx[j]] * r_edge[j];
            out_ids[n] = ray_ids[idx[j]];
            n++;
        }
    }
    result = PyLong_FromSsize_t(n);
done:
    free(idx);
    free(ks);
    free(r_edge);
    free(scratch);
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&b[i]);
    return result;
}

/* ---- taubin --------------------------------------------------------------------------- */

static PyObject *taubin(PyObject *self, PyObject *args)
{
    PyObject *o_rows, *o_cols;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "OOn", &o_rows, &o_cols, &n))
        return NULL;
    if (n >= 0 && n < 3)
        Py_RETURN_NONE; /* no circle: degenerate, as the NumPy twin's division by zero */
    Py_buffer br, bc;
    if (get_buffer(o_rows, &br, "d", 8, n, 0, "rows") < 0)
        return NULL;
    if (get_buffer(o_cols, &bc, "d", 8, n, 0, "cols") < 0) {
        PyBuffer_Release(&br);
        return NULL;
    }
    const double *rows = br.buf, *cols = bc.buf;
    double mr = 0.0, mc = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        mr += rows[i];
        mc += cols[i];
    }
    mr /= n;
    mc /= n;
    double mxx = 0, mxy = 0, mxz = 0, myy = 0, myz = 0, mzz = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double x = cols[i] - mc, y = rows[i] - mr, z = x * x + y * y;
        mxx += x * x; mxy += x * y; mxz += x * z;
        myy += y * y; myz += y * z; mzz += z * z;
    }
    PyBuffer_Release(&br);
    PyBuffer_Release(&bc);
    double inv_n = 1.0 / n;
    mxx *= inv_n; mxy *= inv_n; mxz *= inv_n; myy *= inv_n; myz *= inv_n; mzz *= inv_n;
    double mz = mxx + myy, cov_xy = mxx * myy - mxy * mxy;
    double a3 = 4.0 * mz, a2 = -3.0 * mz * mz - mzz;
    double a1 = mzz * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz - mz * mz * mz;
    double a0 = mxz * mxz * myy + myz * myz * mxx - mzz * cov_xy - 2.0 * mxz * myz * mxy + mz * mz * cov_xy;
    double xn = 0.0, yn = INFINITY;
    for (int it = 0; it < 20; it++) {
        double y_old = yn;
        yn = a0 + xn * (a1 + xn * (a2 + xn * a3));
        if (fabs(yn) > fabs(y_old)) {
            xn = 0.0;
            break;
        }
        double x_old = xn, slope = a1 + xn * (2.0 * a2 + 3.0 * xn * a3);
        if (slope == 0.0)
            Py_RETURN_NONE; /* the NumPy twin's ZeroDivisionError */
        xn = x_old - yn / slope;
        if (xn != 0.0 && fabs((xn - x_old) / xn) < 1e-12)
            break;
    }
    double det = xn * xn - xn * mz + cov_xy;
    if (det == 0.0 || !isfinite(det))
        Py_RETURN_NONE;
    double cx = (mxz * (myy - xn) - myz * mxy) / det / 2.0;
    double cy = (myz * (mxx - xn) - mxz * mxy) / det / 2.0;
    return Py_BuildValue("ddd", cy + mr, cx + mc, sqrt(cx * cx + cy * cy + mz));
}

/* ---- refine --------------------------------------------------------------------------- */

static PyObject *refine(PyObject *self, PyObject *args)
{
    PyObject *o_rows, *o_cols, *o_shape, *o_w, *o_cov;
    Py_ssize_t n;
    double p0, p1, p2;
    int n_iter;
    if (!PyArg_ParseTuple(args, "OOnOdddiOO", &o_rows, &o_cols, &n, &o_shape, &p0, &p1, &p2, &n_iter, &o_w, &o_cov))
        return NULL;
    if (n < 1 || n_iter < 1) {
        PyErr_SetString(PyExc_ValueError, "refine: need points and at least one iteration");
        return NULL;
    }
    Py_buffer b[5];
    int got = 0, has_shape = o_shape != Py_None;
    PyObject *result = NULL;
    double *work = NULL;
    if (add_buffer(o_rows, b, &got, "d", 8, n, 0, "rows") < 0) goto done;
    if (add_buffer(o_cols, b, &got, "d", 8, n, 0, "cols") < 0) goto done;
    if (add_buffer(o_w, b, &got, "d", 8, n, 1, "weights_out") < 0) goto done;
    if (add_buffer(o_cov, b, &got, "d", 8, 9, 1, "cov_out") < 0) goto done;
    if (has_shape) {
        if (add_buffer(o_shape, b, &got, "d", 8, n, 0, "shape_px") < 0) goto done;
    }
    const double *rows = b[0].buf, *cols = b[1].buf, *shape = has_shape ? b[4].buf : NULL;
    double *w = b[2].buf, *cov = b[3].buf;
    work = malloc(4 * n * sizeof *work);
    if (!work) {
        PyErr_NoMemory();
        goto done;
    }
    double *ur = work, *uc = work + n, *resid = work + 2 * n, *spare = work + 3 * n;
    double inv[9] = {0};
    for (int it = 0; it < n_iter; it++) {
        for (Py_ssize_t i = 0; i < n; i++) {
            double dr = rows[i] - p0, dc = cols[i] - p1;
            double dist = hypot(dr, dc) + 1e-12;
            resid[i] = dist - p2 - (has_shape ? shape[i] : 0.0);
            ur[i] = dr / dist;
            uc[i] = dc / dist;
            spare[i] = fabs(resid[i]);
        }
        /* Tukey biweight with c = 4.685 robust sigmas; 0.05 px floor (see granule.py). */
        double scale = 1.4826 * upper_median_d(spare, n);
        scale = scale > 0.05 ? scale : 0.05;
        double inv_c = 1.0 / (4.685 * scale);
        double a = 0, bb = 0, c = 0, e = 0, f = 0, ii = 0, g0 = 0, g1 = 0, g2 = 0;
        for (Py_ssize_t i = 0; i < n; i++) {
            double u = resid[i] * inv_c;
            double wi = 1.0 - u * u;
            wi = wi > 0.0 ? wi * wi : 0.0;
            w[i] = wi;
            double wr = wi * ur[i], wc = wi * uc[i];
            a += wr * ur[i]; bb += wr * uc[i]; c += wr;
            e += wc * uc[i]; f += wc; ii += wi;
            g0 += wr * resid[i]; g1 += wc * resid[i]; g2 += wi * resid[i];
        }
        /* _inverse_3x3(): cofactors of the symmetric normal matrix. */
        double co_a = e * ii - f * f, co_b = c * f - bb * ii, co_c = bb * f - c * e;
        double det = a * co_a + bb * co_b + c * co_c;
        if (!(fabs(det) > 1e-12 * fabs(a * e * ii))) {
            result = Py_None;
            Py_INCREF(result);
            goto done;
        }
        double k = 1.0 / det, co_bf = (bb * c - a * f) * k;
        inv[0] = co_a * k; inv[1] = co_b * k; inv[2] = co_c * k;
        inv[3] = co_b * k; inv[4] = (a * ii - c * c) * k; inv[5] = co_bf;
        inv[6] = co_c * k; inv[7] = co_bf; inv[8] = (a * e - bb * bb) * k;
        double s0 = inv[0] * g0 + inv[1] * g1 + inv[2] * g2;
        double s1 = inv[3] * g0 + inv[4] * g1 + inv[5] * g2;
        double s2 = inv[6] * g0 + inv[7] * g1 + inv[8] * g2;
        p0 += s0; p1 += s1; p2 += s2;
        if (fmax(fabs(s0), fmax(fabs(s1), fabs(s2))) < 1e-3)
            break;
    }
    /* Covariance at the last linearisation. */
    double wsum = 0.0, wrr = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        wsum += w[i];
        wrr += w[i] * resid[i] * resid[i];
    }
    double dof = wsum - 3.0 > 1.0 ? wsum - 3.0 : 1.0;
    double var = wrr / dof;
    for (int q = 0; q < 9; q++)
        cov[q] = inv[q] * var;
    result = Py_BuildValue("dddd", p0, p1, p2, sqrt(var));
done:
    free(work);
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&b[i]);
    return result;
}

/* ---- module --------------------------------------------------------------------------- */

static PyMethodDef methods[] = {
    {"sample_rays", sample_rays, METH_VARARGS,
     "sample_rays(frame, frame_rows, frame_cols, inv_background_or_None, inv_gain, r0, c0, h, w, cy, cx,\n"
     "            d_row, d_col, radii_px, n_rays, n_samples, out)\n--\n\n"
     "Bilinear samples of the normalised region along the rays into out (n_rays x n_samples float32)."},
    {"ring_contrast", ring_contrast, METH_VARARGS,
     "ring_contrast(frame, frame_rows, frame_cols, inv_background_or_None, inv_gain, cy, cx, d_row, d_col,\n"
     "              n_rays, radii_px, n_radii, min_inner, min_outer)\n--\n\n"
     "Median of the normalised frame on the outermost ring minus that on the inner rings (NaN if too few in frame)."},
    {"edge_scan", edge_scan, METH_VARARGS,
     "edge_scan(prof, n_rays, n_samples, inside, d_row, d_col, ray_ids, offsets_px, radius_px, step_px,\n"
     "          centre_row, centre_col, max_row_px, full_min, k3, k4, k_out, rows_out, cols_out, ids_out)\n"
     "--\n\nEdge points of edge_points() after the remap; returns how many were written."},
    {"taubin", taubin, METH_VARARGS,
     "taubin(rows, cols, n)\n--\n\nTaubin circle (row, col, radius), or None if degenerate (n < 3 included)."},
    {"refine", refine, METH_VARARGS,
     "refine(rows, cols, n, shape_px_or_None, row, col, radius, n_iter, weights_out, cov_out)\n--\n\n"
     "Geometric circle fit (row, col, radius, rms); None if the normal matrix is singular."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "tracking._edgefit",
    .m_doc = "Compiled twins of the granule fit's inner loops (see tracking/granule.py).",
    .m_size = -1,
    .m_methods = methods,
};

PyMODINIT_FUNC PyInit__edgefit(void) { return PyModule_Create(&module); }
