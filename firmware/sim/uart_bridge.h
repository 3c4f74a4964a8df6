/* UART0 <-> TCP socket or pty bridge, polled from a simulated-time cycle timer. Bytes go to the MCU
 * only while its receive FIFO has room (XOFF not asserted) and the receiver is enabled. */
#ifndef UK_SIM_UART_BRIDGE_H
#define UK_SIM_UART_BRIDGE_H

#include <simavr/sim_avr.h>
#include <simavr/sim_time.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* Counters the bridge keeps for the stats report. */
typedef struct uk_uart_stats {
    uint64_t to_mcu_bytes;   /* host -> firmware */
    uint64_t from_mcu_bytes; /* firmware -> host (delivered to a client) */
    uint64_t dropped_bytes;  /* firmware -> host with no client, or host not reading */
    uint32_t connections;
    uint32_t refused; /* connections refused because another client was connected */
    uint64_t to_mcu_first_cycle, to_mcu_last_cycle;     /* when the first/last byte was handed in */
    uint64_t from_mcu_first_cycle, from_mcu_last_cycle; /* when the firmware wrote the first/last */
} uk_uart_stats;

/* Open the TCP listener (port 0 picks one) or a pty; writes the URL/path to url (size n).
 * Returns 0, or -1 with a message on stderr. */
int uk_uart_open(avr_t *avr, int use_pty, int tcp_port, char *url, size_t n);

/* Arm the poll timer (at start and after every MCU reset). */
void uk_uart_arm(avr_t *avr);

/* Flush what is pending to the client and close everything. */
void uk_uart_close(void);

/* Counters so far. */
uk_uart_stats uk_uart_get_stats(void);

/* Log every byte with its cycle to `log` (NULL: no log): "CYCLE r XX" for a byte handed to the
 * MCU's receiver, "CYCLE t XX" for one the firmware transmitted. */
void uk_uart_set_log(FILE *log);

#endif
