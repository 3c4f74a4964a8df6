// AVR HAL, serial: USART0 at the `baud` parameter's rate (115200 by default) 8N1, interrupt-driven,
// a receive ring of UK_SERIAL_RX_BYTES (the host's window, INFO rx_window_bytes) and a transmit
// ring of UK_SERIAL_TX_BYTES.
#if defined(__AVR__)

#include <avr/interrupt.h>
#include <util/atomic.h>

#include "../../core/config.h"
#include "avr.h"

#if defined(USART0_RX_vect)
#define USART_RX_vect_NAME USART0_RX_vect
#define USART_UDRE_vect_NAME USART0_UDRE_vect
#else
#define USART_RX_vect_NAME USART_RX_vect
#define USART_UDRE_vect_NAME USART_UDRE_vect
#endif

#ifndef UK_SERIAL_RX_BYTES
#define UK_SERIAL_RX_BYTES 192
#endif
#ifndef UK_SERIAL_TX_BYTES
#define UK_SERIAL_TX_BYTES 128
#endif

namespace uk {
namespace hal {
namespace {

static_assert((UK_SERIAL_TX_BYTES & (UK_SERIAL_TX_BYTES - 1)) == 0, "TX ring: power of two");
static_assert(UK_SERIAL_TX_BYTES - 1 >= SERIAL_TX_FREE_MIN, "TX ring: the core's minimum");
static_assert(UK_SERIAL_RX_BYTES <= 256 && UK_SERIAL_TX_BYTES <= 256, "8-bit ring indices");

volatile uint8_t rx_buf[UK_SERIAL_RX_BYTES];
volatile uint8_t rx_head;  // written by the ISR
volatile uint8_t rx_tail;  // written by the main loop
volatile uint16_t rx_overruns;
uint8_t rx_peek;  // next byte serial_peek() returns (main loop only)
volatile uint8_t tx_buf[UK_SERIAL_TX_BYTES];
volatile uint8_t tx_head;  // written by the main loop
volatile uint8_t tx_tail;  // written by the ISR

// n / d by shift and subtract (d > 0): the firmware links no division routine (tools/check_elf.py),
// and this runs once, at boot.
uint32_t divide(uint32_t n, uint32_t d) {
    uint32_t q = 0, r = 0;
    for (uint8_t i = 32; i-- > 0;) {
        r = (r << 1) | ((n >> i) & 1u);
        if (r >= d) {
            r -= d;
            q |= 1ul << i;
        }
    }
    return q;
}

}  // namespace

// See hal.h. USART0 8N1 with U2X, RX interrupt: UBRR = F_CPU / (8 baud) - 1, rounded (115200:
// 16 at 16 MHz, +2.1 %, what every Arduino uses; 9600: 207, +0.2 %).
void serial_begin(uint32_t baud) {
    const uint32_t ubrr = divide(F_CPU + 4u * baud, 8u * baud) - 1u;
    UCSR0A = static_cast<uint8_t>(1u << U2X0);
    UBRR0 = static_cast<uint16_t>(ubrr);
    UCSR0C = static_cast<uint8_t>((1u << UCSZ01) | (1u << UCSZ00));
    UCSR0B = static_cast<uint8_t>((1u << RXEN0) | (1u << TXEN0) | (1u << RXCIE0));
}

// See hal.h.
int16_t serial_read() {
    const uint8_t tail = rx_tail;
    if (tail == rx_head) return -1;
    const uint8_t byte = rx_buf[tail];
    const uint8_t next = static_cast<uint8_t>(tail + 1u == UK_SERIAL_RX_BYTES ? 0 : tail + 1u);
    rx_tail = next;
    rx_peek = next;
    return byte;
}

// See hal.h.
int16_t serial_peek() {
    const uint8_t at = rx_peek;
    if (at == rx_head) return -1;
    rx_peek = static_cast<uint8_t>(at + 1u == UK_SERIAL_RX_BYTES ? 0 : at + 1u);
    return rx_buf[at];
}

// See hal.h.
// The head moves once, after the last byte: the interrupt sends none of them before all are in.
bool serial_write(const uint8_t* data, uint8_t n) {
    if (serial_tx_free() < n) return false;
    uint8_t head = tx_head;
    for (uint8_t i = 0; i < n; ++i) {
        tx_buf[head] = data[i];
        head = static_cast<uint8_t>((head + 1u) & (UK_SERIAL_TX_BYTES - 1u));
    }
    tx_head = head;
    UCSR0B |= static_cast<uint8_t>(1u << UDRIE0);
    return true;
}

// See hal.h.
uint16_t serial_tx_free() {
    const uint8_t used = static_cast<uint8_t>((tx_head - tx_tail) & (UK_SERIAL_TX_BYTES - 1u));
    return static_cast<uint16_t>(UK_SERIAL_TX_BYTES - 1u - used);
}

// See hal.h. The interrupt handlers being held, nothing else changes UCSR0B meanwhile.
void serial_hold(bool hold) {
    const uint8_t rx_tx = static_cast<uint8_t>((1u << RXCIE0) | (1u << UDRIE0));
    if (hold) {
        UCSR0B &= static_cast<uint8_t>(~rx_tx);
        return;
    }
    uint8_t b = static_cast<uint8_t>(UCSR0B | (1u << RXCIE0));
    if (tx_head != tx_tail) b |= static_cast<uint8_t>(1u << UDRIE0);
    UCSR0B = b;
}

// See hal.h.
uint16_t serial_rx_overruns() {
    uint16_t n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { n = rx_overruns; }
    return n;
}

}  // namespace hal
}  // namespace uk

using namespace uk::hal;

// USART0 receive: into the RX ring, counting overruns when it is full.
ISR(USART_RX_vect_NAME) {
    const uint8_t status = UCSR0A;
    const uint8_t byte = UDR0;
    const uint8_t head = rx_head;
    const uint8_t next = static_cast<uint8_t>(head + 1u == UK_SERIAL_RX_BYTES ? 0 : head + 1u);
    if (next == rx_tail || (status & (1u << DOR0))) {
        if (rx_overruns != 0xFFFF)
            rx_overruns = static_cast<uint16_t>(rx_overruns + 1u);  // saturating
        if (next == rx_tail) return;
    }
    rx_buf[head] = byte;
    rx_head = next;
}

// USART0 data register empty: send the next byte of the TX ring.
ISR(USART_UDRE_vect_NAME) {
    const uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= static_cast<uint8_t>(~(1u << UDRIE0));
        return;
    }
    UDR0 = tx_buf[tail];
    tx_tail = static_cast<uint8_t>((tail + 1u) & (UK_SERIAL_TX_BYTES - 1u));
}

#endif  // __AVR__
