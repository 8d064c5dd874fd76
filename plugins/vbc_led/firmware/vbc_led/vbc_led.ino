/*
 * vbc_led.ino: the LED actuator firmware for an Arduino-compatible board.
 *
 * A thin wrapper: Serial bytes go to the portable protocol core (vbc_led_proto.c), which
 * drives the LED pin through the level callback and times the schedule with micros().
 * The core files live one directory up; `python -m vbc_led.firmware export DIR` assembles a
 * complete sketch folder (see docs/led-firmware.md for flashing with arduino-cli).
 */
#include "vbc_led_proto.h"

#ifndef VBC_LED_PIN
#define VBC_LED_PIN LED_BUILTIN
#endif
#ifndef VBC_LED_BAUD
#define VBC_LED_BAUD 115200
#endif

static vbc_led_t led;

static void write_reply(void *user, const char *text) {
  (void)user;
  Serial.print(text);
}

static void write_level(void *user, uint8_t level, uint32_t now_us) {
  (void)user;
  (void)now_us;
  digitalWrite(VBC_LED_PIN, level ? HIGH : LOW);
}

void setup() {
  pinMode(VBC_LED_PIN, OUTPUT);
  digitalWrite(VBC_LED_PIN, LOW);
  Serial.begin(VBC_LED_BAUD);
  vbc_led_init(&led, write_reply, write_level, NULL, micros());
}

void loop() {
  while (Serial.available() > 0) {
    vbc_led_tick(&led, micros());
    vbc_led_feed(&led, (char)Serial.read(), micros());
  }
  vbc_led_tick(&led, micros());
}
