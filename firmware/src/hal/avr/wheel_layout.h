// Field offsets of WheelRun and WheelExecutor (core/wheel.h, core/executor.h) on AVR (no padding
// there), kept by hand for wheel_avr.S; wheel_tick.cpp checks them against the structs at compile
// time. C preprocessor only.
#ifndef UK_WHEEL_LAYOUT_H
#define UK_WHEEL_LAYOUT_H

#define UK_WR_REF_RATE 0
#define UK_WR_REF_POS 4
#define UK_WR_MEAS_COUNTS 8
#define UK_WR_MEAS_RATE 12
#define UK_WR_INTEGRAL 16
#define UK_WR_SAT_DIR 20
#define UK_WR_KP 21
#define UK_WR_KI 25
#define UK_WR_KX 29
#define UK_WR_FF 33
#define UK_WR_DEADBAND 37
#define UK_WR_LIMIT 39
#define UK_WR_COUNTS_PREV 41
#define UK_WR_PWM 45
#define UK_WR_DUTY 47
#define UK_WR_MOVED 49
#define UK_WR_INVERT 50
#define UK_WR_STALL_MS 51
#define UK_WR_FOLLOW_LIMIT 53
#define UK_WR_FOLLOW_OVER 57
#define UK_WR_SIZE 58
#define UK_WE_SIZE 58

#endif  // UK_WHEEL_LAYOUT_H
