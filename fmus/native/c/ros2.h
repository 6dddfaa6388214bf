/* ROS2, the 2-stage L-stable Rosenbrock W-method of fmus/stiff_integrator.py, in C:
 * same coefficients, error filter, weighted max norm and step-size control, so that a
 * native bearing takes the same internal steps as the Python one. */
#ifndef ROTORDROP_ROS2_H
#define ROTORDROP_ROS2_H

#define ROS2_MAX_N 16

typedef struct {
    long long steps;     /* accepted internal steps (long long: the same state layout on linux64 and win64) */
    long long rejected;  /* rejected internal steps */
} Ros2Stats;

typedef struct {
    int n;                                                  /* number of states, <= ROS2_MAX_N */
    void (*rhs)(void* context, const double* y, double* dydt);
    /* the Jacobian to use at y (n x n, row-major); it may be a lagged one */
    const double* (*jacobian)(void* context, const double* y);
    void* context;
} Ros2System;

/* Integrate y' = rhs(y) over duration from y (overwritten with the end value).  h_first:
 * first step to try (s); *h_next: the proposal for the next call.  Returns 0, or -1 with
 * the reason in why (step below h_min, singular iteration matrix). */
int ros2_integrate(const Ros2System* system, double* y, double duration, double h_first, double rtol,
                   const double* atol, double h_min, double* h_next, Ros2Stats* stats, char* why, int why_size);

/* An LU with partial pivoting of an n x n row-major matrix (a, factored in place) and,
 * row by row, the columns of its nonzero multipliers (L) and of U's nonzeros right of
 * the diagonal, in increasing order. */
typedef struct {
    int n;
    double a[ROS2_MAX_N * ROS2_MAX_N];
    int pivots[ROS2_MAX_N];
    int lower_count[ROS2_MAX_N], upper_count[ROS2_MAX_N];
    unsigned char lower_column[ROS2_MAX_N][ROS2_MAX_N], upper_column[ROS2_MAX_N][ROS2_MAX_N];
} LuFactors;

/* Factor f->a (n x n); 0, or -1 if singular */
int lu_factor(LuFactors* f, int n);
/* b = A^-1 b with A's factors */
void lu_solve(const LuFactors* f, double* b);

#endif
