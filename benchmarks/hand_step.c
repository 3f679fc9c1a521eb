/* hand_step.c: the controller step of vdva_design.model.discrete_controller.discrete_step (plus the rotor
 * forces of vdva_design.model.rotors), written by hand in C99 for the paper's design layout
 * (one absorber per axis, command filter, rotor forces), against the generated vdva.h types.
 *
 * A DELIBERATE BASELINE OF THE SAME STRUCTURE, NOT THE ANCHOR: it follows the discrete
 * step's ordering and the generated header's types and parameter layout, so it is not
 * independent of vdva. Only for benchmarks/bench_codegen.py: the same step, to compare code
 * size, stack use and instructions per step with the CasADi-generated one. The independent
 * anchor is ../shared/anchors/cstep/ (written outside the project; see
 * ../shared/anchors/README.md).
 *
 * Compile with -DHAND_FLOAT against a float vdva.h (single-precision <math.h> functions),
 * without it against a double one. Equations as in the paper: Eq. 14 (v), Eqs. 15-16
 * (theta*, phi*), Eq. 13 (u, tau), Eq. 1 (rotor forces).
 */
#include <math.h>

#include "vdva.h"

typedef vdva_real real;

#ifdef HAND_FLOAT
#define fabs fabsf
#define fmin fminf
#define fmax fmaxf
#define atan atanf
#define cos cosf
#endif

static int finite_all(const real *v, int n) {
  int i, ok = 1;
  for (i = 0; i < n; ++i) ok &= fabs(v[i]) < (real)INFINITY;
  return ok;
}

static real clamp(real x, real lo, real hi) { return fmin(fmax(x, lo), hi); }

/* Eq. 14 with one absorber */
static real axis_v(real e, real de, real eta, real b0, real b1, real ka) {
  return -b0 * e - b1 * de + ka * (eta - e);
}

/* exact ZOH of eta'' = -Omega^2 (eta - e), e held */
static void absorber(real *eta, real *deta, real e, real om, real c, real s) {
  real d = *eta - e, dh = *deta;
  *eta = e + d * c + dh * s / om;
  *deta = -d * om * s + dh * c;
}

uint32_t hand_step(const vdva_params *params, vdva_state *state, const vdva_measurement *meas,
                   const vdva_setpoint *setp, vdva_output *out) {
  vdva_params p;
  vdva_state x;
  vdva_measurement y;
  vdva_setpoint r;
  static const vdva_measurement y0;
  static const vdva_setpoint r0;
  static const vdva_state x0;
  int ok_y, ok_r, ok_x, ok_p, good, limited, guarded, floor_hit, thr_sat, tq_sat, rot_ok, clip = 0, i;
  real tilt, phi_m, theta_m, vx, vy, vz, den, lo, vz_g, den_g, theta_s, phi_s, ddphi, ddtheta;
  real vphi, vtheta, vpsi, ex, ey, ez, ephi, etheta, epsi, u, tphi, ttheta, tpsi, l, dr, fmx, f[4];
  real fc[4];
  if (!params || !state || !meas || !setp || !out) return VDVA_STATUS_NULL_ARGUMENT;
  ok_y = finite_all((const real *)(const void *)meas, 12);
  ok_r = finite_all((const real *)(const void *)setp, 12);
  ok_x = finite_all((const real *)(const void *)state, VDVA_N_STATE);
  ok_p = finite_all((const real *)(const void *)params, VDVA_N_PARAMS - 3);
  y = ok_y ? *meas : y0;
  r = ok_r ? *setp : r0;
  x = ok_x ? *state : x0;
  if (ok_p) p = *params; else vdva_init(&p, 0);
  if (!ok_p) { p.arm_length = params->arm_length; p.drag_coefficient = params->drag_coefficient;
               p.max_rotor_force = params->max_rotor_force; }

  ex = y.x - r.x;
  ey = y.y - r.y;
  ez = y.z - r.z;
  vx = axis_v(ex, y.dx - r.dx, x.eta_x_0, p.beta0_x, p.beta1_x, p.ka_x_0);
  vy = axis_v(ey, y.dy - r.dy, x.eta_y_0, p.beta0_y, p.beta1_y, p.ka_y_0);
  vz = axis_v(ez, y.dz - r.dz, x.eta_z_0, p.beta0_z, p.beta1_z, p.ka_z_0);

  tilt = p.tilt_limit;
  phi_m = clamp(y.phi, -tilt, tilt);        /* limited before cos(phi) cos(theta) */
  theta_m = clamp(y.theta, -tilt, tilt);
  den = p.m * r.ddz + vz + p.m * p.g;        /* Eqs. 15-16, kept >= 0.1 m g */
  lo = (real)0.1 * p.m * p.g;
  floor_hit = den < lo;
  vz_g = fmax(den, lo) - p.m * r.ddz - p.m * p.g;
  den_g = p.m * r.ddz + vz_g + p.m * p.g;
  theta_s = atan(-(p.m * r.ddx + vx) * cos(phi_m) / den_g);
  phi_s = atan((p.m * r.ddy + vy) / den_g);
  limited = fabs(theta_s) > tilt || fabs(phi_s) > tilt;
  theta_s = clamp(theta_s, -tilt, tilt);
  phi_s = clamp(phi_s, -tilt, tilt);

  /* command filter: reference, rate and acceleration from its state */
  ddphi = p.filter_w2 * (phi_s - x.phi_c) - p.filter_2zw * x.dphi_c;
  ddtheta = p.filter_w2 * (theta_s - x.theta_c) - p.filter_2zw * x.dtheta_c;
  ephi = y.phi - x.phi_c;
  etheta = y.theta - x.theta_c;
  epsi = y.psi - r.psi;
  vphi = axis_v(ephi, y.dphi - x.dphi_c, x.eta_phi_0, p.beta0_phi, p.beta1_phi, p.ka_phi_0);
  vtheta = axis_v(etheta, y.dtheta - x.dtheta_c, x.eta_theta_0, p.beta0_theta, p.beta1_theta,
                  p.ka_theta_0);
  vpsi = axis_v(epsi, y.dpsi - r.dpsi, x.eta_psi_0, p.beta0_psi, p.beta1_psi, p.ka_psi_0);

  /* Eq. 13 */
  u = (p.m * r.ddz + vz + p.m * p.g) / (cos(phi_m) * cos(theta_m));
  tphi = p.Jx * ddphi + vphi - (p.Jy - p.Jz) * y.dtheta * y.dpsi + p.Jr * y.dtheta * p.Omega_n;
  ttheta = p.Jy * ddtheta + vtheta - (p.Jz - p.Jx) * y.dphi * y.dpsi - p.Jr * y.dphi * p.Omega_n;
  tpsi = p.Jz * r.ddpsi + vpsi - (p.Jx - p.Jy) * y.dphi * y.dtheta;
  guarded = fabs(y.phi) > tilt || fabs(y.theta) > tilt;
  thr_sat = u < 0 || u > p.max_thrust;
  tq_sat = fabs(tphi) > p.max_torque_phi || fabs(ttheta) > p.max_torque_theta ||
           fabs(tpsi) > p.max_torque_psi;
  good = ok_y && ok_r && ok_p;
  if (good) {
    real fphi = p.filter_a11 * x.phi_c + p.filter_a12 * x.dphi_c + p.filter_b1 * phi_s;
    real fdphi = p.filter_a21 * x.phi_c + p.filter_a22 * x.dphi_c + p.filter_b2 * phi_s;
    real fth = p.filter_a11 * x.theta_c + p.filter_a12 * x.dtheta_c + p.filter_b1 * theta_s;
    real fdth = p.filter_a21 * x.theta_c + p.filter_a22 * x.dtheta_c + p.filter_b2 * theta_s;
    out->u = clamp(u, 0, p.max_thrust);
    out->tau_phi = clamp(tphi, -p.max_torque_phi, p.max_torque_phi);
    out->tau_theta = clamp(ttheta, -p.max_torque_theta, p.max_torque_theta);
    out->tau_psi = clamp(tpsi, -p.max_torque_psi, p.max_torque_psi);
    absorber(&x.eta_x_0, &x.deta_x_0, ex, p.omega_x_0, p.cos_x_0, p.sin_x_0);
    absorber(&x.eta_y_0, &x.deta_y_0, ey, p.omega_y_0, p.cos_y_0, p.sin_y_0);
    absorber(&x.eta_z_0, &x.deta_z_0, ez, p.omega_z_0, p.cos_z_0, p.sin_z_0);
    absorber(&x.eta_phi_0, &x.deta_phi_0, ephi, p.omega_phi_0, p.cos_phi_0, p.sin_phi_0);
    absorber(&x.eta_theta_0, &x.deta_theta_0, etheta, p.omega_theta_0, p.cos_theta_0, p.sin_theta_0);
    absorber(&x.eta_psi_0, &x.deta_psi_0, epsi, p.omega_psi_0, p.cos_psi_0, p.sin_psi_0);
    x.phi_c = fphi;
    x.dphi_c = fdphi;
    x.theta_c = fth;
    x.dtheta_c = fdth;
  } else {
    out->u = p.m * p.g;
    out->tau_phi = out->tau_theta = out->tau_psi = 0;
  }
  *state = x;

  /* Eq. 1: rotor forces, clipped to [0, max]; parameters guarded before the division */
  l = params->arm_length;
  dr = params->drag_coefficient;
  fmx = params->max_rotor_force;
  rot_ok = l > 0 && l < (real)INFINITY && dr > 0 && dr < (real)INFINITY && fmx > 0;
  if (!rot_ok) {
    vdva_params def;
    vdva_init(&def, 0);
    l = def.arm_length;
    dr = def.drag_coefficient;
    fmx = def.max_rotor_force;
  }
  {
    real a = (real)0.5 / l, b = (real)0.25 / dr, q = (real)0.25 * out->u;
    f[0] = q - a * out->tau_theta - b * out->tau_psi;
    f[1] = q + a * out->tau_phi + b * out->tau_psi;
    f[2] = q + a * out->tau_theta - b * out->tau_psi;
    f[3] = q - a * out->tau_phi + b * out->tau_psi;
  }
  for (i = 0; i < 4; ++i) {
    clip |= f[i] < 0 || f[i] > fmx;
    fc[i] = clamp(f[i], 0, fmx);
    out->rotor_force[i] = fc[i];
  }
  return (uint32_t)(!ok_y * 1u + !ok_r * 2u + !ok_x * 4u + !ok_p * 128u +
                    (good ? limited * 8u + guarded * 16u + thr_sat * 32u + tq_sat * 64u +
                            floor_hit * 256u : 0u) +
                    clip * 512u + !rot_ok * 1024u);
}
