/* The MuJoCo plant: a world's MJCF (host/uktool/world/mjcf.py) stepped with the motor duties, read
 * as wheel angles, encoder counts, pose and wheel slip, as host/uktool/world/physics.py does.
 * The state is kept at two physics steps, the last one and the one before, and read at any
 * instant between them by linear interpolation. The robot settles on the floor when the model is
 * loaded, and is held (not stepped) while its motors are off and it is at rest: MuJoCo's contacts
 * creep at rest, which would make every run depend on how long it waited (on the host's timing).
 * No simavr in here: board.c keeps the time.
 * Built without MuJoCo (its Python package missing), uk_mujoco_open fails with how to install it.
 */
#ifndef UK_SIM_PLANT_MUJOCO_H
#define UK_SIM_PLANT_MUJOCO_H

#include <stdint.h>

/* The true state at one instant (index 0 = left wheel, 1 = right). */
typedef struct uk_world_state {
    double angle_rad[2]; /* hinge angles, forward positive */
    double rate_radps[2];
    double x_m, y_m;    /* the chassis body's origin (the axle midpoint) in the world */
    double heading_rad; /* of the chassis' x axis, counter-clockwise, continuous across turns */
    double slip_mps[2]; /* wheel centre speed along the heading minus tyre radius x hinge rate */
} uk_world_state;

typedef struct uk_mujoco uk_mujoco;

/* Load the MJCF at path and check the names and numerics the plant needs; NULL after a one-line
 * message on stderr (file, field, value). */
uk_mujoco *uk_mujoco_open(const char *path);

/* Free the model. */
void uk_mujoco_close(uk_mujoco *mj);

/* The physics step of the model, in nanoseconds (its option timestep). */
uint64_t uk_mujoco_step_ns(const uk_mujoco *mj);

/* One physics step with the signed duties (-1..1) held over it: ctrl = sgn(u) max(|u| - d, 0)
 * with each wheel's dead band d (none when both are 0 and the robot is at rest: it stays). The
 * last step becomes the one before. */
void uk_mujoco_step(uk_mujoco *mj, const double duty[2]);

/* The state at frac (0..1) of the way from the step before to the last step. */
void uk_mujoco_state_at(const uk_mujoco *mj, double frac, uk_world_state *out);

/* A wheel's encoder count for a state: polarity x floor(angle x counts_per_rev / 2 pi). */
int64_t uk_mujoco_counts(const uk_mujoco *mj, const uk_world_state *s, int wheel);

/* Counters: physics steps taken, steps held at rest, steps to settle at load, MuJoCo's resets of
 * the model on bad accelerations (0 in a sound world), and the CPU time the steps took. */
typedef struct uk_mujoco_counters {
    uint64_t steps, held_steps, settle_steps, resets;
    double cpu_s;
} uk_mujoco_counters;
uk_mujoco_counters uk_mujoco_get_counters(const uk_mujoco *mj);

#endif
