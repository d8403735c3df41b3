#define _POSIX_C_SOURCE 199309L
/* The bare cost of the plant's RK4 sub-steps, with no FMI or Python around them. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "model.h"

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 100000;
    Model m;
    char why[128];
    model_set_defaults(&m);
    m.real[VR_OMEGA_INIT] = 0.01;
    m.real[VR_V] = 1.0;
    if (model_initialize(&m, 0.0, why, sizeof(why))) return 1;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < steps; k++) model_rk4_step(&m, 1e-3);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double us = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / 1e3 / steps;
    printf("%.6f %.17g\n", us, m.x[X_OMEGA]);
    return 0;
}
