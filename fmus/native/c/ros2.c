/* ROS2 with error control: a line-by-line port of fmus/stiff_integrator.py (see there
 * for the method's references and why the error estimate is filtered). */
#include "ros2.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define GAMMA (1.0 + 1.0 / sqrt(2.0))
#define SAFETY 0.9
#define MAX_GROWTH 4.0
#define MIN_SHRINK 0.2
#define NONFINITE_ERROR 1e6   /* error norm given to a step that produced NaN or inf */

/* The bearing's iteration matrix is mostly zeros (out of contact its LU holds 38 of 256
 * entries, in contact ~155), so the factors keep, row by row, the columns of their
 * nonzero entries, and the elimination and the solves visit only those.  Skipping an
 * exact zero changes no sum (x - 0 * y is x), so the products are the dense loops', in
 * the same order: the factors and the solutions are the dense ones to the bit. */
int lu_factor(LuFactors* f, int n)
{
    double* a = f->a;
    f->n = n;
    for (int i = 0; i < n; ++i) f->lower_count[i] = 0;
    for (int k = 0; k < n; ++k) {
        int pivot = k;   /* the first largest magnitude, as LAPACK's idamax */
        for (int i = k + 1; i < n; ++i)
            if (fabs(a[i * n + k]) > fabs(a[pivot * n + k])) pivot = i;
        f->pivots[k] = pivot;
        if (a[pivot * n + k] == 0.0) return -1;
        if (pivot != k) {   /* whole rows swap, multipliers (and their columns) included */
            for (int j = 0; j < n; ++j) {
                double swap = a[k * n + j];
                a[k * n + j] = a[pivot * n + j];
                a[pivot * n + j] = swap;
            }
            unsigned char columns[ROS2_MAX_N];
            const int count = f->lower_count[k];
            memcpy(columns, f->lower_column[k], ROS2_MAX_N);
            memcpy(f->lower_column[k], f->lower_column[pivot], ROS2_MAX_N);
            memcpy(f->lower_column[pivot], columns, ROS2_MAX_N);
            f->lower_count[k] = f->lower_count[pivot];
            f->lower_count[pivot] = count;
        }
        int upper = 0;   /* row k of U is final now: its nonzero columns right of k */
        for (int j = k + 1; j < n; ++j)
            if (a[k * n + j] != 0.0) f->upper_column[k][upper++] = (unsigned char)j;
        f->upper_count[k] = upper;
        for (int i = k + 1; i < n; ++i) {
            if (a[i * n + k] == 0.0) continue;   /* its multiplier is zero: no division */
            const double factor = a[i * n + k] / a[k * n + k];
            a[i * n + k] = factor;
            if (factor == 0.0) continue;   /* underflow */
            f->lower_column[i][f->lower_count[i]++] = (unsigned char)k;
            for (int u = 0; u < upper; ++u) {
                const int j = f->upper_column[k][u];
                a[i * n + j] -= factor * a[k * n + j];
            }
        }
    }
    return 0;
}

void lu_solve(const LuFactors* f, double* b)
{
    const int n = f->n;
    const double* lu = f->a;
    /* the factorisation swapped whole rows (multipliers included, as LAPACK's dgetrf):
     * permute b completely first, then substitute forwards and backwards */
    for (int k = 0; k < n; ++k)
        if (f->pivots[k] != k) {
            double swap = b[k];
            b[k] = b[f->pivots[k]];
            b[f->pivots[k]] = swap;
        }
    for (int i = 1; i < n; ++i)
        for (int l = 0; l < f->lower_count[i]; ++l) {
            const int k = f->lower_column[i][l];
            b[i] -= lu[i * n + k] * b[k];
        }
    for (int i = n - 1; i >= 0; --i) {
        double sum = b[i];
        for (int u = 0; u < f->upper_count[i]; ++u) {
            const int j = f->upper_column[i][u];
            sum -= lu[i * n + j] * b[j];
        }
        b[i] = sum / lu[i * n + i];
    }
}

/* One ROS2 step of size h from y: y_new and the filtered error vector.  0, or -1 when
 * the iteration matrix I - gamma h J is singular. */
static int ros2_step(const Ros2System* system, const double* y, double h, double* y_new, double* error)
{
    const int n = system->n;
    LuFactors matrix;
    double k1[ROS2_MAX_N], k2[ROS2_MAX_N], stage[ROS2_MAX_N];
    const double* jac = system->jacobian(system->context, y);
    for (int i = 0; i < n * n; ++i) matrix.a[i] = jac[i] * (-GAMMA * h);
    for (int i = 0; i < n; ++i) matrix.a[i * n + i] += 1.0;
    if (lu_factor(&matrix, n) != 0) return -1;
    system->rhs(system->context, y, k1);
    lu_solve(&matrix, k1);
    for (int i = 0; i < n; ++i) stage[i] = y[i] + h * k1[i];
    system->rhs(system->context, stage, k2);
    for (int i = 0; i < n; ++i) k2[i] -= 2.0 * k1[i];
    lu_solve(&matrix, k2);
    for (int i = 0; i < n; ++i) {
        y_new[i] = y[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
        error[i] = 0.5 * h * (k1[i] + k2[i]);
    }
    lu_solve(&matrix, error);
    return 0;
}

/* weighted max norm of the error; every component meets its own tolerance */
static double error_norm(int n, const double* error, const double* y, const double* y_new, double rtol,
                         const double* atol)
{
    double norm = 0.0;
    for (int i = 0; i < n; ++i) {
        double scale = atol[i] + rtol * fmax(fabs(y[i]), fabs(y_new[i]));
        double weighted = fabs(error[i] / scale);
        if (!isfinite(weighted)) return NONFINITE_ERROR;
        if (weighted > norm) norm = weighted;
    }
    return norm;
}

static double step_factor(double err_norm)
{
    double factor = err_norm > 0.0 ? SAFETY * pow(err_norm, -0.5) : MAX_GROWTH;
    return fmin(MAX_GROWTH, fmax(MIN_SHRINK, factor));
}

int ros2_integrate(const Ros2System* system, double* y, double duration, double h_first, double rtol,
                   const double* atol, double h_min, double* h_next, Ros2Stats* stats, char* why, int why_size)
{
    const int n = system->n;
    double y_new[ROS2_MAX_N], error[ROS2_MAX_N];
    double remaining = duration;
    double h = fmin(h_first, duration);
    while (remaining > 0.0) {
        const int last = h >= remaining * (1.0 - 1e-12);
        const double h_try = last ? remaining : h;
        if (ros2_step(system, y, h_try, y_new, error) != 0) {
            snprintf(why, why_size, "StepSizeUnderflow: singular iteration matrix at step %.3e s", h_try);
            return -1;
        }
        const double err_norm = error_norm(n, error, y, y_new, rtol, atol);
        const double factor = step_factor(err_norm);
        if (err_norm <= 1.0) {
            memcpy(y, y_new, sizeof(double) * n);
            remaining -= h_try;
            if (stats) stats->steps += 1;
            if (last) {
                /* keep the proposal of the unshortened step: a short final step is no
                 * evidence that the next call needs short steps */
                *h_next = h_try < h ? fmax(h, h_try * factor) : h_try * factor;
                return 0;
            }
            h = h_try * factor;
        } else {
            if (stats) stats->rejected += 1;
            h = h_try * factor;
            if (h < h_min) {
                snprintf(why, why_size, "StepSizeUnderflow: step size %.3e s below minimum %.1e s", h, h_min);
                return -1;
            }
        }
    }
    *h_next = h;
    return 0;
}
