/*
 * Arduino.h (test stub) - declarations only, with the signatures of the Teensyduino API
 * that firmware/teensy41 uses, so that the sketch can be syntax-checked with g++ here
 * (tests/firmware/test_c_ctrl.py).  Nothing is implemented here; firmware/tests/sketch_harness.cpp
 * implements these declarations to run the sketch natively (tests/test_sketch.py).
 * The i.MX RT1062 registers the sketch touches directly (GPIO clear register of the enable
 * pin, RTWDOG, clock gate, cycle counter, RAM vector table) are declared as plain volatile
 * objects with the core's names; their values are the core's business (imxrt.h).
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
#define INPUT_PULLUP 2
#define MSBFIRST 1
#define A0 14
#define A1 15

void pinMode(uint8_t pin, uint8_t mode);
void digitalWriteFast(uint8_t pin, uint8_t value);
uint8_t digitalReadFast(uint8_t pin);
int analogRead(uint8_t pin);
void analogReadResolution(unsigned int bits);
void analogReadAveraging(unsigned int num);
void noInterrupts(void);
void interrupts(void);
void __disable_irq(void);
void __enable_irq(void);
uint32_t micros(void);
extern volatile uint32_t F_CPU_ACTUAL;

/* registers (core_pins.h, imxrt.h) */
extern volatile uint32_t GPIO7_DR_CLEAR;
extern volatile uint32_t USB1_PORTSC1; /* the USB port's status: SUSP, the bus is suspended */
#define USB_PORTSC1_SUSP ((uint32_t)(1 << 7))
#define CORE_PIN9_BIT 11
#define CORE_PIN9_BITMASK (1 << (CORE_PIN9_BIT))
#define CORE_PIN9_PORTCLEAR GPIO7_DR_CLEAR
/* A 32-bit peripheral register: reads and writes go through the harness
 * (firmware/tests/sketch_harness.cpp), so a write can have an effect (a watchdog feed) and a
 * read a state (the RTWDOG's ready bits, a running cycle counter). */
struct emtraj_stub_reg32 {
    uint32_t value;
    void operator=(uint32_t v) volatile;
    void operator|=(uint32_t v) volatile;
    operator uint32_t() const volatile;
};
extern volatile emtraj_stub_reg32 ARM_DWT_CYCCNT, CCM_CCGR5;
#define CCM_CCGR_ON 3
#define CCM_CCGR5_WDOG3(n) ((uint32_t)(((n) & 0x03) << 4))
extern volatile emtraj_stub_reg32 WDOG3_CS, WDOG3_CNT, WDOG3_TOVAL, WDOG3_WIN;
#define WDOG_CS_EN ((uint16_t)(1 << 7))
#define WDOG_CS_CLK(n) ((uint16_t)(((n) & 0x03) << 8))
#define WDOG_CS_RCS ((uint16_t)(1 << 10))
#define WDOG_CS_ULK ((uint16_t)(1 << 11))
#define WDOG_CS_CMD32EN ((uint16_t)(1 << 13))
#define WDOG_CS_FLG ((uint16_t)(1 << 14))
#define NVIC_NUM_INTERRUPTS 160
enum IRQ_NUMBER_t { IRQ_TEMPERATURE_PANIC = 64 };
extern "C" void (*volatile _VectorsRam[NVIC_NUM_INTERRUPTS + 16])(void);

class usb_serial_class {
public:
    void begin(long baud);
    int available(void);
    int read(void);
    int availableForWrite(void);
    uint8_t dtr(void);
    size_t print(const char *s);
    size_t println(const char *s);
    size_t write(const char *s);
    int printf(const char *format, ...) __attribute__((format(printf, 2, 3)));
};
extern usb_serial_class Serial;
#endif
