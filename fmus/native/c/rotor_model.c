/* Rotor physics: see rotor_model.h.  Each function names the method of
 * fmus/rotor/model.py (RotorModel) it ports. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rotor_model.h"

#define RK4_STABILITY_MARGIN 1.0   /* omega bound * substep, as RK4_STABILITY_MARGIN in model.py */
#define STATE_MAX (2 * ROTOR_N_MAX + 2)   /* eta, eta', cos and sin of the unbalance angle */

const RotorTables* rotor_tables(const Rotor* rotor) { return &ROTOR_VARIANTS[rotor->p.flexible ? 1 : 0]; }

/* out = A x (+ out when add), A rows x cols row-major with row stride `stride` */
static void product(const double* a, int rows, int cols, int stride, const double* x, double* out, int add)
{
    for (int i = 0; i < rows; ++i) {
        double sum = add ? out[i] : 0.0;
        for (int j = 0; j < cols; ++j) sum += a[i * stride + j] * x[j];
        out[i] = sum;
    }
}

static double row_sum_norm(const double* a, double scale_a, const double* b, double scale_b, int n)
{
    double norm = 0.0;
    for (int i = 0; i < n; ++i) {
        double row = 0.0;
        for (int j = 0; j < n; ++j) row += fabs(scale_a * a[i * n + j] + (b ? scale_b * b[i * n + j] : 0.0));
        if (row > norm) norm = row;
    }
    return norm;
}

/* out = a a (n x n, row-major), scaled to a row-sum norm of 1; returns the norm of a a */
static double normalised_square(const double* a, double* out, int n)
{
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double sum = 0.0;
            for (int k = 0; k < n; ++k) sum += a[i * n + k] * a[k * n + j];
            out[i * n + j] = sum;
        }
    const double norm = row_sum_norm(out, 1.0, NULL, 0.0, n);
    if (norm > 0.0)
        for (int i = 0; i < n * n; ++i) out[i] /= norm;
    return norm;
}

/* RotorModel._stable_substep: RK4_STABILITY_MARGIN / the largest |eigenvalue| of
 * z' = [[0, I], [K, B]] z (B = D + |speed0| G), without an eigensolver (C has none
 * without LAPACK): by Gelfand's formula, ||A^k||^(1/k) >= rho(A) for every k and tends
 * to it, so A is squared SPECTRAL_SQUARINGS times (k = 65536, each square rescaled to
 * norm 1 and its scale kept as a logarithm).  The estimate is never below the largest
 * |eigenvalue| (the substep never longer than the eigenvalues' one) and within ~1e-4
 * above it on the reference rotor.  The velocity rows are scaled by sqrt(||K||) first
 * (a similarity: the same eigenvalues), which keeps the powers' constant near 1.  The
 * harmonic states of the unbalance add +-i speed0. */
#define SPECTRAL_SQUARINGS 16
static double spectral_radius(const RotorTables* t, const RotorParameters* p)
{
    const int n = t->n, m = 2 * n;
    double a[4 * ROTOR_N_MAX * ROTOR_N_MAX], work[4 * ROTOR_N_MAX * ROTOR_N_MAX];
    const double scale = fmax(sqrt(row_sum_norm(t->stiffness_term, 1.0, NULL, 0.0, n)), 1.0);
    memset(a, 0, sizeof a);
    for (int i = 0; i < n; ++i) {
        a[i * m + n + i] = scale;
        for (int j = 0; j < n; ++j) {
            a[(n + i) * m + j] = t->stiffness_term[i * n + j] / scale;
            a[(n + i) * m + n + j] = p->damping_beta * t->damping_per_beta[i * n + j]
                                     + fabs(p->speed0) * t->gyroscopic_term[i * n + j];
        }
    }
    double norm = row_sum_norm(a, 1.0, NULL, 0.0, m);
    if (norm == 0.0) return 0.0;
    for (int i = 0; i < m * m; ++i) a[i] /= norm;
    double log_power = log(norm);   /* log ||A^k||, k = 2^j */
    for (int j = 1; j <= SPECTRAL_SQUARINGS; ++j) {
        double* from = (j % 2) ? a : work;
        double* to = (j % 2) ? work : a;
        const double square = normalised_square(from, to, m);
        if (square == 0.0) return 0.0;   /* nilpotent: no oscillation at all */
        log_power = 2.0 * log_power + log(square);
    }
    return exp(log_power / (double)(1L << SPECTRAL_SQUARINGS));
}

double rotor_substep(const RotorParameters* p)
{
    double omega = fmax(spectral_radius(&ROTOR_VARIANTS[p->flexible ? 1 : 0], p), 1.0);
    if (p->unbalance) omega = fmax(omega, fabs(p->speed0));   /* the unbalance's harmonic states turn at the spin */
    return RK4_STABILITY_MARGIN / omega;
}

/* RotorModel._held_forcing: modal acceleration of gravity, the held inputs, the side load */
static void held_forcing(const Rotor* rotor, double* forcing)
{
    const RotorTables* t = rotor_tables(rotor);
    const double side_load[2] = {rotor->p.side_load_x, rotor->p.side_load_y};
    for (int i = 0; i < t->n; ++i) forcing[i] = rotor->p.gravity * t->gravity_per_g[i];
    product(t->input_term, t->n, 2 * ROTOR_STATIONS, 2 * ROTOR_STATIONS, rotor->forces, forcing, 1);
    product(t->load_term, t->n, 2, 2, side_load, forcing, 1);
}

/* Gaussian elimination with partial pivoting of a (n x n, destroyed) x = b (x in b) */
static int solve(double* a, double* b, int n)
{
    for (int col = 0; col < n; ++col) {
        int pivot = col;
        for (int row = col + 1; row < n; ++row)
            if (fabs(a[row * n + col]) > fabs(a[pivot * n + col])) pivot = row;
        if (a[pivot * n + col] == 0.0) return -1;
        if (pivot != col) {
            for (int j = 0; j < n; ++j) {
                const double swap = a[col * n + j];
                a[col * n + j] = a[pivot * n + j];
                a[pivot * n + j] = swap;
            }
            const double swap = b[col];
            b[col] = b[pivot];
            b[pivot] = swap;
        }
        for (int row = col + 1; row < n; ++row) {
            const double factor = a[row * n + col] / a[col * n + col];
            for (int j = col; j < n; ++j) a[row * n + j] -= factor * a[col * n + j];
            b[row] -= factor * b[col];
        }
    }
    for (int row = n - 1; row >= 0; --row) {
        double sum = b[row];
        for (int j = row + 1; j < n; ++j) sum -= a[row * n + j] * b[j];
        b[row] = sum / a[row * n + row];
    }
    return 0;
}

/* RotorModel.initial_state: static equilibrium on the AMB supports under gravity, the
 * static lift and the side load; at rest laterally, spinning at speed0 */
int rotor_init(Rotor* rotor, const RotorParameters* p, char* why, int why_size)
{
    memset(rotor, 0, sizeof *rotor);
    rotor->p = *p;
    rotor->substep = rotor_substep(p);
    const RotorTables* t = rotor_tables(rotor);
    const int n = t->n;
    const double* amb = t->station_shapes + 4 * n;   /* the AMB rows */
    double support[ROTOR_N_MAX * ROTOR_N_MAX], stiffness[ROTOR_N_MAX * ROTOR_N_MAX];
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double sum = 0.0;
            for (int r = 0; r < 4; ++r) sum += amb[r * n + i] * amb[r * n + j];
            support[i * n + j] = p->support_stiffness * sum;
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double sum = -t->stiffness_term[i * n + j];
            for (int r = 0; r < n; ++r) sum += t->inverse_mass[i * n + r] * support[r * n + j];
            stiffness[i * n + j] = sum;
        }
    double lift[4], side_load[2] = {p->side_load_x, p->side_load_y};
    for (int k = 0; k < 4; ++k) lift[k] = p->gravity * ROTOR_SUPPORT_LIFT_PER_G[k];
    for (int i = 0; i < n; ++i) {
        double sum = p->gravity * t->gravity_per_g[i];
        for (int k = 0; k < 4; ++k) sum += t->input_term[i * 8 + 4 + k] * lift[k];
        rotor->eta[i] = sum + t->load_term[i * 2] * side_load[0] + t->load_term[i * 2 + 1] * side_load[1];
    }
    if (solve(stiffness, rotor->eta, n) != 0) {
        snprintf(why, why_size, "no static equilibrium: the rotor on AMBs of support_stiffness = %g N/m is singular",
                 p->support_stiffness);
        return -1;
    }
    rotor->spin = p->speed0;
    return 0;
}

/* RotorModel._spin_over: exact spin and angle after h under the held torques, and the
 * step-mean spin and spin acceleration */
static void spin_over(const Rotor* rotor, double t, double h, double* spin1, double* angle1, double* mean_spin,
                      double* spin_acc)
{
    const double spin0 = rotor->spin, drag = rotor->p.windage;
    if (t < rotor->p.t_fail) {
        *spin1 = spin0, *angle1 = rotor->angle + spin0 * h, *mean_spin = spin0, *spin_acc = 0.0;
        return;
    }
    const double torque = rotor->torques[0] + rotor->torques[1];
    if (drag > 0.0) {
        const double rate = drag / ROTOR_POLAR_INERTIA, final = torque / drag, decay = exp(-rate * h);
        *spin1 = final + (spin0 - final) * decay;
        *angle1 = rotor->angle + final * h + (spin0 - final) * (1.0 - decay) / rate;
    } else {
        *spin1 = spin0 + torque / ROTOR_POLAR_INERTIA * h;
        *angle1 = rotor->angle + (spin0 + *spin1) / 2 * h;
    }
    *mean_spin = (*angle1 - rotor->angle) / h;
    *spin_acc = (*spin1 - spin0) / h;
}

/* row i of K x, K = stiffness_term by its nonzero entries (rotor_tables.py's pattern: in
 * modal coordinates K is diagonal, so this is a few multiplications, not n; skipping
 * exact zeros changes no sum) */
static double stiffness_row_times(const RotorTables* t, int i, const double* x)
{
    double sum = 0.0;
    for (int k = t->stiffness_start[i]; k < t->stiffness_start[i + 1]; ++k)
        sum += t->stiffness_term[i * t->n + t->stiffness_column[k]] * x[t->stiffness_column[k]];
    return sum;
}

typedef struct {        /* RotorModel._linear_system, in the form the derivative uses */
    int n;
    const RotorTables* tables;     /* K = stiffness_term, taken by its nonzero entries */
    double rate_by_column[ROTOR_N_MAX * ROTOR_N_MAX];   /* D + Omega G, n x n, column-major */
    double forcing[ROTOR_N_MAX];   /* held forces' modal acceleration */
    double cosine[ROTOR_N_MAX];    /* unbalance force's coefficient of cos a */
    double sine[ROTOR_N_MAX];      /* ... of sin a */
    double spin;                   /* the frozen spin, rad/s */
} LinearSystem;

/* (D + Omega G) eta' is accumulated column by column over the runs of nonzero rows of
 * each column (rotor_tables.py's pattern): every element still sums its products in
 * the order of its columns, as the dense row loop did (skipping exact zeros changes no
 * sum), but the inner loop updates independent rows instead of adding into one sum, so
 * it is not one long chain of dependent additions. */
static void derivative(const LinearSystem* s, const double* z, double* dz)
{
    const int n = s->n;
    const RotorTables* t = s->tables;
    const double c = z[2 * n], sn = z[2 * n + 1];
    double sum[ROTOR_N_MAX];
    memcpy(dz, z + n, n * sizeof *dz);
    for (int i = 0; i < n; ++i) sum[i] = 0.0 + stiffness_row_times(t, i, z);
    for (int j = 0; j < n; ++j) {
        const double velocity = z[n + j];
        const double* column = s->rate_by_column + j * n;
        for (int run = t->rate_start[j]; run < t->rate_start[j + 1]; ++run) {
            const int first = t->rate_first[run], last = first + t->rate_length[run];
            for (int i = first; i < last; ++i) sum[i] += column[i] * velocity;
        }
    }
    for (int i = 0; i < n; ++i) dz[n + i] = sum[i] + s->forcing[i] + s->cosine[i] * c + s->sine[i] * sn;
    dz[2 * n] = -s->spin * sn;
    dz[2 * n + 1] = s->spin * c;
}

static void linear_system(const Rotor* rotor, double spin, double spin_acc, LinearSystem* s)
{
    const RotorTables* t = rotor_tables(rotor);
    const int n = s->n = t->n;
    s->tables = t;
    s->spin = rotor->p.unbalance ? spin : 0.0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            s->rate_by_column[j * n + i] = rotor->p.damping_beta * t->damping_per_beta[i * n + j]
                                           + spin * t->gyroscopic_term[i * n + j];
    held_forcing(rotor, s->forcing);
    const double radial = rotor->p.unbalance * spin * spin, tangential = rotor->p.unbalance * spin_acc;
    for (int i = 0; i < n; ++i) {
        s->cosine[i] = t->load_term[2 * i] * radial + t->load_term[2 * i + 1] * tangential;
        s->sine[i] = -t->load_term[2 * i] * tangential + t->load_term[2 * i + 1] * radial;
    }
}

/* RotorModel.step: advance from t by h with the station forces and torques held */
void rotor_step(Rotor* rotor, double t, double h)
{
    const double t_fail = rotor->p.t_fail;
    if (t < t_fail && t_fail < t + h) {   /* the drive lets go inside the step: split it there */
        rotor_step(rotor, t, t_fail - t);
        rotor_step(rotor, t_fail, t + h - t_fail);
        return;
    }
    double spin1, angle1, mean_spin, spin_acc;
    spin_over(rotor, t, h, &spin1, &angle1, &mean_spin, &spin_acc);
    LinearSystem s;
    linear_system(rotor, mean_spin, spin_acc, &s);
    const int n = s.n, size = 2 * n + 2;
    double z[STATE_MAX], k1[STATE_MAX], k2[STATE_MAX], k3[STATE_MAX], k4[STATE_MAX], stage[STATE_MAX];
    memcpy(z, rotor->eta, n * sizeof *z);
    memcpy(z + n, rotor->eta_dot, n * sizeof *z);
    z[2 * n] = cos(rotor->angle + rotor->p.unbalance_phase);
    z[2 * n + 1] = sin(rotor->angle + rotor->p.unbalance_phase);
    int substeps = (int)ceil(h / rotor->substep - 1e-9);
    if (substeps < 1) substeps = 1;
    const double dt = h / substeps;
    for (int step = 0; step < substeps; ++step) {   /* classical RK4 on the linear system */
        derivative(&s, z, k1);
        for (int i = 0; i < size; ++i) stage[i] = z[i] + (dt / 2) * k1[i];
        derivative(&s, stage, k2);
        for (int i = 0; i < size; ++i) stage[i] = z[i] + (dt / 2) * k2[i];
        derivative(&s, stage, k3);
        for (int i = 0; i < size; ++i) stage[i] = z[i] + dt * k3[i];
        derivative(&s, stage, k4);
        for (int i = 0; i < size; ++i) z[i] = z[i] + (dt / 6) * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    memcpy(rotor->eta, z, n * sizeof *z);
    memcpy(rotor->eta_dot, z + n, n * sizeof *z);
    rotor->spin = spin1;
    rotor->angle = angle1;
}

/* RotorModel._acceleration: modal acceleration now, with the forces of the last step held */
static void acceleration(const Rotor* rotor, double t, double* eta_acc)
{
    const RotorTables* tables = rotor_tables(rotor);
    const RotorParameters* p = &rotor->p;
    const int n = tables->n;
    double forcing[ROTOR_N_MAX];
    held_forcing(rotor, forcing);
    const double spin = rotor->spin;
    const double spin_acc = t < p->t_fail ? 0.0
        : (rotor->torques[0] + rotor->torques[1] - p->windage * spin) / ROTOR_POLAR_INERTIA;
    if (p->unbalance) {
        const double a = rotor->angle + p->unbalance_phase, ca = cos(a), sa = sin(a);
        const double force[2] = {p->unbalance * (spin * spin * ca - spin_acc * sa),
                                 p->unbalance * (spin * spin * sa + spin_acc * ca)};
        product(tables->load_term, n, 2, 2, force, forcing, 1);
    }
    for (int i = 0; i < n; ++i) {
        double sum = forcing[i] + stiffness_row_times(tables, i, rotor->eta);
        for (int j = 0; j < n; ++j)
            sum += (p->damping_beta * tables->damping_per_beta[i * n + j] + spin * tables->gyroscopic_term[i * n + j])
                   * rotor->eta_dot[j];
        eta_acc[i] = sum;
    }
}

void rotor_station_motion(const Rotor* rotor, double t, StationMotion motion[ROTOR_STATIONS])
{
    const RotorTables* tables = rotor_tables(rotor);
    const int n = tables->n, rows = 2 * ROTOR_STATIONS;
    double eta_acc[ROTOR_N_MAX], position[2 * ROTOR_STATIONS], velocity[2 * ROTOR_STATIONS],
        accel[2 * ROTOR_STATIONS];
    acceleration(rotor, t, eta_acc);
    product(tables->station_shapes, rows, n, n, rotor->eta, position, 0);
    product(tables->station_shapes, rows, n, n, rotor->eta_dot, velocity, 0);
    product(tables->station_shapes, rows, n, n, eta_acc, accel, 0);
    for (int k = 0; k < ROTOR_STATIONS; ++k) {
        const StationMotion m = {position[2 * k], position[2 * k + 1], velocity[2 * k], velocity[2 * k + 1],
                                 accel[2 * k], accel[2 * k + 1]};
        motion[k] = m;
    }
}

void rotor_sensors(const Rotor* rotor, double position[4], double velocity[4])
{
    const RotorTables* t = rotor_tables(rotor);
    product(t->sensor_shapes, 4, t->n, t->n, rotor->eta, position, 0);
    product(t->sensor_shapes, 4, t->n, t->n, rotor->eta_dot, velocity, 0);
}

static double quadratic_form(const double* a, const double* x, int n)
{
    double form[ROTOR_N_MAX], sum = 0.0;
    product(a, n, n, n, x, form, 0);
    for (int i = 0; i < n; ++i) sum += x[i] * form[i];
    return sum;
}

double rotor_lateral_kinetic_energy(const Rotor* rotor)
{
    const RotorTables* t = rotor_tables(rotor);
    return 0.5 * quadratic_form(t->mass_reduced, rotor->eta_dot, t->n);
}

double rotor_energy(const Rotor* rotor)
{
    const RotorTables* t = rotor_tables(rotor);
    double gravitational = 0.0;
    for (int i = 0; i < t->n; ++i) gravitational -= rotor->eta[i] * rotor->p.gravity * t->gravity_modal_per_g[i];
    return rotor_lateral_kinetic_energy(rotor) + 0.5 * quadratic_form(t->stiffness_reduced, rotor->eta, t->n)
           + gravitational;
}
