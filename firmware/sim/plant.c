/* Plant model: see plant.h and docs/emulators.md for the equations. */
#include "plant.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double UK_TWO_PI = 6.283185307179586;

/* Defaults: a small robot with 33 mm wheels, 0.2 m track and 1440-count encoders. */
void uk_plant_default_params(uk_plant_params *p)
{
    p->wheel_radius_m = 0.033;
    p->track_width_m = 0.2;
    p->counts_per_rev = 1440;
    p->gain_radps_per_duty = 1.5 * 0.5 / 0.033;
    p->time_constant_s = 0.05;
    p->deadband_duty = 0.05;
    p->friction_radps = 0.3;
    p->gain_mismatch[0] = p->gain_mismatch[1] = 0.0;
    p->block_at_s[0] = p->block_at_s[1] = -1.0;
    p->wiring = 0;
}

/* Fault names of the UK_WIRING_* bits, bit 0 first (host/uktool/sim/wiring.py WIRING_FAULTS). */
static const char *const UK_WIRING_NAMES[] = {
    "motors_swapped",       "encoders_swapped",      "left_motor_inverted",
    "right_motor_inverted", "left_encoder_inverted", "right_encoder_inverted",
    "left_encoder_no_a",    "left_encoder_no_b",     "right_encoder_no_a",
    "right_encoder_no_b",   "no_motor_power",
};

/* Parse a comma list of wiring fault names into bits; -1 on an unknown name. */
static int parse_wiring(const char *text, uint32_t *out)
{
    uint32_t bits = 0;
    const size_t n_names = sizeof(UK_WIRING_NAMES) / sizeof(UK_WIRING_NAMES[0]);
    while (*text) {
        size_t len = strcspn(text, ",");
        size_t k = 0;
        while (k < n_names &&
               (strlen(UK_WIRING_NAMES[k]) != len || strncmp(UK_WIRING_NAMES[k], text, len) != 0))
            k++;
        if (len > 0 && k == n_names) return -1;
        if (len > 0) bits |= 1u << k;
        text += len;
        if (*text == ',') text++;
    }
    *out = bits;
    return 0;
}

/* Parse a finite double, returning 0 on success. */
static int parse_double(const char *text, double *out)
{
    char *end = NULL;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

/* Set one parameter from its command-line name. */
int uk_plant_set_param(uk_plant_params *p, const char *name, const char *value)
{
    double v = 0.0;
    if (!strcmp(name, "wiring")) return parse_wiring(value, &p->wiring);
    if (parse_double(value, &v) != 0) return -1;
    if (!strcmp(name, "wheel-radius") && v > 0)
        p->wheel_radius_m = v;
    else if (!strcmp(name, "track-width") && v > 0)
        p->track_width_m = v;
    else if (!strcmp(name, "counts-per-rev") && v >= 1 && v <= 1e7 && v == floor(v))
        p->counts_per_rev = (int32_t)v;
    else if (!strcmp(name, "gain") && v >= 0)
        p->gain_radps_per_duty = v;
    else if (!strcmp(name, "tau") && v > 0)
        p->time_constant_s = v;
    else if (!strcmp(name, "deadband") && v >= 0 && v < 1)
        p->deadband_duty = v;
    else if (!strcmp(name, "friction") && v >= 0)
        p->friction_radps = v;
    else if (!strcmp(name, "mismatch-left") && v > -1)
        p->gain_mismatch[UK_LEFT] = v;
    else if (!strcmp(name, "mismatch-right") && v > -1)
        p->gain_mismatch[UK_RIGHT] = v;
    else if (!strcmp(name, "block-left-at"))
        p->block_at_s[UK_LEFT] = v;
    else if (!strcmp(name, "block-right-at"))
        p->block_at_s[UK_RIGHT] = v;
    else
        return -1;
    return 0;
}

/* Rest at the origin. */
void uk_plant_reset(uk_plant_state *s)
{
    memset(s, 0, sizeof(*s));
}

/* Sign of x as -1, 0 or +1. */
static double sgn(double x)
{
    return (x > 0.0) - (x < 0.0);
}

/* Drive rate (rad/s) a duty produces after the dead band, before friction. */
static double drive_radps(const uk_plant_params *p, int wheel, double duty)
{
    if (duty > 1.0) duty = 1.0;
    if (duty < -1.0) duty = -1.0;
    double excess = fabs(duty) - p->deadband_duty;
    if (excess <= 0.0) return 0.0;
    return p->gain_radps_per_duty * (1.0 + p->gain_mismatch[wheel]) * sgn(duty) * excess;
}

/* Exact lag over dt toward target: returns the new rate, adds the travelled angle. */
static double lag(double rate, double target, double tau, double dt, double *angle)
{
    double decay = exp(-dt / tau);
    *angle += target * dt + (rate - target) * tau * (1.0 - decay);
    return target + (rate - target) * decay;
}

/* One wheel over one step: tau w' = drive - w - friction sgn(w), sticking at 0 when
 * |drive| <= friction. A zero crossing inside the step is located exactly. */
static void wheel_step(const uk_plant_params *p, uk_wheel_state *w, double drive, double dt)
{
    double tau = p->time_constant_s, f = p->friction_radps;
    double dir = sgn(w->rate_radps);
    if (dir == 0.0) dir = fabs(drive) > f ? sgn(drive) : 0.0;
    if (dir == 0.0) return; /* at rest, held by friction */
    double target = drive - f * dir;
    double end = target + (w->rate_radps - target) * exp(-dt / tau);
    if (end * dir >= 0.0) {
        w->rate_radps = lag(w->rate_radps, target, tau, dt, &w->angle_rad);
        return;
    }
    /* the rate reaches zero at t0 inside the step */
    double t0 = tau * log((w->rate_radps - target) / (-target));
    if (t0 > dt) t0 = dt;
    lag(w->rate_radps, target, tau, t0, &w->angle_rad);
    w->rate_radps = 0.0;
    if (fabs(drive) > f) {
        double target2 = drive - f * sgn(drive);
        w->rate_radps = lag(0.0, target2, tau, dt - t0, &w->angle_rad);
    }
}

/* Advance wheels and pose by one step. */
void uk_plant_step(const uk_plant_params *p, uk_plant_state *s, const double duty[2])
{
    const double dt = UK_PLANT_STEP_S;
    double before[2];
    for (int i = 0; i < 2; i++) {
        uk_wheel_state *w = &s->wheel[i];
        before[i] = w->angle_rad;
        if (p->block_at_s[i] >= 0.0 && s->t_s + 0.5 * dt >= p->block_at_s[i]) {
            w->rate_radps = 0.0;
            continue;
        }
        wheel_step(p, w, drive_radps(p, i, duty[i]), dt);
    }
    double d_left = s->wheel[UK_LEFT].angle_rad - before[UK_LEFT];
    double d_right = s->wheel[UK_RIGHT].angle_rad - before[UK_RIGHT];
    double ds = p->wheel_radius_m * (d_left + d_right) / 2.0;
    double dphi = p->wheel_radius_m * (d_right - d_left) / p->track_width_m;
    double mid = s->heading_rad + dphi / 2.0;
    s->x_m += ds * cos(mid);
    s->y_m += ds * sin(mid);
    s->heading_rad += dphi;
    s->t_s += dt;
}

/* Quantised encoder count of one wheel. */
int64_t uk_plant_counts(const uk_plant_params *p, const uk_plant_state *s, int wheel)
{
    return (int64_t)floor(s->wheel[wheel].angle_rad * p->counts_per_rev / UK_TWO_PI);
}
