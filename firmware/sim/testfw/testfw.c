/* Harness test firmware for the ATmega328P (bare avr-libc): exercises every harness feature the
 * real firmware uses, with the project's pin map.
 *   Timer1 fast PWM mode 14 (ICR1 = TOP, 20 kHz) on OC1A (left) / OC1B (right), direction pins
 *   PB0/PD7 (left IN1/IN2) and PB3/PB4 (right IN1/IN2); x4 quadrature on PD2..PD5 by pin-change
 *   interrupt; a 100 Hz Timer2 CTC tick that holds the scope pin PC0 high around a busy loop;
 *   USART0 at 115200 (U2X) with RX and TX interrupts; EEPROM.
 * Line commands (reply "ok" unless stated):
 *   pwm L R      signed duty in 1/TOP units (|v| <= TOP); 0 and TOP use the PORT bit
 *   top N        PWM period in timer counts (ICR1 = N - 1)
 *   cnt          reply "L R" encoder counts
 *   ticks        reply the tick count
 *   busy N       tick work: _delay_loop_2(N), 4 N cycles
 *   ew A V / er A / ewn A N V   EEPROM write byte, read byte (reply value), write V to N bytes
 *   stby B       drive STBY (PD6) high (1) or low (0)
 *   reset        reply "ok", then let the watchdog reset the MCU
 *   halt         reply "ok", then sleep with interrupts off (simavr ends the run)
 *   echo         from now on echo every byte back
 * At boot the busy count is read from EEPROM bytes 0..1 (little endian) unless erased (0xFFFF). */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <util/delay_basic.h>

#define RING 128

static volatile uint8_t rx_buf[RING], tx_buf[RING];
static volatile uint8_t rx_head, rx_tail, tx_head, tx_tail;
static volatile int32_t counts[2];
static volatile uint32_t ticks;
static volatile uint16_t busy_iterations = 1;
static uint16_t top_counts = 800;
static uint8_t last_phase[2];

/* x4 decode: delta[(old << 2) | new] for states A<<1|B; forward is (A,B) 00, 01, 11, 10. */
static const int8_t quad_delta[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};

/* State (A << 1 | B) of one wheel from a PIND sample. */
static uint8_t phase_of(uint8_t pind, uint8_t wheel)
{
    uint8_t a = (pind >> (2 + wheel)) & 1u;
    uint8_t b = (pind >> (4 + wheel)) & 1u;
    return (uint8_t)((a << 1) | b);
}

/* Encoder edges on PD2..PD5. */
ISR(PCINT2_vect)
{
    uint8_t pind = PIND;
    for (uint8_t w = 0; w < 2; w++) {
        uint8_t ph = phase_of(pind, w);
        counts[w] += quad_delta[(last_phase[w] << 2) | ph];
        last_phase[w] = ph;
    }
}

/* Control tick: scope pin high around a known busy loop. */
ISR(TIMER2_COMPA_vect)
{
    PORTC |= _BV(PC0);
    _delay_loop_2(busy_iterations);
    PORTC &= (uint8_t)~_BV(PC0);
    ticks++;
}

/* Received byte into the RX ring (dropped when full, as a real ring would). */
ISR(USART_RX_vect)
{
    uint8_t c = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1) % RING);
    if (next != rx_tail) {
        rx_buf[rx_head] = c;
        rx_head = next;
    }
}

/* Next byte from the TX ring to the UART. */
ISR(USART_UDRE_vect)
{
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)((tx_tail + 1) % RING);
}

/* Queue one byte for transmission, waiting while the ring is full. */
static void put_byte(uint8_t c)
{
    uint8_t next = (uint8_t)((tx_head + 1) % RING);
    while (next == tx_tail) {}
    tx_buf[tx_head] = c;
    tx_head = next;
    UCSR0B |= _BV(UDRIE0);
}

/* Blocking read of one received byte. */
static uint8_t get_byte(void)
{
    while (rx_head == rx_tail) {}
    uint8_t c = rx_buf[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1) % RING);
    return c;
}

/* Send a string. */
static void put_str(const char *s)
{
    while (*s) put_byte((uint8_t)*s++);
}

/* Send a signed decimal number. */
static void put_int(int32_t v)
{
    char digits[12];
    uint8_t n = 0;
    uint32_t u = v < 0 ? (uint32_t)(-v) : (uint32_t)v;
    if (v < 0) put_byte('-');
    do {
        digits[n++] = (char)('0' + u % 10u);
        u /= 10u;
    } while (u);
    while (n) put_byte((uint8_t)digits[--n]);
}

/* Parse a signed decimal number from *p, advancing past it and leading spaces. */
static int32_t parse_int(const char **p)
{
    const char *s = *p;
    while (*s == ' ') s++;
    int8_t sign = 1;
    if (*s == '-') {
        sign = -1;
        s++;
    }
    int32_t v = 0;
    while (*s >= '0' && *s <= '9') v = v * 10 + (*s++ - '0');
    *p = s;
    return sign * v;
}

/* True when line starts with the command word cmd followed by a space or the end. */
static uint8_t is_cmd(const char *line, const char *cmd, const char **rest)
{
    while (*cmd)
        if (*line++ != *cmd++) return 0;
    if (*line != ' ' && *line != '\0') return 0;
    *rest = line;
    return 1;
}

/* Apply a signed duty (in 1/TOP) to one motor: direction pins, then OCR or the PORT bit. */
static void set_motor(uint8_t wheel, int32_t v)
{
    uint8_t fwd = v > 0, rev = v < 0;
    uint16_t mag = (uint16_t)(v < 0 ? -v : v);
    if (mag > top_counts) mag = top_counts;
    if (wheel == 0) {
        PORTB = (uint8_t)((PORTB & ~_BV(PB0)) | (fwd ? _BV(PB0) : 0));
        PORTD = (uint8_t)((PORTD & ~_BV(PD7)) | (rev ? _BV(PD7) : 0));
    } else {
        PORTB = (uint8_t)((PORTB & ~(_BV(PB3) | _BV(PB4))) | (fwd ? _BV(PB3) : 0) |
                          (rev ? _BV(PB4) : 0));
    }
    uint8_t com = wheel == 0 ? _BV(COM1A1) : _BV(COM1B1);
    uint8_t pin = wheel == 0 ? _BV(PB1) : _BV(PB2);
    if (mag == 0 || mag == top_counts) {
        TCCR1A &= (uint8_t)~com;
        PORTB = (uint8_t)((PORTB & ~pin) | (mag ? pin : 0));
    } else {
        if (wheel == 0)
            OCR1A = mag - 1;
        else
            OCR1B = mag - 1;
        TCCR1A |= com;
    }
}

/* Echo every received byte forever. */
static void echo_forever(void)
{
    for (;;) put_byte(get_byte());
}

/* Execute one command line. */
static void run_line(const char *line)
{
    const char *r;
    if (is_cmd(line, "pwm", &r)) {
        int32_t l = parse_int(&r);
        int32_t rr = parse_int(&r);
        set_motor(0, l);
        set_motor(1, rr);
    } else if (is_cmd(line, "top", &r)) {
        top_counts = (uint16_t)parse_int(&r);
        ICR1 = top_counts - 1;
    } else if (is_cmd(line, "cnt", &r)) {
        cli();
        int32_t l = counts[0], rr = counts[1];
        sei();
        put_int(l);
        put_byte(' ');
        put_int(rr);
        put_byte('\n');
        return;
    } else if (is_cmd(line, "ticks", &r)) {
        cli();
        uint32_t t = ticks;
        sei();
        put_int((int32_t)t);
        put_byte('\n');
        return;
    } else if (is_cmd(line, "busy", &r)) {
        uint16_t n = (uint16_t)parse_int(&r);
        cli();
        busy_iterations = n;
        sei();
    } else if (is_cmd(line, "ew", &r)) {
        int32_t a = parse_int(&r);
        eeprom_write_byte((uint8_t *)(uint16_t)a, (uint8_t)parse_int(&r));
    } else if (is_cmd(line, "ewn", &r)) {
        int32_t a = parse_int(&r);
        int32_t n = parse_int(&r);
        uint8_t v = (uint8_t)parse_int(&r);
        for (int32_t i = 0; i < n; i++) eeprom_write_byte((uint8_t *)(uint16_t)(a + i), v);
    } else if (is_cmd(line, "er", &r)) {
        put_int(eeprom_read_byte((const uint8_t *)(uint16_t)parse_int(&r)));
        put_byte('\n');
        return;
    } else if (is_cmd(line, "stby", &r)) {
        if (parse_int(&r))
            PORTD |= _BV(PD6);
        else
            PORTD &= (uint8_t)~_BV(PD6);
    } else if (is_cmd(line, "reset", &r)) {
        put_str("ok\n");
        while (tx_head != tx_tail) {}
        wdt_enable(WDTO_15MS);
        for (;;) {}
    } else if (is_cmd(line, "halt", &r)) {
        put_str("ok\n");
        while (tx_head != tx_tail) {}
        _delay_loop_2(0); /* let the last byte leave the shift register */
        cli();
        SMCR = _BV(SE);
        __asm__ __volatile__("sleep");
    } else if (is_cmd(line, "echo", &r)) {
        put_str("ok\n");
        echo_forever();
    } else {
        put_str("err\n");
        return;
    }
    put_str("ok\n");
}

/* Configure the peripherals of the pin map. */
static void setup(void)
{
    DDRB = _BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB3) | _BV(PB4) | _BV(PB5);
    DDRD = _BV(PD6) | _BV(PD7);
    PORTD = _BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5) | _BV(PD6); /* encoder pull-ups, STBY */
    DDRC = _BV(PC0);
    TCCR1A = _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS10);
    ICR1 = top_counts - 1;
    uint16_t stored = eeprom_read_word((const uint16_t *)0);
    if (stored != 0xFFFFu) busy_iterations = stored;
    TCCR2A = _BV(WGM21);
    OCR2A = 155;
    TCCR2B = _BV(CS22) | _BV(CS21) | _BV(CS20);
    TIMSK2 = _BV(OCIE2A);
    uint8_t pind = PIND;
    last_phase[0] = phase_of(pind, 0);
    last_phase[1] = phase_of(pind, 1);
    PCMSK2 = _BV(PCINT18) | _BV(PCINT19) | _BV(PCINT20) | _BV(PCINT21);
    PCICR = _BV(PCIE2);
    UCSR0A = _BV(U2X0);
    UBRR0 = 16;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    sei();
}

/* Read lines and run them. */
int main(void)
{
    MCUSR = 0;
    wdt_disable();
    setup();
    char line[40];
    uint8_t n = 0;
    for (;;) {
        uint8_t c = get_byte();
        if (c == '\r') continue;
        if (c == '\n') {
            line[n] = '\0';
            run_line(line);
            n = 0;
        } else if (n < sizeof(line) - 1) {
            line[n++] = (char)c;
        }
    }
}
