/*
 * vbc_led_proto: the LED actuator's line protocol and timing state machine.
 *
 * Portable C99 with no Arduino or OS headers: the caller passes every received byte to
 * vbc_led_feed() and calls vbc_led_tick() often with a free-running microsecond clock
 * (micros() on Arduino, CLOCK_MONOTONIC on a host). Replies leave through the write callback,
 * LED changes through the level callback. The same file runs on the microcontroller and in
 * the host test program (host_main.c), so the tests exercise the firmware's real logic.
 *
 * Schedule steps are (level, duration in us); step deadlines are accumulated from the start
 * time, never from the moment a step was noticed, so late ticks do not add up to drift.
 * The protocol is documented in docs/led-firmware.md.
 */
#ifndef VBC_LED_PROTO_H
#define VBC_LED_PROTO_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define VBC_LED_PROTO_VERSION 1
#define VBC_LED_FW_VERSION "1.0.0"

#ifndef VBC_LED_MAX_STEPS
/* 4 bytes a step: 256 steps take 1 KiB, which fits an ATmega328P (2 KiB RAM). */
#define VBC_LED_MAX_STEPS 256
#endif

/* Longest accepted command line, terminator excluded. */
#define VBC_LED_LINE_MAX 48
/* Longest step: 2^31 - 1 us (about 35 minutes); bit 31 of a stored step is its level. */
#define VBC_LED_MAX_STEP_US 0x7FFFFFFFUL

typedef enum {
    VBC_LED_IDLE = 0,    /* no schedule */
    VBC_LED_LOADING = 1, /* LOAD n seen, steps arriving */
    VBC_LED_READY = 2,   /* schedule complete, not running */
    VBC_LED_RUNNING = 3, /* executing */
    VBC_LED_DONE = 4     /* finished; START runs it again */
} vbc_led_state_t;

/* Writes one NUL-terminated reply, newline included. */
typedef void (*vbc_led_write_fn)(void *user, const char *text);
/* Drives the LED; now_us is the clock value at which the change was made. */
typedef void (*vbc_led_level_fn)(void *user, uint8_t level, uint32_t now_us);

typedef struct {
    uint32_t steps[VBC_LED_MAX_STEPS];
    uint16_t n_expected;
    uint16_t n_loaded;
    uint16_t index;
    uint8_t state;
    uint8_t level;
    uint32_t step_start_us;
    uint32_t started_us;
    char line[VBC_LED_LINE_MAX + 1];
    uint8_t line_len;
    uint8_t overflow;
    vbc_led_write_fn write;
    vbc_led_level_fn set_level;
    void *user;
} vbc_led_t;

/* Resets everything, turns the LED off and announces itself ("EVT BOOT ..."). */
void vbc_led_init(vbc_led_t *led, vbc_led_write_fn write, vbc_led_level_fn set_level,
                  void *user, uint32_t now_us);
/* One received byte; a complete line is executed at once (replies written). */
void vbc_led_feed(vbc_led_t *led, char c, uint32_t now_us);
/* Advances the schedule to now_us: changes the LED, reports completion ("EVT DONE ..."). */
void vbc_led_tick(vbc_led_t *led, uint32_t now_us);
/* Microseconds until the next step boundary (0 if due); UINT32_MAX when not running. */
uint32_t vbc_led_us_until_next(const vbc_led_t *led, uint32_t now_us);

#ifdef __cplusplus
}
#endif

#endif /* VBC_LED_PROTO_H */
