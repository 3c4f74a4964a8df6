/* UART0 bridge: see uart_bridge.h. Single-threaded: every socket operation is non-blocking and
 * happens in a cycle timer every UK_UART_POLL_US of simulated time. */
#define _GNU_SOURCE
#include "uart_bridge.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pty.h>
#include <simavr/avr_uart.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#define UK_UART_POLL_US 100
#define UK_TO_MCU_CAP 4096
#define UK_FROM_MCU_CAP 65536
#define UK_UCSR0B 0xC1
#define UK_RXEN0_MASK 0x10
#define UK_REFUSED_MAX 4
#define UK_REFUSED_POLLS 10000 /* 1 s of simulated time at UK_UART_POLL_US */

/* What a second client reads before its connection is closed (host/uktool/device/ports.py
 * shows it), followed by " (PID 1234 `uktool run ...`)" when /proc names the first client (the
 * same line as uktool/holders.py busy_line); nothing it sends is ever given to the MCU. */
#define UK_BUSY_TEXT "busy: another client is connected"
#define UK_COMMAND_MAX 60     /* characters of the client's command line, as holders.COMMAND_MAX */
static char g_busy_line[192]; /* the current client's busy line; empty until first needed */

static avr_t *g_avr;
static avr_irq_t *g_input_irq;
static int g_listen_fd = -1, g_client_fd = -1, g_pty_master = -1, g_pty_slave = -1;
static int g_xoff;
static uint8_t g_to_mcu[UK_TO_MCU_CAP];
static size_t g_to_mcu_len, g_to_mcu_pos;
static uint8_t g_from_mcu[UK_FROM_MCU_CAP];
static size_t g_from_mcu_len;
static uk_uart_stats g_stats;
static FILE *g_log;
/* Refused connections, kept until they hang up (or 1 s) so that closing them with unread bytes
 * does not reset the connection before the client has read the busy message. */
static int g_refused_fd[UK_REFUSED_MAX] = {-1, -1, -1, -1};
static uint32_t g_refused_polls[UK_REFUSED_MAX];
static int g_refused_spoke[UK_REFUSED_MAX]; /* busy said again after its first bytes */

/* Firmware wrote a byte: queue it for the client (or count it lost when nobody listens). */
static void on_output(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (g_client_fd < 0 || g_from_mcu_len >= UK_FROM_MCU_CAP) {
        g_stats.dropped_bytes++;
        return;
    }
    if (g_log)
        fprintf(g_log, "%llu t %02x\n", (unsigned long long)g_avr->cycle, (unsigned)(value & 0xFF));
    if (!g_stats.from_mcu_first_cycle) g_stats.from_mcu_first_cycle = g_avr->cycle;
    g_stats.from_mcu_last_cycle = g_avr->cycle;
    g_from_mcu[g_from_mcu_len++] = (uint8_t)value;
}

/* The MCU's receive FIFO became full. */
static void on_xoff(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    g_xoff = value != 0;
}

static void push_to_mcu(void);

/* Push right after the UART's own callback returns (not from inside it). */
static avr_cycle_count_t push_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    (void)when;
    (void)param;
    push_to_mcu();
    return 0;
}

/* The MCU's receive FIFO has room again: refill it on the next cycle. */
static void on_xon(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (!value) return;
    g_xoff = 0;
    if (g_to_mcu_pos < g_to_mcu_len) avr_cycle_timer_register(g_avr, 1, push_timer, NULL);
}

/* Make a descriptor non-blocking. */
static void set_nonblocking(int fd)
{
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
}

/* Drop the current TCP client. */
static void drop_client(void)
{
    if (g_client_fd >= 0 && g_client_fd != g_pty_master) close(g_client_fd);
    g_client_fd = g_pty_master >= 0 ? g_pty_master : -1;
    g_to_mcu_len = g_to_mcu_pos = 0;
    g_from_mcu_len = 0;
    g_busy_line[0] = 0;
}

/* True when the TCP client has hung up (its end is closed), whatever it left unread. */
static int client_gone(void)
{
    struct pollfd p = {g_client_fd, POLLRDHUP, 0};
    return poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

/* The inode of the established TCP socket from local port `lport` to remote port `rport`
 * (/proc/net/tcp), or 0. */
static unsigned long tcp_inode(unsigned lport, unsigned rport)
{
    FILE *f = fopen("/proc/net/tcp", "r");
    if (!f) return 0;
    char line[512];
    unsigned long found = 0, inode;
    unsigned lp, rp, st;
    if (!fgets(line, sizeof line, f)) line[0] = 0; /* the header */
    while (!found && fgets(line, sizeof line, f)) {
        if (sscanf(line, "%*d: %*x:%x %*x:%x %x %*s %*s %*s %*u %*u %lu", &lp, &rp, &st, &inode) ==
                4 &&
            lp == lport && rp == rport && st == 1)
            found = inode;
    }
    fclose(f);
    return found;
}

/* True when process `pid` has a descriptor on `target` (readlink of /proc/PID/fd/N). */
static int has_fd(const char *pid, const char *target)
{
    char path[300], link[128];
    snprintf(path, sizeof path, "/proc/%.32s/fd", pid);
    DIR *fds = opendir(path);
    if (!fds) return 0;
    int hit = 0;
    struct dirent *e;
    while (!hit && (e = readdir(fds)) != NULL) {
        snprintf(path, sizeof path, "/proc/%.32s/fd/%.32s", pid, e->d_name);
        ssize_t n = readlink(path, link, sizeof link - 1);
        hit = n > 0 && (size_t)n == strlen(target) && memcmp(link, target, (size_t)n) == 0;
    }
    closedir(fds);
    return hit;
}

/* The PID holding socket `inode`, or 0. */
static long pid_of_socket(unsigned long inode)
{
    char target[64];
    snprintf(target, sizeof target, "socket:[%lu]", inode);
    DIR *proc = opendir("/proc");
    if (!proc) return 0;
    long pid = 0;
    struct dirent *e;
    while (!pid && (e = readdir(proc)) != NULL) {
        if (isdigit((unsigned char)e->d_name[0]) && has_fd(e->d_name, target))
            pid = strtol(e->d_name, NULL, 10);
    }
    closedir(proc);
    return pid;
}

/* The argument list argv[from..] of a NUL-separated command line, each argument after the first
 * as given and the first without its directory, joined by spaces (holders.render_command). */
static void join_args(const char *raw, size_t len, size_t from, char *out, size_t n)
{
    size_t k = 0, o = 0;
    for (size_t i = from; i < len && raw[i] && o + 1 < n; ++k) {
        const char *arg = raw + i, *base = strrchr(arg, '/');
        size_t skip = (k == 0 && base) ? (size_t)(base + 1 - arg) : 0;
        if (k) out[o++] = ' ';
        for (const char *c = arg + skip; *c && o + 1 < n; ++c)
            out[o++] = (*c == '`' || !isprint((unsigned char)*c)) ? (*c == '`' ? '\'' : '?') : *c;
        i += strlen(arg) + 1;
    }
    out[o] = 0;
}

/* The command line of `pid` as a person typed it: `python -m uktool run x` shows as
 * `uktool run x`, `python script args` as `script args` (holders.render_command). */
static void command_of(long pid, char *out, size_t n)
{
    char path[64], raw[1024];
    snprintf(path, sizeof path, "/proc/%ld/cmdline", pid);
    FILE *f = fopen(path, "r");
    size_t len = f ? fread(raw, 1, sizeof raw - 1, f) : 0;
    if (f) fclose(f);
    raw[len] = 0;
    size_t from = 0;
    const char *base = strrchr(raw, '/');
    if (strncmp(base ? base + 1 : raw, "python", 6) == 0) {
        from = strlen(raw) + 1;
        while (from < len && raw[from] == '-' && strcmp(raw + from, "-m") &&
               strcmp(raw + from, "-c"))
            from += strlen(raw + from) + 1;
        if (from < len && strcmp(raw + from, "-m") == 0)
            from += 3;
        else if (from >= len || strcmp(raw + from, "-c") == 0)
            from = 0;
    }
    join_args(raw, len, from, out, n);
    if (strlen(out) > UK_COMMAND_MAX) strcpy(out + UK_COMMAND_MAX - 1, "\xe2\x80\xa6"); /* … */
}

/* The busy line for the current TCP client: its PID and command when /proc says (once per
 * client), else the bare text. */
static const char *busy_line(void)
{
    if (g_busy_line[0]) return g_busy_line;
    struct sockaddr_in peer, self;
    socklen_t lp = sizeof peer, ls = sizeof self;
    long pid = 0;
    if (getpeername(g_client_fd, (struct sockaddr *)&peer, &lp) == 0 &&
        getsockname(g_client_fd, (struct sockaddr *)&self, &ls) == 0) {
        unsigned long inode = tcp_inode(ntohs(peer.sin_port), ntohs(self.sin_port));
        pid = inode ? pid_of_socket(inode) : 0;
    }
    char cmd[UK_COMMAND_MAX + 8];
    if (pid) command_of(pid, cmd, sizeof cmd);
    if (pid)
        snprintf(g_busy_line, sizeof g_busy_line, UK_BUSY_TEXT " (PID %ld `%s`)\n", pid, cmd);
    else
        snprintf(g_busy_line, sizeof g_busy_line, UK_BUSY_TEXT "\n");
    return g_busy_line;
}

/* Tell a second client that the robot is taken and keep it until it goes (never read for the
 * MCU), so that closing it with unread bytes does not reset the connection before it reads. */
static void refuse_client(int fd)
{
    set_nonblocking(fd);
    const char *line = busy_line();
    ssize_t n = write(fd, line, strlen(line));
    (void)n;
    g_stats.refused++;
    int slot = 0;
    for (int i = 0; i < UK_REFUSED_MAX; ++i) {
        if (g_refused_fd[i] < 0) {
            slot = i;
            break;
        }
        if (g_refused_polls[i] > g_refused_polls[slot]) slot = i;
    }
    if (g_refused_fd[slot] >= 0) close(g_refused_fd[slot]);
    g_refused_fd[slot] = fd;
    g_refused_polls[slot] = 0;
    g_refused_spoke[slot] = 0;
}

/* Discard what refused clients send. On their first bytes say busy again and end the sending
 * side (a pyserial socket discards what arrived before its open() returned); close each once it
 * hangs up or after UK_REFUSED_POLLS. */
static void reap_refused(void)
{
    uint8_t sink[256];
    for (int i = 0; i < UK_REFUSED_MAX; ++i) {
        if (g_refused_fd[i] < 0) continue;
        ssize_t n = read(g_refused_fd[i], sink, sizeof sink);
        if (n > 0 && !g_refused_spoke[i]) {
            ssize_t w = write(g_refused_fd[i], g_busy_line, strlen(g_busy_line));
            (void)w;
            shutdown(g_refused_fd[i], SHUT_WR);
            g_refused_spoke[i] = 1;
        }
        int gone = n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR);
        if (gone || ++g_refused_polls[i] >= UK_REFUSED_POLLS) {
            close(g_refused_fd[i]);
            g_refused_fd[i] = -1;
        }
    }
}

/* Accept every waiting TCP client: the first one is served; while it is connected any other is
 * refused at once with the busy line. A client that has hung up is dropped first (its unread
 * bytes with it), so a reconnect right after a close is served. */
static void accept_client(void)
{
    if (g_listen_fd < 0) return;
    for (;;) {
        int fd = accept(g_listen_fd, NULL, NULL);
        if (fd < 0) return;
        if (g_client_fd >= 0 && client_gone()) drop_client();
        if (g_client_fd >= 0) {
            refuse_client(fd);
            continue;
        }
        int one = 1;
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
        set_nonblocking(fd);
        g_client_fd = fd;
        g_stats.connections++;
    }
}

/* Send what the firmware produced; keep the rest when the client is slow. */
static void flush_to_client(void)
{
    if (g_client_fd < 0 || g_from_mcu_len == 0) return;
    ssize_t n = write(g_client_fd, g_from_mcu, g_from_mcu_len);
    if (n > 0) {
        memmove(g_from_mcu, g_from_mcu + n, g_from_mcu_len - (size_t)n);
        g_from_mcu_len -= (size_t)n;
        g_stats.from_mcu_bytes += (uint64_t)n;
    } else if (n < 0 && errno != EAGAIN && errno != EINTR && g_pty_master < 0) {
        drop_client();
    }
}

/* Read from the client when our buffer to the MCU is empty. */
static void read_from_client(void)
{
    if (g_client_fd < 0 || g_to_mcu_pos < g_to_mcu_len) return;
    ssize_t n = read(g_client_fd, g_to_mcu, sizeof(g_to_mcu));
    if (n > 0) {
        g_to_mcu_len = (size_t)n;
        g_to_mcu_pos = 0;
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR && errno != EIO)) {
        if (g_pty_master < 0) drop_client();
    }
}

/* Hand bytes to the UART while its receiver is on and its FIFO is not full. */
static void push_to_mcu(void)
{
    while (g_to_mcu_pos < g_to_mcu_len && !g_xoff && (g_avr->data[UK_UCSR0B] & UK_RXEN0_MASK)) {
        if (g_log)
            fprintf(g_log, "%llu r %02x\n", (unsigned long long)g_avr->cycle,
                    g_to_mcu[g_to_mcu_pos]);
        avr_raise_irq(g_input_irq, g_to_mcu[g_to_mcu_pos++]);
        if (!g_stats.to_mcu_bytes) g_stats.to_mcu_first_cycle = g_avr->cycle;
        g_stats.to_mcu_last_cycle = g_avr->cycle;
        g_stats.to_mcu_bytes++;
    }
}

/* Poll timer: one non-blocking round of accept, write, read and push. One poll() asks which of
 * the listener and the client have something, so that a quiet round costs one system call. */
static avr_cycle_count_t poll_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    struct pollfd p[2] = {{g_listen_fd, POLLIN, 0}, {g_client_fd, POLLIN, 0}};
    int ready = poll(p, 2, 0); /* a negative fd is skipped */
    if (ready > 0 && p[0].revents) accept_client();
    reap_refused();
    flush_to_client();
    if (ready > 0 && p[1].revents) read_from_client();
    push_to_mcu();
    return when + avr_usec_to_cycles(avr, UK_UART_POLL_US);
}

/* Open a TCP listener on 127.0.0.1. */
static int open_tcp(int port, char *url, size_t n)
{
    g_listen_fd = socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    setsockopt(g_listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    struct sockaddr_in addr;
    memset(&addr, 0, sizeof(addr));
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = htons((uint16_t)port);
    if (bind(g_listen_fd, (struct sockaddr *)&addr, sizeof(addr)) != 0 ||
        listen(g_listen_fd, 8) != 0) {
        fprintf(stderr, "uk_sim: cannot listen on 127.0.0.1:%d: %s\n", port, strerror(errno));
        return -1;
    }
    socklen_t len = sizeof(addr);
    getsockname(g_listen_fd, (struct sockaddr *)&addr, &len);
    set_nonblocking(g_listen_fd);
    snprintf(url, n, "socket://127.0.0.1:%d", ntohs(addr.sin_port));
    return 0;
}

/* Open a raw pty; we keep the slave open so the master never reports a hang-up. */
static int open_pty(char *url, size_t n)
{
    char name[256];
    if (openpty(&g_pty_master, &g_pty_slave, name, NULL, NULL) != 0) {
        fprintf(stderr, "uk_sim: openpty failed: %s\n", strerror(errno));
        return -1;
    }
    struct termios tio;
    tcgetattr(g_pty_slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(g_pty_slave, TCSANOW, &tio);
    set_nonblocking(g_pty_master);
    g_client_fd = g_pty_master;
    snprintf(url, n, "%s", name);
    return 0;
}

/* Hook the UART's IRQs and open the transport. */
int uk_uart_open(avr_t *avr, int use_pty, int tcp_port, char *url, size_t n)
{
    g_avr = avr;
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    g_input_irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_output, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            on_xoff, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            on_xon, NULL);
    return use_pty ? open_pty(url, n) : open_tcp(tcp_port, url, n);
}

/* See uart_bridge.h. */
void uk_uart_set_log(FILE *log)
{
    g_log = log;
}

/* (Re)start the poll timer. */
void uk_uart_arm(avr_t *avr)
{
    g_xoff = 0;
    avr_cycle_timer_cancel(avr, poll_timer, NULL);
    avr_cycle_timer_register_usec(avr, UK_UART_POLL_US, poll_timer, NULL);
}

/* Flush and close. */
void uk_uart_close(void)
{
    flush_to_client();
    if (g_client_fd >= 0 && g_client_fd != g_pty_master) close(g_client_fd);
    if (g_listen_fd >= 0) close(g_listen_fd);
    if (g_pty_master >= 0) close(g_pty_master);
    if (g_pty_slave >= 0) close(g_pty_slave);
    for (int i = 0; i < UK_REFUSED_MAX; ++i) {
        if (g_refused_fd[i] >= 0) close(g_refused_fd[i]);
        g_refused_fd[i] = -1;
    }
    g_client_fd = g_listen_fd = g_pty_master = g_pty_slave = -1;
}

/* Counters so far. */
uk_uart_stats uk_uart_get_stats(void)
{
    return g_stats;
}
