// AVR HAL, EEPROM: byte reads, and byte writes started without waiting (about 3.3 ms each on an
// ATmega328P); the core's EEPROM writer polls eeprom_ready() between them.
#if defined(__AVR__)

#include <avr/eeprom.h>

#include "avr.h"

namespace uk {
namespace hal {

// See hal.h.
bool eeprom_ready() { return eeprom_is_ready(); }

// See hal.h.
uint8_t eeprom_read(uint16_t addr) {
    return eeprom_read_byte(reinterpret_cast<const uint8_t*>(addr));
}

// See hal.h.
void eeprom_write(uint16_t addr, uint8_t value) {
    // Ready was checked by the caller, so avr-libc's wait for EEPE returns at once.
    eeprom_write_byte(reinterpret_cast<uint8_t*>(addr), value);
}

}  // namespace hal
}  // namespace uk

#endif  // __AVR__
