/* Gyro, tachometers and star tracker, deterministic for a given seed.
 * A parameter of zero makes that error ideal. */
#include "model.h"

#include <math.h>
#include <stdio.h>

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
    m->st_first = m->st_count = 0;
    m->st_valid = false;
    for (int k = 0; k < 4; k++) R(VR_ST_BETA0 + k) = 0.0;  /* no fix delivered yet */
    R(VR_ST_TIME) = 0.0;
    sensors_sample(m, start_time, 0.0, NULL, 0);  /* nothing in flight yet: cannot fail */
}

/* The fix an exposure at this state gives: q composed with a small body-axis error rotation (1, e). */
static void star_tracker(Model *m, double out[4]) {
    const double *q = &m->x[X_BETA];
    double e[3], sigma = R(VR_ST_NOISE) * ARCSEC;
    for (int i = 0; i < 3; i++) e[i] = sigma > 0 ? 0.5 * sigma * gaussian(&m->rng) : 0.0;
    double n = sqrt(1.0 + e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    double d0 = 1.0 / n, d1 = e[0] / n, d2 = e[1] / n, d3 = e[2] / n;
    out[0] = d0 * q[0] - d1 * q[1] - d2 * q[2] - d3 * q[3];
    out[1] = d0 * q[1] + d1 * q[0] + d2 * q[3] - d3 * q[2];
    out[2] = d0 * q[2] - d1 * q[3] + d2 * q[0] + d3 * q[1];
    out[3] = d0 * q[3] + d1 * q[2] - d2 * q[1] + d3 * q[0];
}

/* An exposure at t: its fix is due st_latency later (+- st_latency_jitter, uniform), and never before the
 * fix exposed before it (the head sends its fixes in order). */
static const char *expose(Model *m, double t, char *why, int why_size) {
    if (m->st_count == ST_IN_FLIGHT) {
        snprintf(why, (size_t)why_size, "of %g s holds more than %d fixes in flight at this step size",
                 R(VR_ST_LATENCY), ST_IN_FLIGHT);
        return "st_latency";
    }
    PendingFix *f = &m->st_pending[(m->st_first + m->st_count) % ST_IN_FLIGHT];
    star_tracker(m, f->q);
    double jitter = R(VR_ST_JITTER);
    f->exposure = t;
    f->due = t + R(VR_ST_LATENCY) + (jitter > 0 ? jitter * (2.0 * uniform_open(&m->rng) - 1.0) : 0.0);
    if (m->st_count > 0) {
        const PendingFix *before = &m->st_pending[(m->st_first + m->st_count - 1) % ST_IN_FLIGHT];
        f->due = fmax(f->due, before->due);
    }
    m->st_count++;
    return NULL;
}

const char *sensors_sample(Model *m, double t, double dt, char *why, int why_size) {
    double nd = R(VR_GYRO_ND), rw = R(VR_GYRO_RW);
    for (int i = 0; i < 3; i++) {
        if (rw > 0 && dt > 0) m->gyro_bias[i] += rw * sqrt(dt) * gaussian(&m->rng);
        R(VR_GYRO_BIAS_NOW + i) = m->gyro_bias[i];
        double noise = (nd > 0 && dt > 0) ? nd / sqrt(dt) * gaussian(&m->rng) : 0.0;
        R(VR_GYRO + i) = quantize(m->x[X_OMEGA + i] + m->gyro_bias[i] + noise, R(VR_GYRO_Q));
        R(VR_TACH + i) = quantize(m->x[X_WHEEL + i], R(VR_TACH_Q));
    }
    /* exposure k is due at k / st_rate; a rate of zero exposes every step */
    double rate = R(VR_ST_RATE);
    if (rate <= 0 || t * rate >= (double)m->st_samples - 1e-9) {
        const char *bad = expose(m, t, why, why_size);
        if (bad) return bad;
        m->st_samples = rate > 0 ? (long)floor(t * rate + 1e-9) + 1 : m->st_samples + 1;
    }
    /* one fix out per step, the oldest, once it is due */
    const PendingFix *f = &m->st_pending[m->st_first];
    m->st_valid = m->st_count > 0 && f->due <= t + 1e-9;
    if (m->st_valid) {
        for (int k = 0; k < 4; k++) R(VR_ST_BETA0 + k) = f->q[k];
        R(VR_ST_TIME) = f->exposure;
        m->st_first = (m->st_first + 1) % ST_IN_FLIGHT;
        m->st_count--;
    }
    return NULL;
}
