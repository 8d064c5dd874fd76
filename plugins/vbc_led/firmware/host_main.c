/*
 * host_main.c: runs the firmware's protocol logic (vbc_led_proto.c) on a POSIX host, so the
 * Python actuator can be tested against the real firmware code without a microcontroller.
 *
 *   vbc_led_host [--pty | --stdio | --virtual] [--log FILE]
 *
 * --pty (default): opens a pseudo-terminal, prints "PTY <slave path>" on stdout and speaks the
 *   protocol on it in real time (CLOCK_MONOTONIC). A serial client opens the slave path.
 * --stdio: speaks the protocol on stdin/stdout in real time; exits at end of input.
 * --virtual: deterministic clock for tests. Each input line is "<t_us> <command>" (or just
 *   "<t_us>"): the clock advances to t_us, stopping at every step boundary on the way, then
 *   the command is fed. Replies go to stdout. Exits at end of input. With --poll-us N the
 *   clock instead ticks only every N us, like a slow loop(), to show that lateness does not
 *   accumulate.
 *
 * Every LED change is logged as "LED <0|1> <t_us>" (t_us since program start; the first line
 * is the initial "LED 0") to the log file
 * (default stderr), flushed at once so a test can read it while the program runs.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "vbc_led_proto.h"

static FILE *log_file;
static int out_fd = 1;
static struct timespec t0;

static uint32_t now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((ts.tv_sec - t0.tv_sec) * 1000000LL + (ts.tv_nsec - t0.tv_nsec) / 1000);
}

static void write_all(int fd, const char *buf, size_t len) {
    while (len > 0) {
        ssize_t n = write(fd, buf, len);
        if (n < 0) {
            if (errno == EINTR || errno == EAGAIN) {
                continue;
            }
            return; /* the client went away; the protocol keeps running */
        }
        buf += n;
        len -= (size_t)n;
    }
}

static void on_write(void *user, const char *text) {
    (void)user;
    write_all(out_fd, text, strlen(text));
}

static void on_level(void *user, uint8_t level, uint32_t t_us) {
    static int last = -1;
    (void)user;
    if ((int)level == last) {
        return; /* log changes only: the firmware re-asserts "off" at start and at the end */
    }
    last = (int)level;
    fprintf(log_file, "LED %u %lu\n", (unsigned)level, (unsigned long)t_us);
    fflush(log_file);
}

static int open_pty(int *master_out, int *slave_keep) {
    struct termios tio;
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    const char *name;
    if (master < 0 || grantpt(master) < 0 || unlockpt(master) < 0) {
        perror("vbc_led_host: pty");
        return -1;
    }
    name = ptsname(master);
    if (!name) {
        perror("vbc_led_host: ptsname");
        return -1;
    }
    /* Keep the slave open ourselves: without it the master reports hang-up until a client
     * connects and after every client disconnects. Raw mode: no echo, no line editing. */
    *slave_keep = open(name, O_RDWR | O_NOCTTY);
    if (*slave_keep < 0 || tcgetattr(*slave_keep, &tio) < 0) {
        perror("vbc_led_host: slave");
        return -1;
    }
    cfmakeraw(&tio);
    tcsetattr(*slave_keep, TCSANOW, &tio);
    printf("PTY %s\n", name);
    fflush(stdout);
    *master_out = master;
    return 0;
}

static int run_realtime(vbc_led_t *led, int in_fd) {
    char buf[256];
    for (;;) {
        struct pollfd pfd;
        struct timespec timeout, *tp = NULL;
        uint32_t wait = vbc_led_us_until_next(led, now_us());
        int rc;
        if (wait != 0xFFFFFFFFUL) {
            timeout.tv_sec = wait / 1000000UL;
            timeout.tv_nsec = (long)(wait % 1000000UL) * 1000L;
            tp = &timeout;
        }
        pfd.fd = in_fd;
        pfd.events = POLLIN;
        pfd.revents = 0;
        rc = ppoll(&pfd, 1, tp, NULL);
        if (rc < 0 && errno != EINTR) {
            perror("vbc_led_host: poll");
            return 1;
        }
        if (rc > 0 && (pfd.revents & (POLLIN | POLLHUP | POLLERR))) {
            ssize_t n = read(in_fd, buf, sizeof buf);
            if (n == 0) {
                return 0; /* end of input (stdio mode) */
            }
            if (n < 0) {
                if (errno == EINTR || errno == EAGAIN) {
                    continue;
                }
                perror("vbc_led_host: read");
                return 1;
            }
            for (ssize_t i = 0; i < n; i++) {
                vbc_led_tick(led, now_us());
                vbc_led_feed(led, buf[i], now_us());
            }
        }
        vbc_led_tick(led, now_us());
    }
}

static int run_virtual(vbc_led_t *led, uint32_t poll_us) {
    char line[512];
    uint32_t clock = 0, next_poll = poll_us;
    while (fgets(line, sizeof line, stdin)) {
        char *rest;
        unsigned long t = strtoul(line, &rest, 10);
        if (rest == line) {
            fprintf(stderr, "vbc_led_host: virtual input needs '<t_us> [command]'\n");
            return 2;
        }
        if ((uint32_t)t < clock) {
            fprintf(stderr, "vbc_led_host: virtual time went backwards\n");
            return 2;
        }
        while (poll_us && next_poll <= (uint32_t)t) { /* a loop() that runs every poll_us */
            vbc_led_tick(led, next_poll);
            next_poll += poll_us;
        }
        while (!poll_us) { /* visit every step boundary up to t exactly, as a perfect loop() would */
            uint32_t wait = vbc_led_us_until_next(led, clock);
            if (wait == 0xFFFFFFFFUL || clock + wait > (uint32_t)t) {
                break;
            }
            clock += wait;
            vbc_led_tick(led, clock);
        }
        clock = (uint32_t)t;
        vbc_led_tick(led, clock);
        if (*rest == ' ') {
            rest++;
        }
        for (char *p = rest; *p; p++) {
            vbc_led_feed(led, *p, clock);
        }
        if (!strchr(rest, '\n')) {
            vbc_led_feed(led, '\n', clock);
        }
    }
    return 0;
}

int main(int argc, char **argv) {
    static vbc_led_t led; /* large: keep it off the stack */
    const char *mode = "--pty";
    const char *log_path = NULL;
    unsigned long poll_us = 0;
    int master = -1, slave_keep = -1, rc;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--pty") || !strcmp(argv[i], "--stdio") ||
            !strcmp(argv[i], "--virtual")) {
            mode = argv[i];
        } else if (!strcmp(argv[i], "--poll-us") && i + 1 < argc) {
            poll_us = strtoul(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--log") && i + 1 < argc) {
            log_path = argv[++i];
        } else {
            fprintf(stderr, "usage: %s [--pty | --stdio | --virtual [--poll-us N]] [--log FILE]\n",
                    argv[0]);
            return 2;
        }
    }
    log_file = log_path ? fopen(log_path, "w") : stderr;
    if (!log_file) {
        perror("vbc_led_host: log");
        return 2;
    }
    signal(SIGPIPE, SIG_IGN);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (!strcmp(mode, "--pty")) {
        if (open_pty(&master, &slave_keep) < 0) {
            return 1;
        }
        out_fd = master;
        vbc_led_init(&led, on_write, on_level, NULL, now_us());
        rc = run_realtime(&led, master);
        close(slave_keep);
    } else if (!strcmp(mode, "--stdio")) {
        out_fd = 1;
        vbc_led_init(&led, on_write, on_level, NULL, now_us());
        rc = run_realtime(&led, 0);
    } else {
        out_fd = 1;
        vbc_led_init(&led, on_write, on_level, NULL, 0);
        rc = run_virtual(&led, (uint32_t)poll_us);
    }
    if (log_file != stderr) {
        fclose(log_file);
    }
    return rc;
}
