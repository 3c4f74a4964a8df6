// Device parameters (protocol/uktool-protocol.yaml `params`): RAM copy, defaults, range checks,
// and the controller gains derived from them.
#ifndef UK_PARAMS_H
#define UK_PARAMS_H

#include <stdint.h>

#include "controller.h"

namespace uk {

static const uint8_t PARAMS_MAX = 18;

class Params {
public:
    // Load every default value.
    void set_defaults();
    // Index (0-based) of a parameter id, or -1 if there is none (ids are 1..count).
    static int8_t index_of(uint8_t param_id);
    // Number of parameters.
    static uint8_t count();
    // Value by index.
    int32_t at(uint8_t index) const { return values_[index]; }
    // Value by parameter id (call only with a valid id; ids are 1..count, checked by the tests).
    int32_t get(uint8_t param_id) const { return values_[param_id - 1u]; }
    // Check a value against [min, max] of parameter index `index`.
    static bool in_range(uint8_t index, int32_t value);
    // Store a value (already range-checked).
    void set(uint8_t index, int32_t value) { values_[index] = value; }
    // Replace all values (from EEPROM); false and defaults when any value is out of range.
    bool assign(const int32_t* values);
    // Raw array for saving.
    const int32_t* values() const { return values_; }
    // Controller gains of wheel 0 (left) or 1 (right).
    ControllerGains gains(uint8_t wheel) const;

private:
    int32_t values_[PARAMS_MAX];
};

}  // namespace uk

#endif  // UK_PARAMS_H
