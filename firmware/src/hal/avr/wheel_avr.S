; Why this file exists: the control tick must stay within 2,000 cycles on the ATmega328P, and
; the portable C++ of both wheels does not. Measured on the simavr robot (bench/tick_cycles.py,
; the circle mission, uno image): with core/wheel.cpp's tick_wheels_portable() compiled instead
; (make UK_WHEEL_ASM=0) a tick takes mean 3,813 / max 4,296 cycles (own code 3,778 / 4,135) and
; the image 15,758 B of flash; with this routine mean 1,561 / max 1,796 (own 1,550 / 1,773) and
; 15,242 B. It must equal uk::tick_wheels_portable() (core/wheel.cpp) in every byte it writes,
; which tests/avr/wheel_check.cpp checks on simavr over 50,000 ticks (`make test`).
;
; The control tick of both wheels in AVR assembly: executor integration, encoder measurement and
; the controller, bit for bit what wheel.cpp's tick_wheels_portable() does in C++ (the controller
; arithmetic is firmware/README.md, "Controller arithmetic"). tests/avr/wheel_check.cpp runs both
; on simavr and compares every field they write.
;
; void uk_tick_wheels(WheelRun* wheels, const int32_t* counts, WheelExecutor* ex)
;   wheels r25:r24 (two WheelRun), counts r23:r22 (two raw latched counts), ex r21:r20 (two
;   WheelExecutor, or 0 when the references are already in wheels[].in: the STOP ramp).
;
; Registers while a wheel is worked on:
;   Z = the WheelRun, Y = its WheelExecutor (or 0), X = its encoder count, T flag = first wheel.
;   A0..A5 (r2..r7): the 48-bit sum of the four products (Q16 PWM), its bytes 2..5 = u.
;   REF (r8..r11): the reference rate, clamped. E8 (r12:r13): rate error, Q8. I4 (r14:r15): the
;   integrator as Q4. E4 (r16..r18): position error, Q4 (saturated to 20 bits). G (r19..r21): a
;   gain (three bytes: every gain is below 2^23). ZERO (r22). r23..r25: temporaries, while multiplying the
;   carry counts C2..C4. r0:r1: MUL's product.
; Each product g x v reads v's bytes as unsigned and takes g back off at v's top byte when v is
; negative (g v = g (v + 2^8n) - g 2^8n).

#if defined(__AVR__) && (!defined(UK_WHEEL_ASM) || UK_WHEEL_ASM)
#include "wheel_layout.h"

#define A0 r2
#define A1 r3
#define A2 r4
#define A3 r5
#define A4 r6
#define A5 r7
#define REF0 r8
#define REF1 r9
#define REF2 r10
#define REF3 r11
#define G0 r19
#define G1 r20
#define G2 r21
#define ZERO r22
#define C2 r23
#define C3 r24
#define C4 r25

; A += a x b at byte k (one macro per k). The carry out of byte k + 1 is counted in C(k + 2)
; (C2..C4, folded into A by FOLD_C) instead of being run up to A5 each time.
.macro MAC0 a, b
    mul \a, \b
    add A0, r0
    adc A1, r1
    adc C2, ZERO
.endm
.macro MAC1 a, b
    mul \a, \b
    add A1, r0
    adc A2, r1
    adc C3, ZERO
.endm
.macro MAC2 a, b
    mul \a, \b
    add A2, r0
    adc A3, r1
    adc C4, ZERO
.endm
.macro MAC3 a, b
    mul \a, \b
    add A3, r0
    adc A4, r1
    adc A5, ZERO
.endm
.macro MAC4 a, b
    mul \a, \b
    add A4, r0
    adc A5, r1
.endm

; G = the three low bytes of the 32-bit gain at Z + off.
.macro LOAD_G off
    ldd G0, Z + \off
    ldd G1, Z + \off + 1
    ldd G2, Z + \off + 2
.endm

; A += G x (signed 16-bit vh:vl).
.macro MUL_G_S16 vl, vh
    MAC0 G0, \vl
    MAC1 G1, \vl
    MAC2 G2, \vl
    MAC1 G0, \vh
    MAC2 G1, \vh
    MAC3 G2, \vh
    sbrs \vh, 7
    rjmp 1f
    sub A2, G0
    sbc A3, G1
    sbc A4, G2
    sbc A5, ZERO
1:
.endm

; A += G x (signed 24-bit v2:v1:v0).
.macro MUL_G_S24 v0, v1, v2
    MAC0 G0, \v0
    MAC1 G1, \v0
    MAC2 G2, \v0
    MAC1 G0, \v1
    MAC2 G1, \v1
    MAC3 G2, \v1
    MAC2 G0, \v2
    MAC3 G1, \v2
    MAC4 G2, \v2
    sbrs \v2, 7
    rjmp 1f
    sub A3, G0
    sbc A4, G1
    sbc A5, G2
1:
.endm

; Eight consecutive bytes at Y + off into (LDD8) or from (STD8) eight registers, low byte first.
.macro LDD8 a0, a1, a2, a3, a4, a5, a6, a7, off
    ldd \a0, Y + \off
    ldd \a1, Y + \off + 1
    ldd \a2, Y + \off + 2
    ldd \a3, Y + \off + 3
    ldd \a4, Y + \off + 4
    ldd \a5, Y + \off + 5
    ldd \a6, Y + \off + 6
    ldd \a7, Y + \off + 7
.endm
.macro STD8 a0, a1, a2, a3, a4, a5, a6, a7, off
    std Y + \off, \a0
    std Y + \off + 1, \a1
    std Y + \off + 2, \a2
    std Y + \off + 3, \a3
    std Y + \off + 4, \a4
    std Y + \off + 5, \a5
    std Y + \off + 6, \a6
    std Y + \off + 7, \a7
.endm

; a += b, 64 bits in eight registers each, low byte first.
.macro ADD8 a0, a1, a2, a3, a4, a5, a6, a7, b0, b1, b2, b3, b4, b5, b6, b7
    add \a0, \b0
    adc \a1, \b1
    adc \a2, \b2
    adc \a3, \b3
    adc \a4, \b4
    adc \a5, \b5
    adc \a6, \b6
    adc \a7, \b7
.endm

    .section .text.uk_tick_wheels, "ax", @progbits
    .global uk_tick_wheels
    .type uk_tick_wheels, @function
uk_tick_wheels:
    push r2
    push r3
    push r4
    push r5
    push r6
    push r7
    push r8
    push r9
    push r10
    push r11
    push r12
    push r13
    push r14
    push r15
    push r16
    push r17
    push r28
    push r29
    movw r30, r24
    movw r26, r22
    movw r28, r20
    clr ZERO
    set

.Lwheel:
    ; ---- setpoint: the executor's (D += J, R += D, P += R), or the one in wheels[].in ----
    cp r28, ZERO
    cpc r29, ZERO
    brne .Lintegrate
    ldd REF0, Z + UK_WR_REF_RATE
    ldd REF1, Z + UK_WR_REF_RATE + 1
    ldd REF2, Z + UK_WR_REF_RATE + 2
    ldd REF3, Z + UK_WR_REF_RATE + 3
    ldd r16, Z + UK_WR_REF_POS
    ldd r17, Z + UK_WR_REF_POS + 1
    ldd r18, Z + UK_WR_REF_POS + 2
    ldd r19, Z + UK_WR_REF_POS + 3
    rjmp .Lmeasure
.Lintegrate:
    LDD8 r14, r15, r16, r17, r18, r19, r20, r21, 16     ; D
    LDD8 r6, r7, r8, r9, r10, r11, r12, r13, 24         ; J
    ADD8 r14, r15, r16, r17, r18, r19, r20, r21, r6, r7, r8, r9, r10, r11, r12, r13
    STD8 r14, r15, r16, r17, r18, r19, r20, r21, 16     ; D += J
    LDD8 r6, r7, r8, r9, r10, r11, r12, r13, 8          ; R
    ADD8 r6, r7, r8, r9, r10, r11, r12, r13, r14, r15, r16, r17, r18, r19, r20, r21
    STD8 r6, r7, r8, r9, r10, r11, r12, r13, 8          ; R += D
    LDD8 r14, r15, r16, r17, r18, r19, r20, r21, 0      ; P
    ADD8 r14, r15, r16, r17, r18, r19, r20, r21, r6, r7, r8, r9, r10, r11, r12, r13
    STD8 r14, r15, r16, r17, r18, r19, r20, r21, 0      ; P += R
    ; in.ref_rate = R bytes 2..5 (already REF), in.ref_pos = P bytes 3..6 (r17..r20, Q8), kept
    ; in r16..r19 as the other path has them
    std Z + UK_WR_REF_RATE, REF0
    std Z + UK_WR_REF_RATE + 1, REF1
    std Z + UK_WR_REF_RATE + 2, REF2
    std Z + UK_WR_REF_RATE + 3, REF3
    std Z + UK_WR_REF_POS, r17
    std Z + UK_WR_REF_POS + 1, r18
    std Z + UK_WR_REF_POS + 2, r19
    std Z + UK_WR_REF_POS + 3, r20
    mov r16, r17
    mov r17, r18
    mov r18, r19
    mov r19, r20

.Lmeasure:
    ; ---- delta (r20, r21, r24, r25) = count - counts_prev, negated for an inverted encoder ----
    ld r20, X+
    ld r21, X+
    ld r24, X+
    ld r25, X+
    ldd r23, Z + UK_WR_COUNTS_PREV
    std Z + UK_WR_COUNTS_PREV, r20
    sub r20, r23
    ldd r23, Z + UK_WR_COUNTS_PREV + 1
    std Z + UK_WR_COUNTS_PREV + 1, r21
    sbc r21, r23
    ldd r23, Z + UK_WR_COUNTS_PREV + 2
    std Z + UK_WR_COUNTS_PREV + 2, r24
    sbc r24, r23
    ldd r23, Z + UK_WR_COUNTS_PREV + 3
    std Z + UK_WR_COUNTS_PREV + 3, r25
    sbc r25, r23
    ldd r23, Z + UK_WR_INVERT
    sbrs r23, 0
    rjmp 2f
    com r25
    com r24
    com r21
    neg r20
    sbci r21, 0xFF
    sbci r24, 0xFF
    sbci r25, 0xFF
2:
    mov r23, r20
    or r23, r21
    or r23, r24
    or r23, r25
    cpse r23, ZERO
    ldi r23, 1
    std Z + UK_WR_MOVED, r23
    ; in.meas_counts += delta (bytes 0..2 kept in r12, r13, r2); in.meas_rate = delta << 16
    ldd r12, Z + UK_WR_MEAS_COUNTS
    add r12, r20
    std Z + UK_WR_MEAS_COUNTS, r12
    ldd r13, Z + UK_WR_MEAS_COUNTS + 1
    adc r13, r21
    std Z + UK_WR_MEAS_COUNTS + 1, r13
    ldd r2, Z + UK_WR_MEAS_COUNTS + 2
    adc r2, r24
    std Z + UK_WR_MEAS_COUNTS + 2, r2
    ldd r23, Z + UK_WR_MEAS_COUNTS + 3
    adc r23, r25
    std Z + UK_WR_MEAS_COUNTS + 3, r23
    std Z + UK_WR_MEAS_RATE, ZERO
    std Z + UK_WR_MEAS_RATE + 1, ZERO
    std Z + UK_WR_MEAS_RATE + 2, r20
    std Z + UK_WR_MEAS_RATE + 3, r21

    ; ---- E4 (r16..r18) = sat20((ref_pos - (meas_counts << 8)) >> 4), ref_pos (Q8) in r16..r19:
    ; the 32-bit difference d, then d >> 4 when it fits 20 bits (bits 23..31 of d all equal),
    ; else 2^19 - 1 or -2^19 by the sign of d ----
    sub r17, r12
    sbc r18, r13
    sbc r19, r2
    mov r23, r18
    lsl r23
    sbc r23, r23
    cp r23, r19
    breq 21f
    ldi r16, 0xFF
    ldi r17, 0xFF
    ldi r18, 0x07
    sbrs r19, 7
    rjmp 22f
    ldi r16, 0x00
    ldi r17, 0x00
    ldi r18, 0xF8
    rjmp 22f
21:
    swap r16
    andi r16, 0x0F
    swap r17
    mov r23, r17
    andi r23, 0xF0
    or r16, r23
    andi r17, 0x0F
    swap r18
    mov r23, r18
    andi r23, 0xF0
    or r17, r23
    andi r18, 0x0F
    swap r19
    andi r19, 0xF0
    or r18, r19
22:
    ; ---- follow_over = 1 when the limit L (3 bytes, 0: no check) is set and E4 > L or E4 < -L ----
    ldd r23, Z + UK_WR_FOLLOW_LIMIT
    ldd r24, Z + UK_WR_FOLLOW_LIMIT + 1
    ldd r25, Z + UK_WR_FOLLOW_LIMIT + 2
    clr r19
    mov r0, r23
    or r0, r24
    or r0, r25
    breq 24f
    cp r23, r16
    cpc r24, r17
    cpc r25, r18
    brlt 23f
    add r23, r16
    adc r24, r17
    adc r25, r18
    brpl 24f
23:
    ldi r19, 1
24:
    std Z + UK_WR_FOLLOW_OVER, r19

    ; ---- REF = clamp(ref, 2^30 - 1), but -2^30 is kept: it gives the same E8, REF >> 8 and sign
    ; as -(2^30 - 1) (their low bytes differ, and no result reads REF0 but the sign test) ----
    mov r0, REF3
    lsl r0
    eor r0, REF3
    brpl 5f
    sbrc REF3, 7
    rjmp 4f
    ldi r23, 0xFF
    mov REF0, r23
    mov REF1, r23
    mov REF2, r23
    ldi r23, 0x3F
    mov REF3, r23
    rjmp 5f
4:
    ldi r23, 0x01
    mov REF0, r23
    mov REF1, ZERO
    mov REF2, ZERO
    ldi r23, 0xC0
    mov REF3, r23
5:

    ; ---- E8 (r12:r13) = sat16((REF - (delta << 16)) >> 8) ----
    mov r12, REF1
    mov r13, REF2
    sub r13, r20
    mov r23, REF3
    sbc r23, r21
    mov r24, r13
    lsl r24
    sbc r24, r24
    cp r24, r23
    breq 6f
    ldi r24, 0xFF
    mov r12, r24
    ldi r24, 0x7F
    mov r13, r24
    sbrs r23, 7
    rjmp 6f
    clr r12
    ldi r24, 0x80
    mov r13, r24
6:

    ; ---- integrator (r19..r21, 24 bits): held while saturated the way E8 pushes, else clamped ----
    ldd r19, Z + UK_WR_INTEGRAL
    ldd r20, Z + UK_WR_INTEGRAL + 1
    ldd r21, Z + UK_WR_INTEGRAL + 2
    ldd r23, Z + UK_WR_SAT_DIR
    tst r23
    breq 7f
    brmi 8f
    sbrc r13, 7
    rjmp 7f
    mov r24, r12
    or r24, r13
    breq 7f
    rjmp 9f
8:
    sbrc r13, 7
    rjmp 9f
7:
    clr r24
    sbrc r13, 7
    com r24
    add r19, r12
    adc r20, r13
    adc r21, r24
    cpi r19, 0xF1
    ldi r24, 0xFF
    cpc r20, r24
    ldi r24, 0x07
    cpc r21, r24
    brlt 10f
    ldi r19, 0xF0
    ldi r20, 0xFF
    ldi r21, 0x07
    rjmp 11f
10:
    cpi r19, 0x10
    cpc r20, ZERO
    ldi r24, 0xF8
    cpc r21, r24
    brge 11f
    ldi r19, 0x10
    ldi r20, 0x00
    ldi r21, 0xF8
11:
    std Z + UK_WR_INTEGRAL, r19
    std Z + UK_WR_INTEGRAL + 1, r20
    std Z + UK_WR_INTEGRAL + 2, r21
    mov r24, r21
    lsl r24
    sbc r24, r24
    std Z + UK_WR_INTEGRAL + 3, r24
9:
    ; I4 (r14:r15) = integrator >> 4
    mov r24, r19
    swap r24
    andi r24, 0x0F
    mov r23, r20
    swap r23
    mov r25, r23
    andi r23, 0xF0
    or r24, r23
    mov r14, r24
    andi r25, 0x0F
    mov r23, r21
    swap r23
    andi r23, 0xF0
    or r25, r23
    mov r15, r25

    ; ---- A = FF x (REF >> 8) + KP x E8 + KI x I4 + KX x E4, REF >> 8 = REF bytes 1..3 ----
    clr C2
    clr C3
    clr C4
    LOAD_G UK_WR_FF
    mul G0, REF1
    movw A0, r0
    mul G1, REF2
    movw A2, r0
    mul G2, REF3
    movw A4, r0
    MAC1 G0, REF2
    MAC1 G1, REF1
    MAC2 G0, REF3
    MAC2 G2, REF1
    MAC3 G1, REF3
    MAC3 G2, REF2
    sbrs REF3, 7
    rjmp 12f
    sub A3, G0
    sbc A4, G1
    sbc A5, G2
12:
    LOAD_G UK_WR_KP
    MUL_G_S16 r12, r13
    LOAD_G UK_WR_KI
    MUL_G_S16 r14, r15
    LOAD_G UK_WR_KX
    MUL_G_S24 r16, r17, r18
    add A2, C2
    adc A3, C3
    adc A4, C4
    adc A5, ZERO
    ; ---- A += deadband << 16 towards the sign of REF (none when REF is 0) ----
    ldd r23, Z + UK_WR_DEADBAND
    ldd r24, Z + UK_WR_DEADBAND + 1
    sbrc REF3, 7
    rjmp 13f
    mov r25, REF0
    or r25, REF1
    or r25, REF2
    or r25, REF3
    breq 14f
    add A2, r23
    adc A3, r24
    adc A4, ZERO
    adc A5, ZERO
    rjmp 14f
13:
    sub A2, r23
    sbc A3, r24
    sbc A4, ZERO
    sbc A5, ZERO
14:

    ; ---- u = A >> 16 (A2..A5): sat_dir, pwm = clamp(u, pwm_limit) ----
    ldd r23, Z + UK_WR_LIMIT
    ldd r24, Z + UK_WR_LIMIT + 1
    cp r23, A2
    cpc r24, A3
    cpc ZERO, A4
    cpc ZERO, A5
    brge 15f
    mov A2, r23
    mov A3, r24
    ldi r25, 1
    rjmp 17f
15:
    clr r19
    clr r20
    sub r19, r23
    sbc r20, r24
    sbc r21, r21
    cp A2, r19
    cpc A3, r20
    cpc A4, r21
    cpc A5, r21
    brge 16f
    mov A2, r19
    mov A3, r20
    ldi r25, 0xFF
    rjmp 17f
16:
    ldi r25, 0
17:
    std Z + UK_WR_SAT_DIR, r25
    std Z + UK_WR_PWM, A2
    std Z + UK_WR_PWM + 1, A3
    ; ---- duty = |pwm| x 25 / 32 (= x 200 / 256, floor), negative when the sign of pwm and the
    ; motor polarity bit differ ----
    movw r24, A2
    sbrs r25, 7
    rjmp 19f
    com r25
    neg r24
    sbci r25, 0xFF
19:
    ldi r23, 200
    mul r24, r23
    mov r20, r1
    mul r25, r23
    add r20, r0
    mov r21, r1
    adc r21, ZERO
    ldd r23, Z + UK_WR_INVERT
    ldi r24, 2
    sbrc A3, 7
    eor r23, r24
    sbrs r23, 1
    rjmp 20f
    com r21
    neg r20
    sbci r21, 0xFF
20:
    std Z + UK_WR_DUTY, r20
    std Z + UK_WR_DUTY + 1, r21

    ; ---- the next wheel ----
    brtc .Ldone
    clt
    adiw r30, UK_WR_SIZE
    cp r28, ZERO
    cpc r29, ZERO
    breq 18f
    adiw r28, UK_WE_SIZE
18:
    rjmp .Lwheel

.Ldone:
    clr r1
    pop r29
    pop r28
    pop r17
    pop r16
    pop r15
    pop r14
    pop r13
    pop r12
    pop r11
    pop r10
    pop r9
    pop r8
    pop r7
    pop r6
    pop r5
    pop r4
    pop r3
    pop r2
    ret
    .size uk_tick_wheels, . - uk_tick_wheels

#endif
