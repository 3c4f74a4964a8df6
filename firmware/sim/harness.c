/* uk_sim: the simavr virtual robot. Loads an ATmega328P ELF, runs it at 16 MHz with a plant model
 * of the motors and encoders on its pins, bridges UART0 to TCP or a pty, keeps the EEPROM in a
 * file, measures the control tick on PC0 and logs the plant's ground truth. With --mjcf the plant
 * is a world's MuJoCo model (plant_mujoco.c) instead of the ideal one (plant.c).
 * usage: see usage() below and docs/emulators.md. */
#define _GNU_SOURCE
#include <errno.h>
#include <signal.h>
#include <simavr/avr_eeprom.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_time.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "board.h"
#include "plant.h"
#include "plant_mujoco.h"
#include "uart_bridge.h"

#define UK_F_CPU 16000000u
#define UK_EEPROM_BYTES 1024
#define UK_REG_EECR 0x3F
#define UK_EEPE_MASK 0x02
#define UK_EEMPE_MASK 0x04

/* Command-line options. */
typedef struct options {
    const char *elf, *eeprom_path, *truth_path, *stats_path, *profile_path, *uart_log_path,
        *tick_log_path, *mjcf_path, *world_truth_path;
    int use_pty, tcp_port, realtime, tb6612;
    double truth_rate_hz, report_every_s, eeprom_write_us;
    uint64_t stop_at_cycle, stop_after_eeprom_writes, reset_after_eeprom_writes;
    uk_plant_params plant;
} options;

static volatile sig_atomic_t g_signal;
static volatile sig_atomic_t g_reset_request; /* SIGUSR1: reset the MCU as its RESET pin would */
static uint64_t g_resets;
static avr_t *g_avr;
static options g_opt;
static int g_need_rearm;
static void (*g_core_reset)(avr_t *);
static uint64_t g_eeprom_writes;
/* --eeprom: a write since the file was last saved, and the cycle of that save. The file follows
 * the EEPROM within EEPROM_SAVE_CYCLES, so a harness killed outright (SIGKILL: the power pulled)
 * keeps what the firmware had written by then, as a real EEPROM does. */
static int g_eeprom_dirty;
static avr_cycle_count_t g_eeprom_saved_at;
#define EEPROM_SAVE_CYCLES (UK_F_CPU / 100) /* 10 ms simulated */
static const char *g_stop_reason = "signal";
static int g_stop_now;
static struct timespec g_wall_start;
static uint8_t g_eeprom_shadow[UK_EEPROM_BYTES]; /* last image read from the MCU */
static int g_mcu_terminated;
static uint64_t *g_profile; /* --profile: cycles spent at each word address while PC0 is high */
static uk_mujoco *g_mj;     /* --mjcf: the MuJoCo plant */
#define UK_FLASH_WORDS 16384u
#define UK_REG_PORTC 0x28

/* Print usage and exit 2. */
static void usage(const char *why)
{
    fprintf(
        stderr,
        "uk_sim: %s\n"
        "usage: uk_sim FIRMWARE.elf [--port N | --pty] [--eeprom FILE] [--realtime]\n"
        "  [--driver l298n|tb6612]\n"
        "  [--truth FILE] [--truth-rate HZ] [--stats FILE] [--report-every SIM_S]\n"
        "  [--stop-at-cycle N] [--duration SIM_S] [--stop-after-eeprom-writes K]\n"
        "  [--reset-after-eeprom-writes K]   (SIGUSR1 also resets the MCU)\n"
        "  [--profile FILE]   (cycles per instruction address while the tick pin PC0 is high)\n"
        "  [--tick-log FILE]  (one line per control tick: rise cycle, span, own cycles)\n"
        "  [--uart-log FILE]  (every UART byte with its cycle)\n"
        "  [--eeprom-write-us US]   (EEPE stays set US microseconds per byte; default 0)\n"
        "  [--mjcf FILE]  (the plant is this MuJoCo model: host/uktool/world/mjcf.py)\n"
        "  [--world-truth FILE]  (true pose and wheel slip at every control tick of each run)\n"
        "  plant: [--wheel-radius M] [--track-width M] [--counts-per-rev N] [--gain RADPS]\n"
        "  [--tau S] [--deadband DUTY] [--friction RADPS] [--mismatch-left F]\n"
        "  [--mismatch-right F] [--block-left-at S] [--block-right-at S]\n"
        "  [--wiring FAULT,...]  (motors_swapped, encoders_swapped, left/right_motor_inverted,\n"
        "  left/right_encoder_inverted, left/right_encoder_no_a/no_b, no_motor_power)\n",
        why);
    exit(2);
}

/* Parse a non-negative number option or exit with its name. */
static double number_arg(const char *name, const char *text)
{
    char *end = NULL;
    double v = strtod(text, &end);
    if (end == text || *end || v < 0) {
        fprintf(stderr, "uk_sim: option --%s: expected a number >= 0, got '%s'\n", name, text);
        exit(2);
    }
    return v;
}

/* Fill g_opt from argv. */
static void parse_options(int argc, char **argv)
{
    uk_plant_default_params(&g_opt.plant);
    g_opt.truth_rate_hz = 100.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "--", 2) != 0) {
            if (g_opt.elf) usage("more than one firmware file given");
            g_opt.elf = a;
            continue;
        }
        const char *name = a + 2;
        if (!strcmp(name, "pty")) {
            g_opt.use_pty = 1;
            continue;
        }
        if (!strcmp(name, "realtime")) {
            g_opt.realtime = 1;
            continue;
        }
        if (i + 1 >= argc) usage("option needs a value");
        const char *v = argv[++i];
        if (!strcmp(name, "port"))
            g_opt.tcp_port = (int)number_arg(name, v);
        else if (!strcmp(name, "eeprom"))
            g_opt.eeprom_path = v;
        else if (!strcmp(name, "truth"))
            g_opt.truth_path = v;
        else if (!strcmp(name, "driver")) {
            if (strcmp(v, "l298n") && strcmp(v, "tb6612"))
                usage("--driver must be l298n or tb6612");
            g_opt.tb6612 = !strcmp(v, "tb6612");
        } else if (!strcmp(name, "stats"))
            g_opt.stats_path = v;
        else if (!strcmp(name, "profile"))
            g_opt.profile_path = v;
        else if (!strcmp(name, "uart-log"))
            g_opt.uart_log_path = v;
        else if (!strcmp(name, "tick-log"))
            g_opt.tick_log_path = v;
        else if (!strcmp(name, "mjcf"))
            g_opt.mjcf_path = v;
        else if (!strcmp(name, "world-truth"))
            g_opt.world_truth_path = v;
        else if (!strcmp(name, "eeprom-write-us"))
            g_opt.eeprom_write_us = number_arg(name, v);
        else if (!strcmp(name, "truth-rate"))
            g_opt.truth_rate_hz = number_arg(name, v);
        else if (!strcmp(name, "report-every"))
            g_opt.report_every_s = number_arg(name, v);
        else if (!strcmp(name, "stop-at-cycle"))
            g_opt.stop_at_cycle = (uint64_t)number_arg(name, v);
        else if (!strcmp(name, "duration"))
            g_opt.stop_at_cycle = (uint64_t)(number_arg(name, v) * UK_F_CPU);
        else if (!strcmp(name, "stop-after-eeprom-writes"))
            g_opt.stop_after_eeprom_writes = (uint64_t)number_arg(name, v);
        else if (!strcmp(name, "reset-after-eeprom-writes"))
            g_opt.reset_after_eeprom_writes = (uint64_t)number_arg(name, v);
        else if (uk_plant_set_param(&g_opt.plant, name, v) != 0) {
            fprintf(stderr, "uk_sim: option --%s: unknown option or bad value '%s'\n", name, v);
            exit(2);
        }
    }
    if (!g_opt.elf) usage("no firmware file given");
    if (g_opt.truth_rate_hz <= 0 || g_opt.truth_rate_hz > 1.0 / UK_PLANT_STEP_S)
        usage("--truth-rate must be in (0, 10000] Hz");
    for (int w = 0; w < 2; w++)
        if (g_opt.mjcf_path && g_opt.plant.block_at_s[w] >= 0) {
            fprintf(stderr, "uk_sim: option --block-%s-at: needs the ideal plant, not --mjcf\n",
                    w == UK_LEFT ? "left" : "right");
            exit(2);
        }
}

/* SIGTERM/SIGINT: ask the main loop to stop. */
static void on_signal(int sig)
{
    g_signal = sig;
}

/* SIGUSR1: ask the main loop to reset the MCU (an external reset: the plant and EEPROM stay). */
static void on_reset_signal(int sig)
{
    (void)sig;
    g_reset_request = 1;
}

/* Seconds of wall time since start. */
static double wall_s(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - g_wall_start.tv_sec) +
           1e-9 * (double)(now.tv_nsec - g_wall_start.tv_nsec);
}

/* Seconds of CPU time this process has used (the speed measure that other load does not skew). */
static double cpu_s(void)
{
    struct timespec now;
    if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now) != 0) return 0.0;
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

/* Idle firmware (SLEEP) costs no wall time: simulated time jumps to the next event. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

/* Real-time pacing: every 1 ms simulated, sleep until the wall clock catches up. */
static avr_cycle_count_t pace_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    double ahead_s = (double)avr->cycle / UK_F_CPU - wall_s();
    if (ahead_s > 0) {
        struct timespec ts = {(time_t)ahead_s, (long)((ahead_s - (double)(time_t)ahead_s) * 1e9)};
        nanosleep(&ts, NULL);
    }
    return when + avr_usec_to_cycles(avr, 1000);
}

/* Write the stats (JSON) file and/or a summary line on stderr. */
static void report(int to_stderr)
{
    uk_tick_stats t = uk_board_tick_stats();
    uk_uart_stats u = uk_uart_get_stats();
    uk_mujoco_counters m = {0, 0, 0, 0, 0.0};
    if (g_mj) m = uk_mujoco_get_counters(g_mj);
    double sim_s = (double)g_avr->cycle / UK_F_CPU, wall = wall_s();
    double mean = t.count ? (double)t.total_high_cycles / (double)t.count : 0.0;
    /* CPU share over whole tick periods: highs of all but the last tick over first..last rise */
    double span = (double)(t.last_rise_cycle - t.first_rise_cycle);
    double share =
        t.count > 1 && span > 0 ? (double)(t.total_high_cycles - t.last_high_cycles) / span : 0.0;
    double ratio = wall > 0 ? sim_s / wall : 0.0;
    if (to_stderr)
        fprintf(stderr,
                "uk_sim: sim %.3f s, %.2fx real time; tick count %llu mean %.1f max %llu "
                "cycles, cpu %.4f; eeprom writes %llu; uart in %llu out %llu dropped %llu\n",
                sim_s, ratio, (unsigned long long)t.count, mean, (unsigned long long)t.max_cycles,
                share, (unsigned long long)g_eeprom_writes, (unsigned long long)u.to_mcu_bytes,
                (unsigned long long)u.from_mcu_bytes, (unsigned long long)u.dropped_bytes);
    if (!g_opt.stats_path) return;
    char tmp[4096];
    snprintf(tmp, sizeof(tmp), "%s.tmp", g_opt.stats_path);
    FILE *f = fopen(tmp, "w");
    if (!f) return;
    fprintf(
        f,
        "{\"sim_time_s\": %.6f, \"cycles\": %llu, \"wall_time_s\": %.6f, \"realtime_ratio\": "
        "%.4f,\n"
        " \"cpu_time_s\": %.6f, \"plant\": \"%s\",\n"
        " \"physics\": {\"steps\": %llu, \"held_steps\": %llu, \"settle_steps\": %llu, "
        "\"resets\": %llu, \"cpu_s\": %.6f},\n"
        " \"tick\": {\"count\": %llu, \"mean_cycles\": %.3f, \"max_cycles\": %llu, "
        "\"min_cycles\": %llu, \"cpu_share\": %.9g,\n"
        "  \"own_mean_cycles\": %.3f, \"own_max_cycles\": %llu},\n"
        " \"eeprom_writes\": %llu, \"resets\": %llu, \"stop_reason\": \"%s\",\n"
        " \"uart\": {\"to_mcu_bytes\": %llu, \"from_mcu_bytes\": %llu, \"dropped_bytes\": %llu, "
        "\"connections\": %u, \"refused\": %u,\n  \"to_mcu_first_cycle\": %llu, "
        "\"to_mcu_last_cycle\": %llu, "
        "\"from_mcu_first_cycle\": %llu, \"from_mcu_last_cycle\": %llu}}\n",
        sim_s, (unsigned long long)g_avr->cycle, wall, ratio, cpu_s(), g_mj ? "mujoco" : "ideal",
        (unsigned long long)m.steps, (unsigned long long)m.held_steps,
        (unsigned long long)m.settle_steps, (unsigned long long)m.resets, m.cpu_s,
        (unsigned long long)t.count, mean, (unsigned long long)t.max_cycles,
        (unsigned long long)t.min_cycles, share,
        t.count ? (double)t.total_own_cycles / (double)t.count : 0.0,
        (unsigned long long)t.max_own_cycles, (unsigned long long)g_eeprom_writes,
        (unsigned long long)g_resets, g_stop_reason, (unsigned long long)u.to_mcu_bytes,
        (unsigned long long)u.from_mcu_bytes, (unsigned long long)u.dropped_bytes, u.connections,
        u.refused, (unsigned long long)u.to_mcu_first_cycle,
        (unsigned long long)u.to_mcu_last_cycle, (unsigned long long)u.from_mcu_first_cycle,
        (unsigned long long)u.from_mcu_last_cycle);
    fclose(f);
    rename(tmp, g_opt.stats_path);
}

/* Periodic report every --report-every simulated seconds. */
static avr_cycle_count_t report_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    (void)param;
    report(1);
    return when + (avr_cycle_count_t)(g_opt.report_every_s * UK_F_CPU);
}

static void read_eeprom(void);

/* Load the EEPROM file into the MCU (missing file: keep the ELF's EEPROM or erased 0xFF). */
static int load_eeprom(void)
{
    uint8_t image[UK_EEPROM_BYTES], check[UK_EEPROM_BYTES];
    FILE *f = fopen(g_opt.eeprom_path, "rb");
    if (!f) return errno == ENOENT ? 0 : -1;
    size_t n = fread(image, 1, sizeof(image), f);
    fclose(f);
    if (n != sizeof(image)) {
        fprintf(stderr, "uk_sim: %s: expected %d bytes of EEPROM, found %zu\n", g_opt.eeprom_path,
                UK_EEPROM_BYTES, n);
        return -1;
    }
    avr_eeprom_desc_t d = {.ee = image, .offset = 0, .size = sizeof(image)};
    avr_ioctl(g_avr, AVR_IOCTL_EEPROM_SET, &d); /* returns -1 even on success: check the data */
    avr_eeprom_desc_t g = {.ee = check, .offset = 0, .size = sizeof(check)};
    avr_ioctl(g_avr, AVR_IOCTL_EEPROM_GET, &g);
    if (memcmp(g.ee, image, sizeof(image)) != 0) {
        fprintf(stderr, "uk_sim: %s: EEPROM image did not load\n", g_opt.eeprom_path);
        return -1;
    }
    return 0;
}

/* Refresh the shadow copy of the EEPROM from the MCU. */
static void read_eeprom(void)
{
    avr_eeprom_desc_t d = {.ee = g_eeprom_shadow, .offset = 0, .size = UK_EEPROM_BYTES};
    avr_ioctl(g_avr, AVR_IOCTL_EEPROM_GET, &d); /* -1 even on success */
    if (d.ee != g_eeprom_shadow) memcpy(g_eeprom_shadow, d.ee, UK_EEPROM_BYTES);
}

/* Save the EEPROM to the file (a temporary file, then renamed). After the firmware ended with
 * SLEEP and interrupts off, simavr has already freed the MCU: the shadow copy is saved then. */
static int save_eeprom(void)
{
    if (!g_mcu_terminated) read_eeprom();
    char tmp[4096];
    snprintf(tmp, sizeof(tmp), "%s.tmp", g_opt.eeprom_path);
    FILE *f = fopen(tmp, "wb");
    if (!f || fwrite(g_eeprom_shadow, 1, UK_EEPROM_BYTES, f) != UK_EEPROM_BYTES || fclose(f) != 0) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", tmp, strerror(errno));
        return -1;
    }
    return rename(tmp, g_opt.eeprom_path);
}

/* Save the EEPROM file now if there is one (a failed save is reported and retried later). */
static void save_eeprom_now(void)
{
    g_eeprom_saved_at = g_avr->cycle;
    if (!g_opt.eeprom_path) return;
    if (save_eeprom() == 0) g_eeprom_dirty = 0;
}

/* --eeprom-write-us: the write in progress is over, EEPE reads 0 again. */
static avr_cycle_count_t release_eepe(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    avr->data[UK_REG_EECR] &= (uint8_t)~UK_EEPE_MASK;
    return 0;
}

/* --eeprom-write-us: simavr writes the byte at once and clears EEPE; set it again right after,
 * for as long as a real ATmega328P takes to program the byte. */
static avr_cycle_count_t hold_eepe(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    avr->data[UK_REG_EECR] |= UK_EEPE_MASK;
    avr_cycle_timer_register_usec(avr, (uint32_t)g_opt.eeprom_write_us, release_eepe, NULL);
    return 0;
}

/* A write to EECR with EEMPE and EEPE set commits one EEPROM byte. */
static void on_eecr(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if ((value & (UK_EEPE_MASK | UK_EEMPE_MASK)) != (UK_EEPE_MASK | UK_EEMPE_MASK)) return;
    g_eeprom_writes++;
    g_eeprom_dirty = 1;
    if (g_opt.eeprom_write_us > 0) avr_cycle_timer_register(g_avr, 1, hold_eepe, NULL);
    read_eeprom();
    if (g_opt.stop_after_eeprom_writes && g_eeprom_writes >= g_opt.stop_after_eeprom_writes) {
        g_stop_reason = "eeprom-writes";
        g_stop_now = 1;
    }
    if (g_opt.reset_after_eeprom_writes && g_eeprom_writes == g_opt.reset_after_eeprom_writes)
        g_reset_request = 1;
}

/* Every MCU reset drops cycle timers and external pin levels: re-arm after it completes. */
static void on_core_reset(avr_t *avr)
{
    if (g_core_reset) g_core_reset(avr);
    g_need_rearm = 1;
}

/* Arm every timer and external input of the harness. */
static void arm(void)
{
    uk_board_arm(g_avr);
    uk_uart_arm(g_avr);
    if (g_opt.realtime) avr_cycle_timer_register_usec(g_avr, 1000, pace_timer, NULL);
    if (g_opt.report_every_s > 0)
        avr_cycle_timer_register(g_avr, (avr_cycle_count_t)(g_opt.report_every_s * UK_F_CPU),
                                 report_timer, NULL);
    g_need_rearm = 0;
}

/* Create the MCU and load the firmware. */
static int make_mcu(void)
{
    static elf_firmware_t fw;
    if (elf_read_firmware(g_opt.elf, &fw) != 0) {
        fprintf(stderr, "uk_sim: %s: cannot read the firmware ELF\n", g_opt.elf);
        return -1;
    }
    g_avr = avr_make_mcu_by_name("atmega328p");
    if (!g_avr || avr_init(g_avr) != 0) return -1;
    avr_load_firmware(g_avr, &fw);
    g_avr->frequency = UK_F_CPU;
    g_avr->sleep = no_sleep;
    g_core_reset = g_avr->reset;
    g_avr->reset = on_core_reset;
    avr_irq_register_notify(avr_iomem_getirq(g_avr, UK_REG_EECR, NULL, AVR_IOMEM_IRQ_ALL), on_eecr,
                            NULL);
    return 0;
}

/* One instruction (or interrupt entry). Cycles inside an interrupt handler are reported to the
 * tick statistics (the tick's own cycles leave them out); with --profile, each instruction's
 * cycles go to its address while PC0 is high. */
static int step(void)
{
    const uint32_t pc = g_avr->pc;
    const avr_cycle_count_t before = g_avr->cycle;
    const int in_isr = g_avr->interrupts.running_ptr > 0;
    const int in_tick = g_avr->data[UK_REG_PORTC] & 1;
    const int state = avr_run(g_avr);
    const avr_cycle_count_t spent = g_avr->cycle - before;
    if (in_isr || g_avr->interrupts.running_ptr > 0) uk_board_isr_cycles(spent);
    if (g_profile && in_tick) g_profile[(pc >> 1) % UK_FLASH_WORDS] += spent;
    return state;
}

/* Write the --profile histogram: one "byte-address cycles" line (hex, decimal) per address hit. */
static int save_profile(void)
{
    FILE *f = fopen(g_opt.profile_path, "w");
    if (!f) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.profile_path, strerror(errno));
        return -1;
    }
    for (uint32_t w = 0; w < UK_FLASH_WORDS; w++)
        if (g_profile[w])
            fprintf(f, "%x %llu\n", (unsigned)(w * 2), (unsigned long long)g_profile[w]);
    return fclose(f);
}

/* Run until a signal, a stop condition, or the firmware ends. */
static int run(void)
{
    for (;;) {
        int state = step();
        if (state == cpu_Done || state == cpu_Crashed) {
            g_mcu_terminated = state == cpu_Done; /* simavr called avr_terminate itself */
            g_stop_reason = state == cpu_Done ? "firmware-done" : "crashed";
            return state == cpu_Crashed ? 1 : 0;
        }
        if (g_reset_request) {
            g_reset_request = 0;
            g_resets++;
            avr_reset(g_avr); /* drops cycle timers and pin levels: on_core_reset re-arms */
        }
        if (g_need_rearm) arm();
        if (g_eeprom_dirty && g_avr->cycle - g_eeprom_saved_at >= EEPROM_SAVE_CYCLES)
            save_eeprom_now();
        if (g_signal || g_stop_now) return 0;
        if (g_opt.stop_at_cycle && g_avr->cycle >= g_opt.stop_at_cycle) {
            g_stop_reason = "cycle";
            return 0;
        }
    }
}

/* Set everything up, announce the port on stdout, run, save and report. */
int main(int argc, char **argv)
{
    parse_options(argc, argv);
    int url_fd = dup(STDOUT_FILENO);
    dup2(STDERR_FILENO, STDOUT_FILENO); /* libsimavr's own prints go to stderr */
    FILE *truth = NULL;
    if (g_opt.truth_path && !(truth = fopen(g_opt.truth_path, "w"))) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.truth_path, strerror(errno));
        return 2;
    }
    if (make_mcu() != 0 || (g_opt.eeprom_path && load_eeprom() != 0)) return 2;
    if (g_opt.profile_path && !(g_profile = calloc(UK_FLASH_WORDS, sizeof *g_profile))) return 2;
    FILE *uart_log = NULL;
    if (g_opt.uart_log_path && !(uart_log = fopen(g_opt.uart_log_path, "w"))) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.uart_log_path, strerror(errno));
        return 2;
    }
    uk_uart_set_log(uart_log);
    FILE *tick_log = NULL;
    if (g_opt.tick_log_path && !(tick_log = fopen(g_opt.tick_log_path, "w"))) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.tick_log_path, strerror(errno));
        return 2;
    }
    uk_board_set_tick_log(tick_log);
    read_eeprom();
    uint32_t truth_steps = (uint32_t)(1.0 / (UK_PLANT_STEP_S * g_opt.truth_rate_hz) + 0.5);
    uk_board_init(g_avr, &g_opt.plant, truth, truth_steps, g_opt.tb6612);
    if (g_opt.mjcf_path && !(g_mj = uk_mujoco_open(g_opt.mjcf_path))) return 2;
    uk_board_set_mujoco(g_mj);
    FILE *world_truth = NULL;
    if (g_opt.world_truth_path && !(world_truth = fopen(g_opt.world_truth_path, "w"))) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.world_truth_path, strerror(errno));
        return 2;
    }
    uk_board_set_world_truth(world_truth);
    char url[512];
    if (uk_uart_open(g_avr, g_opt.use_pty, g_opt.tcp_port, url, sizeof(url)) != 0) return 2;
    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sa.sa_handler = on_reset_signal;
    sigaction(SIGUSR1, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    arm();
    clock_gettime(CLOCK_MONOTONIC, &g_wall_start);
    dprintf(url_fd, "%s\n", url);
    close(url_fd);
    int rc = run();
    if (rc)
        fprintf(stderr, "uk_sim: firmware crashed at pc 0x%04x, cycle %llu\n", (unsigned)g_avr->pc,
                (unsigned long long)g_avr->cycle);
    uk_uart_close();
    if (uart_log) fclose(uart_log);
    if (tick_log) fclose(tick_log);
    uk_board_log_truth(g_avr);
    if (truth) fclose(truth);
    if (world_truth && fclose(world_truth) != 0) {
        fprintf(stderr, "uk_sim: cannot write %s: %s\n", g_opt.world_truth_path, strerror(errno));
        rc = 1;
    }
    if (g_opt.eeprom_path && save_eeprom() != 0) rc = 1;
    if (g_profile && save_profile() != 0) rc = 1;
    report(1);
    if (!g_mcu_terminated) avr_terminate(g_avr);
    uk_mujoco_close(g_mj);
    return rc;
}
