/* The robot around the MCU: see board.h. */
#include "board.h"

#include <simavr/avr_extint.h>
#include <simavr/avr_ioport.h>
#include <simavr/sim_cycle_timers.h>
#include <math.h>
#include <string.h>

/* ATmega328P data-space addresses. */
enum {
    REG_PORTB = 0x25,
    REG_DDRB = 0x24,
    REG_PORTD = 0x2B,
    REG_DDRD = 0x2A,
    REG_TCCR1A = 0x80,
    REG_TCCR1B = 0x81,
    REG_ICR1L = 0x86,
    REG_OCR1AL = 0x88,
};

#define UK_LED_BIT 5             /* status LED D13 = PB5: high from RUN until the motors go off */
#define UK_CONTROL_PERIOD_S 0.01 /* the firmware's control tick, for the truth rows' t_s */
#define UK_PLANT_STEP_NS 100000u /* UK_PLANT_STEP_S */

static const uk_plant_params *g_params;
static uk_plant_state g_plant;
static double g_duty[2];
static int64_t g_pin_count[2];
static avr_cycle_count_t g_edge_spacing_cycles = 1;
static avr_irq_t *g_encoder_irq[4];
static FILE *g_truth;
static uint32_t g_truth_period_steps, g_steps_since_truth;
static uk_tick_stats g_tick;
static avr_cycle_count_t g_rise_cycle;
static uint64_t g_isr_cycles_in_tick;
static int g_scope_high;
static int g_require_stby;
static FILE *g_tick_log;
/* The MuJoCo plant: the plant timer's clock, the end of the last physics step (ahead of the
 * clock; the step before ends behind it) and the state at the clock. */
static uk_mujoco *g_mj;
static uint64_t g_mj_step_ns, g_mj_end_ns, g_plant_ns;
static uk_world_state g_world;
/* The truth rows of runs: the run number, its tick, its origin pose, the LED level. */
static FILE *g_world_truth;
static int g_run, g_led_high;
static uint64_t g_run_tick;
static uk_world_state g_origin;

/* 16-bit register at a data address (low byte first). */
static uint16_t reg16(const avr_t *avr, uint16_t addr)
{
    return (uint16_t)(avr->data[addr] | (avr->data[addr + 1] << 8));
}

/* Output level of a pin: its PORT bit when configured as output, else low. */
static int out_level(const avr_t *avr, uint16_t port, uint16_t ddr, int bit)
{
    return (avr->data[ddr] >> bit) & (avr->data[port] >> bit) & 1;
}

/* Timer1 TOP for a waveform mode, with whether it is a fast (single-slope) mode; 0 = not PWM. */
static uint16_t timer1_top(const avr_t *avr, int wgm, int *fast)
{
    static const uint16_t fixed[16] = {0, 0xFF, 0x1FF, 0x3FF, 0, 0xFF, 0x1FF, 0x3FF};
    *fast = (wgm >= 5 && wgm <= 7) || wgm == 14 || wgm == 15;
    if (wgm == 8 || wgm == 10 || wgm == 14) return reg16(avr, REG_ICR1L);
    if (wgm == 9 || wgm == 11 || wgm == 15) return reg16(avr, REG_OCR1AL);
    return fixed[wgm];
}

/* Duty of OC1A/OC1B from WGM and COM bits, OCR1x, TOP, and the PORT bit when disconnected. */
double uk_board_pwm_duty(const avr_t *avr, int channel)
{
    uint8_t a = avr->data[REG_TCCR1A], b = avr->data[REG_TCCR1B];
    int bit = channel == 0 ? 1 : 2;
    if (!((avr->data[REG_DDRB] >> bit) & 1)) return 0.0;
    int com = channel == 0 ? (a >> 6) & 3 : (a >> 4) & 3;
    int wgm = (a & 3) | ((b >> 1) & 0x0C);
    int fast = 0;
    uint16_t top = timer1_top(avr, wgm, &fast);
    int toggle_mode = channel == 0 && com == 1 && (wgm == 9 || wgm == 11 || wgm == 15);
    if (com == 0 || (com == 1 && !toggle_mode) || top == 0)
        return (avr->data[REG_PORTB] >> bit) & 1;
    if ((b & 7) == 0)
        return 0.0; /* timer stopped with the pin connected: level undefined, treat as off */
    if (toggle_mode) return 0.5;
    uint16_t ocr = reg16(avr, (uint16_t)(REG_OCR1AL + 2 * channel));
    double high;
    if (fast)
        high = ocr >= top ? 1.0 : (ocr + 1.0) / (top + 1.0);
    else
        high = ocr >= top ? 1.0 : (double)ocr / top;
    return com == 3 ? 1.0 - high : high;
}

/* Signed motor duty: PWM duty with the sign from IN1/IN2 (IN1 high = forward). */
double uk_board_motor_duty(const avr_t *avr, int wheel)
{
    int in1, in2;
    if (g_require_stby && !out_level(avr, REG_PORTD, REG_DDRD, 6)) return 0.0;
    if (wheel == UK_LEFT) {
        in1 = out_level(avr, REG_PORTB, REG_DDRB, 0);
        in2 = out_level(avr, REG_PORTD, REG_DDRD, 7);
    } else {
        in1 = out_level(avr, REG_PORTB, REG_DDRB, 3);
        in2 = out_level(avr, REG_PORTB, REG_DDRB, 4);
    }
    double duty = uk_board_pwm_duty(avr, wheel);
    if (in1 && !in2) return duty;
    if (!in1 && in2) return -duty;
    return 0.0;
}

/* The plant's encoder count of a wheel now. */
static int64_t plant_counts(int wheel)
{
    if (g_mj) return uk_mujoco_counts(g_mj, &g_world, wheel);
    return uk_plant_counts(g_params, &g_plant, wheel);
}

/* The wheel whose encoder reaches encoder input i (--wiring encoders_swapped crosses them). */
static int source_wheel(int input)
{
    return (g_params->wiring & UK_WIRING_ENCODERS_SWAPPED) ? 1 - input : input;
}

/* The count encoder input i shows: its wheel's count, negated when that encoder's A and B wires
 * are swapped (--wiring left/right_encoder_inverted). */
static int64_t input_counts(int input)
{
    int w = source_wheel(input);
    uint32_t inverted =
        w == UK_LEFT ? UK_WIRING_LEFT_ENCODER_INVERTED : UK_WIRING_RIGHT_ENCODER_INVERTED;
    int64_t c = plant_counts(w);
    return (g_params->wiring & inverted) ? -c : c;
}

/* Each wheel's motor duty from the two output duties, through the --wiring faults: no power,
 * the motors swapped between the outputs, a motor's wires reversed. */
static void wheel_duties(const double out[2], double duty[2])
{
    uint32_t wiring = g_params->wiring;
    int swapped = (wiring & UK_WIRING_MOTORS_SWAPPED) != 0;
    for (int w = 0; w < 2; w++) {
        uint32_t inverted =
            w == UK_LEFT ? UK_WIRING_LEFT_MOTOR_INVERTED : UK_WIRING_RIGHT_MOTOR_INVERTED;
        duty[w] = out[swapped ? 1 - w : w];
        if (wiring & inverted) duty[w] = -duty[w];
        if (wiring & UK_WIRING_NO_MOTOR_POWER) duty[w] = 0.0;
    }
}

/* Drive PD2..PD5 from the displayed counts: phase 0..3 = (A,B) 00, 01, 11, 10 (B leads A when
 * the wheel turns forward, the order the firmware's decoder counts up). A channel whose wire is
 * missing (--wiring ..._encoder_no_a/no_b of the wheel wired to the input) stays low. */
static void drive_encoder_pins(avr_t *avr)
{
    uint8_t value = 0;
    for (int i = 0; i < 2; i++) {
        int phase = (int)(g_pin_count[i] & 3);
        int a = phase >= 2, b = phase == 1 || phase == 2;
        int left = source_wheel(i) == UK_LEFT;
        if (g_params->wiring & (left ? UK_WIRING_LEFT_ENCODER_NO_A : UK_WIRING_RIGHT_ENCODER_NO_A))
            a = 0;
        if (g_params->wiring & (left ? UK_WIRING_LEFT_ENCODER_NO_B : UK_WIRING_RIGHT_ENCODER_NO_B))
            b = 0;
        value |= (uint8_t)((a << (2 + i)) | (b << (4 + i)));
    }
    avr_ioport_external_t ext = {.name = 'D', .mask = 0x3C, .value = value};
    avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL('D'), &ext);
    for (int i = 0; i < 4; i++) avr_raise_irq(g_encoder_irq[i], (value >> (2 + i)) & 1);
}

/* Move each wheel's pins one count toward the plant's count; repeat while behind. */
static avr_cycle_count_t edge_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    int behind = 0;
    for (int i = 0; i < 2; i++) {
        int64_t target = input_counts(i);
        if (target != g_pin_count[i]) g_pin_count[i] += target > g_pin_count[i] ? 1 : -1;
        behind |= target != g_pin_count[i];
    }
    drive_encoder_pins(avr);
    return behind ? when + g_edge_spacing_cycles : 0;
}

/* Spread the edges owed after a plant step evenly over the next step (the spacing is updated
 * every step, so a wheel that speeds up never falls more than one step behind). */
static void schedule_edges(avr_t *avr, avr_cycle_count_t step_cycles)
{
    int64_t most = 0;
    for (int i = 0; i < 2; i++) {
        int64_t d = input_counts(i) - g_pin_count[i];
        if (d < 0) d = -d;
        if (d > most) most = d;
    }
    if (most == 0) return;
    g_edge_spacing_cycles = step_cycles / (avr_cycle_count_t)most;
    if (g_edge_spacing_cycles == 0) g_edge_spacing_cycles = 1;
    if (!avr_cycle_timer_status(avr, edge_timer, NULL))
        avr_cycle_timer_register(avr, 1, edge_timer, NULL);
}

/* The true state at the plant's last step (at most one 100 us plant step ago, the state the
 * encoder pins are catching up with): MuJoCo's, or the ideal plant's with no slip. */
static void true_state(uk_world_state *s)
{
    if (g_mj) {
        *s = g_world;
        return;
    }
    memset(s, 0, sizeof(*s));
    for (int w = 0; w < 2; w++) {
        s->angle_rad[w] = g_plant.wheel[w].angle_rad;
        s->rate_radps[w] = g_plant.wheel[w].rate_radps;
    }
    s->x_m = g_plant.x_m;
    s->y_m = g_plant.y_m;
    s->heading_rad = g_plant.heading_rad;
}

/* One ground-truth CSV row (the plant's state at its last step). */
void uk_board_log_truth(const avr_t *avr)
{
    if (!g_truth) return;
    uk_world_state now;
    true_state(&now);
    double t_s = g_mj ? (double)g_plant_ns * 1e-9 : g_plant.t_s;
    fprintf(g_truth,
            "%.6f,%llu,%.9g,%.9g,%.9g,%.9g,%.12g,%.12g,%lld,%lld,%lld,%lld,%.9g,%.9g,%.9g\n", t_s,
            (unsigned long long)avr->cycle, g_duty[0], g_duty[1], now.rate_radps[0],
            now.rate_radps[1], now.angle_rad[0], now.angle_rad[1], (long long)plant_counts(0),
            (long long)plant_counts(1), (long long)g_pin_count[0], (long long)g_pin_count[1],
            now.x_m, now.y_m, now.heading_rad);
}

/* One truth row of the current run: the true pose now in the run's origin frame, the slip. */
static void world_truth_row(void)
{
    uk_world_state s;
    true_state(&s);
    double dx = s.x_m - g_origin.x_m, dy = s.y_m - g_origin.y_m;
    double c = cos(g_origin.heading_rad), n = sin(g_origin.heading_rad);
    fprintf(g_world_truth, "%d,%llu,%.3f,%.7f,%.7f,%.7f,%.7f,%.7f\n", g_run,
            (unsigned long long)g_run_tick, (double)g_run_tick * UK_CONTROL_PERIOD_S,
            c * dx + n * dy, -n * dx + c * dy, s.heading_rad - g_origin.heading_rad, s.slip_mps[0],
            s.slip_mps[1]);
}

/* Status LED changed: a rise starts a run (its origin and tick 0), a fall ends it. */
static void led_level(int high)
{
    if (high && !g_led_high && g_world_truth) {
        g_run++;
        g_run_tick = 0;
        true_state(&g_origin);
        world_truth_row();
    } else if (!high && g_led_high && g_world_truth) {
        fflush(g_world_truth);
    }
    g_led_high = high;
}

/* PB5 pin IRQ: the status LED. */
static void on_led(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    led_level(value != 0);
}

/* MuJoCo: advance the plant clock by one plant step; take the physics steps it has reached, each
 * with the duty sampled now (at its start), and read the state at the clock, interpolated between
 * the step before (it ended behind the clock) and the last step (it ends ahead of it). */
static void mujoco_advance(void)
{
    g_plant_ns += UK_PLANT_STEP_NS;
    while (g_plant_ns >= g_mj_end_ns) {
        uk_mujoco_step(g_mj, g_duty);
        g_mj_end_ns += g_mj_step_ns;
    }
    double frac = 1.0 - (double)(g_mj_end_ns - g_plant_ns) / (double)g_mj_step_ns;
    uk_mujoco_state_at(g_mj, frac, &g_world);
}

/* Plant timer: sample the drive, step the plant, owe encoder edges, log truth. */
static avr_cycle_count_t plant_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    avr_cycle_count_t step_cycles = avr_usec_to_cycles(avr, (uint32_t)(UK_PLANT_STEP_S * 1e6));
    const double out[2] = {uk_board_motor_duty(avr, UK_LEFT), uk_board_motor_duty(avr, UK_RIGHT)};
    wheel_duties(out, g_duty);
    if (g_mj)
        mujoco_advance();
    else
        uk_plant_step(g_params, &g_plant, g_duty);
    schedule_edges(avr, step_cycles);
    if (g_truth && ++g_steps_since_truth >= g_truth_period_steps) {
        g_steps_since_truth = 0;
        uk_board_log_truth(avr);
    }
    return when + step_cycles;
}

/* Scope pin PC0 changed: time the high phase. */
static void on_scope(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    avr_t *avr = (avr_t *)param;
    if (value && !g_scope_high) {
        g_rise_cycle = avr->cycle;
        g_isr_cycles_in_tick = 0;
        if (g_led_high && g_world_truth) {
            g_run_tick++;
            world_truth_row();
        }
    } else if (!value && g_scope_high) {
        uint64_t high = avr->cycle - g_rise_cycle;
        uint64_t own = high > g_isr_cycles_in_tick ? high - g_isr_cycles_in_tick : 0;
        g_tick.total_own_cycles += own;
        if (g_tick_log)
            fprintf(g_tick_log, "%llu %llu %llu\n", (unsigned long long)g_rise_cycle,
                    (unsigned long long)high, (unsigned long long)own);
        if (own > g_tick.max_own_cycles) g_tick.max_own_cycles = own;
        g_tick.count++;
        g_tick.total_high_cycles += high;
        if (high > g_tick.max_cycles) g_tick.max_cycles = high;
        if (g_tick.count == 1 || high < g_tick.min_cycles) g_tick.min_cycles = high;
        if (g_tick.count == 1) g_tick.first_rise_cycle = g_rise_cycle;
        g_tick.last_rise_cycle = g_rise_cycle;
        g_tick.last_high_cycles = high;
    }
    g_scope_high = value != 0;
}

/* Log every tick to f (NULL = none): see board.h. */
void uk_board_set_tick_log(FILE *f)
{
    g_tick_log = f;
}

/* Use the MuJoCo plant: see board.h. */
void uk_board_set_mujoco(uk_mujoco *mj)
{
    g_mj = mj;
    g_mj_step_ns = mj ? uk_mujoco_step_ns(mj) : 0;
    g_mj_end_ns = g_plant_ns = 0;
    if (mj) uk_mujoco_state_at(mj, 1.0, &g_world);
}

/* Write truth rows of runs to f: see board.h. */
void uk_board_set_world_truth(FILE *f)
{
    g_world_truth = f;
    if (f) fprintf(f, "run,tick,t_s,x_m,y_m,heading_rad,slip_left_mps,slip_right_mps\n");
}

/* Attach to the MCU. */
void uk_board_init(avr_t *avr, const uk_plant_params *params, FILE *truth,
                   uint32_t truth_period_steps, int require_stby)
{
    g_require_stby = require_stby;
    g_params = params;
    uk_plant_reset(&g_plant);
    g_truth = truth;
    g_truth_period_steps = truth_period_steps ? truth_period_steps : 1;
    for (int i = 0; i < 4; i++)
        g_encoder_irq[i] = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2 + i);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('C'), 0), on_scope, avr);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), UK_LED_BIT), on_led,
                            avr);
    if (g_truth)
        fprintf(g_truth,
                "t_s,cycle,duty_left,duty_right,rate_left_radps,rate_right_radps,"
                "angle_left_rad,angle_right_rad,counts_left,counts_right,"
                "pin_counts_left,pin_counts_right,x_m,y_m,heading_rad\n");
}

/* Arm timers and pins; the plant keeps its state across an MCU reset (the wheels do). */
void uk_board_arm(avr_t *avr)
{
    avr_extint_set_strict_lvl_trig(avr, 0, 0);
    avr_extint_set_strict_lvl_trig(avr, 1, 0);
    g_scope_high = 0;
    led_level((avr->data[REG_PORTB] >> UK_LED_BIT) & 1); /* a reset turns it off */
    drive_encoder_pins(avr);
    avr_cycle_timer_cancel(avr, plant_timer, NULL);
    avr_cycle_timer_cancel(avr, edge_timer, NULL);
    avr_cycle_timer_register_usec(avr, (uint32_t)(UK_PLANT_STEP_S * 1e6), plant_timer, NULL);
}

/* Plant state so far. */
const uk_plant_state *uk_board_plant(void)
{
    return &g_plant;
}

/* See board.h. */
void uk_board_isr_cycles(uint64_t cycles)
{
    if (g_scope_high) g_isr_cycles_in_tick += cycles;
}

/* Tick figures so far. */
uk_tick_stats uk_board_tick_stats(void)
{
    return g_tick;
}
