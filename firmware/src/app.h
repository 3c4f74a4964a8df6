// Firmware entry points called by firmware.ino's setup() and loop() (and by native harnesses).
#ifndef UK_APP_H
#define UK_APP_H

#include "core/device.h"

namespace uk {

// Initialise the hardware, then the device (parameters, stored table, EVENT BOOT).
void app_setup();
// One pass of the main loop.
void app_loop();
// The device instance (for native tests and fuzzers).
Device& app_device();

}  // namespace uk

#endif  // UK_APP_H
