; Why this file exists: the serial interrupts wait while the control tick runs, the encoder edges
; cannot (an edge held back is an edge lost), so every edge that falls in a tick lengthens it. The
; C++ handler of encoder.cpp (make UK_ENCODER_ASM=0) takes 134 cycles an edge with its entry and
; return: on the circle a tick of 1,771 cycles of its own that two edges fell into spanned 2,038,
; over the 2,000-cycle budget. This one takes 61-81 (tests/avr/encoder_check.cpp prints them): two
; edges add at most 162 (bench/tick_cycles.py: span max 1,849, own 1,783). It also samples the pins
; faster: 109,600 counts/s a wheel are counted exactly (87,200 before; bench/encoder_rate.py).
;
; It equals encoder.cpp's C++ handler of two-channel encoders:
;   pins = UK_ENC_PIN;  changed = prev ^ pins;  prev = pins;
;   for each wheel w: steps[w] += QUAD_DELTA[prev AB << 2 | current AB];
;                     if (both of w's channels changed) overrun |= 1 << w;
; with the two wheels' decoding done by one lookup in a 256-byte table indexed by the previous
; and the current sample of the four encoder pins (a nibble each, contiguous on every board).
; tests/avr/encoder_check.cpp drives the pins through all 256 transitions on simavr and checks
; the counts and flags against QUAD_DELTA (`make test`).

#if defined(__AVR__)
#include <avr/io.h>

#include "board_config.h"
#endif

#if defined(__AVR__) && UK_ENCODER_CHANNELS == 2 && UK_ENCODER_ASM
    .file "encoder_avr.S"  ; the local symbols' file, not the object's path (reproducible ELF)

#if UK_ENC_RIGHT_A != UK_ENC_LEFT_A + 1 || UK_ENC_LEFT_B != UK_ENC_LEFT_A + 2 || \
    UK_ENC_RIGHT_B != UK_ENC_LEFT_A + 3
#error "encoder_avr.S: the encoder pins must be left A, right A, left B, right B in one nibble"
#endif

; The table's byte for sample `prev` -> `cur` (nibbles: bit 0 left A, 1 right A, 2 left B, 3 right
; B). A wheel's phase (A, B) -> 2 A + (A ^ B) counts 0, 1, 2, 3 along +1 steps (00 01 11 10, as
; QUAD_DELTA); d = (phase now - phase before) mod 4 is 1 (+1), 3 (-1), 2 (both channels changed:
; an edge missed) or 0. Bits of the entry: 0 left missed, 1 right missed, 4 left +1, 5 left -1,
; 6 right +1, 7 right -1.
#define PHASE(n, a, b) (((((n) >> (a)) & 1) << 1) | ((((n) >> (a)) ^ ((n) >> (b))) & 1))
#define DIFF(p, c, a, b) ((PHASE(c, a, b) - PHASE(p, a, b)) & 3)
#define PLUS(d) ((d) & 1 & ~((d) >> 1))
#define MINUS(d) ((d) & ((d) >> 1) & 1)
#define MISSED(d) (((d) >> 1) & 1 & ~(d))
#define WHEEL(d, miss_bit, plus_bit) \
    ((MISSED(d) << (miss_bit)) | (PLUS(d) << (plus_bit)) | (MINUS(d) << ((plus_bit) + 1)))
#define ENTRY(i) \
    (WHEEL(DIFF((i) >> 4, (i) & 15, 0, 2), 0, 4) | WHEEL(DIFF((i) >> 4, (i) & 15, 1, 3), 1, 6))

    .section .progmem.uk_quad_table, "a", @progbits
    .type uk_quad_table, @object
uk_quad_table:
    i = 0
    .rept 256
    .byte ENTRY(i)
    i = i + 1
    .endr
    .size uk_quad_table, 256

; Encoder edges (the pin-change vector of the encoder pins): x4 decoding of both wheels.
; r24: the table entry; r25: the sample; Z: the table, then a wheel's steps.
    .section .text.uk_encoder_isr, "ax", @progbits
    .global UK_ENC_VECT
    .type UK_ENC_VECT, @function
UK_ENC_VECT:
    push r24
    in r24, _SFR_IO_ADDR(SREG)
    push r24
    push r25
    push r30
    push r31
    lds r25, _SFR_MEM_ADDR(UK_ENC_PIN)  ; sample the pins first
#if UK_ENC_LEFT_A >= 1
    lsr r25
#endif
#if UK_ENC_LEFT_A >= 2
    lsr r25
#endif
#if UK_ENC_LEFT_A >= 3
#error "encoder_avr.S: shift the pins down from bit UK_ENC_LEFT_A"
#endif
    andi r25, 0x0F                      ; the current nibble
    lds r30, uk_enc_prev                ; the previous one, as its high nibble
    or r30, r25
    swap r25
    sts uk_enc_prev, r25
    ldi r31, 0
    subi r30, lo8(-(uk_quad_table))
    sbci r31, hi8(-(uk_quad_table))
    lpm r24, Z
    mov r25, r24
    andi r25, 0x03
    breq 1f                             ; no edge missed
    lds r30, uk_enc_overrun
    or r30, r25
    sts uk_enc_overrun, r30
1:  mov r25, r24
    andi r25, 0x30
    breq 2f                             ; the left wheel did not move
    lds r30, uk_enc_steps
    lds r31, uk_enc_steps + 1
    sbrc r24, 4
    adiw r30, 1
    sbrc r24, 5
    sbiw r30, 1
    sts uk_enc_steps + 1, r31
    sts uk_enc_steps, r30
2:  andi r24, 0xC0
    breq 3f                             ; the right wheel did not move
    lds r30, uk_enc_steps + 2
    lds r31, uk_enc_steps + 3
    sbrc r24, 6
    adiw r30, 1
    sbrc r24, 7
    sbiw r30, 1
    sts uk_enc_steps + 3, r31
    sts uk_enc_steps + 2, r30
3:  pop r31
    pop r30
    pop r25
    pop r24
    out _SFR_IO_ADDR(SREG), r24
    pop r24
    reti
    .size UK_ENC_VECT, . - UK_ENC_VECT

#endif
