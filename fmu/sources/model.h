/* Spacecraft with three reaction wheels on the body axes, driven by voltage.
 * Notation of Dwyer, "Exact Nonlinear Control of Spacecraft Slewing
 * Maneuvers with Internal Momentum Transfer" (Eqs. 1-4, 9).
 * Model code only: no FMI types here, so an FMI 3.0 glue can reuse it. */
#ifndef SPACECRAFT_MODEL_H
#define SPACECRAFT_MODEL_H

#include <stdbool.h>
#include <stdint.h>

#define SC_PI 3.14159265358979323846

/* Value references; modelDescription.xml uses the same numbers. */
typedef enum {
    VR_V = 1,              /* V[1..3]            input, V          */
    VR_T_EXT = 4,          /* T_ext[1..3]        input, N m        */
    VR_DRIVER = 7,         /* driver[1..3]       input: the share of i_max wheel i's driver gives (0: failed open) */
    VR_BETA0_INIT = 10,
    VR_BETA_INIT = 11,     /* beta_init[1..3]                      */
    VR_OMEGA_INIT = 14,    /* omega_init[1..3]   rad/s             */
    VR_WHEEL_INIT = 17,    /* Omega_init[1..3]   rad/s             */
    VR_I0 = 20,            /* I0[1,1]..I0[3,3]   row major, kg m2  */
    VR_IA = 29,            /* IA[1..3]           kg m2             */
    VR_K_M = 32,           /* motor constant     N m/A = V s/rad   */
    VR_R = 33,             /* winding resistance ohm               */
    VR_I_MAX = 34,         /* current limit      A                 */
    VR_V_BUS = 35,         /* supply voltage     V                 */
    VR_FRICTION_C = 36,    /* Coulomb friction   N m               */
    VR_FRICTION_V = 37,    /* viscous friction   N m s/rad         */
    VR_FRICTION_W = 38,    /* Coulomb smoothing speed rad/s        */
    VR_WHEEL_MAX = 39,     /* wheel speed limit  rad/s             */
    VR_GYRO_ND = 40,       /* gyro noise density rad/s/sqrt(Hz)    */
    VR_GYRO_BIAS = 41,     /* gyro_bias[1..3]    rad/s             */
    VR_GYRO_RW = 44,       /* bias random walk   rad/s/sqrt(s)     */
    VR_GYRO_Q = 45,        /* gyro quantum       rad/s             */
    VR_TACH_Q = 46,        /* tach resolution    rad/s             */
    VR_ST_NOISE = 47,      /* star tracker noise arcsec (1 sigma)  */
    VR_ST_RATE = 48,       /* star tracker rate  Hz                */
    VR_H_STEP = 49,        /* internal RK4 step  s                 */
    VR_ST_LATENCY = 50,    /* star tracker: exposure to delivery, s */
    VR_ST_JITTER = 51,     /* its spread, s (uniform +-)           */
    VR_BETA0 = 100,
    VR_BETA = 101,
    VR_OMEGA = 104,
    VR_WHEEL = 107,
    VR_TAU = 110,
    VR_I_MOTOR = 113,
    VR_H_BODY = 116,
    VR_H_INERTIAL = 119,
    VR_V_APPLIED = 122,
    VR_GYRO = 125,
    VR_TACH = 128,
    VR_ST_BETA0 = 131,
    VR_ST_BETA = 132,
    VR_E_ELECTRICAL = 135, /* energy integrals, J                  */
    VR_E_RESISTIVE = 136,
    VR_E_FRICTION = 137,
    VR_E_KINETIC = 138,
    VR_GYRO_BIAS_NOW = 139, /* gyro_bias_now[1..3] rad/s: truth     */
    VR_ST_TIME = 142,      /* st_time: the delivered fix's exposure, s */
    VR_REAL_END = 143,
    VR_SEED = 200,         /* Integer parameter                    */
    VR_SATURATED = 300,    /* Boolean saturated[1..3]              */
    VR_ST_VALID = 303      /* Boolean: a star-tracker sample was taken this step */
} ValueReference;

/* A star-tracker fix taken and not yet delivered: its exposure time, when it is due out, its quaternion. */
typedef struct { double exposure, due, q[4]; } PendingFix;
#define ST_IN_FLIGHT 64  /* fixes a star tracker holds between exposure and delivery */

/* Integrated state: quaternion, body rate, wheel speeds, energy integrals. */
enum { X_BETA = 0, X_OMEGA = 4, X_WHEEL = 7, X_E_ELEC = 10, X_E_RES = 11, X_E_FRIC = 12, N_STATES = 13 };

typedef struct {
    double real[VR_REAL_END];   /* every Real variable, indexed by value reference */
    double x[N_STATES];
    double J_inv[9];            /* (I0 - IA)^-1, Eq. 4 */
    bool saturated[3];
    bool st_valid;
    int seed;
    uint64_t rng;
    double gyro_bias[3];        /* current bias, drifting by random walk */
    long st_samples;            /* star-tracker samples taken so far */
    PendingFix st_pending[ST_IN_FLIGHT];  /* exposed, not yet delivered: a ring, oldest at st_first */
    int st_first, st_count;
    char bad_name[32];          /* the variable a failed step names */
} Model;

/* Bounds of the internal solver: the RK4 sub-step, and how many sub-steps one communication step may take. */
#define H_STEP_MIN 1e-6
#define H_STEP_MAX 1.0
#define MAX_SUBSTEPS 100000L

/* The name of a variable by value reference: "omega[2]", "I0[1,3]", "k_m"; NULL if there is none. */
const char *model_variable_name(unsigned vr, char *out, int n);

void model_set_defaults(Model *m);
/* Checks parameters and sets up the state; returns the name of the first bad
 * variable with a reason in `why`, or NULL when all is well. */
const char *model_initialize(Model *m, double start_time, char *why, int why_size);
/* Advances by `h` with one RK4 step (the driver's clamps are re-evaluated at each stage). */
void model_rk4_step(Model *m, double h);
/* Advances from t to t + H in equal RK4 sub-steps no longer than h_step, then updates the outputs and
 * samples the sensors: the fixed-step solver any FMI glue shares. Returns NULL, or the name of what
 * went wrong (a bad step, a state that is no longer finite) with the reason in `why`. */
const char *model_do_step(Model *m, double t, double H, char *why, int why_size);
/* Updates the truth outputs from the state. */
void model_update_outputs(Model *m);
/* Samples gyro and tachometers at time t after a step of length dt; exposes the star tracker at its own
 * rate and delivers the oldest fix due by t (st_latency after its exposure). Returns NULL, or the name of
 * what went wrong with the reason in `why`. */
const char *sensors_sample(Model *m, double t, double dt, char *why, int why_size);
void sensors_reset(Model *m, double start_time);

#endif
