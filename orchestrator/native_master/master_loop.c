/* The compiled master loop: the time loop of orchestrator/masters (Jacobi, Gauss-Seidel,
 * adaptive) over FMI 2.0 and FMI 3.0 co-simulation instances (any mix), with no Python
 * inside it.  An FMI 3.0 instance may end a step early at an event inside it (a contact
 * onset), as the Python adaptive master lets it (AdaptiveMaster._sweep): the others then
 * step only to that instant, nothing is rolled back.  An FMI 3.0 instance in event mode
 * passes through it where it asks (eventHandlingNeeded) or its nextEventTime is reached,
 * as orchestrator/fmi3.py's Fmi3Instance does, and its nextEventTime ends a step too.
 *
 * The Python face (orchestrator/native_master/loop.py) instantiates and initialises the
 * FMUs (fmpy), configures the Python master object and hands this loop everything it
 * reads: per component its binary (dlopened here; the same file fmpy loaded, so the same
 * handle), its fmi2Component or fmi3Instance and the value references and buffers of its ports (the very
 * buffers of the Python side), the routes, the probes and the master's options.  Every
 * floating-point operation is the Python master's, in the same order (-ffp-contract=off),
 * so both give the same trajectories to the bit.
 *
 * master_run() advances at most max_steps accepted steps and returns, so that the host
 * can take the recorded rows, report progress and handle Ctrl-C between chunks.  A chunk
 * ends between accepted steps: no FMU state is saved across a return.
 */
#define _POSIX_C_SOURCE 199309L   /* clock_gettime */
#include <dlfcn.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "fmi3FunctionTypes.h"

/* the structures, enumerations and constants shared with the Python face (loop.py) and
 * the Python adaptive master (orchestrator/masters/step_control.py): generated at build
 * time by orchestrator/native_master/layout.py */
#include "master_layout.h"

size_t master_struct_size(void) { return sizeof(Master); }
size_t master_unit_size(void) { return sizeof(Unit); }

static int fail(Master *m, int code, int unit, double t, double h) {
    m->failure.code = code;
    m->failure.unit = unit;
    m->failure.t = t;
    m->failure.h = h;
    m->failure.time = unit >= 0 ? m->units[unit].time : t;
    return -1;
}

static int fail_call(Master *m, int unit, int call, int status) {
    m->failure.call = call;
    m->failure.status = status;
    return fail(m, FAIL_CALL, unit, m->units[unit].time, 0.0);
}

static double now(void) {
    struct timespec clock;
    clock_gettime(CLOCK_MONOTONIC, &clock);
    return (double)clock.tv_sec + 1e-9 * (double)clock.tv_nsec;
}

/* an FMI call, its time added to the unit's when timing (a benchmark: the FMUs' own share) */
#define TIMED(m, u, status, expression) \
    do { \
        double started_ = (m)->timing ? now() : 0.0; \
        status = (expression); \
        if ((m)->timing) (u)->fmi_seconds += now() - started_; \
    } while (0)

/* fmpy's check: a status above fmi2Warning fails the call */
#define CHECKED(m, k, call, expression) \
    do { \
        int status_; \
        TIMED(m, &(m)->units[k], status_, expression); \
        if (status_ > fmi2Warning) return fail_call(m, k, call, status_); \
    } while (0)

/* ----- loading -------------------------------------------------------------------------- */
static void *symbol(Unit *u, const char *name) { return dlsym(u->library, name); }

int master_load(Master *m) {
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        u->library = dlopen(u->library_path, RTLD_NOW | RTLD_LOCAL);
        if (!u->library || (u->fmi_version != 2 && u->fmi_version != 3)) return fail(m, FAIL_LOAD, k, m->t, 0.0);
        const char *const *names = FMI_FUNCTIONS[u->fmi_version - 2];
        u->do_step = symbol(u, names[CALL_DO_STEP]);
        u->get_real = symbol(u, names[CALL_GET_REAL]);
        u->set_real = symbol(u, names[CALL_SET_REAL]);
        u->get_state = symbol(u, names[CALL_GET_STATE]);
        u->set_state = symbol(u, names[CALL_SET_STATE]);
        u->free_state = symbol(u, names[CALL_FREE_STATE]);
        if (!u->do_step || !u->get_real || !u->set_real || !u->get_state || !u->set_state || !u->free_state)
            return fail(m, FAIL_LOAD, k, m->t, 0.0);
        if (u->event_mode) {   /* FMI 3.0 only (loop.py sets it for an Fmi3Instance in event mode) */
            u->enter_event_mode = symbol(u, names[CALL_ENTER_EVENT_MODE]);
            u->update_discrete_states = symbol(u, names[CALL_UPDATE_DISCRETE_STATES]);
            u->enter_step_mode = symbol(u, names[CALL_ENTER_STEP_MODE]);
            if (u->fmi_version != 3 || !u->enter_event_mode || !u->update_discrete_states || !u->enter_step_mode)
                return fail(m, FAIL_LOAD, k, m->t, 0.0);
        }
        u->saved = NULL;
        u->saved_inputs = u->inputs.size ? malloc(sizeof(double) * u->inputs.size) : NULL;
        if (u->inputs.size && !u->saved_inputs) return fail(m, FAIL_MEMORY, k, m->t, 0.0);
    }
    return 0;
}

static int unit_free_state(Unit *u);

void master_unload(Master *m) {
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        if (u->saved && u->free_state) unit_free_state(u);
        u->saved = NULL;
        free(u->saved_inputs);
        u->saved_inputs = NULL;
        if (u->library) dlclose(u->library);
        u->library = NULL;
    }
}

/* ----- one signature for both versions' functions (the statuses are numbered alike) ------ */
static int unit_get(Unit *u, const Group *g) {
    if (u->fmi_version == 2)
        return ((fmi2GetRealTYPE *)u->get_real)(u->component, g->references, (size_t)g->size, g->values);
    return ((fmi3GetFloat64TYPE *)u->get_real)(u->component, g->references, (size_t)g->size, g->values,
                                               (size_t)g->size);
}

static int unit_set(Unit *u, const Group *g) {
    if (u->fmi_version == 2)
        return ((fmi2SetRealTYPE *)u->set_real)(u->component, g->references, (size_t)g->size, g->values);
    return ((fmi3SetFloat64TYPE *)u->set_real)(u->component, g->references, (size_t)g->size, g->values,
                                               (size_t)g->size);
}

/* a step from t of h; *last: where it ended (before t + h after an FMI 3.0 early return);
 * *event: FMI 3.0 eventHandlingNeeded */
static int unit_do_step(Unit *u, double t, double h, int *early, double *last, int *event) {
    *early = *event = 0;
    *last = t + h;
    if (u->fmi_version == 2) return ((fmi2DoStepTYPE *)u->do_step)(u->component, t, h, fmi2True);
    fmi3Boolean needed = fmi3False, terminate = fmi3False, returned = fmi3False;
    fmi3Float64 reached = t + h;
    int status = ((fmi3DoStepTYPE *)u->do_step)(u->component, t, h, fmi3True, &needed, &terminate, &returned,
                                                 &reached);
    if (returned) {   /* Fmi3Instance.do_step: time is the last successful time */
        *early = 1;
        *last = reached;
    }
    *event = needed ? 1 : 0;
    return status;
}

static int unit_update_discrete_states(Unit *u, int *need_update, int *terminate, int *defined, double *next) {
    fmi3Boolean update = fmi3False, stop = fmi3False, nominals = fmi3False, values = fmi3False, known = fmi3False;
    fmi3Float64 at = 0.0;
    int status = ((fmi3UpdateDiscreteStatesTYPE *)u->update_discrete_states)(u->component, &update, &stop, &nominals,
                                                                             &values, &known, &at);
    *need_update = update ? 1 : 0;
    *terminate = stop ? 1 : 0;
    *defined = known ? 1 : 0;
    *next = at;
    return status;
}

static int unit_get_state(Unit *u) {
    if (u->fmi_version == 2) return ((fmi2GetFMUstateTYPE *)u->get_state)(u->component, (fmi2FMUstate *)&u->saved);
    return ((fmi3GetFMUStateTYPE *)u->get_state)(u->component, (fmi3FMUState *)&u->saved);
}

static int unit_set_state(Unit *u) {
    if (u->fmi_version == 2) return ((fmi2SetFMUstateTYPE *)u->set_state)(u->component, u->saved);
    return ((fmi3SetFMUStateTYPE *)u->set_state)(u->component, u->saved);
}

static int unit_free_state(Unit *u) {
    if (u->fmi_version == 2) return ((fmi2FreeFMUstateTYPE *)u->free_state)(u->component, (fmi2FMUstate *)&u->saved);
    return ((fmi3FreeFMUStateTYPE *)u->free_state)(u->component, (fmi3FMUState *)&u->saved);
}

/* ----- the four operations of orchestrator.coupling.CoupledSystem ---------------------- */
static int read_group(Master *m, int k, Group *g) {
    Unit *u = &m->units[k];
    CHECKED(m, k, CALL_GET_REAL, unit_get(u, g));
    return 0;
}

static int push(Master *m, int k) {
    Unit *u = &m->units[k];
    CHECKED(m, k, CALL_SET_REAL, unit_set(u, &u->inputs));
    return 0;
}

static int exchange(Master *m, int k) {
    Unit *u = &m->units[k];
    if (read_group(m, k, &u->outputs)) return -1;
    for (int i = 0; i < u->outputs.size; i++)
        if (!isfinite(u->outputs.values[i])) {
            m->failure.index = i;
            return fail(m, FAIL_NOT_FINITE, k, u->time, 0.0);
        }
    for (int r = 0; r < m->n_routes; r++) {
        Route *route = &m->routes[r];
        if (route->source != k) continue;
        double *target = m->units[route->target].inputs.values;
        for (int i = 0; i < route->size; i++) target[route->target_index[i]] = u->outputs.values[route->source_index[i]];
    }
    return 0;
}

/* Fmi3Instance.handle_event: event mode at the unit's time, fmi3UpdateDiscreteStates until
 * no further update is needed (its nextEventTime kept), step mode */
static int handle_event(Master *m, int k) {
    Unit *u = &m->units[k];
    CHECKED(m, k, CALL_ENTER_EVENT_MODE, ((fmi3EnterEventModeTYPE *)u->enter_event_mode)(u->component));
    int need_update = 1, terminate = 0, defined = 0;
    double next = 0.0;
    for (int i = 0; i < EVENT_ITERATIONS && need_update; i++) {
        CHECKED(m, k, CALL_UPDATE_DISCRETE_STATES, unit_update_discrete_states(u, &need_update, &terminate, &defined,
                                                                              &next));
        if (terminate) return fail(m, FAIL_TERMINATE, k, u->time, 0.0);
    }
    if (need_update) return fail(m, FAIL_EVENT_ITERATION, k, u->time, 0.0);
    u->next_event_time = defined ? next : INFINITY;
    CHECKED(m, k, CALL_ENTER_STEP_MODE, ((fmi3EnterStepModeTYPE *)u->enter_step_mode)(u->component));
    return 0;
}

static int checked_step(Master *m, int k, double t, double h) {
    Unit *u = &m->units[k];
    u->time = t;
    int status, early, event;
    double last;
    TIMED(m, u, status, unit_do_step(u, t, h, &early, &last, &event));
    if (status == fmi2Discard) return fail(m, FAIL_DISCARD, k, t, h);
    if (status > fmi2Warning) return fail_call(m, k, CALL_DO_STEP, status);
    u->returned_early = early;
    u->time = last;
    if (u->event_mode && (event || u->time >= u->next_event_time - EVENT_EPSILON))
        return handle_event(m, k);   /* the FMU asked for it, or its announced instant is reached */
    return 0;
}

static int save_all(Master *m) {
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        CHECKED(m, k, CALL_GET_STATE, unit_get_state(u));
        memcpy(u->saved_inputs, u->inputs.values, sizeof(double) * u->inputs.size);
        u->saved_next_event_time = u->next_event_time;
    }
    return 0;
}

static int restore_all(Master *m, double t) {
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        CHECKED(m, k, CALL_SET_STATE, unit_set_state(u));
        u->time = t;
        u->next_event_time = u->saved_next_event_time;
        memcpy(u->inputs.values, u->saved_inputs, sizeof(double) * u->inputs.size);
    }
    return 0;
}

static int free_all(Master *m) {
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        if (!u->saved) continue;
        int status;
        TIMED(m, u, status, unit_free_state(u));
        u->saved = NULL;
        if (status > fmi2Warning) return fail_call(m, k, CALL_FREE_STATE, status);
    }
    return 0;
}

/* ----- dense output: MasterAlgorithm._step_component / _output_points ---------------------- */
static int add_pending(Master *m, int k, double point) {
    Unit *u = &m->units[k];
    if (read_group(m, k, &u->probes)) return -1;
    long slot = m->n_dense + m->n_pending++;
    m->dense_times[slot] = point;
    m->dense_units[slot] = k;
    memcpy(m->dense_values + slot * m->dense_width, u->probes.values, sizeof(double) * u->probes.size);
    return 0;
}

static int step_component(Master *m, int k, double t, double h) {
    if (!m->units[k].pieced) return checked_step(m, k, t, h);
    double dt = m->output_interval, t1 = t + h, start = t;
    long long first = (long long)floor(t / dt) + 1, last = (long long)ceil(t1 / dt) - 1;
    for (long long j = first; j <= last; j++) {
        double point = (double)j * dt;
        if (!(t + EVENT_EPSILON < point && point < t1 - EVENT_EPSILON)) continue;
        if (checked_step(m, k, start, point - start) || add_pending(m, k, point)) return -1;
        start = point;
    }
    return checked_step(m, k, start, t + h - start);
}

/* the points of the accepted step (those before its end) become dense output */
static void keep_pending(Master *m, double step_end) {
    long kept = 0;
    for (long i = 0; i < m->n_pending; i++) {
        long from = m->n_dense + i, to = m->n_dense + kept;
        if (!(m->dense_times[from] < step_end - EVENT_EPSILON)) continue;
        if (from != to) {
            m->dense_times[to] = m->dense_times[from];
            m->dense_units[to] = m->dense_units[from];
            memmove(m->dense_values + to * m->dense_width, m->dense_values + from * m->dense_width,
                    sizeof(double) * m->dense_width);
        }
        kept++;
    }
    m->n_dense += kept;
    m->n_pending = 0;
}

/* an upper bound on the dense points of a step of size h */
static long dense_bound(Master *m, double h) {
    if (m->output_interval <= 0.0) return 0;
    long per_unit = (long)(h / m->output_interval) + 2, bound = 0;
    for (int k = 0; k < m->n_units; k++) bound += m->units[k].pieced ? per_unit : 0;
    return bound;
}

/* ----- the masters' _advance -------------------------------------------------------------- */
static int step_all(Master *m, double t, double h) {   /* MasterAlgorithm._step_all */
    m->n_pending = 0;
    for (int i = 0; i < m->n_order; i++) {
        int k = m->order[i];
        if (push(m, k) || step_component(m, k, t, h) || exchange(m, k)) return -1;
    }
    m->fmu_steps += m->n_order;
    return 0;
}

static int push_in_order(Master *m) {
    for (int i = 0; i < m->n_order; i++)
        if (push(m, m->order[i])) return -1;
    return 0;
}

static int advance_jacobi(Master *m, double h, double *taken) {
    double t = m->t, grid_end = m->grid[m->steps_from_anchor + 1 - m->grid_base];
    if (fabs(t + h - grid_end) <= EVENT_EPSILON) {
        *taken = grid_end - t;   /* the difference of two grid points: t + h lands on the grid */
        m->steps_from_anchor += 1;
    } else {                     /* cut short off the grid: the grid restarts there */
        *taken = h;
        m->anchor = t + h;
        m->anchor_moved = 1;
        m->steps_from_anchor = 0;
    }
    m->n_pending = 0;
    for (int k = 0; k < m->n_units; k++)
        if (step_component(m, k, t, *taken)) return -1;
    for (int k = 0; k < m->n_units; k++)
        if (exchange(m, k)) return -1;
    for (int k = 0; k < m->n_units; k++)
        if (push(m, k)) return -1;
    m->fmu_steps += m->n_units;
    return 0;
}

static double growth_factor(double error) {   /* step_control.growth_factor */
    if (error <= 0.0) return STEP_MAX_GROWTH;
    double factor = STEP_SAFETY * pow(error, -1.0 / STEP_DEFECT_ORDER);
    factor = factor > STEP_MIN_SHRINK ? factor : STEP_MIN_SHRINK;
    return STEP_MAX_GROWTH < factor ? STEP_MAX_GROWTH : factor;
}

static int read_gaps(Master *m, double *gaps) {
    for (int k = 0; k < m->n_units; k++)
        if (m->units[k].gap.size) {
            if (read_group(m, k, &m->units[k].gap)) return -1;
            gaps[k] = m->units[k].gap.values[0];
        }
    return 0;
}

/* AdaptiveMaster._onset_step: a shorter step landing on a contact onset, or 0 (none) */
static int onset_step(Master *m, const double *before, double *after, double h, double *onset) {
    double smallest = INFINITY;
    int opening = 0;
    *onset = 0.0;
    if (read_gaps(m, after)) return -1;
    for (int k = 0; k < m->n_units; k++) {
        if (!m->units[k].gap.size || !(before[k] > 0.0 && after[k] < -m->onset_tolerance)) continue;
        double fraction = before[k] / (before[k] - after[k]);
        smallest = (opening && !(fraction < smallest)) ? smallest : fraction;
        opening = 1;
    }
    if (opening) {
        double aimed = h * smallest * STEP_ONSET_AIM;
        *onset = aimed > m->min_step ? aimed : m->min_step;
    }
    return 0;
}

static int prediction_defect(Master *m, double *worst) {   /* AdaptiveMaster._defect */
    *worst = 0.0;
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        if (!u->predicted.size) continue;
        if (read_group(m, k, &u->predicted)) return -1;
        double largest = 0.0;
        for (int i = 0; i < u->predicted.size; i++) {   /* np.max: NaN wins */
            double d = fabs(u->predicted.values[i] - u->inputs.values[u->predicted_index[i]]);
            if (i == 0 || isnan(d) || d > largest) largest = d;
            if (isnan(d)) break;
        }
        if (largest > *worst) *worst = largest;          /* max(worst, x): a NaN never wins */
    }
    return 0;
}

/* AdaptiveMaster._step_from: step the order from index first; *index: the first that
 * returned early (*to_instant its step to that instant), or -1 */
static int step_from(Master *m, int first, double t, double h, int *index, double *to_instant) {
    *index = -1;
    for (int i = first; i < m->n_order; i++) {
        int k = m->order[i];
        if (push(m, k) || step_component(m, k, t, h) || exchange(m, k)) return -1;
        m->fmu_steps += 1;
        Unit *u = &m->units[k];
        if (u->returned_early && u->time < t + h) {
            *index = i;
            *to_instant = u->time - t;
            return 0;
        }
    }
    return 0;
}

/* AdaptiveMaster._sweep: the Gauss-Seidel step, ended where an FMU returned early; *h
 * becomes the step's size */
static int sweep(Master *m, double t, double *h) {
    int first = 0, index;
    double to_instant;
    m->n_pending = 0;
    for (;;) {
        if (step_from(m, first, t, *h, &index, &to_instant)) return -1;
        if (index < 0) return 0;
        *h = to_instant;
        m->early_returns += 1;
        if (index == 0) first = 1;   /* nothing went past the instant: the others step to it */
        else {                       /* the ones before it did: take the step again, to the instant */
            if (restore_all(m, t)) return -1;
            m->n_pending = 0;
            first = 0;
        }
    }
}

static int try_adaptive(Master *m, double *h, const double *before, double *after, int *accepted) {
    double t = m->t, onset, defect;
    if ((m->sweep ? sweep(m, t, h) : step_all(m, t, *h)) || push_in_order(m) || onset_step(m, before, after, *h, &onset)
        || prediction_defect(m, &defect)) return -1;
    double error = defect / m->tolerance;
    if (onset == 0.0 && error <= 1.0) {
        double next = *h * growth_factor(error);
        m->step_size = next < m->max_step ? next : m->max_step;
        *accepted = 1;
        return 0;
    }
    m->rejected += 1;
    if (onset != 0.0) m->rejected_at_onset += 1;
    if (restore_all(m, t)) return -1;
    double shrink = growth_factor(error);
    double retry = onset != 0.0 ? onset : *h * (shrink > STEP_MIN_SHRINK ? shrink : STEP_MIN_SHRINK);
    if (retry < m->min_step) return fail(m, FAIL_STEP_TOO_SMALL, -1, t, retry);
    *h = retry;
    return 0;
}

static int advance_adaptive(Master *m, double h, double *taken, double *before, double *after) {
    int accepted = 0, failed = 0;
    if (read_gaps(m, before) || save_all(m)) {
        free_all(m);
        return -1;
    }
    for (int attempt = 0; attempt < m->max_rejections && !accepted && !failed; attempt++)
        failed = try_adaptive(m, &h, before, after, &accepted);
    Failure first = m->failure;
    int freed = free_all(m);
    if (failed) {
        m->failure = first;   /* the step's own failure is the one reported */
        return -1;
    }
    if (freed) return -1;
    if (!accepted) return fail(m, FAIL_REJECTIONS, -1, m->t, h);
    *taken = h;
    return 0;
}

/* ----- MasterAlgorithm.step / run ---------------------------------------------------------- */
static double next_event(Master *m, int *failed) {   /* MasterAlgorithm.next_event */
    double upcoming = INFINITY;
    for (int k = 0; k < m->n_units; k++) {
        if (!m->units[k].event.size) continue;
        if (read_group(m, k, &m->units[k].event)) { *failed = 1; return 0.0; }
        double e = m->units[k].event.values[0];
        if (e > m->t + EVENT_EPSILON && e < upcoming) upcoming = e;
    }
    for (int k = 0; k < m->n_units; k++) {   /* FMI 3.0 event mode: the nextEventTime learnt at the last event */
        double e = m->units[k].next_event_time;
        if (m->units[k].event_mode && e > m->t + EVENT_EPSILON && e < upcoming) upcoming = e;
    }
    return upcoming;
}

static int record_row(Master *m) {
    double *row = m->rows + m->n_rows * m->row_width;
    for (int k = 0; k < m->n_units; k++) {
        Unit *u = &m->units[k];
        if (!u->probes.size) continue;
        if (read_group(m, k, &u->probes)) return -1;
        memcpy(row + u->probe_offset, u->probes.values, sizeof(double) * u->probes.size);
    }
    m->row_times[m->n_rows++] = m->t;
    return 0;
}

int master_run(Master *m, long max_steps, double *gaps_before, double *gaps_after) {
    for (long n = 0; n < max_steps; n++) {
        if (!(m->t < m->t_end - EVENT_EPSILON)) return RUN_DONE;
        if (m->kind == JACOBI && (m->anchor_moved || m->steps_from_anchor + 1 - m->grid_base >= m->grid_size))
            return RUN_NEED_GRID;
        int failed = 0;
        double h = m->step_size, to_end = m->t_end - m->t, event = next_event(m, &failed) - m->t, taken = 0.0;
        if (failed) return RUN_FAILED;
        if (to_end < h) h = to_end;
        if (event < h) h = event;
        if (m->t + h > m->t_end - EVENT_EPSILON) h = m->t_end - m->t;   /* no sliver at the end */
        if (m->n_rows >= m->rows_capacity || m->n_dense + dense_bound(m, h) > m->dense_capacity) return RUN_CHUNK;
        if (m->kind == JACOBI) failed = advance_jacobi(m, h, &taken);
        else if (m->kind == GAUSS_SEIDEL) {
            taken = h;
            failed = step_all(m, m->t, h) || push_in_order(m);
        } else failed = advance_adaptive(m, h, &taken, gaps_before, gaps_after);
        if (failed) return RUN_FAILED;
        keep_pending(m, m->t + taken);
        m->t += taken;
        m->accepted += 1;
        m->smallest_step = taken < m->smallest_step ? taken : m->smallest_step;
        m->largest_step = taken > m->largest_step ? taken : m->largest_step;
        if (record_row(m)) return RUN_FAILED;
    }
    return m->t < m->t_end - EVENT_EPSILON ? RUN_CHUNK : RUN_DONE;
}
