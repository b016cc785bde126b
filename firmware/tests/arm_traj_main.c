/*
 * arm_traj_main.c - a minimal Cortex-M7 program around the trajectory evaluator, linked by
 * `make -C firmware arm` only to measure what the evaluator, its tables and the libm
 * functions it pulls in (sinhf, coshf) cost in flash and RAM (arm-none-eabi-size).
 * With -DEMTRAJ_ARM_BASELINE it is the same program without the evaluator.
 */
#include "emtraj_trajectory.h"

volatile emtraj_real emtraj_arm_t;
volatile emtraj_real emtraj_arm_out;

int main(void)
{
    for (;;) {
#ifndef EMTRAJ_ARM_BASELINE
        emtraj_ref_t r;
        emtraj_real volt;
        (void)emtraj_traj_eval_ff(&emtraj_trajectory, emtraj_arm_t, &r, &volt);
        emtraj_arm_out = r.pos + r.vel + r.acc + r.jerk + volt;
#else
        emtraj_arm_out = emtraj_arm_t;
#endif
    }
}
