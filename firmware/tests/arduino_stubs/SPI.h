/* SPI.h (test stub): the Teensyduino SPI signatures, declarations only. */
#ifndef EMTRAJ_STUB_SPI_H
#define EMTRAJ_STUB_SPI_H
#include <stdint.h>
#define SPI_MODE0 0x00
class SPISettings {
public:
    SPISettings(uint32_t clock, uint8_t bitOrder, uint8_t dataMode);
};
class SPIClass {
public:
    void begin();
    void beginTransaction(SPISettings settings);
    uint16_t transfer16(uint16_t data);
    void endTransaction(void);
};
extern SPIClass SPI;
#endif
