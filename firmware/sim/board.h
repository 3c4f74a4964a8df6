/* The robot around the MCU: reads the motor drive from Timer1 and the direction pins, integrates
 * the plant (the ideal one of plant.c, or a world's MuJoCo model), drives the encoder pins,
 * measures the control tick on the scope pin PC0, logs the plant's ground truth and, per run
 * (status LED on PB5), the true pose at every control tick. Pin map: docs/architecture.md. */
#ifndef UK_SIM_BOARD_H
#define UK_SIM_BOARD_H

#include <simavr/sim_avr.h>
#include <simavr/sim_time.h>
#include <stdint.h>
#include <stdio.h>

#include "plant.h"
#include "plant_mujoco.h"

/* Control-tick figures from the scope pin. */
typedef struct uk_tick_stats {
    uint64_t count;
    uint64_t total_high_cycles;
    uint64_t max_cycles;
    uint64_t min_cycles;
    uint64_t first_rise_cycle;
    uint64_t last_rise_cycle;
    uint64_t last_high_cycles;
    /* The same highs without the cycles spent in interrupt handlers (the tick's own work). */
    uint64_t total_own_cycles;
    uint64_t max_own_cycles;
} uk_tick_stats;

/* Signed duty (-1..1) of one motor decoded from the registers and pins (0 = left, 1 = right). */
double uk_board_motor_duty(const avr_t *avr, int wheel);

/* Signed duty (-1..1) of a Timer1 channel before the direction pins (0 = OC1A, 1 = OC1B). */
double uk_board_pwm_duty(const avr_t *avr, int channel);

/* Attach to the MCU: plant parameters, optional truth log (NULL = none) every truth_period_steps,
 * require_stby: a TB6612FNG driver, whose outputs are off unless STBY (PD6) is driven high. */
void uk_board_init(avr_t *avr, const uk_plant_params *params, FILE *truth,
                   uint32_t truth_period_steps, int require_stby);

/* Log every control tick to f (NULL = none): one line "rise_cycle span_cycles own_cycles". */
void uk_board_set_tick_log(FILE *f);

/* Drive the MuJoCo plant instead of the ideal one (NULL = the ideal one; before uk_board_arm):
 * one physics step per model timestep with the duty sampled at its start, the encoder edges
 * from the wheel angles interpolated between steps. */
void uk_board_set_mujoco(uk_mujoco *mj);

/* Write the truth CSV of host/uktool/world/truth.py to f (NULL = none; header now): a run starts
 * when the status LED rises (row tick 0, its pose the run's origin), each rise of PC0 while the
 * LED is high is the next tick, with the pose then (the plant's at its last 100 us step) in the
 * origin's frame. */
void uk_board_set_world_truth(FILE *f);

/* Arm the plant timer and drive the encoder pins (at start and after every MCU reset). */
void uk_board_arm(avr_t *avr);

/* Write one ground-truth row now (used at exit). */
void uk_board_log_truth(const avr_t *avr);

/* Plant state and tick figures so far. */
const uk_plant_state *uk_board_plant(void);
uk_tick_stats uk_board_tick_stats(void);
/* Cycles an interrupt handler took (counted against the tick when the scope pin is high). */
void uk_board_isr_cycles(uint64_t cycles);

#endif
