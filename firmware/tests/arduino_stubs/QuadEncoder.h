/* QuadEncoder.h (test stub): the Teensy 4.x QuadEncoder signatures, declarations only. */
#ifndef EMTRAJ_STUB_QUADENCODER_H
#define EMTRAJ_STUB_QUADENCODER_H
#include <stdint.h>
class QuadEncoder {
public:
    QuadEncoder(uint8_t encoder_ch = 255, uint8_t PhaseA_pin = 255, uint8_t PhaseB_pin = 255, uint8_t pin_pus = 0,
                uint8_t index_pin = 255, uint8_t home_pin = 255, uint8_t trigger_pin = 255);
    void setInitConfig();
    void init();
    int32_t read();
    void write(uint32_t value);
};
#endif
