// The generated wire definition (firmware/include/uk_protocol.h) with its tables placed in flash
// on AVR, plus readers for those tables that work on both AVR and native builds.
#ifndef UK_PROTO_H
#define UK_PROTO_H

#include <stdint.h>

#if defined(__AVR__)
#include "../hal/avr/arch.h"
#else
#define UK_PROGMEM
#define UK_READ_U8(p) (*(p))
#define UK_READ_I32(p) (*(p))
#endif

// The Makefile and PlatformIO put firmware/include on the include path; the Arduino IDE does not,
// so fall back to the header's place relative to this file.
#if defined(__has_include)
#if __has_include("uk_protocol.h")
#include "uk_protocol.h"
#else
#include "../../include/uk_protocol.h"
#endif
#else
#include "uk_protocol.h"
#endif

#endif  // UK_PROTO_H
