// The controller step of WheelController::step_portable() (firmware/README.md, "Controller
// arithmetic") as one AVR assembly block, used by WheelController::step() on AVR. The compiled C++
// spends more cycles moving 32-bit values between registers and the stack than multiplying;
// here every value stays in a register from load to use.
//
// Register contract (controller.cpp binds them): Z (r30:31) = &in on entry, then &gains (from
// r22:23); X (r26:27) = this (integral_q8_ at +0, sat_dir_ at +4); result PWM in r24:25.
// Working registers: REF r18-r21, E8 r2:r3, E4 r4:r5, U r6-r9 (the command being formed),
// I4 r10:r11, gain or temporary r12-r15, product P r18-r21, window bytes r16, r17, r24,
// zero r25 (while multiplying); r0/r1 are MUL's output and r1 is cleared after the last MUL.
#ifndef UK_CONTROLLER_AVR_H
#define UK_CONTROLLER_AVR_H

// P (r18-r21) = bytes 2..5 of gain (r12-r15) x v (signed 16 bit vl:vh): floor(g v / 2^16).
#define UK_C_SHORT(vl, vh) \
    "clr r25\n\t" \
    UK_ASM_MUL_Q16_SHORT("r12", "r13", "r14", "r15", vl, vh, "r16", "r18", "r19", "r20", "r21", "r25")

// Load the 32-bit gain at Z + off into r12-r15.
#define UK_C_GAIN(o0, o1, o2, o3) \
    "ldd r12, Z+" o0 "\n\t" "ldd r13, Z+" o1 "\n\t" "ldd r14, Z+" o2 "\n\t" "ldd r15, Z+" o3 "\n\t"

// P >>= 4 (arithmetic), then U += P.
#define UK_C_ADD_SHR4 \
    "asr r21\n\t" "ror r20\n\t" "ror r19\n\t" "ror r18\n\t" \
    "asr r21\n\t" "ror r20\n\t" "ror r19\n\t" "ror r18\n\t" \
    "asr r21\n\t" "ror r20\n\t" "ror r19\n\t" "ror r18\n\t" \
    "asr r21\n\t" "ror r20\n\t" "ror r19\n\t" "ror r18\n\t" \
    "add r6, r18\n\t" "adc r7, r19\n\t" "adc r8, r20\n\t" "adc r9, r21\n\t"

#define UK_CONTROLLER_STEP_ASM \
    /* ---- ref = clamp(in.ref_rate_q16, 2^30 - 1) ---- */ \
    "ld r18, Z\n\t" "ldd r19, Z+1\n\t" "ldd r20, Z+2\n\t" "ldd r21, Z+3\n\t" \
    "mov r0, r21\n\t" "lsl r0\n\t" "eor r0, r21\n\t"   /* bit 7: bit 30 xor bit 31 */ \
    "brmi 2f\n\t" \
    "cp r18, r1\n\t" "cpc r19, r1\n\t" "cpc r20, r1\n\t" "ldi r24, 0xC0\n\t" "cpc r21, r24\n\t" \
    "brne 3f\n\t" \
    "ldi r18, 1\n\t" "rjmp 3f\n"                       /* -2^30 -> -(2^30 - 1) */ \
    "2:\n\t" \
    "sbrc r21, 7\n\t" "rjmp 4f\n\t" \
    "ldi r18, 0xFF\n\t" "ldi r19, 0xFF\n\t" "ldi r20, 0xFF\n\t" "ldi r21, 0x3F\n\t" "rjmp 3f\n" \
    "4:\n\t" \
    "ldi r18, 0x01\n\t" "ldi r19, 0\n\t" "ldi r20, 0\n\t" "ldi r21, 0xC0\n" \
    "3:\n\t" \
    /* ---- e_rate8 = sat16(i32(ref - meas_rate_q16) >> 8) -> r2:r3 ---- */ \
    "movw r12, r18\n\t" "movw r14, r20\n\t" \
    "ldd r0, Z+12\n\t" "sub r12, r0\n\t" "ldd r0, Z+13\n\t" "sbc r13, r0\n\t" \
    "ldd r0, Z+14\n\t" "sbc r14, r0\n\t" "ldd r0, Z+15\n\t" "sbc r15, r0\n\t" \
    "mov r2, r13\n\t" "mov r3, r14\n\t" \
    "mov r0, r14\n\t" "lsl r0\n\t" "sbc r0, r0\n\t"    /* sign of byte 2 */ \
    "cp r0, r15\n\t" "breq 5f\n\t" \
    "ldi r24, 0xFF\n\t" "mov r2, r24\n\t" "ldi r24, 0x7F\n\t" "mov r3, r24\n\t" \
    "sbrs r15, 7\n\t" "rjmp 5f\n\t" \
    "clr r2\n\t" "ldi r24, 0x80\n\t" "mov r3, r24\n" \
    "5:\n\t" \
    /* ---- e_pos4 = sat16(i32(ref_pos_q16 - (meas_counts << 16)) >> 12) -> r4:r5 ---- */ \
    "ldd r13, Z+5\n\t" "ldd r14, Z+6\n\t" "ldd r15, Z+7\n\t" \
    "ldd r0, Z+8\n\t" "sub r14, r0\n\t" "ldd r0, Z+9\n\t" "sbc r15, r0\n\t" \
    "mov r24, r15\n\t" "asr r24\n\t" "asr r24\n\t" "asr r24\n\t" \
    "subi r24, 0xFF\n\t" "cpi r24, 2\n\t" "brsh 6f\n\t"   /* bits 31..27 not all equal */ \
    "mov r24, r13\n\t" "swap r24\n\t" "andi r24, 0x0F\n\t" \
    "mov r25, r14\n\t" "swap r25\n\t" "mov r16, r25\n\t" "andi r25, 0xF0\n\t" "or r24, r25\n\t" \
    "andi r16, 0x0F\n\t" \
    "mov r25, r15\n\t" "swap r25\n\t" "andi r25, 0xF0\n\t" "or r16, r25\n\t" \
    "mov r4, r24\n\t" "mov r5, r16\n\t" "rjmp 7f\n" \
    "6:\n\t" \
    "ldi r24, 0xFF\n\t" "mov r4, r24\n\t" "ldi r24, 0x7F\n\t" "mov r5, r24\n\t" \
    "sbrs r15, 7\n\t" "rjmp 7f\n\t" \
    "clr r4\n\t" "ldi r24, 0x80\n\t" "mov r5, r24\n" \
    "7:\n\t" \
    /* ---- u = (ff * ref) >> 32 -> r6-r9 (gains from here on) ---- */ \
    "movw r30, r22\n\t" \
    UK_C_GAIN("12", "13", "14", "15") \
    "clr r25\n\t" \
    UK_ASM_MUL_Q16_Q16("r12", "r13", "r14", "r15", "r18", "r19", "r20", "r21", \
                       "r16", "r17", "r24", "r6", "r7", "r8", "r9", "r25") \
    /* ---- u += deadband if ref > 0, -= if ref < 0 ---- */ \
    "ldd r12, Z+16\n\t" "ldd r13, Z+17\n\t" \
    "clr r14\n\t" "sbrc r13, 7\n\t" "com r14\n\t" \
    "sbrc r21, 7\n\t" "rjmp 2f\n\t" \
    "mov r0, r18\n\t" "or r0, r19\n\t" "or r0, r20\n\t" "or r0, r21\n\t" "breq 3f\n\t" \
    "add r6, r12\n\t" "adc r7, r13\n\t" "adc r8, r14\n\t" "adc r9, r14\n\t" "rjmp 3f\n" \
    "2:\n\t" \
    "sub r6, r12\n\t" "sbc r7, r13\n\t" "sbc r8, r14\n\t" "sbc r9, r14\n" \
    "3:\n\t" \
    /* ---- integrator: held while saturated the way e_rate8 pushes; clamp(I8 + e_rate8, IL8) ---- */ \
    "ld r18, X+\n\t" "ld r19, X+\n\t" "ld r20, X+\n\t" "ld r21, X+\n\t" "ld r24, X\n\t" \
    "tst r24\n\t" "breq 4f\n\t" "brmi 5f\n\t" \
    "sbrc r3, 7\n\t" "rjmp 4f\n\t"                       /* sat > 0, e < 0: integrate */ \
    "mov r0, r2\n\t" "or r0, r3\n\t" "breq 4f\n\t" "rjmp 6f\n" /* e > 0: hold */ \
    "5:\n\t" \
    "sbrc r3, 7\n\t" "rjmp 6f\n"                          /* sat < 0, e < 0: hold */ \
    "4:\n\t" \
    "clr r0\n\t" "sbrc r3, 7\n\t" "com r0\n\t" \
    "add r18, r2\n\t" "adc r19, r3\n\t" "adc r20, r0\n\t" "adc r21, r0\n\t" \
    "cpi r18, 0xF1\n\t" "ldi r25, 0xFF\n\t" "cpc r19, r25\n\t" "ldi r25, 0x07\n\t" "cpc r20, r25\n\t" \
    "cpc r21, r1\n\t" "brlt 7f\n\t"                      /* I < 524273 */ \
    "ldi r18, 0xF0\n\t" "ldi r19, 0xFF\n\t" "ldi r20, 0x07\n\t" "ldi r21, 0\n\t" "rjmp 8f\n" \
    "7:\n\t" \
    "cpi r18, 0x10\n\t" "cpc r19, r1\n\t" "ldi r25, 0xF8\n\t" "cpc r20, r25\n\t" "ldi r25, 0xFF\n\t" \
    "cpc r21, r25\n\t" "brge 8f\n\t"                     /* I >= -524272 */ \
    "ldi r18, 0x10\n\t" "ldi r19, 0\n\t" "ldi r20, 0xF8\n\t" "ldi r21, 0xFF\n" \
    "8:\n\t" \
    "st -X, r21\n\t" "st -X, r20\n\t" "st -X, r19\n\t" "st -X, r18\n\t" "rjmp 9f\n" \
    "6:\n\t" \
    "sbiw r26, 4\n" \
    "9:\n\t" \
    /* I4 = I8 >> 4 (|I8| <= 524272, so it fits 16 bits): bits 4..19 -> r10:r11 */ \
    "mov r10, r18\n\t" "swap r10\n\t" "mov r24, r10\n\t" "andi r24, 0x0F\n\t" \
    "mov r25, r19\n\t" "swap r25\n\t" "mov r16, r25\n\t" "andi r25, 0xF0\n\t" "or r24, r25\n\t" \
    "mov r10, r24\n\t" \
    "andi r16, 0x0F\n\t" "mov r25, r20\n\t" "swap r25\n\t" "andi r25, 0xF0\n\t" "or r16, r25\n\t" \
    "mov r11, r16\n\t" \
    /* ---- u += (kp * e_rate8) >> 24 ---- */ \
    UK_C_GAIN("0", "1", "2", "3") \
    UK_C_SHORT("r2", "r3") \
    "clr r0\n\t" "sbrc r21, 7\n\t" "com r0\n\t" \
    "add r6, r19\n\t" "adc r7, r20\n\t" "adc r8, r21\n\t" "adc r9, r0\n\t" \
    /* ---- u += (ki * (I8 >> 4)) >> 20 ---- */ \
    UK_C_GAIN("4", "5", "6", "7") \
    UK_C_SHORT("r10", "r11") \
    UK_C_ADD_SHR4 \
    /* ---- u += (kx * e_pos4) >> 20 ---- */ \
    UK_C_GAIN("8", "9", "10", "11") \
    UK_C_SHORT("r4", "r5") \
    UK_C_ADD_SHR4 \
    /* ---- sat_dir and pwm = clamp(u, pwm_limit) ---- */ \
    "ldd r12, Z+18\n\t" "ldd r13, Z+19\n\t" \
    "cp r12, r6\n\t" "cpc r13, r7\n\t" "cpc r1, r8\n\t" "cpc r1, r9\n\t" "brge 2f\n\t" \
    "movw r24, r12\n\t" "ldi r16, 1\n\t" "rjmp 4f\n" \
    "2:\n\t" \
    "clr r14\n\t" "clr r15\n\t" "sub r14, r12\n\t" "sbc r15, r13\n\t" \
    "clr r17\n\t" "sbrc r15, 7\n\t" "com r17\n\t" \
    "cp r6, r14\n\t" "cpc r7, r15\n\t" "cpc r8, r17\n\t" "cpc r9, r17\n\t" "brge 3f\n\t" \
    "movw r24, r14\n\t" "ldi r16, 0xFF\n\t" "rjmp 4f\n" \
    "3:\n\t" \
    "movw r24, r6\n\t" "clr r16\n" \
    "4:\n\t" \
    "adiw r26, 4\n\t" "st X, r16\n\t"

#endif  // UK_CONTROLLER_AVR_H
