// GENERATED from protocol/uktool-protocol.yaml by tools/ukgen/codegen.py; do not edit.
// Schema hash 0x8D582F78. See protocol/spec.md.
#ifndef UK_PROTOCOL_H
#define UK_PROTOCOL_H

#include <stdint.h>

// Define UK_PROGMEM as PROGMEM before including this header to keep tables in flash.
#ifndef UK_PROGMEM
#define UK_PROGMEM
#endif

namespace uk {
namespace proto {

constexpr uint8_t PROTOCOL_VERSION = 1;
constexpr uint32_t SCHEMA_HASH = 0x8D582F78u;
constexpr uint32_t BAUD = 115200u;
// Largest frame on the wire (delimiter included) and body (type, seq, payload, CRC).
constexpr uint8_t MAX_FRAME_BYTES = 64;
constexpr uint8_t MAX_BODY_BYTES = 62;
constexpr uint8_t HEADER_BYTES = 2;
constexpr uint8_t CRC_BYTES = 2;
constexpr uint8_t MAX_PAYLOAD_BYTES = 58;
constexpr uint8_t DELIMITER = 0;
constexpr uint8_t OFF_TYPE = 0;  // body byte offsets
constexpr uint8_t OFF_SEQ = 1;
constexpr uint8_t OFF_PAYLOAD = 2;
// CRC-16/MCRF4XX (avr-libc _crc_ccitt_update) and CRC-32/ISO-HDLC (zlib).
constexpr uint16_t CRC16_INIT = 0xFFFF;
constexpr uint16_t CRC16_POLY_REFLECTED = 0x8408;
constexpr uint16_t CRC16_CHECK = 0x6F91;
constexpr uint32_t CRC32_POLY_REFLECTED = 0xEDB88320u;
constexpr uint32_t CRC32_CHECK = 0xCBF43926u;

constexpr uint8_t LINK_MAX_WINDOW_FRAMES = 8;
constexpr uint8_t LINK_RTO_MIN_MS = 25;
constexpr uint16_t LINK_RTO_MAX_MS = 5000;
constexpr uint8_t LINK_RETRIES = 5;
constexpr uint16_t LINK_BOOT_WAIT_MS = 2000;

constexpr int32_t PWM_FULL_SCALE = 1024;  // PWM command units for 100 % duty; telemetry pwm and PWM parameters use it
constexpr int32_t GAIN_FRAC_BITS = 16;  // Controller gains are Q16.16: real gain = value / 65536
constexpr int32_t RATE_FRAC_BITS = 16;  // Wheel rates on the wire are Q16.16 counts per control tick
constexpr int32_t STOP_RAMP_TICKS = 64;  // A STOP or end-of-table ramp reaches zero within this many ticks from any rate: each wheel's step is max(stop_ramp, 4 x ((|rate_q16| >> 8) + 1)) in Q16, more than |rate| / 64
constexpr int32_t DRIVE_RATE_MAX_Q16 = 4194304;  // Largest |left| and |right| of a RATE-mode DRIVE: 64 counts per tick in Q16.16
constexpr int32_t DRIVE_HOLD_MS_MAX = 2000;  // Largest DRIVE.hold_ms (the smallest is 1)
constexpr int32_t STOP_DEADLINE_TICKS = 100;  // Ticks in STOPPING after which the device cuts the motors itself with STOP_TIMEOUT (1 s at 100 Hz)
constexpr int32_t STREAM_QUEUE_BYTES = 80;  // Bytes a device's stream queue holds (every board: the EEPROM writer's buffer, idle during a run); a streamed run starts once it is full
constexpr int32_t STREAM_MAX_BYTES = 65535;  // Largest STREAM_BEGIN.total_len: a streamed table is at most this long (the device's table checks count bytes in 16 bits); a v3 figure-eight of 6 bytes a second streams for about three hours
constexpr int32_t UPLOAD_IDLE_TIMEOUT_MS = 30000;  // RECEIVING with no upload frame (new, duplicate or damaged) for longer than this, and no upload request waiting on the EEPROM: the device drops the staged bytes, returns to READY/IDLE with the stored table intact and sends EVENT UPLOAD_TIMEOUT. A live host leaves at most 5 s (rto_max_ms) between resends, 7.7 s when one is lost (spec section 3): about 4 times that, for a device clock running ahead of the host's, as the firmware on simavr does

// Device state machine
enum class State : uint8_t {
    IDLE = 0,  // motors off, no valid table stored
    RECEIVING = 1,  // an upload is being staged into the spare EEPROM slot; motors off
    READY = 2,  // motors off, a valid table is stored and may be run
    RUNNING = 3,  // the executor replays the table (the stored one, or a streamed one: STREAM_BEGIN) and the controller drives the motors; a streamed run first fills its queue with the motors off and the tick at 0, and moves from EVENT RUN_STARTED on
    STOPPING = 4,  // controlled ramp of both wheel references to zero (STOP, end of table)
    FAULT = 5,  // motors off and latched until CLEAR_FAULT (an ESTOP: until ESTOP_CLEAR, through resets and power cycles); fault bits say why
    DRIVING = 6,  // streamed DRIVE setpoints drive the wheels; no table is replayed
};
constexpr uint8_t STATE_COUNT = 7;

// How DRIVE.left and DRIVE.right are read
enum class DriveMode : uint8_t {
    RATE = 0,  // closed loop: left/right are wheel rates in Q16.16 counts per control tick, within +-DRIVE_RATE_MAX_Q16; the controller with all its gains tracks them. The reference rate slews toward the setpoint by at most stop_ramp per tick and the reference position integrates the reference rate, so the following-error and stall checks work as in a run
    PWM = 1,  // open loop: left/right are PWM commands in PWM_FULL_SCALE units (within +-PWM_FULL_SCALE), clamped to +-pwm_limit, motor polarity and swap applied, no controller; stall detection applies, the following-error check does not
};
constexpr uint8_t DRIVE_MODE_COUNT = 2;

// Result codes carried by NAK (OK is never sent in a NAK; an ACK means OK)
enum class Error : uint8_t {
    OK = 0,  // success
    BAD_LENGTH = 1,  // payload length does not match the message layout
    UNKNOWN_MESSAGE = 2,  // message type is not a request this device knows
    SEQ_GAP = 3,  // link: seq is ahead of the expected one; resend from next_seq (does not consume a seq)
    NO_SESSION = 4,  // no HELLO received since reset; only HELLO, PING, STATUS_GET, STOP and ESTOP are served
    SCHEMA_MISMATCH = 5,  // the host's HELLO carried another protocol version or schema hash
    ILLEGAL_STATE = 6,  // the message is not legal in the current state
    NO_TABLE = 7,  // RUN without a valid stored table
    FAULT_ACTIVE = 8,  // refused while in FAULT; send CLEAR_FAULT first (ESTOP_CLEAR while the ESTOP is latched: CLEAR_FAULT itself is refused FAULT_ACTIVE then)
    TOO_LARGE = 9,  // UPLOAD_BEGIN total_len is 0 or above the table capacity
    OVERFLOW = 10,  // UPLOAD_DATA would go beyond the total_len given in UPLOAD_BEGIN
    LENGTH_MISMATCH = 11,  // UPLOAD_COMMIT before total_len bytes were received
    CRC_MISMATCH = 12,  // CRC-32 of the staged bytes differs from UPLOAD_BEGIN's crc32
    TABLE_INVALID = 13,  // the staged table's header is malformed (magic, version, sizes)
    PERIOD_MISMATCH = 14,  // the table was compiled for another control period than the device's
    TABLE_MISMATCH = 15,  // RUN's table_crc32 is not the stored table's CRC-32
    BAD_PARAM_ID = 16,  // no parameter with this id
    OUT_OF_RANGE = 17,  // parameter value outside [min, max]
    STORAGE_ERROR = 18,  // EEPROM read-back differs from what was written
    STREAM_FULL = 19,  // STREAM_DATA not taken, nothing changed: the stream queue has no room for the chunk yet, or its offset is not the next byte the device expects (an earlier chunk was not taken). Flow control, not a failure: send the bytes from that offset again later
};
constexpr uint8_t ERROR_COUNT = 20;

// Codes of asynchronous EVENT messages
enum class Event : uint8_t {
    BOOT = 0,  // the device (re)started; detail = MCU reset cause register (MCUSR on AVR)
    FAULT_RAISED = 1,  // a fault bit was set and the device entered FAULT; detail = the new bits
    RUN_STARTED = 2,  // RUN accepted; detail = table CRC-32 (as i32)
    TABLE_DONE = 3,  // the executor reached the end of the table; detail = ticks run
    STOPPED = 4,  // a STOP ramp (or the end-of-table ramp) finished, motors off; detail = ticks run
    FAULT_CLEARED = 5,  // CLEAR_FAULT accepted; detail = the bits that were cleared
    DRIVE_TIMEOUT = 6,  // no DRIVE arrived within the last one's hold_ms: the device stopped the wheels itself (RATE: the STOP ramp; PWM: motors off at once); detail = ticks driven. Not a fault: nothing latches
    UPLOAD_TIMEOUT = 7,  // an upload went quiet for longer than UPLOAD_IDLE_TIMEOUT_MS: the staged bytes were dropped, the stored table stays; detail = bytes received. Not a fault: nothing latches
    ESTOP_CLEARED = 8,  // ESTOP_CLEAR accepted: the ESTOP latch is released (in RAM and EEPROM) and FAULT left; detail = the bits that were cleared
    STREAM_UNDERRUN = 9,  // a streamed run's executor needed a segment whose bytes had not arrived: the STOP ramp runs from this tick's rates, then FAULT with UNDERRUN (EVENT FAULT_RAISED); detail = the table bytes received
    STREAM_DONE = 10,  // the last byte of a streamed table arrived and the table passed every check (its CRC-32 included); detail = the fewest bytes the stream queue held from RUN_STARTED until then
};
constexpr uint8_t EVENT_COUNT = 11;

// Board identifiers reported by INFO
enum class Board : uint8_t {
    UNKNOWN = 0,  // not identified
    UNO = 1,  // Arduino Uno (ATmega328P)
    NANO = 2,  // Arduino Nano (ATmega328P)
    MEGA2560 = 3,  // Arduino Mega 2560 (ATmega2560)
    SIMAVR = 4,  // the AVR firmware running in the simavr virtual robot
    NATIVE = 5,  // the portable firmware core built for the host
    EMULATOR = 6,  // the Python simulated device (emu://)
};
constexpr uint8_t BOARD_COUNT = 7;

// Message type ids (body byte 0).
enum class MsgType : uint8_t {
    HELLO = 0x01,  // request
    PING = 0x02,  // request
    STATUS_GET = 0x03,  // request
    UPLOAD_BEGIN = 0x10,  // request
    UPLOAD_DATA = 0x11,  // request
    UPLOAD_COMMIT = 0x12,  // request
    UPLOAD_ABORT = 0x13,  // request
    STREAM_BEGIN = 0x14,  // request
    STREAM_DATA = 0x15,  // request
    RUN = 0x20,  // request
    STOP = 0x21,  // request
    ESTOP = 0x22,  // request
    CLEAR_FAULT = 0x23,  // request
    DRIVE = 0x24,  // request
    ESTOP_CLEAR = 0x25,  // request
    PARAM_GET = 0x30,  // request
    PARAM_SET = 0x31,  // request
    PARAM_DEFAULTS = 0x32,  // request
    ACK = 0x40,  // reply
    NAK = 0x41,  // reply
    INFO = 0x42,  // reply
    STATUS = 0x43,  // reply
    PARAM_VALUE = 0x44,  // reply
    TELEMETRY = 0x80,  // async
    EVENT = 0x81,  // async
};

// Fault bits (STATUS.fault_bits, EVENT.fault_bits); run-time bits (0-4, 8-11) latch FAULT, boot-time bits (5-7) only report
namespace fault_bit {
constexpr uint16_t ESTOP = uint16_t(1u << 0);  // ESTOP received; latched in EEPROM: it survives a reset and a power cycle (the device boots in FAULT with it) and only ESTOP_CLEAR releases it (CLEAR_FAULT does not)
constexpr uint16_t STALL_LEFT = uint16_t(1u << 1);  // left |pwm| >= stall_pwm with no encoder count for stall_time_ms
constexpr uint16_t STALL_RIGHT = uint16_t(1u << 2);  // right wheel stall, as above
constexpr uint16_t LINK_TIMEOUT = uint16_t(1u << 3);  // no valid frame from the host for link_timeout_ms while RUNNING, STOPPING or DRIVING
constexpr uint16_t TICK_OVERRUN = uint16_t(1u << 4);  // a control tick did not finish before the next one was due
constexpr uint16_t WATCHDOG_RESET = uint16_t(1u << 5);  // the last reset was caused by the hardware watchdog
constexpr uint16_t TABLE_CORRUPT = uint16_t(1u << 6);  // the stored table failed its CRC-32 at boot and was discarded
constexpr uint16_t PARAMS_CORRUPT = uint16_t(1u << 7);  // stored parameters failed their check at boot; defaults loaded
constexpr uint16_t FOLLOWING_ERROR = uint16_t(1u << 8);  // a wheel's |reference - measured| position exceeded following_error_max counts while RUNNING, STOPPING or DRIVING in RATE mode
constexpr uint16_t STOP_TIMEOUT = uint16_t(1u << 9);  // a STOP or end-of-table ramp was still running at its deadline (STOP_DEADLINE_TICKS); the device cut the motors itself
constexpr uint16_t ENCODER_OVERRUN = uint16_t(1u << 10);  // while RUNNING, STOPPING or DRIVING, a wheel's encoder stepped faster than the device samples it (both channels changed between two samples): its counts can no longer be trusted
constexpr uint16_t UNDERRUN = uint16_t(1u << 11);  // a streamed run starved: its executor needed a segment that had not arrived (the host stalled, the cable was pulled). The wheels ramp to a stop as for STOP, then FAULT
}

// TELEMETRY.flags
namespace telemetry_bit {
constexpr uint8_t SAT_LEFT = uint8_t(1u << 0);  // left PWM was clamped to pwm_limit this tick
constexpr uint8_t SAT_RIGHT = uint8_t(1u << 1);  // right PWM was clamped this tick
constexpr uint8_t TABLE_END = uint8_t(1u << 2);  // the executor is past the last segment (references ramp to zero)
constexpr uint8_t TX_DROPPED = uint8_t(1u << 3);  // at least one earlier TELEMETRY was skipped because the TX buffer was full
}

// Message layouts: offsets are from the first payload byte (after type and seq).
namespace msg {
// HELLO (request): Open a session: resets the device's expected seq to this frame's seq + 1 (accepted with any seq).
namespace hello {
constexpr uint8_t ID = 0x01;
constexpr uint8_t LEN_MIN = 5;
constexpr uint8_t LEN_MAX = 5;
constexpr bool READ_ONLY = true;
constexpr bool SESSIONLESS = true;
constexpr uint8_t OFF_PROTOCOL_VERSION = 0;  // u8
constexpr uint8_t OFF_SCHEMA_HASH = 1;  // u32
}
// PING (request): Liveness and round-trip check; also refreshes the link timeout.
namespace ping {
constexpr uint8_t ID = 0x02;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = true;
constexpr bool SESSIONLESS = true;
}
// STATUS_GET (request): Ask for the device state.
namespace status_get {
constexpr uint8_t ID = 0x03;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = true;
constexpr bool SESSIONLESS = true;
}
// UPLOAD_BEGIN (request): Start staging a table of total_len bytes into the spare slot; the stored table stays valid until COMMIT.
namespace upload_begin {
constexpr uint8_t ID = 0x10;
constexpr uint8_t LEN_MIN = 6;
constexpr uint8_t LEN_MAX = 6;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_TOTAL_LEN = 0;  // u16 bytes
constexpr uint8_t OFF_CRC32 = 2;  // u32
}
// UPLOAD_DATA (request): Next chunk of the table; its offset is the number of bytes accepted since UPLOAD_BEGIN (in-order link delivery). ACKed only once stored.
namespace upload_data {
constexpr uint8_t ID = 0x11;
constexpr uint8_t LEN_MIN = 1;
constexpr uint8_t LEN_MAX = 58;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_DATA = 0;  // bytes [1..58]
}
// UPLOAD_COMMIT (request): Verify length, CRC-32 and table header of the staged bytes and make them the stored table atomically.
namespace upload_commit {
constexpr uint8_t ID = 0x12;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
}
// UPLOAD_ABORT (request): Discard the staged bytes; the previously stored table (if any) stays.
namespace upload_abort {
constexpr uint8_t ID = 0x13;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
}
// STREAM_BEGIN (request): Start a streamed run of a table that is sent as it runs and never stored (the stored table stays untouched): RUNNING with an empty stream queue, motors off. The table's bytes follow in STREAM_DATA; the device checks them as they arrive (its header against the device before anything moves) and starts the run (EVENT RUN_STARTED) once the queue is full or holds the whole table. Waits for EEPROM writes still in progress (the queue shares their buffer).
namespace stream_begin {
constexpr uint8_t ID = 0x14;
constexpr uint8_t LEN_MIN = 8;
constexpr uint8_t LEN_MAX = 8;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_TOTAL_LEN = 0;  // u32 bytes
constexpr uint8_t OFF_CRC32 = 4;  // u32
}
// STREAM_DATA (request): The next bytes of a streamed table. ACK: every byte was taken and checked; STREAM_FULL: none was (no room yet, or not the next offset): send them again later. A chunk that fails the table checks (TABLE_INVALID, PERIOD_MISMATCH, CRC_MISMATCH; OVERFLOW past total_len) ends the stream: before motion the device returns to READY/IDLE, after it the STOP ramp runs.
namespace stream_data {
constexpr uint8_t ID = 0x15;
constexpr uint8_t LEN_MIN = 5;
constexpr uint8_t LEN_MAX = 58;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_OFFSET = 0;  // u32 bytes
constexpr uint8_t OFF_DATA = 4;  // bytes [1..54]
}
// RUN (request): Start replaying the stored table from tick 0; refused unless table_crc32 names the stored table.
namespace run {
constexpr uint8_t ID = 0x20;
constexpr uint8_t LEN_MIN = 4;
constexpr uint8_t LEN_MAX = 4;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_TABLE_CRC32 = 0;  // u32
}
// STOP (request): Controlled stop: ramp both wheel references to zero at stop_ramp (faster when needed to end within STOP_RAMP_TICKS), then motors off. Always accepted.
namespace stop {
constexpr uint8_t ID = 0x21;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = true;
}
// ESTOP (request): Emergency stop: motors off at once, FAULT with ESTOP. Acted on before any seq check, in every state. The latch is then written to EEPROM from the main loop (after the motors are off), so it survives a reset and a power cycle until ESTOP_CLEAR.
namespace estop {
constexpr uint8_t ID = 0x22;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = true;
}
// CLEAR_FAULT (request): Leave FAULT (to READY if a valid table is stored, else IDLE) and clear the fault bits. Refused FAULT_ACTIVE (nothing changes) while the ESTOP is latched: that takes ESTOP_CLEAR.
namespace clear_fault {
constexpr uint8_t ID = 0x23;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
}
// DRIVE (request): Stream wheel setpoints (see drive_mode). From IDLE or READY it enters DRIVING with tick, telemetry tick and measured counts from 0, as RUN does; in DRIVING it replaces the setpoints (a DRIVE of the other mode is refused ILLEGAL_STATE: STOP first). The setpoints hold for hold_ms; when no DRIVE follows in time the device stops the wheels itself with EVENT DRIVE_TIMEOUT. Values out of bounds are refused OUT_OF_RANGE and change nothing.
namespace drive {
constexpr uint8_t ID = 0x24;
constexpr uint8_t LEN_MIN = 11;
constexpr uint8_t LEN_MAX = 11;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_MODE = 0;  // u8
constexpr uint8_t OFF_LEFT = 1;  // i32
constexpr uint8_t OFF_RIGHT = 5;  // i32
constexpr uint8_t OFF_HOLD_MS = 9;  // u16 ms
}
// ESTOP_CLEAR (request): Release the ESTOP latch (RAM and EEPROM; ACK once the EEPROM byte is written and read back, STORAGE_ERROR if not) and leave FAULT as CLEAR_FAULT does, clearing every fault bit; EVENT ESTOP_CLEARED. The only request that releases a latched ESTOP.
namespace estop_clear {
constexpr uint8_t ID = 0x25;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
}
// PARAM_GET (request): Read one parameter.
namespace param_get {
constexpr uint8_t ID = 0x30;
constexpr uint8_t LEN_MIN = 1;
constexpr uint8_t LEN_MAX = 1;
constexpr bool READ_ONLY = true;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_PARAM_ID = 0;  // u8
}
// PARAM_SET (request): Write one parameter to RAM and EEPROM; the reply echoes the stored value.
namespace param_set {
constexpr uint8_t ID = 0x31;
constexpr uint8_t LEN_MIN = 5;
constexpr uint8_t LEN_MAX = 5;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
constexpr uint8_t OFF_PARAM_ID = 0;  // u8
constexpr uint8_t OFF_VALUE = 1;  // i32
}
// PARAM_DEFAULTS (request): Restore every parameter to its default (RAM and EEPROM).
namespace param_defaults {
constexpr uint8_t ID = 0x32;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
constexpr bool READ_ONLY = false;
constexpr bool SESSIONLESS = false;
}
// ACK (reply): The request with this seq (and every earlier one) was executed successfully.
namespace ack {
constexpr uint8_t ID = 0x40;
constexpr uint8_t LEN_MIN = 0;
constexpr uint8_t LEN_MAX = 0;
}
// NAK (reply): The request with this seq was refused (error), or for SEQ_GAP: frames from next_seq on must be resent.
namespace nak {
constexpr uint8_t ID = 0x41;
constexpr uint8_t LEN_MIN = 2;
constexpr uint8_t LEN_MAX = 2;
constexpr uint8_t OFF_ERROR = 0;  // u8
constexpr uint8_t OFF_NEXT_SEQ = 1;  // u8
}
// INFO (reply): Answer to HELLO. Its layout is frozen for every protocol version so a mismatch can always be reported.
namespace info {
constexpr uint8_t ID = 0x42;
constexpr uint8_t LEN_MIN = 30;
constexpr uint8_t LEN_MAX = 30;
constexpr uint8_t OFF_PROTOCOL_VERSION = 0;  // u8
constexpr uint8_t OFF_SCHEMA_HASH = 1;  // u32
constexpr uint8_t OFF_FW_MAJOR = 5;  // u8
constexpr uint8_t OFF_FW_MINOR = 6;  // u8
constexpr uint8_t OFF_FW_PATCH = 7;  // u8
constexpr uint8_t OFF_BUILD_ID = 8;  // u32
constexpr uint8_t OFF_BOARD = 12;  // u8
constexpr uint8_t OFF_MCU_SIGNATURE = 13;  // u32
constexpr uint8_t OFF_CONTROL_PERIOD_US = 17;  // u32 us
constexpr uint8_t OFF_TABLE_CAPACITY_BYTES = 21;  // u16 bytes
constexpr uint8_t OFF_RX_WINDOW_BYTES = 23;  // u16 bytes
constexpr uint8_t OFF_MAX_FRAME_BYTES = 25;  // u8 bytes
constexpr uint8_t OFF_ACK_DELAY_MAX_MS = 26;  // u16 ms
constexpr uint8_t OFF_PARAM_COUNT = 28;  // u8
constexpr uint8_t OFF_SESSION_OK = 29;  // u8
}
// STATUS (reply): Answer to STATUS_GET.
namespace status {
constexpr uint8_t ID = 0x43;
constexpr uint8_t LEN_MIN = 25;
constexpr uint8_t LEN_MAX = 25;
constexpr uint8_t OFF_STATE = 0;  // u8
constexpr uint8_t OFF_FAULT_BITS = 1;  // u16
constexpr uint8_t OFF_TABLE_LEN = 3;  // u16 bytes
constexpr uint8_t OFF_TABLE_CRC32 = 5;  // u32
constexpr uint8_t OFF_RUN_TICK = 9;  // u32 ticks
constexpr uint8_t OFF_UPTIME_MS = 13;  // u32 ms
constexpr uint8_t OFF_RX_BAD_CRC = 17;  // u16
constexpr uint8_t OFF_RX_BAD_FRAME = 19;  // u16
constexpr uint8_t OFF_RX_OVERFLOW = 21;  // u16
constexpr uint8_t OFF_SEQ_GAPS = 23;  // u16
}
// PARAM_VALUE (reply): Answer to PARAM_GET and PARAM_SET.
namespace param_value {
constexpr uint8_t ID = 0x44;
constexpr uint8_t LEN_MIN = 5;
constexpr uint8_t LEN_MAX = 5;
constexpr uint8_t OFF_PARAM_ID = 0;  // u8
constexpr uint8_t OFF_VALUE = 1;  // i32
}
// TELEMETRY (async): Sent every telemetry_divider ticks while RUNNING, STOPPING or DRIVING, and once on the tick that ends the run or the drive. In PWM-mode DRIVING the reference rates are 0 and the reference counts equal the measured counts.
namespace telemetry {
constexpr uint8_t ID = 0x80;
constexpr uint8_t LEN_MIN = 42;
constexpr uint8_t LEN_MAX = 42;
constexpr uint8_t OFF_TICK = 0;  // u32 ticks
constexpr uint8_t OFF_STATE = 4;  // u8
constexpr uint8_t OFF_FLAGS = 5;  // u8
constexpr uint8_t OFF_LEFT_REF_COUNTS = 6;  // i32 counts
constexpr uint8_t OFF_LEFT_MEAS_COUNTS = 10;  // i32 counts
constexpr uint8_t OFF_LEFT_REF_RATE_Q16 = 14;  // i32 counts/tick Q16.16
constexpr uint8_t OFF_LEFT_MEAS_RATE_Q16 = 18;  // i32 counts/tick Q16.16
constexpr uint8_t OFF_LEFT_PWM = 22;  // i16 PWM_FULL_SCALE
constexpr uint8_t OFF_RIGHT_REF_COUNTS = 24;  // i32 counts
constexpr uint8_t OFF_RIGHT_MEAS_COUNTS = 28;  // i32 counts
constexpr uint8_t OFF_RIGHT_REF_RATE_Q16 = 32;  // i32 counts/tick Q16.16
constexpr uint8_t OFF_RIGHT_MEAS_RATE_Q16 = 36;  // i32 counts/tick Q16.16
constexpr uint8_t OFF_RIGHT_PWM = 40;  // i16 PWM_FULL_SCALE
}
// EVENT (async): Something happened (see event codes); faults are also latched in STATUS, so a lost EVENT is never lost information.
namespace event {
constexpr uint8_t ID = 0x81;
constexpr uint8_t LEN_MIN = 12;
constexpr uint8_t LEN_MAX = 12;
constexpr uint8_t OFF_CODE = 0;  // u8
constexpr uint8_t OFF_STATE = 1;  // u8
constexpr uint8_t OFF_FAULT_BITS = 2;  // u16
constexpr uint8_t OFF_TICK = 4;  // u32 ticks
constexpr uint8_t OFF_DETAIL = 8;  // i32
}
}  // namespace msg

// Parameters: ids, and plain arrays indexed 0..PARAM_COUNT-1 in id order.
constexpr uint8_t PARAM_COUNT = 18;
namespace param {
constexpr uint8_t KP = 1;  // i32 PWM per (count/tick)
constexpr uint8_t KI = 2;  // i32 PWM per count
constexpr uint8_t KX = 3;  // i32 PWM per count
constexpr uint8_t FF_LEFT = 4;  // i32 PWM per (count/tick)
constexpr uint8_t FF_RIGHT = 5;  // i32 PWM per (count/tick)
constexpr uint8_t DEADBAND_LEFT = 6;  // u16 PWM
constexpr uint8_t DEADBAND_RIGHT = 7;  // u16 PWM
constexpr uint8_t PWM_LIMIT = 8;  // u16 PWM
constexpr uint8_t STOP_RAMP = 9;  // u32 counts/tick per tick
constexpr uint8_t STALL_PWM = 10;  // u16 PWM
constexpr uint8_t STALL_TIME_MS = 11;  // u16 ms
constexpr uint8_t LINK_TIMEOUT_MS = 12;  // u16 ms
constexpr uint8_t COUNTS_PER_REV = 13;  // u16 counts
constexpr uint8_t TELEMETRY_DIVIDER = 14;  // u8 ticks
constexpr uint8_t POLARITY = 15;  // u8 bits
constexpr uint8_t FOLLOWING_ERROR_MAX = 16;  // u16 counts
constexpr uint8_t DRIVER = 17;  // u8 
constexpr uint8_t BAUD = 18;  // u32 bit/s
}
// Storage type codes used in PARAM_TYPE.
enum class ParamType : uint8_t { U8 = 0, I8 = 1, U16 = 2, I16 = 3, U32 = 4, I32 = 5 };
const uint8_t PARAM_ID[PARAM_COUNT] UK_PROGMEM = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
const uint8_t PARAM_TYPE[PARAM_COUNT] UK_PROGMEM = {5, 5, 5, 5, 5, 2, 2, 2, 4, 2, 2, 2, 2, 0, 0, 2, 0, 4};
const int32_t PARAM_MIN[PARAM_COUNT] UK_PROGMEM = {0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 9600};
const int32_t PARAM_MAX[PARAM_COUNT] UK_PROGMEM = {16777216, 4194304, 4194304, 67108864, 67108864, 1024, 1024, 1024, 16777216, 1024, 10000, 60000, 65535, 255, 63, 16384, 2, 115200};
const int32_t PARAM_DEFAULT[PARAM_COUNT] UK_PROGMEM = {524288, 32768, 131072, 1966080, 1966080, 80, 80, 1024, 32768, 700, 500, 0, 1440, 1, 0, 720, 0, 115200};
// Symbolic values of parameter driver.
namespace driver_value {
constexpr uint8_t L298N = 0;
constexpr uint8_t TB6612FNG = 1;
constexpr uint8_t PWM_DIR = 2;
}

// Request legality: OUTCOME_OK executes, OUTCOME_NOOP acks without effect, other values are the Error to NAK with. Columns: IDLE, RECEIVING, READY, RUNNING, STOPPING, FAULT, DRIVING.
constexpr uint8_t OUTCOME_OK = 0;
constexpr uint8_t OUTCOME_NOOP = 0xFE;
constexpr uint8_t REQUEST_COUNT = 18;
const uint8_t REQUEST_TYPES[REQUEST_COUNT] UK_PROGMEM = {0x01, 0x02, 0x03, 0x10, 0x11, 0x12, 0x13, 0x14, 0x15, 0x20, 0x21, 0x22, 0x23, 0x24, 0x25, 0x30, 0x31, 0x32};
// Payload length limits of each request, in REQUEST_TYPES order.
const uint8_t REQUEST_LEN_MIN[REQUEST_COUNT] UK_PROGMEM = {5, 0, 0, 6, 1, 0, 0, 8, 5, 4, 0, 0, 0, 11, 0, 1, 5, 0};
const uint8_t REQUEST_LEN_MAX[REQUEST_COUNT] UK_PROGMEM = {5, 0, 0, 6, 58, 0, 0, 8, 58, 4, 0, 0, 0, 11, 0, 1, 5, 0};
const uint8_t LEGALITY[REQUEST_COUNT][STATE_COUNT] UK_PROGMEM = {
    {0, 0, 0, 0, 0, 0, 0},  // HELLO
    {0, 0, 0, 0, 0, 0, 0},  // PING
    {0, 0, 0, 0, 0, 0, 0},  // STATUS_GET
    {0, 0, 0, 6, 6, 8, 6},  // UPLOAD_BEGIN
    {6, 0, 6, 6, 6, 8, 6},  // UPLOAD_DATA
    {6, 0, 6, 6, 6, 8, 6},  // UPLOAD_COMMIT
    {254, 0, 254, 254, 254, 254, 254},  // UPLOAD_ABORT
    {0, 6, 0, 6, 6, 8, 6},  // STREAM_BEGIN
    {6, 6, 6, 0, 6, 8, 6},  // STREAM_DATA
    {7, 6, 0, 6, 6, 8, 6},  // RUN
    {254, 254, 254, 0, 254, 254, 0},  // STOP
    {0, 0, 0, 0, 0, 0, 0},  // ESTOP
    {254, 254, 254, 254, 254, 0, 254},  // CLEAR_FAULT
    {0, 6, 0, 6, 6, 8, 0},  // DRIVE
    {254, 254, 254, 254, 254, 0, 254},  // ESTOP_CLEAR
    {0, 0, 0, 0, 0, 0, 0},  // PARAM_GET
    {0, 6, 0, 6, 6, 0, 6},  // PARAM_SET
    {0, 6, 0, 6, 6, 0, 6},  // PARAM_DEFAULTS
};

// Define UK_READ_U8 as pgm_read_byte before including this header when UK_PROGMEM is
// PROGMEM.
#ifndef UK_READ_U8
#define UK_READ_U8(p) (*(p))
#endif

// Row of a request type in the request tables above (REQUEST_COUNT if none): a search of
// REQUEST_TYPES, which costs no RAM where a switch would become a lookup array.
inline uint8_t request_index(uint8_t type) {
    uint8_t i = 0;
    while (i < REQUEST_COUNT && UK_READ_U8(&REQUEST_TYPES[i]) != type) ++i;
    return i;
}

// True if the request type changes nothing (executed again when duplicated).
inline bool is_read_only(uint8_t type) {
    return type == 0x01 || type == 0x02 || type == 0x03 || type == 0x30;
}

// True if the request type is served before a matching HELLO.
inline bool is_sessionless(uint8_t type) {
    return type == 0x01 || type == 0x02 || type == 0x03 || type == 0x21 || type == 0x22;
}

// Little-endian field access on payload bytes (no alignment or packing assumed).
inline uint16_t get_u16(const uint8_t* p) {
    return uint16_t(p[0] | (uint16_t(p[1]) << 8));
}
inline uint32_t get_u32(const uint8_t* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) |
           (uint32_t(p[3]) << 24);
}
inline int16_t get_i16(const uint8_t* p) { return int16_t(get_u16(p)); }
inline int32_t get_i32(const uint8_t* p) { return int32_t(get_u32(p)); }
inline void put_u16(uint8_t* p, uint16_t v) {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
    p[2] = uint8_t(v >> 16);
    p[3] = uint8_t(v >> 24);
}
inline void put_i16(uint8_t* p, int16_t v) { put_u16(p, uint16_t(v)); }
inline void put_i32(uint8_t* p, int32_t v) { put_u32(p, uint32_t(v)); }

}  // namespace proto
}  // namespace uk

#endif  // UK_PROTOCOL_H
