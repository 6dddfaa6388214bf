/* The bearing's Jacobian and its communication step (BackupBearing._contact_jacobian,
 * _step_jacobian, _lagged_jacobian and step of fmus/backup_bearing/model.py). */
#include "bearing_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define N N_STEP_STATES
#define AT(row, col) ((row) * N + (col))
#define MIN_INTERNAL_STEP 1e-12   /* s, below it the step is refused (as in the Python) */

static double bore_radius(const BearingParameters* p) { return p->journal_radius + p->clearance; }

/* d(force x, force y, torque on the journal)/d(x_j, y_j, vx_j, vy_j, omega_b); the race's
 * r_b, v_b enter with the opposite sign.  Returns 0 out of contact (no block). */
int bearing_contact_jacobian(const BearingParameters* p, const double y[N], double spin, double block[3][5])
{
    const double dx = y[XJ] - y[XB], dy = y[YJ] - y[YB];
    const double distance = hypot(dx, dy);
    if (distance <= p->clearance) return 0;
    const double nx = dx / distance, ny = dy / distance;
    const double tx = -ny, ty = nx;
    const double dvx = y[VXJ] - y[VXB], dvy = y[VYJ] - y[VYB];
    double kc = p->contact_stiffness;
    double cc = p->contact_damping;
    const double rate = dvx * nx + dvy * ny;
    double normal = kc * (distance - p->clearance) + cc * rate;
    if (bearing_has_contact_form(p)) {
        double extra, slope;
        bearing_contact_form(p, distance - p->clearance, &extra, &slope);
        normal += extra;
        kc += slope;   /* d(normal)/d(penetration) from here on */
    }
    if (bearing_has_contact_rate_form(p)) {
        double extra, slope;
        bearing_contact_rate_form(p, rate, &extra, &slope);
        normal += extra;
        cc += slope;   /* d(normal)/d(rate) from here on, c_c (1 + c1 + 2 c2 |w|) */
    }
    if (normal <= 0.0) return 0;
    /* dn/dr = P/d with P = I - n n^T; dt/dr = R P/d with R the +90 degree rotation */
    const double pxx = (1 - nx * nx) / distance, pxy = -nx * ny / distance, pyy = (1 - ny * ny) / distance;
    const double txx = -pxy, txy = -pyy, tyx = pxx, tyy = pxy;
    const double dN_dx = kc * nx + cc * (dvx * pxx + dvy * pxy);
    const double dN_dy = kc * ny + cc * (dvx * pxy + dvy * pyy);
    const double slip = dvx * tx + dvy * ty + spin * p->journal_radius - y[WB] * bore_radius(p);
    const double th = tanh(slip / FRICTION_SLIP_SCALE);
    double mu = p->friction_coefficient, dmu_dn = 0.0, dmu_ds = 0.0;
    if (bearing_has_friction_form(p)) mu = bearing_friction_form(p, normal, slip, &dmu_dn, &dmu_ds);
    const double friction = -mu * normal * th;
    double dF_dN = -mu * th;
    double dF_ds = -mu * normal * (1.0 - th * th) / FRICTION_SLIP_SCALE;
    if (dmu_dn != 0.0 || dmu_ds != 0.0) {
        dF_dN -= normal * dmu_dn * th;
        dF_ds -= normal * th * dmu_ds;
    }
    const double ds_dx = dvx * txx + dvy * tyx;
    const double ds_dy = dvx * txy + dvy * tyy;
    const double fric[5] = {dF_dN * dN_dx + dF_ds * ds_dx, dF_dN * dN_dy + dF_ds * ds_dy,
                            dF_dN * cc * nx + dF_ds * tx, dF_dN * cc * ny + dF_ds * ty,
                            dF_ds * -bore_radius(p)};
    const double dN[5] = {dN_dx, dN_dy, cc * nx, cc * ny, 0.0};
    /* force on the journal: -N n + friction t */
    const double dn[2][5] = {{pxx, pxy, 0.0, 0.0, 0.0}, {pxy, pyy, 0.0, 0.0, 0.0}};
    const double dt[2][5] = {{txx, txy, 0.0, 0.0, 0.0}, {tyx, tyy, 0.0, 0.0, 0.0}};
    for (int col = 0; col < 5; ++col) {
        block[0][col] = -nx * dN[col] - normal * dn[0][col] + tx * fric[col] + friction * dt[0][col];
        block[1][col] = -ny * dN[col] - normal * dn[1][col] + ty * fric[col] + friction * dt[1][col];
        block[2][col] = p->journal_radius * fric[col];
    }
    return 1;
}

/* the constant part: race and mount spring-dampers, journal proxy kinematics */
static void linear_jacobian(const BearingParameters* p, double jac[N * N])
{
    const int race[2][4] = {{XB, VXB, XM, VXM}, {YB, VYB, YM, VYM}};
    memset(jac, 0, sizeof(double) * N * N);
    for (int axis = 0; axis < 2; ++axis) {
        const int pos = race[axis][0], vel = race[axis][1], mount_pos = race[axis][2], mount_vel = race[axis][3];
        const double mb = p->inner_mass, mm = p->mount_mass;
        jac[AT(pos, vel)] = 1.0;
        jac[AT(vel, pos)] = -p->bearing_stiffness / mb;
        jac[AT(vel, vel)] = -p->bearing_damping / mb;
        jac[AT(vel, mount_pos)] = p->bearing_stiffness / mb;
        jac[AT(vel, mount_vel)] = p->bearing_damping / mb;
        jac[AT(mount_pos, mount_vel)] = 1.0;
        jac[AT(mount_vel, pos)] = p->bearing_stiffness / mm;
        jac[AT(mount_vel, vel)] = p->bearing_damping / mm;
        jac[AT(mount_vel, mount_pos)] = -(p->bearing_stiffness + p->mount_stiffness) / mm;
        jac[AT(mount_vel, mount_vel)] = -(p->bearing_damping + p->mount_damping) / mm;
    }
    jac[AT(XJ, VXJ)] = jac[AT(YJ, VYJ)] = 1.0;
}

/* the contact force and torque act on the race (opposite sign), on the journal proxy
 * (through its effective mass) and feed the impulses */
static void add_contact_terms(const BearingParameters* p, double block[3][5], double effective_mass,
                              double jac[N * N])
{
    static const int columns[9] = {XJ, YJ, VXJ, VYJ, XB, YB, VXB, VYB, WB};
    static const int rows[8] = {VXB, VYB, WB, VXJ, VYJ, IX, IY, IT};
    const double inverse_mass = effective_mass > 0.0 ? 1.0 / effective_mass : 0.0;
    /* which of (force x, force y, torque) drives each row, and with what weight */
    const int source[8] = {0, 1, 2, 0, 1, 0, 1, 2};
    const double weight[8] = {-1.0 / p->inner_mass, -1.0 / p->inner_mass,
                              -bore_radius(p) / p->journal_radius / p->inner_race_inertia,
                              inverse_mass, inverse_mass, 1.0, 1.0, 1.0};
    for (int r = 0; r < 8; ++r) {
        const double* g = block[source[r]];
        const double gradient[9] = {g[0], g[1], g[2], g[3], -g[0], -g[1], -g[2], -g[3], g[4]};
        for (int c = 0; c < 9; ++c) jac[AT(rows[r], columns[c])] += weight[r] * gradient[c];
    }
}

void bearing_step_jacobian(const BearingParameters* p, const double y[N], const JournalPrediction* prediction,
                           double jac[N * N])
{
    double block[3][5];
    linear_jacobian(p, jac);
    const double th = tanh(y[WB] / RACE_DRAG_SPIN_SCALE);
    double drag_slope = p->inner_race_drag_torque / RACE_DRAG_SPIN_SCALE * (1.0 - th * th)
                        + p->inner_race_viscous_drag;
    if (bearing_has_race_drag_form(p)) {
        double slope;
        bearing_race_drag_form(p, y[WB], th, (1.0 - th * th) / RACE_DRAG_SPIN_SCALE, &slope);
        drag_slope += slope;
    }
    jac[AT(WB, WB)] = -drag_slope / p->inner_race_inertia;
    if (bearing_has_mount_form(p)) {
        double slope;
        bearing_mount_form(p, y[XM] - p->anchor_x, 0, &slope);
        jac[AT(VXM, XM)] -= slope / p->mount_mass;
        bearing_mount_form(p, y[YM] - p->anchor_y, 1, &slope);
        jac[AT(VYM, YM)] -= slope / p->mount_mass;
    }
    if (bearing_contact_jacobian(p, y, prediction->spin, block))
        add_contact_terms(p, block, prediction->effective_mass, jac);
}

/* what the integrator's callbacks see during one communication step */
typedef struct {
    const BearingParameters* p;
    const JournalPrediction* prediction;
    double force0_x, force0_y;  /* N, contact force at the step start */
    int cached_contact;         /* -1: no Jacobian yet; else the contact state it was made in */
    double jac[N * N];
} StepContext;

static void step_rhs(void* context, const double* y, double* dydt)
{
    const StepContext* s = context;
    bearing_step_rhs(s->p, y, s->prediction, s->force0_x, s->force0_y, dydt);
}

/* The lagged Jacobian: re-evaluated only when the contact opens or closes.  ROS2 is a
 * W-method, second order with any Jacobian, so within a step the one of its first
 * internal step serves; only the switching contact terms must be current. */
static const double* lagged_jacobian(void* context, const double* y)
{
    StepContext* s = context;
    const int in_contact = hypot(y[XJ] - y[XB], y[YJ] - y[YB]) > s->p->clearance;
    if (s->cached_contact != in_contact) {
        s->cached_contact = in_contact;
        bearing_step_jacobian(s->p, y, s->prediction, s->jac);
    }
    return s->jac;
}

/* BackupBearing.step: advance by h (s) with the journal predicted over the step */
int bearing_step(Bearing* bearing, double h, const JournalPrediction* prediction, BearingStepResult* result,
                 Ros2Stats* stats, char* why, int why_size)
{
    const BearingParameters* p = &bearing->p;
    double y[N] = {0.0};
    memcpy(y, bearing->state, sizeof(double) * N_PHYSICAL);
    y[XJ] = prediction->x;
    y[YJ] = prediction->y;
    y[VXJ] = prediction->vx;
    y[VYJ] = prediction->vy;
    const Contact c0 = bearing_contact(p, bearing->state, prediction->x, prediction->y, prediction->vx,
                                       prediction->vy, prediction->spin);
    StepContext context = {p, prediction, c0.force_x, c0.force_y, -1, {0.0}};
    const Ros2System system = {N, step_rhs, lagged_jacobian, &context};
    double h_next;
    if (ros2_integrate(&system, y, h, bearing->next_internal_step, bearing->rtol, bearing->atol,
                       MIN_INTERNAL_STEP, &h_next, stats, why, why_size) != 0)
        return -1;
    bearing->next_internal_step = h_next;
    memcpy(bearing->state, y, sizeof(double) * N_PHYSICAL);
    result->end_contact = bearing_contact(p, bearing->state, y[XJ], y[YJ], y[VXJ], y[VYJ], prediction->spin);
    result->mean_force_x = y[IX] / h;
    result->mean_force_y = y[IY] / h;
    result->mean_torque = y[IT] / h;
    result->min_gap = result->end_contact.gap < c0.gap ? result->end_contact.gap : c0.gap;
    result->predicted_x = y[XJ];
    result->predicted_y = y[YJ];
    return 0;
}

/* load-cell force F_mount = k_mt (r_m - o) + c_mt v_m, N (docs/spec/physics.md section 3) */
void bearing_mount_force(const Bearing* bearing, double* force_x, double* force_y)
{
    const BearingParameters* p = &bearing->p;
    const double* s = bearing->state;
    *force_x = p->mount_stiffness * (s[XM] - p->anchor_x) + p->mount_damping * s[VXM];
    *force_y = p->mount_stiffness * (s[YM] - p->anchor_y) + p->mount_damping * s[VYM];
    if (bearing_has_mount_form(p)) {
        double slope;
        *force_x += bearing_mount_form(p, s[XM] - p->anchor_x, 0, &slope);
        *force_y += bearing_mount_form(p, s[YM] - p->anchor_y, 1, &slope);
    }
}

/* kinetic + elastic + gravitational energy of race, mount and race spin, J, plus the
 * contact spring's 1/2 k_c delta^2 when the journal position is given */
double bearing_energy(const Bearing* bearing, int with_journal, double journal_x, double journal_y)
{
    const BearingParameters* p = &bearing->p;
    const double* s = bearing->state;
    double contact = 0.0;
    if (with_journal) {
        const double penetration = hypot(journal_x - s[XB], journal_y - s[YB]) - p->clearance;
        contact = penetration > 0 ? 0.5 * p->contact_stiffness * (penetration * penetration) : 0.0;
    }
    const double kinetic = 0.5 * p->inner_mass * (s[VXB] * s[VXB] + s[VYB] * s[VYB])
                           + 0.5 * p->mount_mass * (s[VXM] * s[VXM] + s[VYM] * s[VYM])
                           + 0.5 * p->inner_race_inertia * (s[WB] * s[WB]);
    double elastic = 0.5 * p->bearing_stiffness * ((s[XB] - s[XM]) * (s[XB] - s[XM]) + (s[YB] - s[YM]) * (s[YB] - s[YM]))
                     + 0.5 * p->mount_stiffness * ((s[XM] - p->anchor_x) * (s[XM] - p->anchor_x)
                                                    + (s[YM] - p->anchor_y) * (s[YM] - p->anchor_y));
    if (bearing_has_mount_form(p))
        elastic += bearing_mount_form_energy(p, s[XM] - p->anchor_x, 0) + bearing_mount_form_energy(p, s[YM] - p->anchor_y, 1);
    const double gravity = p->gravity * (p->inner_mass * s[YB] + p->mount_mass * s[YM]);
    return kinetic + elastic + gravity + contact;
}
