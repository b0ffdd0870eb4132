/* Compiled twins of the simulator's hot loop: the Dormand-Prince 5(4) step loop
   (simulate/stepper.py) and the fused accelerations of the segments (simulate/fused_rhs.py).

   step_loop()    the exact twin of stepper._step_loop(), which stays the reference (and is
                  used where this module was not built): the steps of one segment, their error
                  norm and step-size control, the storing of each accepted step and the cheap
                  event checks (the window of the position levels, the sign test of the other
                  events). It calls back into Python where the Python loop does: the step
                  bound once a step, each non-position event's function once per accepted
                  step, stepper._first_event for a step that crosses (or may graze) an event,
                  and the acceleration six times a step, unless that is an Acceleration of
                  this module: then it is evaluated in C, without a Python call.
   dp_step, dense_coefficients, locate_level, locate_newton
                  the twins of stepper._dp_step, _dense_coefficients, locate_level and
                  _locate_newton (the event's function and slope called back).
   Acceleration   a(y, v) of one kind of segment with its constants bound, the twin of the
                  closures of fused_rhs.py (which build it with the same constants); callable
                  from Python as they are.

   The floating-point operations are those of the Python code, in the same order (every
   product and sum is grouped as Python groups it, left to right; -ffp-contract=off keeps
   a * b + c two roundings; x ** p is C's pow and math.sqrt C's sqrt, as in CPython), and a
   division by zero or the square root of a negative number raises as in Python: the results
   are bit-identical (tests/test_simulate/test_sim_native.py).

   Built for CPython's limited API of 3.11 (no vectorcall there: callbacks go through
   PyObject_CallFunctionObjArgs, which CPython runs as a vectorcall without an argument
   tuple). */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

/* ---- the accelerations (simulate/fused_rhs.py) -------------------------------------- */

/* The kinds of Acceleration and the constants each binds, in this order (the names of
   fused_rhs.py's closures; `film` is the film's, `wet` the wet contact's own):
   constant   const, inv_m                                      -> const inv_m
   contact    gravity_accel, k, c                               -> fused_rhs._contact's dry
   film       origin, weight_m, lub_m, tension_m, buoy_m, drag_m, drag_a, drag_b, inv_r,
              two_r, three_r, r, sin_t, cos_t, buoy_full, drag_equator     -> _film's acc
   wet        the 16 of film, then x0, r, two_r, three_r, drag_a, drag_b, buoy_m, drag_m,
              drag_equator, weight_m, k, c                      -> _contact's wet
   stretched  h_s, edge, const, viscous, inv_m                  -> _bridge's stretched
   capillary  offset, inv_den, wetted, shrink, h_s, edge, const, pressure, viscous, inv_m
                                                                -> _bridge's acc */
enum Kind { CONSTANT, CONTACT, FILM, WET, STRETCHED, CAPILLARY, N_KINDS };
static const char *const KIND_NAMES[N_KINDS] = {"constant", "contact", "film", "wet",
                                                "stretched", "capillary"};
static const int KIND_SIZES[N_KINDS] = {2, 3, 16, 28, 5, 10};
#define MAX_CONSTANTS 28
#define FILM_SIZE 16

typedef struct {
    PyObject_HEAD
    int kind;
    double c[MAX_CONSTANTS];
} Acceleration;

static PyObject *AccelerationType; /* set at module init */

/* Python's ZeroDivisionError / ValueError of float division and math.sqrt; returns -1 */
static int zero_division(void)
{
    PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
    return -1;
}

static int domain_error(void)
{
    PyErr_SetString(PyExc_ValueError, "math domain error");
    return -1;
}

/* the film's acceleration, fused_rhs._film's acc; 0, or -1 with an exception set */
static int film(const double *c, double y, double v, double *out)
{
    const double origin = c[0], weight_m = c[1], lub_m = c[2], tension_m = c[3],
                 buoy_m = c[4], drag_m = c[5], drag_a = c[6], drag_b = c[7], inv_r = c[8],
                 two_r = c[9], three_r = c[10], r = c[11], sin_t = c[12], cos_t = c[13],
                 buoy_full = c[14], drag_equator = c[15];
    double total;
    if (lub_m != 0.0) { /* (Python's truth of a float: NaN is true as well) */
        if (y == 0.0)
            return zero_division();
        total = weight_m + lub_m * v / y;
    } else {
        total = weight_m;
    }
    double x = origin + y;
    if (!(x > 0.0)) {
        *out = total;
        return 0;
    }
    double speed = v >= 0.0 ? v : -v;
    double drag = (drag_a + drag_b * sqrt(speed) + 0.4 * speed) * v;
    if (x < two_r) {
        double cos_a = 1.0 - x * inv_r;
        double arg = 1.0 - cos_a * cos_a;
        if (arg < 0.0)
            return domain_error();
        double sin_a = sqrt(arg);
        double st = sin_t * cos_a + cos_t * sin_a;
        total = total + (tension_m * sin_a * (st >= 0.0 ? st : -st)
                         - buoy_m * x * x * (three_r - x));
        if (x < r) {
            *out = total - drag_m * x * (two_r - x) * drag;
            return 0;
        }
    } else {
        total = total - buoy_full;
    }
    *out = total - drag_equator * drag;
    return 0;
}

/* a(y, v) of an Acceleration; 0, or -1 with an exception set */
static int evaluate(const Acceleration *a, double y, double v, double *out)
{
    const double *c = a->c;
    switch (a->kind) {
    case CONSTANT:
        *out = c[0] * c[1];
        return 0;
    case CONTACT: {
        const double gravity_accel = c[0], k = c[1], damping = c[2];
        if (y <= 0.0) {
            *out = gravity_accel;
            return 0;
        }
        double q = pow(y, 0.25);
        *out = gravity_accel - (k * y * q + damping * v) * q;
        return 0;
    }
    case FILM:
        return film(c, y, v, out);
    case WET: {
        if (y <= 0.0)
            return film(c, y, v, out);
        const double *w = c + FILM_SIZE;
        const double x0 = w[0], r = w[1], two_r = w[2], three_r = w[3], drag_a = w[4],
                     drag_b = w[5], buoy_m = w[6], drag_m = w[7], drag_equator = w[8],
                     weight_m = w[9], k = w[10], damping = w[11];
        double x = x0 + y;
        double speed = v >= 0.0 ? v : -v;
        double drag = (drag_a + drag_b * sqrt(speed) + 0.4 * speed) * v;
        double liquid;
        if (x < r) {
            liquid = x * (buoy_m * x * (three_r - x) + drag_m * (two_r - x) * drag);
        } else {
            double hc = x < two_r ? x : two_r;
            liquid = buoy_m * hc * hc * (three_r - hc) + drag_equator * drag;
        }
        double q = pow(y, 0.25);
        *out = weight_m - liquid - (k * y * q + damping * v) * q;
        return 0;
    }
    case STRETCHED: {
        const double h_s = c[0], edge = c[1], cst = c[2], viscous = c[3], inv_m = c[4];
        double gap = h_s - y;
        if (gap + edge == 0.0 || gap == 0.0)
            return zero_division();
        double shape = edge / (gap + edge);
        *out = (cst - viscous * v / gap * shape * shape) * inv_m;
        return 0;
    }
    case CAPILLARY: {
        const double offset = c[0], inv_den = c[1], wetted = c[2], shrink = c[3], h_s = c[4],
                     edge = c[5], cst = c[6], pressure = c[7], viscous = c[8], inv_m = c[9];
        double r1 = (offset - y) * inv_den;
        double r2 = wetted - r1 * shrink;
        double gap = h_s - y;
        if (gap + edge == 0.0 || r1 == 0.0 || r2 == 0.0 || gap == 0.0)
            return zero_division();
        double shape = edge / (gap + edge);
        *out = (cst + pressure * (1.0 / r1 - 1.0 / r2) - viscous * v / gap * shape * shape)
               * inv_m;
        return 0;
    }
    }
    PyErr_SetString(PyExc_SystemError, "simulate._dopri: unknown Acceleration kind");
    return -1;
}

static PyObject *acceleration_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    const char *name;
    PyObject *constants;
    if (kwds != NULL && PyDict_Size(kwds) > 0) {
        PyErr_SetString(PyExc_TypeError, "Acceleration(kind, constants) takes no keywords");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "sO!:Acceleration", &name, &PyTuple_Type, &constants))
        return NULL;
    int kind = 0;
    while (kind < N_KINDS && strcmp(name, KIND_NAMES[kind]) != 0)
        kind++;
    if (kind == N_KINDS)
        return PyErr_Format(PyExc_ValueError, "unknown Acceleration kind %R", PyTuple_GetItem(args, 0));
    if (PyTuple_Size(constants) != KIND_SIZES[kind])
        return PyErr_Format(PyExc_ValueError, "Acceleration %s binds %d constants, got %zd", name,
                            KIND_SIZES[kind], PyTuple_Size(constants));
    allocfunc alloc = (allocfunc)PyType_GetSlot(type, Py_tp_alloc);
    Acceleration *self = (Acceleration *)alloc(type, 0);
    if (self == NULL)
        return NULL;
    self->kind = kind;
    for (int i = 0; i < MAX_CONSTANTS; i++)
        self->c[i] = i < KIND_SIZES[kind] ? PyFloat_AsDouble(PyTuple_GetItem(constants, i)) : 0.0;
    if (PyErr_Occurred()) {
        Py_DECREF(self);
        return NULL;
    }
    return (PyObject *)self;
}

static PyObject *acceleration_call(PyObject *self, PyObject *args, PyObject *kwds)
{
    double y, v, out;
    if (!PyArg_ParseTuple(args, "dd:Acceleration", &y, &v))
        return NULL;
    if (evaluate((Acceleration *)self, y, v, &out) < 0)
        return NULL;
    return PyFloat_FromDouble(out);
}

static PyObject *acceleration_kind(PyObject *self, void *closure)
{
    return PyUnicode_FromString(KIND_NAMES[((Acceleration *)self)->kind]);
}

static PyObject *acceleration_constants(PyObject *self, void *closure)
{
    const Acceleration *a = (const Acceleration *)self;
    PyObject *out = PyTuple_New(KIND_SIZES[a->kind]);
    for (int i = 0; out != NULL && i < KIND_SIZES[a->kind]; i++) {
        PyObject *item = PyFloat_FromDouble(a->c[i]);
        if (item == NULL || PyTuple_SetItem(out, i, item) < 0) {
            Py_CLEAR(out);
        }
    }
    return out;
}

static void acceleration_dealloc(PyObject *self)
{
    PyTypeObject *type = Py_TYPE(self);
    freefunc free_ = (freefunc)PyType_GetSlot(type, Py_tp_free);
    free_(self);
    Py_DECREF(type);
}

static PyGetSetDef acceleration_getset[] = {
    {"kind", acceleration_kind, NULL, "The kind of segment (str).", NULL},
    {"constants", acceleration_constants, NULL, "The constants it binds (tuple of float).",
     NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyDoc_STRVAR(acceleration_doc,
"Acceleration(kind, constants)\n--\n\n"
"a(y, v) (m/s^2) of one kind of segment with its constants bound, compiled: the twin of a\n"
"closure of simulate.fused_rhs (see there and simulate/_dopri.c for the kinds).");

static PyType_Slot acceleration_slots[] = {
    {Py_tp_new, acceleration_new},
    {Py_tp_call, acceleration_call},
    {Py_tp_dealloc, acceleration_dealloc},
    {Py_tp_getset, acceleration_getset},
    {Py_tp_doc, (void *)acceleration_doc},
    {0, NULL},
};

static PyType_Spec acceleration_spec = {
    .name = "simulate._dopri.Acceleration",
    .basicsize = sizeof(Acceleration),
    .itemsize = 0,
    .flags = Py_TPFLAGS_DEFAULT,
    .slots = acceleration_slots,
};

/* ---- the step loop (simulate/stepper.py) -------------------------------------------- */

/* Dormand-Prince 5(4) tableau, as simulate/stepper.py (and scipy.integrate.RK45) */
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561,
                    A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247,
                    A64 = 49.0 / 176, A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784,
                    B6 = 11.0 / 84;
static const double E1 = -71.0 / 57600, E3 = 71.0 / 16695, E4 = -71.0 / 1920,
                    E5 = 17253.0 / 339200, E6 = -22.0 / 525, E7 = 1.0 / 40;
static const double SAFETY = 0.9, MIN_FACTOR = 0.2, MAX_FACTOR = 10.0;

/* A position event: y = level, crossed in `direction`. */
typedef struct {
    Py_ssize_t index;
    double level;
    long direction;
} Level;

/* Any other event: its function g(y, v), crossed in `direction`. */
typedef struct {
    Py_ssize_t index;
    PyObject *func; /* borrowed from the caller's list */
    long direction;
} Other;

/* stepper._crossed(): whether g went from g0 to g1 through zero in the direction */
static int crossed(double g0, double g1, long direction)
{
    if (direction < 0)
        return g0 > 0.0 && 0.0 >= g1;
    if (direction > 0)
        return g0 < 0.0 && 0.0 <= g1;
    return g0 * g1 <= 0.0 && g0 != 0.0;
}

/* stepper._level_window(): the nearest levels at or below and at or above y */
static void level_window(const Level *levels, Py_ssize_t n, double y, double *lo, double *hi)
{
    *lo = -INFINITY;
    *hi = INFINITY;
    for (Py_ssize_t i = 0; i < n; i++) {
        double level = levels[i].level;
        if (*lo < level && level <= y)
            *lo = level;
        if (y <= level && level < *hi)
            *hi = level;
    }
}

/* func(y, v) of a Python callable as a float; its result object in *result if `result` is
   not NULL (a new reference), else released. 0, or -1 with an exception set. */
static int call_yv(PyObject *func, double y, double v, double *out, PyObject **result)
{
    PyObject *oy = PyFloat_FromDouble(y), *ov = PyFloat_FromDouble(v), *r = NULL;
    if (oy != NULL && ov != NULL)
        r = PyObject_CallFunctionObjArgs(func, oy, ov, NULL);
    Py_XDECREF(oy);
    Py_XDECREF(ov);
    if (r == NULL)
        return -1;
    *out = PyFloat_AsDouble(r);
    if (*out == -1.0 && PyErr_Occurred()) {
        Py_DECREF(r);
        return -1;
    }
    if (result != NULL)
        *result = r;
    else
        Py_DECREF(r);
    return 0;
}

/* the segment's acceleration: compiled if it is an Acceleration, else called */
static int accel(PyObject *acc, const Acceleration *native, double y, double v, double *out)
{
    return native != NULL ? evaluate(native, y, v, out) : call_yv(acc, y, v, out, NULL);
}

/* One Dormand-Prince step from (y, v) with a1 = a(y, v): stepper._dp_step */
typedef struct {
    double y_new, v_new, a7, err_y, err_v;
    double ky[6], kv[6]; /* the six non-zero stages of y (v, v3..v6, v_new) and of v */
} Step;

static int dp_step(PyObject *acc, const Acceleration *native, double y, double v, double a1,
                   double h, Step *s)
{
    double k2v, k3v, k4v, k5v, k6v, a7;
    double v2 = v + h * A21 * a1;
    if (accel(acc, native, y + h * A21 * v, v2, &k2v) < 0)
        return -1;
    double v3 = v + h * (A31 * a1 + A32 * k2v);
    if (accel(acc, native, y + h * (A31 * v + A32 * v2), v3, &k3v) < 0)
        return -1;
    double v4 = v + h * (A41 * a1 + A42 * k2v + A43 * k3v);
    if (accel(acc, native, y + h * (A41 * v + A42 * v2 + A43 * v3), v4, &k4v) < 0)
        return -1;
    double v5 = v + h * (A51 * a1 + A52 * k2v + A53 * k3v + A54 * k4v);
    if (accel(acc, native, y + h * (A51 * v + A52 * v2 + A53 * v3 + A54 * v4), v5, &k5v) < 0)
        return -1;
    double v6 = v + h * (A61 * a1 + A62 * k2v + A63 * k3v + A64 * k4v + A65 * k5v);
    if (accel(acc, native, y + h * (A61 * v + A62 * v2 + A63 * v3 + A64 * v4 + A65 * v5), v6,
              &k6v) < 0)
        return -1;
    double y_new = y + h * (B1 * v + B3 * v3 + B4 * v4 + B5 * v5 + B6 * v6);
    double v_new = v + h * (B1 * a1 + B3 * k3v + B4 * k4v + B5 * k5v + B6 * k6v);
    if (accel(acc, native, y_new, v_new, &a7) < 0)
        return -1;
    s->y_new = y_new;
    s->v_new = v_new;
    s->a7 = a7;
    s->err_y = h * (E1 * v + E3 * v3 + E4 * v4 + E5 * v5 + E6 * v6 + E7 * v_new);
    s->err_v = h * (E1 * a1 + E3 * k3v + E4 * k4v + E5 * k5v + E6 * k6v + E7 * a7);
    const double ky[6] = {v, v3, v4, v5, v6, v_new}, kv[6] = {a1, k3v, k4v, k5v, k6v, a7};
    memcpy(s->ky, ky, sizeof ky);
    memcpy(s->kv, kv, sizeof kv);
    return 0;
}

/* the native Acceleration behind acc, or NULL for any other callable */
static const Acceleration *native_of(PyObject *acc)
{
    return PyObject_TypeCheck(acc, (PyTypeObject *)AccelerationType) ? (Acceleration *)acc
                                                                     : NULL;
}

/* (index, level, direction) or (index, func, direction) items of a list into `n` entries */
static int parse_events(PyObject *list, Py_ssize_t n, Level *levels, Other *others)
{
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyList_GetItem(list, i);
        PyObject *index, *what, *direction;
        if (item == NULL || !PyArg_ParseTuple(item, "OOO", &index, &what, &direction))
            return -1;
        Py_ssize_t k = PyLong_AsSsize_t(index);
        long d = PyLong_AsLong(direction);
        if (PyErr_Occurred())
            return -1;
        if (levels != NULL) {
            levels[i].index = k;
            levels[i].level = PyFloat_AsDouble(what);
            levels[i].direction = d;
            if (PyErr_Occurred())
                return -1;
        } else {
            others[i].index = k;
            others[i].func = what;
            others[i].direction = d;
        }
    }
    return 0;
}

/* a tuple of n floats */
static PyObject *floats(int n, const double *x)
{
    PyObject *out = PyTuple_New(n);
    for (int i = 0; out != NULL && i < n; i++) {
        PyObject *item = PyFloat_FromDouble(x[i]);
        if (item == NULL || PyTuple_SetItem(out, i, item) < 0)
            Py_CLEAR(out);
    }
    return out;
}

PyDoc_STRVAR(step_loop_doc,
"step_loop(acc, step_bound, others, levels, g_old, first_event, events, steps, t_stop, y, v,\n"
"          a1, h, rtol, atol_y, atol_v, tries_left, root_floor, lo, hi, grazing)\n--\n\n"
"The step loop of one segment: simulate.stepper._step_loop, compiled (the same arguments and\n"
"result; see there).");

static PyObject *step_loop(PyObject *self, PyObject *args)
{
    PyObject *acc, *step_bound, *others_list, *levels_list, *g_old, *first_event, *events, *steps;
    double t_stop, y, v, a1, h, rtol, atol_y, atol_v, root_floor, lo, hi;
    Py_ssize_t tries_left;
    int grazing;
    if (!PyArg_ParseTuple(args, "OOO!O!O!OOO!ddddddddndddp:step_loop", &acc, &step_bound,
                          &PyList_Type, &others_list, &PyList_Type, &levels_list, &PyList_Type,
                          &g_old, &first_event, &events, &PyList_Type, &steps, &t_stop, &y, &v,
                          &a1, &h, &rtol, &atol_y, &atol_v, &tries_left, &root_floor, &lo, &hi,
                          &grazing))
        return NULL;
    const Acceleration *native = native_of(acc);
    Py_ssize_t n_levels = PyList_Size(levels_list), n_others = PyList_Size(others_list);
    Level *levels = PyMem_Malloc((n_levels + 1) * sizeof(Level));
    Other *others = PyMem_Malloc((n_others + 1) * sizeof(Other));
    PyObject *result = NULL;
    const char *status = NULL;
    if (levels == NULL || others == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    if (parse_events(levels_list, n_levels, levels, NULL) < 0
        || parse_events(others_list, n_others, NULL, others) < 0)
        goto done;
    double t = 0.0, h_prev = 0.0, root_prev = root_floor;
    int rejected_last = 0;
    double ay = y >= 0.0 ? y : -y, av = v >= 0.0 ? v : -v; /* |y| and |v| at the step start */
    for (;;) {
        if (tries_left <= 0) {
            status = "step_limit";
            break;
        }
        double left = t_stop - t;
        if (left <= 0.0) {
            status = "time_limit";
            break;
        }
        if (h < 1e-14 * t || h < 1e-300) { /* the clock would no longer advance */
            status = "failed";
            break;
        }
        if (h > left)
            h = left;
        if (step_bound != Py_None) {
            double bound;
            if (call_yv(step_bound, y, v, &bound, NULL) < 0)
                goto done;
            if (bound < h)
                h = bound;
        }
        tries_left -= 1;
        Step st;
        if (dp_step(acc, native, y, v, a1, h, &st) < 0)
            goto done;
        const double y_new = st.y_new, v_new = st.v_new, a7 = st.a7;
        double ay_new = y_new >= 0.0 ? y_new : -y_new;
        double av_new = v_new >= 0.0 ? v_new : -v_new;
        double den_y = atol_y + rtol * (ay >= ay_new ? ay : ay_new);
        double den_v = atol_v + rtol * (av >= av_new ? av : av_new);
        if (den_y == 0.0 || den_v == 0.0) {
            zero_division();
            goto done;
        }
        double e_y = st.err_y / den_y, e_v = st.err_v / den_v;
        double err2 = 0.5 * (e_y * e_y + e_v * e_v); /* the squared RMS norm */
        if (!(err2 <= 1.0)) { /* too large, or not finite */
            if (isfinite(err2) && isfinite(a7)) {
                double factor = SAFETY * pow(err2, -0.1);
                h *= factor > MIN_FACTOR ? factor : MIN_FACTOR;
            } else {
                h *= MIN_FACTOR;
            }
            rejected_last = 1;
            continue;
        }
        /* an event crossed in this step? */
        int crossed_any = 0;
        if (!(lo < y_new && y_new < hi)) {
            for (Py_ssize_t i = 0; i < n_levels && !crossed_any; i++)
                crossed_any = crossed(y - levels[i].level, y_new - levels[i].level,
                                      levels[i].direction);
            if (!crossed_any)
                level_window(levels, n_levels, y_new, &lo, &hi);
        }
        for (Py_ssize_t i = 0; i < n_others && !crossed_any; i++) {
            PyObject *o_g;
            double g_new;
            if (call_yv(others[i].func, y_new, v_new, &g_new, &o_g) < 0)
                goto done;
            PyObject *o_g0 = PyList_GetItem(g_old, others[i].index);
            double g0 = o_g0 == NULL ? -1.0 : PyFloat_AsDouble(o_g0);
            if (g0 == -1.0 && PyErr_Occurred()) {
                Py_DECREF(o_g);
                goto done;
            }
            if (crossed(g0, g_new, others[i].direction)) {
                Py_DECREF(o_g);
                crossed_any = 1;
            } else if (PyList_SetItem(g_old, others[i].index, o_g) < 0) { /* steals o_g */
                goto done;
            }
        }
        double stages[16] = {t, h, y, v}; /* the step as stored: t, h, y, v, ky, kv */
        memcpy(stages + 4, st.ky, sizeof st.ky);
        memcpy(stages + 10, st.kv, sizeof st.kv);
        if (crossed_any || (grazing && v < 0.0 && 0.0 < v_new)) {
            for (Py_ssize_t i = 0; i < n_levels; i++) {
                PyObject *g = PyFloat_FromDouble(y - levels[i].level);
                if (g == NULL || PyList_SetItem(g_old, levels[i].index, g) < 0)
                    goto done;
            }
            PyObject *ky = floats(6, stages + 4), *kv = floats(6, stages + 10);
            PyObject *hit = ky == NULL || kv == NULL ? NULL : PyObject_CallFunction(
                first_event, "OOdddOOdd", events, g_old, y, v, h, ky, kv, y_new, v_new);
            if (hit != NULL && hit != Py_None)
                result = Py_BuildValue("(sndddddOOOdd)", "event", tries_left, t, y, v, a1, h,
                                       hit, ky, kv, y_new, v_new);
            Py_XDECREF(ky);
            Py_XDECREF(kv);
            if (hit == NULL || hit != Py_None) {
                Py_XDECREF(hit);
                goto done; /* an error, or the event that ends the segment */
            }
            Py_DECREF(hit);
        }
        {
            PyObject *stored = floats(16, stages);
            if (stored == NULL)
                goto done;
            int failed = PyList_Append(steps, stored);
            Py_DECREF(stored);
            if (failed < 0)
                goto done;
        }
        /* step control: the standard factor, and Gustafsson's predictive one (as in Hairer's
           RADAU5), whichever is smaller */
        double err2_c = err2 > 1e-20 ? err2 : 1e-20;
        double inv_root = pow(err2_c, -0.1);
        double standard = SAFETY * inv_root;
        double factor = standard < MAX_FACTOR ? standard : MAX_FACTOR;
        if (h_prev > 0.0) {
            double predictive = standard * (h / h_prev) * (root_prev * inv_root);
            if (predictive < factor)
                factor = predictive;
        }
        if (factor < MIN_FACTOR)
            factor = MIN_FACTOR;
        h_prev = h;
        root_prev = err2_c > 1e-8 ? 1.0 / inv_root : root_floor;
        if (rejected_last) {
            if (factor > 1.0)
                factor = 1.0;
            rejected_last = 0;
        }
        t = t + h;
        y = y_new;
        v = v_new;
        a1 = a7;
        ay = ay_new;
        av = av_new;
        h *= factor;
    }
    result = Py_BuildValue("(sndddddOOOdd)", status, tries_left, t, y, v, a1, h, Py_None, Py_None,
                           Py_None, NAN, NAN);
done:
    PyMem_Free(levels);
    PyMem_Free(others);
    return result;
}

PyDoc_STRVAR(dp_step_doc,
"dp_step(acc, y, v, a1, h)\n--\n\n"
"One Dormand-Prince step: simulate.stepper._dp_step, compiled.");

static PyObject *py_dp_step(PyObject *self, PyObject *args)
{
    PyObject *acc;
    double y, v, a1, h;
    Step s;
    if (!PyArg_ParseTuple(args, "Odddd:dp_step", &acc, &y, &v, &a1, &h)
        || dp_step(acc, native_of(acc), y, v, a1, h, &s) < 0)
        return NULL;
    PyObject *ky = floats(6, s.ky), *kv = floats(6, s.kv), *out = NULL;
    if (ky != NULL && kv != NULL)
        out = Py_BuildValue("(dddddOO)", s.y_new, s.v_new, s.a7, s.err_y, s.err_v, ky, kv);
    Py_XDECREF(ky);
    Py_XDECREF(kv);
    return out;
}

/* the columns sigma^2..sigma^4 of the dense-output matrix P (rows: stages 1, 3..7; the
   sigma^1 column is (1, 0, 0, 0, 0, 0)), as stepper.P */
static const double P[6][3] = {
    {-8048581381.0 / 2820520608, 8663915743.0 / 2820520608, -12715105075.0 / 11282082432},
    {131558114200.0 / 32700410799, -68118460800.0 / 10900136933, 87487479700.0 / 32700410799},
    {-1754552775.0 / 470086768, 14199869525.0 / 1410260304, -10690763975.0 / 1880347072},
    {127303824393.0 / 49829197408, -318862633887.0 / 49829197408,
     701980252875.0 / 199316789632},
    {-282668133.0 / 205662961, 2019193451.0 / 616988883, -1453857185.0 / 822651844},
    {40617522.0 / 29380423, -110615467.0 / 29380423, 69997945.0 / 29380423},
};

PyDoc_STRVAR(dense_coefficients_doc,
"dense_coefficients(k)\n--\n\n"
"The quartic dense output's coefficients of one component from its six non-zero stages:\n"
"simulate.stepper._dense_coefficients, compiled.");

static PyObject *dense_coefficients(PyObject *self, PyObject *arg)
{
    double k[6];
    if (!PyArg_ParseTuple(arg, "dddddd:dense_coefficients", k, k + 1, k + 2, k + 3, k + 4, k + 5))
        return NULL;
    double q[4] = {k[0]};
    for (int j = 0; j < 3; j++)
        q[j + 1] = k[0] * P[0][j] + k[1] * P[1][j] + k[2] * P[2][j] + k[3] * P[3][j]
                   + k[4] * P[4][j] + k[5] * P[5][j];
    return floats(4, q);
}

PyDoc_STRVAR(locate_level_doc,
"locate_level(level, y, h, qy, upper=1.0, tol=1e-15)\n--\n\n"
"Where the dense output of y reaches level, by Newton's method: simulate.stepper.locate_level,\n"
"compiled (None where that gives up).");

static PyObject *locate_level(PyObject *self, PyObject *args)
{
    double level, y, h, q[4], upper = 1.0, tol = 1e-15;
    if (!PyArg_ParseTuple(args, "ddd(dddd)|dd:locate_level", &level, &y, &h, q, q + 1, q + 2,
                          q + 3, &upper, &tol))
        return NULL;
    double c1 = h * q[0], c2 = h * q[1], c3 = h * q[2], c4 = h * q[3];
    double d2 = 2.0 * c2, d3 = 3.0 * c3, d4 = 4.0 * c4;
    double p0 = y - level;
    double p1 = p0 + upper * (c1 + upper * (c2 + upper * (c3 + upper * c4)));
    if (p0 == p1)
        Py_RETURN_NONE;
    double s = upper * p0 / (p0 - p1);
    for (int i = 0; i < 8; i++) {
        double dp = c1 + s * (d2 + s * (d3 + s * d4));
        if (dp == 0.0)
            Py_RETURN_NONE;
        double step = (p0 + s * (c1 + s * (c2 + s * (c3 + s * c4)))) / dp;
        s -= step;
        if (!(0.0 <= s && s <= upper))
            Py_RETURN_NONE;
        if (-tol < step && step < tol)
            return PyFloat_FromDouble(s);
    }
    Py_RETURN_NONE;
}

PyDoc_STRVAR(locate_newton_doc,
"locate_newton(ev, y, v, h, qy, qv, upper, tol=1e-15)\n--\n\n"
"Where the event ev reaches zero on the step's dense output, by Newton's method with its slope:\n"
"simulate.stepper._locate_newton, compiled (None where that gives up).");

static PyObject *locate_newton(PyObject *self, PyObject *args)
{
    PyObject *ev;
    double y, v, h, qy[4], qv[4], upper, tol = 1e-15;
    if (!PyArg_ParseTuple(args, "Oddd(dddd)(dddd)d|d:locate_newton", &ev, &y, &v, &h, qy, qy + 1,
                          qy + 2, qy + 3, qv, qv + 1, qv + 2, qv + 3, &upper, &tol))
        return NULL;
    PyObject *func = PyObject_GetAttrString(ev, "func"), *slope = NULL, *out = NULL;
    if (func == NULL || (slope = PyObject_GetAttrString(ev, "slope")) == NULL)
        goto done;
    /* the dense output's polynomials in sigma, their coefficients scaled once */
    const double y1 = qy[0], y2 = qy[1], y3 = qy[2], y4 = qy[3];
    const double v1 = qv[0], v2 = qv[1], v3 = qv[2], v4 = qv[3];
    const double cy1 = h * y1, cy2 = h * y2, cy3 = h * y3, cy4 = h * y4;
    const double cv1 = h * v1, cv2 = h * v2, cv3 = h * v3, cv4 = h * v4;
    const double dy2 = 2.0 * y2, dy3 = 3.0 * y3, dy4 = 4.0 * y4;
    const double dv2 = 2.0 * v2, dv3 = 3.0 * v3, dv4 = 4.0 * v4;
    double g0, gu;
    if (call_yv(func, y, v, &g0, NULL) < 0
        || call_yv(func, y + upper * (cy1 + upper * (cy2 + upper * (cy3 + upper * cy4))),
                   v + upper * (cv1 + upper * (cv2 + upper * (cv3 + upper * cv4))), &gu,
                   NULL) < 0)
        goto done;
    if (g0 == gu || g0 * gu > 0.0) {
        out = Py_NewRef(Py_None);
        goto done;
    }
    double s = upper * g0 / (g0 - gu);
    for (int i = 0; i < 8; i++) {
        double ys = y + s * (cy1 + s * (cy2 + s * (cy3 + s * cy4)));
        double vs = v + s * (cv1 + s * (cv2 + s * (cv3 + s * cv4)));
        PyObject *r = PyObject_CallFunction(slope, "dddd", ys, vs,
                                            y1 + s * (dy2 + s * (dy3 + s * dy4)),
                                            v1 + s * (dv2 + s * (dv3 + s * dv4)));
        if (r == NULL)
            goto done;
        double slope_value = PyFloat_AsDouble(r);
        Py_DECREF(r);
        if (slope_value == -1.0 && PyErr_Occurred())
            goto done;
        double dg = h * slope_value, g;
        if (dg == 0.0) {
            out = Py_NewRef(Py_None);
            goto done;
        }
        if (call_yv(func, ys, vs, &g, NULL) < 0)
            goto done;
        double step = g / dg;
        s -= step;
        if (!(0.0 <= s && s <= upper)) {
            out = Py_NewRef(Py_None);
            goto done;
        }
        if (-tol < step && step < tol) {
            out = PyFloat_FromDouble(s);
            goto done;
        }
    }
    out = Py_NewRef(Py_None);
done:
    Py_XDECREF(func);
    Py_XDECREF(slope);
    return out;
}

/* ---- the module ----------------------------------------------------------------------- */

static PyMethodDef methods[] = {
    {"step_loop", step_loop, METH_VARARGS, step_loop_doc},
    {"dp_step", py_dp_step, METH_VARARGS, dp_step_doc},
    {"dense_coefficients", dense_coefficients, METH_O, dense_coefficients_doc},
    {"locate_level", locate_level, METH_VARARGS, locate_level_doc},
    {"locate_newton", locate_newton, METH_VARARGS, locate_newton_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "simulate._dopri",
    .m_doc = "Compiled twins of the simulator's step loop and fused accelerations (see "
             "simulate/stepper.py and simulate/fused_rhs.py).",
    .m_size = -1,
    .m_methods = methods,
};

PyMODINIT_FUNC PyInit__dopri(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    AccelerationType = PyType_FromSpec(&acceleration_spec);
    if (AccelerationType == NULL || PyModule_AddObjectRef(m, "Acceleration", AccelerationType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
