/* AMB physics: see amb_model.h; each function names the Python method it ports. */
#include "amb_model.h"

#include <math.h>

/* residual_share: the share of the AMB's own law left since_failure s after it failed */
double amb_residual_share(const AmbParameters* p, double since_failure)
{
    const double tau = since_failure / RESIDUAL_TIME;
    if (tau >= 1.0)
        return 0.0;
    const double rest = 1.0 - tau;
    return rest * rest * (p->residual_c1 + p->residual_c2 * tau);
}

/* Amb.force: force on the rotor at time t (s) for displacement (m) and velocity (m/s) */
void amb_force(const AmbParameters* p, double t, double x, double y, double vx, double vy,
               double* force_x, double* force_y)
{
    double fx = p->lift_x - p->stiffness * x - p->damping * vx;
    double fy = p->lift_y - p->stiffness * y - p->damping * vy;
    if (t < p->t_fail) {
        *force_x = fx;
        *force_y = fy;
        return;
    }
    const double own_x = fx, own_y = fy;
    if (p->decay_time > 0.0) {
        const double factor = exp(-(t - p->t_fail) / p->decay_time);
        fx = fx * factor;
        fy = fy * factor;
    } else {
        fx = fy = 0.0;
    }
    if (p->residual_c1 != 0.0 || p->residual_c2 != 0.0) {   /* zero leaves the plain law untouched */
        const double share = amb_residual_share(p, t - p->t_fail);
        fx = fx + share * own_x;
        fy = fy + share * own_y;
    }
    *force_x = fx + p->negative_stiffness * x;
    *force_y = fy + p->negative_stiffness * y;
}

/* PlanarMotion.position_at / velocity_at: the quadratic prediction s seconds in */
void motion_position_at(const RotorMotion* m, double s, double* x, double* y)
{
    *x = m->x + m->vx * s + 0.5 * m->ax * s * s;
    *y = m->y + m->vy * s + 0.5 * m->ay * s * s;
}

/* Amb.mean_force: exact mean over [t, t+h] along the predicted motion by 3-point
 * Gauss-Legendre (exact for the quintics met here).  A step must not straddle t_fail. */
void amb_mean_force(const AmbParameters* p, double t, double h, const RotorMotion* motion,
                    double* mean_x, double* mean_y)
{
    const double nodes[3] = {0.5 - sqrt(15.0) / 10.0, 0.5, 0.5 + sqrt(15.0) / 10.0};
    const double weights[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
    *mean_x = *mean_y = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double s = nodes[k] * h;
        double x, y, fx, fy;
        motion_position_at(motion, s, &x, &y);
        amb_force(p, t + s, x, y, motion->vx + motion->ax * s, motion->vy + motion->ay * s, &fx, &fy);
        *mean_x += weights[k] * fx;
        *mean_y += weights[k] * fy;
    }
}

/* Amb.next_event_time: the next instant the force law jumps, s (inf: none) */
double amb_next_event_time(const AmbParameters* p, double t) { return t < p->t_fail ? p->t_fail : INFINITY; }
