// Parameter table backed by the generated PARAM_* arrays.
#include "params.h"

#include "proto.h"

namespace uk {

static_assert(proto::PARAM_COUNT == PARAMS_MAX, "Params storage matches the definition");

// See params.h.
void Params::set_defaults() {
    for (uint8_t i = 0; i < proto::PARAM_COUNT; ++i)
        values_[i] = UK_READ_I32(&proto::PARAM_DEFAULT[i]);
}

// See params.h.
int8_t Params::index_of(uint8_t param_id) {
    if (param_id == 0 || param_id > proto::PARAM_COUNT) return -1;
    return static_cast<int8_t>(param_id - 1u);
}

// See params.h.
uint8_t Params::count() { return proto::PARAM_COUNT; }

// See params.h.
bool Params::in_range(uint8_t index, int32_t value) {
    return value >= UK_READ_I32(&proto::PARAM_MIN[index]) &&
           value <= UK_READ_I32(&proto::PARAM_MAX[index]);
}

// See params.h.
bool Params::assign(const int32_t* values) {
    for (uint8_t i = 0; i < proto::PARAM_COUNT; ++i) {
        if (!in_range(i, values[i])) {
            set_defaults();
            return false;
        }
    }
    for (uint8_t i = 0; i < proto::PARAM_COUNT; ++i) values_[i] = values[i];
    return true;
}

// See params.h.
ControllerGains Params::gains(uint8_t wheel) const {
    return controller_gains(get(proto::param::KP), get(proto::param::KI), get(proto::param::KX),
                            get(wheel ? proto::param::FF_RIGHT : proto::param::FF_LEFT),
                            static_cast<int16_t>(get(wheel ? proto::param::DEADBAND_RIGHT
                                                           : proto::param::DEADBAND_LEFT)),
                            static_cast<int16_t>(get(proto::param::PWM_LIMIT)));
}

}  // namespace uk
