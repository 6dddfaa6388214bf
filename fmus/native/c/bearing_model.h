/* Backup-bearing physics, a C port of fmus/backup_bearing/model.py (the source of truth:
 * same equations, same operation order where it matters for round-off).
 *
 *   journal --contact (k_c, c_c, mu)--> inner race m_b --(k_b, c_b)--> mount m_mt --(k_mt, c_mt)--> anchor o
 *
 * SI units throughout; x horizontal, y up (gravity along -y), spin positive about +z.
 * Everything here is a plain function of plain structs, so the FMU state stays a plain
 * struct and tests can call each function through ctypes. */
#ifndef ROTORDROP_BEARING_MODEL_H
#define ROTORDROP_BEARING_MODEL_H

#include "ros2.h"

#define FRICTION_SLIP_SCALE 1e-3   /* m/s, regularisation of Coulomb friction (docs/spec/physics.md) */
#define RACE_DRAG_SPIN_SCALE 0.1   /* rad/s, regularisation of the race's Coulomb drag */
#define MOUNT_FORCE_TOLERANCE 0.5  /* N: load-cell accuracy asked at DEFAULT_RTOL */
#define DEFAULT_RTOL 1e-4
#define FIRST_INTERNAL_STEP 1e-5   /* s, the integrator's first proposal */

/* state layout: inner race (0-3), mount (4-7), race spin (8), journal proxy (9-12),
 * impulses (13-15); the journal and impulses live only inside one step */
enum { XB, YB, VXB, VYB, XM, YM, VXM, VYM, WB, XJ, YJ, VXJ, VYJ, IX, IY, IT, N_STEP_STATES };
#define N_PHYSICAL 9

typedef struct {
    double clearance;               /* radial clearance R_airgap, m */
    double journal_radius;          /* R_j, m */
    double contact_stiffness;       /* k_c, N/m */
    double contact_damping;         /* c_c, N s/m */
    double inner_mass;              /* m_b, kg */
    double bearing_stiffness;       /* k_b, N/m */
    double bearing_damping;         /* c_b, N s/m */
    double mount_mass;              /* m_mt, kg */
    double mount_stiffness;         /* k_mt, N/m */
    double mount_damping;           /* c_mt, N s/m */
    double inner_race_inertia;      /* J_ir, kg m^2 */
    double inner_race_drag_torque;  /* T_d, N m */
    double inner_race_viscous_drag; /* b_ir, N m s */
    double friction_coefficient;    /* mu, 1 (0: contact_friction off) */
    double anchor_x;                /* housing anchor o, m (bb_offset) */
    double anchor_y;
    double gravity;                 /* m/s^2 */
    /* the forms (fmus/backup_bearing/forms.py, docs/forms.md), 1, all 0 = off */
    double friction_load_c1, friction_load_c2;   /* mu + c1 x + c2 x^2, x = F_n / 100 N */
    double friction_slip_c1, friction_slip_c2;   /* mu + c1 u + c2 u^2, u = |s| / 10 m/s */
    double contact_form_c1, contact_form_c2;     /* F_n + k_c 1e-5 m (c1 x + c2 x^2), x = delta / 1e-5 m */
    double mount_form_c1;                        /* mount force + k_mt c1 u per axis */
    double mount_form_c3;                        /* mount force + 250 N c3 (u / 5e-6 m)^3 per axis */
    double race_drag_c1, race_drag_c2;           /* race drag + 0.005 N m (c1 v + c2 v^2), v = |w_b| / 1000 rad/s */
    double mount_x_form_c1, mount_x_form_c3;     /* along x only, on top of mount_form_c1, c3 */
    double mount_y_form_c1, mount_y_form_c3;     /* along y only, on top of mount_form_c1, c3 */
    double contact_rate_c1, contact_rate_c2;     /* F_n + c_c 0.1 m/s (c1 w + c2 w |w|), w = delta' / 0.1 m/s */
} BearingParameters;

#define FORM_LOAD_SCALE 100.0          /* N */
#define FORM_SLIP_SCALE 10.0           /* m/s */
#define FORM_PENETRATION_SCALE 1e-5    /* m */
#define FORM_MOUNT_SCALE 5e-6          /* m */
#define FORM_MOUNT_FORCE_SCALE 250.0   /* N */
#define FORM_RACE_SPIN_SCALE 1000.0    /* rad/s */
#define FORM_RACE_DRAG_TORQUE_SCALE 0.005   /* N m */
#define FORM_RATE_SCALE 0.1            /* m/s: the reference rig's hardest impacts, 0.06 .. 0.08 m/s */
int bearing_has_mount_form(const BearingParameters* p);
/* axis: 0 along x, 1 along y */
double bearing_mount_form(const BearingParameters* p, double displacement, int axis, double* slope);
double bearing_mount_form_energy(const BearingParameters* p, double displacement, int axis);
int bearing_has_contact_form(const BearingParameters* p);
int bearing_has_friction_form(const BearingParameters* p);
int bearing_has_race_drag_form(const BearingParameters* p);
double bearing_race_drag_form(const BearingParameters* p, double spin, double regularised_sign, double sign_slope,
                              double* slope);
void bearing_contact_form(const BearingParameters* p, double penetration, double* force, double* slope);
int bearing_has_contact_rate_form(const BearingParameters* p);
/* rate: the penetration's rate delta' (m/s); slope: d(force)/d(rate), N s/m */
void bearing_contact_rate_form(const BearingParameters* p, double rate, double* force, double* slope);
double bearing_friction_form(const BearingParameters* p, double normal, double slip, double* dmu_dn, double* dmu_ds);

/* instantaneous contact quantities: forces on the rotor / journal */
typedef struct {
    double gap;           /* clearance - |r_j - r_b|, m (negative: penetration) */
    double normal_force;  /* F_n >= 0, N */
    double force_x;       /* N */
    double force_y;
    double torque;        /* friction torque on the rotor spin, N m */
    double slip;          /* m/s */
} Contact;

/* the journal's motion over the coming step as the host predicts it at its start */
typedef struct {
    double x, y;            /* m */
    double vx, vy;          /* m/s */
    double ax, ay;          /* m/s^2 */
    double spin;            /* rad/s */
    double effective_mass;  /* kg; > 0 lets the contact force act on the prediction */
} JournalPrediction;

/* one bearing's complete state, a plain struct: copying it saves the bearing */
typedef struct {
    BearingParameters p;
    double rtol;                     /* relative tolerance of the integrator */
    double atol[N_STEP_STATES];      /* absolute tolerances (inf: not controlled) */
    double state[N_PHYSICAL];        /* x_b, y_b, vx_b, vy_b, x_m, y_m, vx_m, vy_m, omega_b */
    double next_internal_step;       /* s, the error control's proposal */
} Bearing;

typedef struct {
    double mean_force_x, mean_force_y;  /* N, impulse / h */
    double mean_torque;                 /* N m */
    Contact end_contact;                /* at the step end */
    double min_gap;                     /* m */
    double predicted_x, predicted_y;    /* m, journal prediction at the step end */
} BearingStepResult;

void bearing_init(Bearing* bearing, const BearingParameters* p, double rtol);
void bearing_equilibrium(const BearingParameters* p, double state[N_PHYSICAL]);
void bearing_tolerances(const BearingParameters* p, double rtol, double atol[N_STEP_STATES]);
Contact bearing_contact(const BearingParameters* p, const double* state, double journal_x, double journal_y,
                        double journal_vx, double journal_vy, double spin);
void bearing_race_derivatives(const BearingParameters* p, const double* y, const Contact* c, double out[N_PHYSICAL]);
void bearing_step_rhs(const BearingParameters* p, const double y[N_STEP_STATES], const JournalPrediction* prediction,
                      double force0_x, double force0_y, double out[N_STEP_STATES]);
int bearing_contact_jacobian(const BearingParameters* p, const double y[N_STEP_STATES], double spin,
                             double block[3][5]);
void bearing_step_jacobian(const BearingParameters* p, const double y[N_STEP_STATES],
                           const JournalPrediction* prediction, double jac[N_STEP_STATES * N_STEP_STATES]);
int bearing_step(Bearing* bearing, double h, const JournalPrediction* prediction, BearingStepResult* result,
                 Ros2Stats* stats, char* why, int why_size);
void bearing_mount_force(const Bearing* bearing, double* force_x, double* force_y);
double bearing_energy(const Bearing* bearing, int with_journal, double journal_x, double journal_y);

#endif
