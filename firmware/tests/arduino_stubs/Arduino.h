/*
 * Arduino.h (test stub) - declarations only, with the signatures of the Teensyduino API
 * that firmware/teensy41 uses, so that the sketch can be syntax-checked with g++ here
 * (tests/test_c_ctrl.py).  Nothing is implemented: the sketch is never linked against it.
 */
#ifndef EMTRAJ_STUB_ARDUINO_H
#define EMTRAJ_STUB_ARDUINO_H
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define INPUT 0
#define MSBFIRST 1
#define A0 14
#define A1 15

void pinMode(uint8_t pin, uint8_t mode);
void digitalWriteFast(uint8_t pin, uint8_t value);
int analogRead(uint8_t pin);
void analogReadResolution(unsigned int bits);
void analogReadAveraging(unsigned int num);
void noInterrupts(void);
void interrupts(void);

class usb_serial_class {
public:
    void begin(long baud);
    int available(void);
    int read(void);
    size_t print(const char *s);
    size_t println(const char *s);
    size_t write(const char *s);
    int printf(const char *format, ...) __attribute__((format(printf, 2, 3)));
};
extern usb_serial_class Serial;
#endif
