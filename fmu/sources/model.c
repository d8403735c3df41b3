#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define R(vr) (m->real[(vr)])

const char *model_variable_name(unsigned vr, char *out, int n) {
    static const struct { unsigned first, count; const char *name; } groups[] = {
        {VR_V, 3, "V"}, {VR_T_EXT, 3, "T_ext"}, {VR_DRIVER, 3, "driver"}, {VR_BETA0_INIT, 1, "beta0_init"}, {VR_BETA_INIT, 3, "beta_init"},
        {VR_OMEGA_INIT, 3, "omega_init"}, {VR_WHEEL_INIT, 3, "Omega_init"}, {VR_IA, 3, "IA"}, {VR_K_M, 1, "k_m"},
        {VR_R, 1, "R"}, {VR_I_MAX, 1, "i_max"}, {VR_V_BUS, 1, "V_bus"}, {VR_FRICTION_C, 1, "friction_coulomb"},
        {VR_FRICTION_V, 1, "friction_viscous"}, {VR_FRICTION_W, 1, "friction_speed"},
        {VR_WHEEL_MAX, 1, "Omega_max"}, {VR_GYRO_ND, 1, "gyro_noise_density"}, {VR_GYRO_BIAS, 3, "gyro_bias"},
        {VR_GYRO_RW, 1, "gyro_bias_random_walk"}, {VR_GYRO_Q, 1, "gyro_quantum"},
        {VR_TACH_Q, 1, "tach_resolution"}, {VR_ST_NOISE, 1, "st_noise"}, {VR_ST_RATE, 1, "st_rate"},
        {VR_H_STEP, 1, "h_step"}, {VR_ST_LATENCY, 1, "st_latency"}, {VR_ST_JITTER, 1, "st_latency_jitter"},
        {VR_BETA0, 1, "beta0"}, {VR_BETA, 3, "beta"}, {VR_OMEGA, 3, "omega"},
        {VR_WHEEL, 3, "Omega"}, {VR_TAU, 3, "tau"}, {VR_I_MOTOR, 3, "i_motor"}, {VR_H_BODY, 3, "h_body"},
        {VR_H_INERTIAL, 3, "h_inertial"}, {VR_V_APPLIED, 3, "V_applied"}, {VR_GYRO, 3, "gyro"},
        {VR_TACH, 3, "tach"}, {VR_ST_BETA0, 1, "st_beta0"}, {VR_ST_BETA, 3, "st_beta"},
        {VR_E_ELECTRICAL, 1, "E_electrical"}, {VR_E_RESISTIVE, 1, "E_resistive"}, {VR_E_FRICTION, 1, "E_friction"},
        {VR_E_KINETIC, 1, "E_kinetic"}, {VR_GYRO_BIAS_NOW, 3, "gyro_bias_now"}, {VR_ST_TIME, 1, "st_time"},
        {VR_SEED, 1, "seed"},
        {VR_SATURATED, 3, "saturated"},
        {VR_ST_VALID, 1, "st_valid"}};
    if (vr >= VR_I0 && vr < VR_I0 + 9) {
        snprintf(out, n, "I0[%u,%u]", (vr - VR_I0) / 3 + 1, (vr - VR_I0) % 3 + 1);
        return out;
    }
    for (size_t k = 0; k < sizeof(groups) / sizeof(groups[0]); k++)
        if (vr >= groups[k].first && vr < groups[k].first + groups[k].count) {
            if (groups[k].count == 1) snprintf(out, n, "%s", groups[k].name);
            else snprintf(out, n, "%s[%u]", groups[k].name, vr - groups[k].first + 1);
            return out;
        }
    snprintf(out, n, "value reference %u", vr);
    return NULL;
}

void model_set_defaults(Model *m) {
    memset(m, 0, sizeof(*m));
    R(VR_BETA0_INIT) = 1.0;
    /* Appendix D inertias; wheels of 0.05 kg m2 */
    const double I0[9] = {87.212, -0.2237, -0.2237, -0.2237, 86.067, -0.2237, -0.2237, -0.2237, 114.562};
    for (int k = 0; k < 9; k++) R(VR_I0 + k) = I0[k];
    for (int i = 0; i < 3; i++) R(VR_IA + i) = 0.05;
    for (int i = 0; i < 3; i++) R(VR_DRIVER + i) = 1.0;  /* every driver whole */
    /* HR16-class wheel on a 28 V bus: 0.2 N m at 5 A, back-EMF 25.1 V at 6000 rpm,
       full torque up to 4300 rpm, then falling to 0.058 N m at 6000 rpm. */
    R(VR_K_M) = 0.04;
    R(VR_R) = 2.0;
    R(VR_I_MAX) = 5.0;
    R(VR_V_BUS) = 28.0;
    R(VR_FRICTION_C) = 0.0;
    R(VR_FRICTION_V) = 0.0;
    R(VR_FRICTION_W) = 0.5;
    R(VR_WHEEL_MAX) = 6000.0 * 2.0 * SC_PI / 60.0;
    R(VR_ST_RATE) = 10.0;
    R(VR_H_STEP) = 1e-3;
    m->seed = 1;
}

/* Cholesky test: is the symmetric 3x3 matrix a positive definite? */
static bool positive_definite(const double a[9]) {
    double l11 = a[0];
    if (!(l11 > 0)) return false;
    l11 = sqrt(l11);
    double l21 = a[3] / l11, l31 = a[6] / l11;
    double d2 = a[4] - l21 * l21;
    if (!(d2 > 0)) return false;
    double l22 = sqrt(d2);
    double l32 = (a[7] - l31 * l21) / l22;
    return a[8] - l31 * l31 - l32 * l32 > 0;
}

static void invert3(const double a[9], double inv[9]) {
    double c0 = a[4] * a[8] - a[5] * a[7];
    double c1 = a[5] * a[6] - a[3] * a[8];
    double c2 = a[3] * a[7] - a[4] * a[6];
    double det = a[0] * c0 + a[1] * c1 + a[2] * c2;
    inv[0] = c0 / det;
    inv[1] = (a[2] * a[7] - a[1] * a[8]) / det;
    inv[2] = (a[1] * a[5] - a[2] * a[4]) / det;
    inv[3] = c1 / det;
    inv[4] = (a[0] * a[8] - a[2] * a[6]) / det;
    inv[5] = (a[2] * a[3] - a[0] * a[5]) / det;
    inv[6] = c2 / det;
    inv[7] = (a[1] * a[6] - a[0] * a[7]) / det;
    inv[8] = (a[0] * a[4] - a[1] * a[3]) / det;
}

#define FAIL(name, ...) do { snprintf(why, why_size, __VA_ARGS__); return (name); } while (0)

const char *model_initialize(Model *m, double start_time, char *why, int why_size) {
    static const struct { int vr; const char *name; } positive[] = {
        {VR_IA, "IA[1]"}, {VR_IA + 1, "IA[2]"}, {VR_IA + 2, "IA[3]"}, {VR_K_M, "k_m"}, {VR_R, "R"},
        {VR_I_MAX, "i_max"}, {VR_V_BUS, "V_bus"}, {VR_FRICTION_W, "friction_speed"},
        {VR_WHEEL_MAX, "Omega_max"}};
    static const struct { int vr; const char *name; } non_negative[] = {
        {VR_FRICTION_C, "friction_coulomb"}, {VR_FRICTION_V, "friction_viscous"},
        {VR_GYRO_ND, "gyro_noise_density"}, {VR_GYRO_RW, "gyro_bias_random_walk"},
        {VR_GYRO_Q, "gyro_quantum"}, {VR_TACH_Q, "tach_resolution"}, {VR_ST_NOISE, "st_noise"},
        {VR_ST_RATE, "st_rate"}, {VR_ST_LATENCY, "st_latency"}, {VR_ST_JITTER, "st_latency_jitter"}};
    for (size_t k = 0; k < sizeof(positive) / sizeof(positive[0]); k++)
        if (!(R(positive[k].vr) > 0) || !isfinite(R(positive[k].vr)))
            FAIL(positive[k].name, "must be positive and finite, got %g", R(positive[k].vr));
    for (size_t k = 0; k < sizeof(non_negative) / sizeof(non_negative[0]); k++)
        if (!(R(non_negative[k].vr) >= 0) || !isfinite(R(non_negative[k].vr)))
            FAIL(non_negative[k].name, "must be non-negative and finite, got %g", R(non_negative[k].vr));
    if (R(VR_ST_JITTER) > R(VR_ST_LATENCY))
        FAIL("st_latency_jitter", "must not exceed st_latency (%g s: a fix is never out before its exposure), got %g",
             R(VR_ST_LATENCY), R(VR_ST_JITTER));
    if (!(R(VR_H_STEP) >= H_STEP_MIN && R(VR_H_STEP) <= H_STEP_MAX))
        FAIL("h_step", "must be from %g to %g s, got %g", H_STEP_MIN, H_STEP_MAX, R(VR_H_STEP));

    const double *I0 = &R(VR_I0);
    double scale = fabs(I0[0]) + fabs(I0[4]) + fabs(I0[8]);
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (fabs(I0[3 * i + j] - I0[3 * j + i]) > 1e-12 * scale)
                FAIL("I0", "must be symmetric: I0[%d,%d] = %g but I0[%d,%d] = %g", i + 1, j + 1,
                     I0[3 * i + j], j + 1, i + 1, I0[3 * j + i]);
    if (!positive_definite(I0)) FAIL("I0", "must be positive definite");
    double J[9];
    memcpy(J, I0, sizeof(J));
    for (int i = 0; i < 3; i++) J[4 * i] -= R(VR_IA + i);
    if (!positive_definite(J)) FAIL("IA", "leaves I0 - IA not positive definite (Eq. 4 needs it)");
    invert3(J, m->J_inv);

    double q[4] = {R(VR_BETA0_INIT), R(VR_BETA_INIT), R(VR_BETA_INIT + 1), R(VR_BETA_INIT + 2)};
    double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(norm > 0.5 && norm < 1.5))
        FAIL("beta_init", "the initial quaternion must have unit norm, got %g", norm);
    for (int k = 0; k < 4; k++) m->x[X_BETA + k] = q[k] / norm;
    for (int i = 0; i < 3; i++) {
        m->x[X_OMEGA + i] = R(VR_OMEGA_INIT + i);
        m->x[X_WHEEL + i] = R(VR_WHEEL_INIT + i);
        m->saturated[i] = false;
    }
    m->x[X_E_ELEC] = m->x[X_E_RES] = m->x[X_E_FRIC] = 0.0;
    sensors_reset(m, start_time);
    model_update_outputs(m);
    return NULL;
}

typedef struct { double i, V, tau, friction; bool clamped; } WheelDrive;

/* Wheel i's driver clamps voltage to the bus, current to its limit (the share of
 * i_max it gives: 0, failed open, gives none), and cuts any current that would
 * speed a wheel beyond its limit. The applied voltage is what the bridge
 * actually delivers, so energy balances exactly. */
static WheelDrive drive(const Model *m, int i, double V_cmd, double Omega) {
    double km = R(VR_K_M), Rw = R(VR_R), i_max = R(VR_I_MAX) * R(VR_DRIVER + i), V_bus = R(VR_V_BUS);
    WheelDrive d = {0};
    double V = fmin(fmax(V_cmd, -V_bus), V_bus);
    d.clamped = V != V_cmd;
    d.i = (V - km * Omega) / Rw;
    if (fabs(d.i) > i_max) {
        d.i = copysign(i_max, d.i);
        d.clamped = true;
    }
    if (fabs(Omega) >= R(VR_WHEEL_MAX) && d.i * Omega > 0) {
        d.i = 0.0;
        d.clamped = true;
    }
    d.V = d.i * Rw + km * Omega;
    d.friction = R(VR_FRICTION_C) * tanh(Omega / R(VR_FRICTION_W)) + R(VR_FRICTION_V) * Omega;
    d.tau = km * d.i - d.friction;
    return d;
}

/* h = I0 omega + IA Omega (Eq. 1); I0 omega alone in `I0w`, for the kinetic energy. */
static void momentum(const Model *m, const double *w, const double *W, double I0w[3], double h[3]) {
    const double *I0 = &R(VR_I0);
    for (int i = 0; i < 3; i++) {
        I0w[i] = I0[3 * i] * w[0] + I0[3 * i + 1] * w[1] + I0[3 * i + 2] * w[2];
        h[i] = I0w[i] + R(VR_IA + i) * W[i];
    }
}

static void cross(const double a[3], const double b[3], double c[3]) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static void derivatives(Model *m, const double *x, double *dx) {
    const double *beta = &x[X_BETA], *w = &x[X_OMEGA], *W = &x[X_WHEEL];
    double tau[3], I0w[3], h[3], hxw[3], rhs[3];
    dx[X_E_ELEC] = dx[X_E_RES] = dx[X_E_FRIC] = 0.0;
    for (int i = 0; i < 3; i++) {
        WheelDrive d = drive(m, i, R(VR_V + i), W[i]);
        m->saturated[i] = m->saturated[i] || d.clamped;
        tau[i] = d.tau;
        dx[X_E_ELEC] += d.V * d.i;
        dx[X_E_RES] += d.i * d.i * R(VR_R);
        dx[X_E_FRIC] += d.friction * W[i];
    }
    momentum(m, w, W, I0w, h);
    cross(h, w, hxw);
    for (int i = 0; i < 3; i++) rhs[i] = hxw[i] - tau[i] + R(VR_T_EXT + i); /* Eq. 4 */
    for (int i = 0; i < 3; i++) {
        dx[X_OMEGA + i] = m->J_inv[3 * i] * rhs[0] + m->J_inv[3 * i + 1] * rhs[1] + m->J_inv[3 * i + 2] * rhs[2];
        dx[X_WHEEL + i] = tau[i] / R(VR_IA + i) - dx[X_OMEGA + i]; /* Eq. 3 */
    }
    double bxw[3];
    cross(&beta[1], w, bxw);
    dx[X_BETA] = -0.5 * (w[0] * beta[1] + w[1] * beta[2] + w[2] * beta[3]); /* Eq. 9a */
    for (int i = 0; i < 3; i++) dx[X_BETA + 1 + i] = 0.5 * (beta[0] * w[i] + bxw[i]); /* Eq. 9b */
}

void model_rk4_step(Model *m, double h) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], y[N_STATES];
    derivatives(m, m->x, k1);
    for (int j = 0; j < N_STATES; j++) y[j] = m->x[j] + 0.5 * h * k1[j];
    derivatives(m, y, k2);
    for (int j = 0; j < N_STATES; j++) y[j] = m->x[j] + 0.5 * h * k2[j];
    derivatives(m, y, k3);
    for (int j = 0; j < N_STATES; j++) y[j] = m->x[j] + h * k3[j];
    derivatives(m, y, k4);
    for (int j = 0; j < N_STATES; j++) m->x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    double *b = &m->x[X_BETA];
    double norm = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3]); /* Eq. 10 */
    for (int k = 0; k < 4; k++) b[k] /= norm;
}

/* C(beta), Eq. 6: inertial to body. */
static void direction_cosines(const double *b, double C[9]) {
    double s = b[0] * b[0] - (b[1] * b[1] + b[2] * b[2] + b[3] * b[3]);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[3 * i + j] = 2.0 * b[1 + i] * b[1 + j] + (i == j ? s : 0.0);
    C[1] += 2.0 * b[0] * b[3];
    C[2] -= 2.0 * b[0] * b[2];
    C[3] -= 2.0 * b[0] * b[3];
    C[5] += 2.0 * b[0] * b[1];
    C[6] += 2.0 * b[0] * b[2];
    C[7] -= 2.0 * b[0] * b[1];
}

void model_update_outputs(Model *m) {
    const double *w = &m->x[X_OMEGA], *W = &m->x[X_WHEEL];
    double C[9], I0w[3], kinetic = 0.0;
    momentum(m, w, W, I0w, &R(VR_H_BODY));
    for (int k = 0; k < 4; k++) R(VR_BETA0 + k) = m->x[X_BETA + k];
    for (int i = 0; i < 3; i++) {
        WheelDrive d = drive(m, i, R(VR_V + i), W[i]);
        R(VR_OMEGA + i) = w[i];
        R(VR_WHEEL + i) = W[i];
        R(VR_TAU + i) = d.tau;
        R(VR_I_MOTOR + i) = d.i;
        R(VR_V_APPLIED + i) = d.V;
        /* body with locked wheels plus each wheel's absolute spin */
        kinetic += 0.5 * w[i] * (I0w[i] - R(VR_IA + i) * w[i]) + 0.5 * R(VR_IA + i) * (w[i] + W[i]) * (w[i] + W[i]);
    }
    direction_cosines(&m->x[X_BETA], C);
    for (int i = 0; i < 3; i++)
        R(VR_H_INERTIAL + i) = C[i] * R(VR_H_BODY) + C[3 + i] * R(VR_H_BODY + 1) + C[6 + i] * R(VR_H_BODY + 2);
    R(VR_E_ELECTRICAL) = m->x[X_E_ELEC];
    R(VR_E_RESISTIVE) = m->x[X_E_RES];
    R(VR_E_FRICTION) = m->x[X_E_FRIC];
    R(VR_E_KINETIC) = kinetic;
}

const char *model_do_step(Model *m, double t, double H, char *why, int why_size) {
    if (!(H > 0) || !isfinite(H))
        FAIL("communicationStepSize", "must be positive and finite, got %g", H);
    double steps = ceil(H / R(VR_H_STEP) - 1e-9);
    if (steps > (double)MAX_SUBSTEPS)
        FAIL("communicationStepSize", "%g s would take %.3g sub-steps of h_step = %g s, more than the %ld allowed",
             H, steps, R(VR_H_STEP), MAX_SUBSTEPS);
    long n = steps < 1 ? 1 : (long)steps;
    double h = H / (double)n;
    for (int i = 0; i < 3; i++) m->saturated[i] = false;
    for (long k = 0; k < n; k++) model_rk4_step(m, h);
    for (int j = 0; j < N_STATES; j++)
        if (!isfinite(m->x[j])) {  /* the states are the outputs beta0 ... Omega[3], then the energies */
            model_variable_name(j < X_E_ELEC ? VR_BETA0 + j : VR_E_ELECTRICAL + (j - X_E_ELEC), m->bad_name,
                                sizeof(m->bad_name));
            FAIL(m->bad_name, "is no longer finite after the step from t = %g s (an input or parameter out of any "
                 "physical range?)", t);
        }
    model_update_outputs(m);
    return sensors_sample(m, t + H, H, why, why_size);
}
