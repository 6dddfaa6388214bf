/* Backup-bearing physics: see bearing_model.h.  Each function names the Python method
 * of fmus/backup_bearing/model.py it ports; tests/test_native_bearing_functions.py holds
 * them to it at random states. */
#include "bearing_model.h"

#include <math.h>
#include <string.h>

static double bore_radius(const BearingParameters* p) { return p->journal_radius + p->clearance; }

/* BackupBearing.equilibrium_state: static equilibrium under gravity, no contact */
void bearing_equilibrium(const BearingParameters* p, double state[N_PHYSICAL])
{
    /* the mount's spring with its form's linear part along y (k_mt (1 + c1), forms.py) */
    const double mount_y = p->anchor_y - (p->inner_mass + p->mount_mass) * p->gravity
        / (p->mount_stiffness * (1.0 + (p->mount_form_c1 + p->mount_y_form_c1)));
    const double race_y = mount_y - p->inner_mass * p->gravity / p->bearing_stiffness;
    memset(state, 0, sizeof(double) * N_PHYSICAL);
    state[XB] = state[XM] = p->anchor_x;
    state[YB] = race_y;
    state[YM] = mount_y;
}

/* BackupBearing._prepare's tolerance vector: race and mount positions by the load-cell
 * force they make, the journal proxy by the clearance, velocities by each subsystem's
 * natural frequency; the impulses are not controlled (inf).  All scale with rtol. */
void bearing_tolerances(const BearingParameters* p, double rtol, double atol[N_STEP_STATES])
{
    const double scale = rtol / DEFAULT_RTOL;
    const double race_tol = scale * MOUNT_FORCE_TOLERANCE / p->mount_stiffness;
    const double journal_tol = scale * 1e-4 * p->clearance;
    const double race_rate = sqrt(p->bearing_stiffness / p->inner_mass);
    const double mount_rate = sqrt((p->bearing_stiffness + p->mount_stiffness) / p->mount_mass);
    const double contact_rate = sqrt(p->contact_stiffness / fmax(p->inner_mass, 1e-12));
    atol[XB] = atol[YB] = atol[XM] = atol[YM] = race_tol;
    atol[VXB] = atol[VYB] = race_tol * race_rate;
    atol[VXM] = atol[VYM] = race_tol * mount_rate;
    atol[WB] = 1e-3;   /* rad/s, absolute (as in the Python) */
    atol[XJ] = atol[YJ] = journal_tol;
    atol[VXJ] = atol[VYJ] = journal_tol * contact_rate;
    atol[IX] = atol[IY] = atol[IT] = INFINITY;
}

void bearing_init(Bearing* bearing, const BearingParameters* p, double rtol)
{
    memset(bearing, 0, sizeof *bearing);
    bearing->p = *p;
    bearing->rtol = rtol;
    bearing_tolerances(p, rtol, bearing->atol);
    bearing_equilibrium(p, bearing->state);
    bearing->next_internal_step = FIRST_INTERNAL_STEP;
}

/* fmus/backup_bearing/forms.py: the forms' corrections, zero coefficients = the plain law */
int bearing_has_contact_form(const BearingParameters* p)
{
    return p->contact_form_c1 != 0.0 || p->contact_form_c2 != 0.0;
}

int bearing_has_friction_form(const BearingParameters* p)
{
    return p->friction_load_c1 != 0.0 || p->friction_load_c2 != 0.0 || p->friction_slip_c1 != 0.0
           || p->friction_slip_c2 != 0.0;
}

void bearing_contact_form(const BearingParameters* p, double penetration, double* force, double* slope)
{
    const double x = penetration / FORM_PENETRATION_SCALE;
    *force = p->contact_stiffness * FORM_PENETRATION_SCALE * (p->contact_form_c1 * x + p->contact_form_c2 * x * x);
    *slope = p->contact_stiffness * (p->contact_form_c1 + 2.0 * p->contact_form_c2 * x);
}

int bearing_has_contact_rate_form(const BearingParameters* p)
{
    return p->contact_rate_c1 != 0.0 || p->contact_rate_c2 != 0.0;
}

/* contact_rate_form: the contact's damping re-tuned (c1) and growing with the impact speed (c2), odd in the rate */
void bearing_contact_rate_form(const BearingParameters* p, double rate, double* force, double* slope)
{
    const double w = rate / FORM_RATE_SCALE;
    *force = p->contact_damping * FORM_RATE_SCALE * (p->contact_rate_c1 * w + p->contact_rate_c2 * w * fabs(w));
    *slope = p->contact_damping * (p->contact_rate_c1 + 2.0 * p->contact_rate_c2 * fabs(w));
}

double bearing_friction_form(const BearingParameters* p, double normal, double slip, double* dmu_dn, double* dmu_ds)
{
    const double x = normal / FORM_LOAD_SCALE;
    const double u = fabs(slip) / FORM_SLIP_SCALE;
    const double mu = p->friction_coefficient + (p->friction_load_c1 * x + p->friction_load_c2 * x * x)
                      + (p->friction_slip_c1 * u + p->friction_slip_c2 * u * u);
    const double sign = slip > 0.0 ? 1.0 : slip < 0.0 ? -1.0 : 0.0;
    *dmu_dn = (p->friction_load_c1 + 2.0 * p->friction_load_c2 * x) / FORM_LOAD_SCALE;
    *dmu_ds = sign * (p->friction_slip_c1 + 2.0 * p->friction_slip_c2 * u) / FORM_SLIP_SCALE;
    return mu;
}

int bearing_has_mount_form(const BearingParameters* p)
{
    return p->mount_form_c1 != 0.0 || p->mount_form_c3 != 0.0 || p->mount_x_form_c1 != 0.0
        || p->mount_x_form_c3 != 0.0 || p->mount_y_form_c1 != 0.0 || p->mount_y_form_c3 != 0.0;
}

/* forms.mount_coefficients: (c1, c3) along the axis, both axes' plus that axis's own */
static void mount_coefficients(const BearingParameters* p, int axis, double* c1, double* c3)
{
    *c1 = p->mount_form_c1 + (axis == 0 ? p->mount_x_form_c1 : p->mount_y_form_c1);
    *c3 = p->mount_form_c3 + (axis == 0 ? p->mount_x_form_c3 : p->mount_y_form_c3);
}

double bearing_mount_form(const BearingParameters* p, double displacement, int axis, double* slope)
{
    double c1, c3;
    mount_coefficients(p, axis, &c1, &c3);
    const double u = displacement / FORM_MOUNT_SCALE;
    const double linear = p->mount_stiffness * c1;
    *slope = linear + 3.0 * FORM_MOUNT_FORCE_SCALE * c3 * u * u / FORM_MOUNT_SCALE;
    return linear * displacement + FORM_MOUNT_FORCE_SCALE * c3 * u * u * u;
}

int bearing_has_race_drag_form(const BearingParameters* p)
{
    return p->race_drag_c1 != 0.0 || p->race_drag_c2 != 0.0;
}

/* race_drag_form: the drag torque's correction (N m) and its slope in the race spin (N m s);
 * regularised_sign = tanh(spin / RACE_DRAG_SPIN_SCALE), sign_slope its derivative */
double bearing_race_drag_form(const BearingParameters* p, double spin, double regularised_sign, double sign_slope,
                              double* slope)
{
    const double v = fabs(spin) / FORM_RACE_SPIN_SCALE;
    const double shape = p->race_drag_c1 * v + p->race_drag_c2 * v * v;
    const double sign = spin > 0.0 ? 1.0 : spin < 0.0 ? -1.0 : 0.0;
    const double shape_slope = sign * (p->race_drag_c1 + 2.0 * p->race_drag_c2 * v) / FORM_RACE_SPIN_SCALE;
    *slope = FORM_RACE_DRAG_TORQUE_SCALE * (sign_slope * shape + regularised_sign * shape_slope);
    return FORM_RACE_DRAG_TORQUE_SCALE * regularised_sign * shape;
}

double bearing_mount_form_energy(const BearingParameters* p, double displacement, int axis)
{
    double c1, c3;
    mount_coefficients(p, axis, &c1, &c3);
    const double u = displacement / FORM_MOUNT_SCALE;
    return 0.5 * p->mount_stiffness * c1 * displacement * displacement
        + 0.25 * FORM_MOUNT_FORCE_SCALE * c3 * FORM_MOUNT_SCALE * pow(u, 4);
}

/* BackupBearing.contact: the normal law of docs/spec/physics.md section 3 and the friction of
 * contact_friction (section 4); state holds at least the 9 bearing states */
Contact bearing_contact(const BearingParameters* p, const double* state, double journal_x, double journal_y,
                        double journal_vx, double journal_vy, double spin)
{
    Contact c = {0};
    const double dx = journal_x - state[XB], dy = journal_y - state[YB];
    const double distance = hypot(dx, dy);
    c.gap = p->clearance - distance;
    if (c.gap >= 0.0) return c;
    const double nx = dx / distance, ny = dy / distance;
    const double dvx = journal_vx - state[VXB], dvy = journal_vy - state[VYB];
    const double rate = dvx * nx + dvy * ny;   /* the penetration's rate delta', m/s */
    double normal = p->contact_stiffness * (-c.gap) + p->contact_damping * rate;
    if (bearing_has_contact_form(p)) {
        double extra, slope;
        bearing_contact_form(p, -c.gap, &extra, &slope);
        normal += extra;
    }
    if (bearing_has_contact_rate_form(p)) {   /* forms.py: the damping's own law in the rate */
        double extra, slope;
        bearing_contact_rate_form(p, rate, &extra, &slope);
        normal += extra;
    }
    if (normal <= 0.0) return c;
    const double tx = -ny, ty = nx;
    const double slip = dvx * tx + dvy * ty + spin * p->journal_radius - state[WB] * bore_radius(p);
    double mu = p->friction_coefficient, dmu_dn = 0.0, dmu_ds = 0.0;
    if (bearing_has_friction_form(p)) mu = bearing_friction_form(p, normal, slip, &dmu_dn, &dmu_ds);
    const double friction = -mu * normal * tanh(slip / FRICTION_SLIP_SCALE);
    c.normal_force = normal;
    c.force_x = -normal * nx + friction * tx;
    c.force_y = -normal * ny + friction * ty;
    c.torque = p->journal_radius * friction;
    c.slip = slip;
    return c;
}

/* BackupBearing.race_derivatives: the 9 bearing states' rates for a given contact */
void bearing_race_derivatives(const BearingParameters* p, const double* y, const Contact* c, double out[N_PHYSICAL])
{
    const double race_fx = -c->force_x, race_fy = -c->force_y;
    const double race_torque = -bore_radius(p) / p->journal_radius * c->torque;
    const double bx = p->bearing_stiffness * (y[XB] - y[XM]) + p->bearing_damping * (y[VXB] - y[VXM]);
    const double by = p->bearing_stiffness * (y[YB] - y[YM]) + p->bearing_damping * (y[VYB] - y[VYM]);
    double mx = p->mount_stiffness * (y[XM] - p->anchor_x) + p->mount_damping * y[VXM];
    double my = p->mount_stiffness * (y[YM] - p->anchor_y) + p->mount_damping * y[VYM];
    if (bearing_has_mount_form(p)) {
        double slope;
        mx += bearing_mount_form(p, y[XM] - p->anchor_x, 0, &slope);
        my += bearing_mount_form(p, y[YM] - p->anchor_y, 1, &slope);
    }
    double drag = p->inner_race_drag_torque * tanh(y[WB] / RACE_DRAG_SPIN_SCALE)
                  + p->inner_race_viscous_drag * y[WB];
    if (bearing_has_race_drag_form(p)) {   /* forms.py: the drag's own law in the race spin */
        double slope;
        drag += bearing_race_drag_form(p, y[WB], tanh(y[WB] / RACE_DRAG_SPIN_SCALE), 0.0, &slope);
    }
    out[XB] = y[VXB];
    out[YB] = y[VYB];
    out[VXB] = (race_fx - bx) / p->inner_mass;
    out[VYB] = (race_fy - by) / p->inner_mass - p->gravity;
    out[XM] = y[VXM];
    out[YM] = y[VYM];
    out[VXM] = (bx - mx) / p->mount_mass;
    out[VYM] = (by - my) / p->mount_mass - p->gravity;
    out[WB] = (race_torque - drag) / p->inner_race_inertia;
}

static int reacts_to_force(double effective_mass) { return effective_mass > 0.0 && isfinite(effective_mass); }

/* BackupBearing._step_rhs: bearing, journal proxy (its prediction, corrected through the
 * effective mass by the change of the contact force since the step start) and impulses */
void bearing_step_rhs(const BearingParameters* p, const double y[N_STEP_STATES], const JournalPrediction* prediction,
                      double force0_x, double force0_y, double out[N_STEP_STATES])
{
    const Contact c = bearing_contact(p, y, y[XJ], y[YJ], y[VXJ], y[VYJ], prediction->spin);
    double journal_ax = prediction->ax, journal_ay = prediction->ay;
    if (reacts_to_force(prediction->effective_mass)) {
        journal_ax += (c.force_x - force0_x) / prediction->effective_mass;
        journal_ay += (c.force_y - force0_y) / prediction->effective_mass;
    }
    bearing_race_derivatives(p, y, &c, out);
    out[XJ] = y[VXJ];
    out[YJ] = y[VYJ];
    out[VXJ] = journal_ax;
    out[VYJ] = journal_ay;
    out[IX] = c.force_x;
    out[IY] = c.force_y;
    out[IT] = c.torque;
}
