/* Gyro, tachometers and star tracker, deterministic for a given seed.
 * A parameter of zero makes that error ideal. */
#include "model.h"

#include <math.h>

#define R(vr) (m->real[(vr)])
#define ARCSEC (SC_PI / (180.0 * 3600.0))

static uint64_t splitmix64(uint64_t *s) {
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double uniform_open(uint64_t *s) { return ((double)(splitmix64(s) >> 11) + 0.5) / 9007199254740992.0; }

/* Box-Muller; one draw per call keeps the stream order simple. */
static double gaussian(uint64_t *s) {
    double u1 = uniform_open(s), u2 = uniform_open(s);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * SC_PI * u2);
}

static double quantize(double value, double quantum) { return quantum > 0 ? quantum * nearbyint(value / quantum) : value; }

void sensors_reset(Model *m, double start_time) {
    m->rng = (uint64_t)(uint32_t)m->seed * 0x2545F4914F6CDD1Dull + 1u;
    for (int i = 0; i < 3; i++) m->gyro_bias[i] = R(VR_GYRO_BIAS + i);
    m->st_samples = 0;
    m->st_valid = false;
    sensors_sample(m, start_time, 0.0);
}

static void star_tracker(Model *m) {
    const double *q = &m->x[X_BETA];
    double e[3], sigma = R(VR_ST_NOISE) * ARCSEC;
    for (int i = 0; i < 3; i++) e[i] = sigma > 0 ? 0.5 * sigma * gaussian(&m->rng) : 0.0;
    /* measured = q composed with a small body-axis error rotation (1, e) */
    double n = sqrt(1.0 + e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    double d0 = 1.0 / n, d1 = e[0] / n, d2 = e[1] / n, d3 = e[2] / n;
    double out[4] = {
        d0 * q[0] - d1 * q[1] - d2 * q[2] - d3 * q[3],
        d0 * q[1] + d1 * q[0] + d2 * q[3] - d3 * q[2],
        d0 * q[2] - d1 * q[3] + d2 * q[0] + d3 * q[1],
        d0 * q[3] + d1 * q[2] - d2 * q[1] + d3 * q[0],
    };
    for (int k = 0; k < 4; k++) R(VR_ST_BETA0 + k) = out[k];
}

void sensors_sample(Model *m, double t, double dt) {
    double nd = R(VR_GYRO_ND), rw = R(VR_GYRO_RW);
    for (int i = 0; i < 3; i++) {
        if (rw > 0 && dt > 0) m->gyro_bias[i] += rw * sqrt(dt) * gaussian(&m->rng);
        R(VR_GYRO_BIAS_NOW + i) = m->gyro_bias[i];
        double noise = (nd > 0 && dt > 0) ? nd / sqrt(dt) * gaussian(&m->rng) : 0.0;
        R(VR_GYRO + i) = quantize(m->x[X_OMEGA + i] + m->gyro_bias[i] + noise, R(VR_GYRO_Q));
        R(VR_TACH + i) = quantize(m->x[X_WHEEL + i], R(VR_TACH_Q));
    }
    /* sample k is due at k / st_rate; a rate of zero samples every step */
    double rate = R(VR_ST_RATE);
    m->st_valid = rate <= 0 || t * rate >= (double)m->st_samples - 1e-9;
    if (m->st_valid) {
        star_tracker(m);
        m->st_samples = rate > 0 ? (long)floor(t * rate + 1e-9) + 1 : m->st_samples + 1;
    }
}
