/* IntervalTimer.h (test stub): the Teensy 4 signatures, declarations only. */
#ifndef EMTRAJ_STUB_INTERVALTIMER_H
#define EMTRAJ_STUB_INTERVALTIMER_H
#include <stdint.h>
class IntervalTimer {
public:
    bool begin(void (*funct)(), unsigned int microseconds);
    void end();
    void priority(uint8_t n);
};
#endif
