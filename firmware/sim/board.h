/* The robot around the MCU: reads the motor drive from Timer1 and the direction pins, integrates
 * the plant, drives the encoder pins, measures the control tick on the scope pin PC0 and logs the
 * plant's ground truth. Pin map: docs/architecture.md. */
#ifndef UK_SIM_BOARD_H
#define UK_SIM_BOARD_H

#include <simavr/sim_avr.h>
#include <simavr/sim_time.h>
#include <stdint.h>
#include <stdio.h>

#include "plant.h"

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
