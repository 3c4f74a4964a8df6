// uktool firmware: replays a fixed-point trajectory table with closed-loop PI wheel control.
// Open this folder in the Arduino IDE (Uno, Nano or Mega 2560) and upload; the sources are in
// src/ (portable core in src/core, hardware layer in src/hal) and the wiring in docs/wiring.md.
#include "src/app.h"

// Arduino entry: hardware and device initialisation (motors off, watchdog on).
void setup() { uk::app_setup(); }

// Arduino entry: one pass of the firmware's main loop.
void loop() { uk::app_loop(); }
