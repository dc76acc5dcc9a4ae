/* engine_model.h - mean-value diesel engine with VGT and EGR (Wahlstrom & Eriksson 2011),
 * extended with start of injection, engine-out emissions, NOx analyser dynamics, seeded
 * measurement noise and the base ECU's air-path set-point loops.
 *
 * The model knows nothing about FMI; fmu2_cosim.c wraps it. Parameter, input and output
 * indices come from engine_config.h, which the build generates from the Python tables
 * (dyncal_gen/engine/params.py, dyncal_gen/signals.py) so the names exist in one place.
 */
#ifndef DYNCAL_ENGINE_MODEL_H
#define DYNCAL_ENGINE_MODEL_H

#include <stdint.h>
#include "engine_config.h"

/* States, in the order of the reference model. */
enum {
    X_P_IM, X_P_EM, X_XO_IM, X_XO_EM, X_W_T, X_U_EGR1, X_U_EGR2, X_U_VGT, NX
};

/* Delay lines hold one value per RK4 substep. */
#define ACTUATOR_LINE_MAX 512
#define ANALYSER_LINE_MAX 8192

typedef struct {
    double buf[ANALYSER_LINE_MAX];
    int len;   /* delay in samples; the line holds len+1 values */
    int head;  /* index of the newest value */
} delay_line_t;

typedef struct {
    double p[EP_COUNT];        /* parameters (SI units as in params.py) */
    double u[N_INPUTS];        /* inputs as last set by the importer */
    double y[N_OUTPUTS];       /* outputs at the current time */
    double x[NX];              /* continuous states */
    double time;

    /* derived constants, computed once in engine_initialize() */
    double h;                  /* substep of the current communication step */
    double rc_1mga;            /* r_c^(1-gamma_a) */
    double rc_ga1;             /* r_c^(gamma_a-1) */
    double exp_a;              /* 1 - 1/gamma_a */
    double exp_e;              /* 1 - 1/gamma_e */
    double cyl_eff;            /* 1 - r_c^(1-gamma_cyl) */
    double egr_peak_u;         /* position where the EGR area polynomial peaks */

    /* transport delays of the actuators and of the NOx analyser */
    delay_line_t egr_line, vgt_line, nox_line;
    double nox_lagged;         /* state of the analyser's first-order lag */

    /* air-path loops (base ECU) */
    double i_vgt, i_egr;       /* integrator states */
    double egr_cmd, vgt_cmd;   /* commands sent to the actuators */
    double loop_clock;         /* time since the last loop execution */

    /* exhaust temperature fixed point, carried between evaluations */
    double x_r, T_1;

    /* measurement noise, drawn once per communication step */
    uint64_t rng;
    double noise[N_OUTPUTS];
} engine_t;

/* Set parameters to the engine's defaults (from engine_config.h). */
void engine_set_defaults(engine_t *m);
/* Initialise states from the current inputs; returns 0, or -1 if a delay does not fit its line. */
int engine_initialize(engine_t *m);
/* Advance by dt seconds with the inputs held; returns 0, or -1 on a non-finite state. */
int engine_step(engine_t *m, double dt);
/* Recompute outputs from the states and current inputs (no state change). */
void engine_update_outputs(engine_t *m);

#endif /* DYNCAL_ENGINE_MODEL_H */
