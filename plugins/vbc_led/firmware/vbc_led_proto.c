/*
 * vbc_led_proto.c: line parser, schedule storage and timing state machine (see the header).
 * No dynamic memory and no libc: number formatting and parsing are local,
 * so the file builds unchanged for AVR, ARM and the host.
 */
#include "vbc_led_proto.h"

#define STEP_LEVEL_BIT 0x80000000UL

static const char *const STATE_NAMES[] = {"IDLE", "LOADING", "READY", "RUNNING", "DONE"};

/* -- small string helpers ------------------------------------------------------------------ */

static char *put_str(char *dst, const char *end, const char *src) {
    while (*src && dst < end) {
        *dst++ = *src++;
    }
    return dst;
}

static char *put_u32(char *dst, const char *end, uint32_t value) {
    char tmp[10];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (value % 10U));
        value /= 10U;
    } while (value && n < 10);
    while (n > 0 && dst < end) {
        *dst++ = tmp[--n];
    }
    return dst;
}

/* Builds "a<u>b<u>c..." replies: text pieces and numbers alternate as given. */
typedef struct {
    char buf[96];
    char *p;
} reply_t;

static void r_begin(reply_t *r) { r->p = r->buf; }
static void r_str(reply_t *r, const char *s) { r->p = put_str(r->p, r->buf + sizeof r->buf - 2, s); }
static void r_u32(reply_t *r, uint32_t v) { r->p = put_u32(r->p, r->buf + sizeof r->buf - 2, v); }
static void r_send(vbc_led_t *led, reply_t *r) {
    *r->p++ = '\n';
    *r->p = '\0';
    led->write(led->user, r->buf);
}

static void reply(vbc_led_t *led, const char *a, const char *b) {
    reply_t r;
    r_begin(&r);
    r_str(&r, a);
    if (b) {
        r_str(&r, b);
    }
    r_send(led, &r);
}

static int streq(const char *a, const char *b) {
    while (*a && *a == *b) {
        a++;
        b++;
    }
    return *a == *b;
}

/* Parses a decimal number of 1..10 digits into *out; 0 on junk or overflow. */
static int parse_u32(const char *s, uint32_t *out) {
    uint32_t v = 0;
    int digits = 0;
    if (!*s) {
        return 0;
    }
    for (; *s; s++) {
        uint32_t d;
        if (*s < '0' || *s > '9') {
            return 0;
        }
        d = (uint32_t)(*s - '0');
        if (v > (0xFFFFFFFFUL - d) / 10U) {
            return 0;
        }
        v = v * 10U + d;
        if (++digits > 10) {
            return 0;
        }
    }
    *out = v;
    return 1;
}

/* Splits the line in place on spaces; returns the token count (at most max). -1 if more. */
static int tokenize(char *line, char **tok, int max) {
    int n = 0;
    char *p = line;
    while (*p) {
        while (*p == ' ' || *p == '\t') {
            *p++ = '\0';
        }
        if (!*p) {
            break;
        }
        if (n == max) {
            return -1;
        }
        tok[n++] = p;
        while (*p && *p != ' ' && *p != '\t') {
            p++;
        }
    }
    return n;
}

/* -- LED and schedule ----------------------------------------------------------------------- */

static void set_level(vbc_led_t *led, uint8_t level, uint32_t now_us) {
    led->level = level;
    led->set_level(led->user, level, now_us);
}

static uint32_t step_us(const vbc_led_t *led, uint16_t i) { return led->steps[i] & ~STEP_LEVEL_BIT; }
static uint8_t step_level(const vbc_led_t *led, uint16_t i) {
    return (uint8_t)((led->steps[i] & STEP_LEVEL_BIT) ? 1 : 0);
}

static void finish(vbc_led_t *led, uint32_t now_us) {
    reply_t r;
    set_level(led, 0, now_us);
    led->state = VBC_LED_DONE;
    r_begin(&r);
    r_str(&r, "EVT DONE steps=");
    r_u32(&r, led->n_loaded);
    r_str(&r, " us=");
    r_u32(&r, now_us - led->started_us);
    r_send(led, &r);
}

void vbc_led_tick(vbc_led_t *led, uint32_t now_us) {
    if (led->state != VBC_LED_RUNNING) {
        return;
    }
    /* Several boundaries may have passed if the caller was late: skip through all of them. */
    while ((uint32_t)(now_us - led->step_start_us) >= step_us(led, led->index)) {
        led->step_start_us += step_us(led, led->index);
        led->index++;
        if (led->index >= led->n_loaded) {
            finish(led, now_us);
            return;
        }
        if ((uint32_t)(now_us - led->step_start_us) < step_us(led, led->index) &&
            step_level(led, led->index) != led->level) {
            set_level(led, step_level(led, led->index), now_us);
        }
    }
}

uint32_t vbc_led_us_until_next(const vbc_led_t *led, uint32_t now_us) {
    uint32_t elapsed, dur;
    if (led->state != VBC_LED_RUNNING) {
        return 0xFFFFFFFFUL;
    }
    elapsed = now_us - led->step_start_us;
    dur = step_us(led, led->index);
    return elapsed >= dur ? 0 : dur - elapsed;
}

/* -- commands ------------------------------------------------------------------------------- */

static void cmd_status(vbc_led_t *led) {
    reply_t r;
    r_begin(&r);
    r_str(&r, "OK STATUS state=");
    r_str(&r, STATE_NAMES[led->state]);
    r_str(&r, " loaded=");
    r_u32(&r, led->n_loaded);
    r_str(&r, " expected=");
    r_u32(&r, led->n_expected);
    r_str(&r, " index=");
    r_u32(&r, led->index);
    r_str(&r, " led=");
    r_u32(&r, led->level);
    r_send(led, &r);
}

static void cmd_version(vbc_led_t *led) {
    reply_t r;
    r_begin(&r);
    r_str(&r, "OK VERSION vbc_led fw=" VBC_LED_FW_VERSION " proto=");
    r_u32(&r, VBC_LED_PROTO_VERSION);
    r_str(&r, " max_steps=");
    r_u32(&r, VBC_LED_MAX_STEPS);
    r_send(led, &r);
}

static void execute(vbc_led_t *led, char *line, uint32_t now_us) {
    char *tok[4];
    int n = tokenize(line, tok, 4);
    char *c;
    reply_t r;
    if (n == 0) {
        return; /* blank lines are ignored so a host can send "\n" to resynchronise */
    }
    if (n < 0) {
        reply(led, "ERR SYNTAX too many arguments", 0);
        return;
    }
    for (c = tok[0]; *c; c++) { /* commands are case-insensitive */
        if (*c >= 'a' && *c <= 'z') {
            *c = (char)(*c - 'a' + 'A');
        }
    }
    if (streq(tok[0], "PING") && n == 1) {
        reply(led, "OK PONG", 0);
    } else if (streq(tok[0], "VERSION") && n == 1) {
        cmd_version(led);
    } else if (streq(tok[0], "STATUS") && n == 1) {
        cmd_status(led);
    } else if (streq(tok[0], "LOAD") && n == 2) {
        uint32_t count;
        if (led->state == VBC_LED_RUNNING) {
            reply(led, "ERR BUSY running; STOP first", 0);
        } else if (!parse_u32(tok[1], &count)) {
            reply(led, "ERR SYNTAX LOAD needs a step count", 0);
        } else if (count < 1 || count > VBC_LED_MAX_STEPS) {
            r_begin(&r);
            r_str(&r, "ERR RANGE step count must be 1..");
            r_u32(&r, VBC_LED_MAX_STEPS);
            r_send(led, &r);
        } else {
            led->n_expected = (uint16_t)count;
            led->n_loaded = 0;
            led->index = 0;
            led->state = VBC_LED_LOADING;
            r_begin(&r);
            r_str(&r, "OK LOAD ");
            r_u32(&r, count);
            r_send(led, &r);
        }
    } else if (streq(tok[0], "STEP") && n == 3) {
        uint32_t level, dur;
        if (led->state != VBC_LED_LOADING) {
            reply(led, "ERR STATE STEP outside LOAD", 0);
        } else if (!parse_u32(tok[1], &level) || !parse_u32(tok[2], &dur)) {
            reply(led, "ERR SYNTAX STEP needs <0|1> <duration_us>", 0);
        } else if (level > 1 || dur < 1 || dur > VBC_LED_MAX_STEP_US) {
            reply(led, "ERR RANGE level 0|1, duration 1..2147483647 us", 0);
        } else {
            led->steps[led->n_loaded] = dur | (level ? STEP_LEVEL_BIT : 0);
            r_begin(&r);
            r_str(&r, "OK STEP ");
            r_u32(&r, led->n_loaded);
            r_send(led, &r);
            led->n_loaded++;
            if (led->n_loaded == led->n_expected) {
                led->state = VBC_LED_READY;
            }
        }
    } else if (streq(tok[0], "START") && n == 1) {
        if (led->state == VBC_LED_RUNNING) {
            reply(led, "ERR BUSY already running", 0);
        } else if (led->state != VBC_LED_READY && led->state != VBC_LED_DONE) {
            reply(led, "ERR STATE no complete schedule loaded", 0);
        } else {
            led->state = VBC_LED_RUNNING;
            led->index = 0;
            led->started_us = now_us;
            led->step_start_us = now_us;
            r_begin(&r);
            r_str(&r, "OK START ");
            r_u32(&r, led->n_loaded);
            r_send(led, &r);
            set_level(led, step_level(led, 0), now_us);
        }
    } else if (streq(tok[0], "STOP") && n == 1) {
        if (led->state == VBC_LED_RUNNING) {
            set_level(led, 0, now_us);
            led->state = VBC_LED_READY;
        } else if (led->level) {
            set_level(led, 0, now_us);
        }
        r_begin(&r);
        r_str(&r, "OK STOP ");
        r_u32(&r, led->index);
        r_send(led, &r);
    } else if (streq(tok[0], "CLEAR") && n == 1) {
        if (led->state == VBC_LED_RUNNING) {
            reply(led, "ERR BUSY running; STOP first", 0);
        } else {
            led->state = VBC_LED_IDLE;
            led->n_expected = led->n_loaded = led->index = 0;
            reply(led, "OK CLEAR", 0);
        }
    } else if (streq(tok[0], "PING") || streq(tok[0], "VERSION") || streq(tok[0], "STATUS") ||
               streq(tok[0], "LOAD") || streq(tok[0], "STEP") || streq(tok[0], "START") ||
               streq(tok[0], "STOP") || streq(tok[0], "CLEAR")) {
        reply(led, "ERR SYNTAX wrong number of arguments for ", tok[0]);
    } else {
        reply(led, "ERR UNKNOWN command ", tok[0]);
    }
}

void vbc_led_feed(vbc_led_t *led, char c, uint32_t now_us) {
    if (c == '\r') {
        return;
    }
    if (c == '\n') {
        if (led->overflow) {
            led->overflow = 0;
            led->line_len = 0;
            reply(led, "ERR TOOLONG line longer than 48 characters", 0);
            return;
        }
        led->line[led->line_len] = '\0';
        led->line_len = 0;
        {
            /* reject control and non-ASCII bytes here so tokens are printable in replies */
            const char *p;
            for (p = led->line; *p; p++) {
                if ((unsigned char)*p < 0x20 && *p != '\t') {
                    reply(led, "ERR SYNTAX control character in line", 0);
                    return;
                }
                if ((unsigned char)*p > 0x7E) {
                    reply(led, "ERR SYNTAX non-ASCII byte in line", 0);
                    return;
                }
            }
        }
        execute(led, led->line, now_us);
        return;
    }
    if (led->overflow) {
        return;
    }
    if (led->line_len >= VBC_LED_LINE_MAX) {
        led->overflow = 1;
        return;
    }
    led->line[led->line_len++] = c;
}

void vbc_led_init(vbc_led_t *led, vbc_led_write_fn write, vbc_led_level_fn set_level_fn,
                  void *user, uint32_t now_us) {
    reply_t r;
    led->n_expected = led->n_loaded = led->index = 0;
    led->state = VBC_LED_IDLE;
    led->level = 0;
    led->step_start_us = led->started_us = now_us;
    led->line_len = 0;
    led->overflow = 0;
    led->write = write;
    led->set_level = set_level_fn;
    led->user = user;
    set_level(led, 0, now_us);
    r_begin(&r);
    r_str(&r, "EVT BOOT vbc_led fw=" VBC_LED_FW_VERSION " proto=");
    r_u32(&r, VBC_LED_PROTO_VERSION);
    r_send(led, &r);
}
