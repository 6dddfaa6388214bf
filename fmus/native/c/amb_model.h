/* Active-magnetic-bearing physics, a C port of fmus/amb/model.py (the source of truth):
 * a spring-damper with static lift, failing at t_fail (docs/spec/physics.md section 2, effects
 * amb_decay and amb_negative_stiffness).  SI units; no states. */
#ifndef ROTORDROP_AMB_MODEL_H
#define ROTORDROP_AMB_MODEL_H

typedef struct {
    double stiffness;           /* k_amb, N/m per axis */
    double damping;             /* c_amb, N s/m per axis */
    double lift_x, lift_y;      /* static lift F_lift, N */
    double t_fail;              /* failure instant, s */
    double decay_time;          /* tau of amb_decay, s; 0 = instant loss */
    double negative_stiffness;  /* k_neg of amb_negative_stiffness, N/m; 0 = off */
    double residual_c1, residual_c2;  /* the residual form w(tau) = (1 - tau)^2 (c1 + c2 tau), 1; 0 = off */
} AmbParameters;

#define RESIDUAL_TIME 0.02   /* s: the residual form's time scale, tau = (t - t_fail) / RESIDUAL_TIME */

/* rotor displacement at the AMB node and its derivatives at a step start */
typedef struct {
    double x, y;    /* m */
    double vx, vy;  /* m/s */
    double ax, ay;  /* m/s^2 */
} RotorMotion;

void amb_force(const AmbParameters* p, double t, double x, double y, double vx, double vy,
               double* force_x, double* force_y);
void amb_mean_force(const AmbParameters* p, double t, double h, const RotorMotion* motion,
                    double* mean_x, double* mean_y);
void motion_position_at(const RotorMotion* motion, double s, double* x, double* y);
double amb_residual_share(const AmbParameters* p, double since_failure);
double amb_next_event_time(const AmbParameters* p, double t);

#endif
