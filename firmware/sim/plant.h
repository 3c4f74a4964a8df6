/* Plant model of the differential-drive robot: two DC motors (first-order lag with dead band,
 * Coulomb friction and gain mismatch), quadrature encoders and the robot's planar pose.
 * The same equations are implemented in host/uktool/sim/plant.py; the two are tested
 * against each other through plant_driver. */
#ifndef UK_SIM_PLANT_H
#define UK_SIM_PLANT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Fixed integration step of the plant: 100 us (exact discretisation of the lag within a step). */
#define UK_PLANT_STEP_S 100e-6

enum { UK_LEFT = 0, UK_RIGHT = 1 };

/* Wiring faults between the MCU and the plant (bits of uk_plant_params.wiring), in the order of
 * host/uktool/sim/wiring.py WIRING_FAULTS; the option --wiring takes their names, comma
 * separated. Per-wheel faults name the physical wheel; the swaps are cables crossed between the
 * sides; a missing encoder channel is an input pin held low. board.c applies them. */
enum {
    UK_WIRING_MOTORS_SWAPPED = 1u << 0,
    UK_WIRING_ENCODERS_SWAPPED = 1u << 1,
    UK_WIRING_LEFT_MOTOR_INVERTED = 1u << 2,
    UK_WIRING_RIGHT_MOTOR_INVERTED = 1u << 3,
    UK_WIRING_LEFT_ENCODER_INVERTED = 1u << 4,
    UK_WIRING_RIGHT_ENCODER_INVERTED = 1u << 5,
    UK_WIRING_LEFT_ENCODER_NO_A = 1u << 6,
    UK_WIRING_LEFT_ENCODER_NO_B = 1u << 7,
    UK_WIRING_RIGHT_ENCODER_NO_A = 1u << 8,
    UK_WIRING_RIGHT_ENCODER_NO_B = 1u << 9,
    UK_WIRING_NO_MOTOR_POWER = 1u << 10,
};

/* Physical and emulator parameters; every field carries its unit. */
typedef struct uk_plant_params {
    double wheel_radius_m;
    double track_width_m;
    int32_t counts_per_rev;     /* quadrature edges (x4) per wheel revolution */
    double gain_radps_per_duty; /* steady-state wheel rate per unit duty above the dead band */
    double time_constant_s;     /* first-order lag of the motor */
    double deadband_duty;       /* |duty| at or below this produces no drive */
    double friction_radps;      /* Coulomb friction as the steady-state rate it removes */
    double gain_mismatch[2];    /* per wheel: gain multiplied by (1 + mismatch) */
    double block_at_s[2];       /* per wheel: blocked from this time on; < 0 = never */
    uint32_t wiring;            /* UK_WIRING_* faults (0: wired right) */
} uk_plant_params;

/* State of one wheel. */
typedef struct uk_wheel_state {
    double rate_radps;
    double angle_rad;
} uk_wheel_state;

/* State of the whole plant. */
typedef struct uk_plant_state {
    double t_s;
    uk_wheel_state wheel[2];
    double x_m, y_m, heading_rad;
} uk_plant_state;

/* Fill params with the defaults documented in docs/emulators.md. */
void uk_plant_default_params(uk_plant_params *p);

/* Set one parameter by its option name ("wheel-radius", ..., "wiring" with a comma list of fault
 * names); returns 0, or -1 if unknown/bad. */
int uk_plant_set_param(uk_plant_params *p, const char *name, const char *value);

/* Reset the state to rest at the origin, heading 0. */
void uk_plant_reset(uk_plant_state *s);

/* Advance the plant by one UK_PLANT_STEP_S with the signed duties (-1..1) held constant. */
void uk_plant_step(const uk_plant_params *p, uk_plant_state *s, const double duty[2]);

/* Encoder count of a wheel: floor(angle * counts_per_rev / 2 pi). */
int64_t uk_plant_counts(const uk_plant_params *p, const uk_plant_state *s, int wheel);

#ifdef __cplusplus
}
#endif

#endif
