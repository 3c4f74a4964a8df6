/* Runs the C plant on a duty sequence read from stdin and prints its state, for the tests that
 * compare it with the Python plant.
 * usage: plant_driver [--PARAM VALUE ...] < lines of "duty_left duty_right steps"
 * prints per input line: t_s rate_l rate_r angle_l angle_r x_m y_m heading_rad counts_l counts_r */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "plant.h"

/* Parse the plant options, step the plant per stdin line, print the state after each line. */
int main(int argc, char **argv)
{
    uk_plant_params params;
    uk_plant_default_params(&params);
    for (int i = 1; i < argc; i += 2) {
        if (strncmp(argv[i], "--", 2) != 0 || i + 1 >= argc ||
            uk_plant_set_param(&params, argv[i] + 2, argv[i + 1]) != 0) {
            fprintf(stderr, "plant_driver: bad option %s\n", argv[i]);
            return 2;
        }
    }
    uk_plant_state state;
    uk_plant_reset(&state);
    double duty[2];
    long steps = 0;
    while (scanf("%lf %lf %ld", &duty[0], &duty[1], &steps) == 3) {
        for (long k = 0; k < steps; k++) uk_plant_step(&params, &state, duty);
        printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %" PRId64 " %" PRId64 "\n",
               state.t_s, state.wheel[0].rate_radps, state.wheel[1].rate_radps,
               state.wheel[0].angle_rad, state.wheel[1].angle_rad, state.x_m, state.y_m,
               state.heading_rad, uk_plant_counts(&params, &state, 0),
               uk_plant_counts(&params, &state, 1));
    }
    return 0;
}
