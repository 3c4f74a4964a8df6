"""GENERATED from protocol/uktool-protocol.yaml by uktool.protocol.codegen; do not edit."""

from __future__ import annotations

from enum import IntEnum, IntFlag

PROTOCOL_VERSION = 1
SCHEMA_HASH = 0xB64CA1D0
PROTOCOL = {'name': 'uktool',
 'version': 1,
 'baud': 115200,
 'byte_format': '8N1',
 'max_frame_bytes': 64,
 'max_body_bytes': 62,
 'header_bytes': 2,
 'crc_bytes': 2,
 'max_payload_bytes': 58,
 'delimiter': 0,
 'crc16': {'name': 'CRC-16/MCRF4XX',
           'poly_reflected': 33800,
           'init': 65535,
           'xorout': 0,
           'check': 28561},
 'crc32': {'name': 'CRC-32/ISO-HDLC',
           'poly_reflected': 3988292384,
           'init': 4294967295,
           'xorout': 4294967295,
           'check': 3421780262}}
LINK = {'seq_modulo': 256,
 'max_window_frames': 8,
 'rto_min_ms': 25,
 'rto_max_ms': 5000,
 'retries': 5,
 'boot_wait_ms': 2000,
 'hello_retry_ms': 250,
 'hello_attempts': 12}
PWM_FULL_SCALE = 1024
GAIN_FRAC_BITS = 16
RATE_FRAC_BITS = 16


class MsgKind(IntEnum):
    """How a message travels (not on the wire; used by generators and tables)."""

    REQUEST = 0
    REPLY = 1
    ASYNC = 2


class State(IntEnum):
    """Device state machine."""

    IDLE = 0
    RECEIVING = 1
    READY = 2
    RUNNING = 3
    STOPPING = 4
    FAULT = 5


class ErrorCode(IntEnum):
    """Result codes carried by NAK (OK is never sent in a NAK; an ACK means OK)."""

    OK = 0
    BAD_LENGTH = 1
    UNKNOWN_MESSAGE = 2
    SEQ_GAP = 3
    NO_SESSION = 4
    SCHEMA_MISMATCH = 5
    ILLEGAL_STATE = 6
    NO_TABLE = 7
    FAULT_ACTIVE = 8
    TOO_LARGE = 9
    OVERFLOW = 10
    LENGTH_MISMATCH = 11
    CRC_MISMATCH = 12
    TABLE_INVALID = 13
    PERIOD_MISMATCH = 14
    TABLE_MISMATCH = 15
    BAD_PARAM_ID = 16
    OUT_OF_RANGE = 17
    STORAGE_ERROR = 18


class EventCode(IntEnum):
    """Codes of asynchronous EVENT messages."""

    BOOT = 0
    FAULT_RAISED = 1
    RUN_STARTED = 2
    TABLE_DONE = 3
    STOPPED = 4
    FAULT_CLEARED = 5


class Board(IntEnum):
    """Board identifiers reported by INFO."""

    UNKNOWN = 0
    UNO = 1
    NANO = 2
    MEGA2560 = 3
    SIMAVR = 4
    NATIVE = 5
    EMULATOR = 6


class MsgType(IntEnum):
    """Message type ids (body byte 0)."""

    HELLO = 0x01
    PING = 0x02
    STATUS_GET = 0x03
    UPLOAD_BEGIN = 0x10
    UPLOAD_DATA = 0x11
    UPLOAD_COMMIT = 0x12
    UPLOAD_ABORT = 0x13
    RUN = 0x20
    STOP = 0x21
    ESTOP = 0x22
    CLEAR_FAULT = 0x23
    PARAM_GET = 0x30
    PARAM_SET = 0x31
    PARAM_DEFAULTS = 0x32
    ACK = 0x40
    NAK = 0x41
    INFO = 0x42
    STATUS = 0x43
    PARAM_VALUE = 0x44
    TELEMETRY = 0x80
    EVENT = 0x81


class Fault(IntFlag):
    """Fault bits (STATUS.fault_bits, EVENT.fault_bits); any set bit latches FAULT."""

    ESTOP = 1
    STALL_LEFT = 2
    STALL_RIGHT = 4
    LINK_TIMEOUT = 8
    TICK_OVERRUN = 16
    WATCHDOG_RESET = 32
    TABLE_CORRUPT = 64
    PARAMS_CORRUPT = 128


class TelemetryFlag(IntFlag):
    """TELEMETRY.flags."""

    SAT_LEFT = 1
    SAT_RIGHT = 2
    TABLE_END = 4
    TX_DROPPED = 8


# name -> (id, kind, reply, min_len, max_len, fields);
# field = (name, type, offset, size, min_len, enum, flags)
MESSAGES = {
    'HELLO': (0x01, 'REQUEST', 'INFO', 5, 5, (
        ('protocol_version', 'u8', 0, 1, 0, None, None),
        ('schema_hash', 'u32', 1, 4, 0, None, None),
    )),
    'PING': (0x02, 'REQUEST', 'ACK', 0, 0, (
    )),
    'STATUS_GET': (0x03, 'REQUEST', 'STATUS', 0, 0, (
    )),
    'UPLOAD_BEGIN': (0x10, 'REQUEST', 'ACK', 6, 6, (
        ('total_len', 'u16', 0, 2, 0, None, None),
        ('crc32', 'u32', 2, 4, 0, None, None),
    )),
    'UPLOAD_DATA': (0x11, 'REQUEST', 'ACK', 1, 58, (
        ('data', 'bytes', 0, 58, 1, None, None),
    )),
    'UPLOAD_COMMIT': (0x12, 'REQUEST', 'ACK', 0, 0, (
    )),
    'UPLOAD_ABORT': (0x13, 'REQUEST', 'ACK', 0, 0, (
    )),
    'RUN': (0x20, 'REQUEST', 'ACK', 4, 4, (
        ('table_crc32', 'u32', 0, 4, 0, None, None),
    )),
    'STOP': (0x21, 'REQUEST', 'ACK', 0, 0, (
    )),
    'ESTOP': (0x22, 'REQUEST', 'ACK', 0, 0, (
    )),
    'CLEAR_FAULT': (0x23, 'REQUEST', 'ACK', 0, 0, (
    )),
    'PARAM_GET': (0x30, 'REQUEST', 'PARAM_VALUE', 1, 1, (
        ('param_id', 'u8', 0, 1, 0, None, None),
    )),
    'PARAM_SET': (0x31, 'REQUEST', 'PARAM_VALUE', 5, 5, (
        ('param_id', 'u8', 0, 1, 0, None, None),
        ('value', 'i32', 1, 4, 0, None, None),
    )),
    'PARAM_DEFAULTS': (0x32, 'REQUEST', 'ACK', 0, 0, (
    )),
    'ACK': (0x40, 'REPLY', None, 0, 0, (
    )),
    'NAK': (0x41, 'REPLY', None, 2, 2, (
        ('error', 'u8', 0, 1, 0, 'error', None),
        ('next_seq', 'u8', 1, 1, 0, None, None),
    )),
    'INFO': (0x42, 'REPLY', None, 30, 30, (
        ('protocol_version', 'u8', 0, 1, 0, None, None),
        ('schema_hash', 'u32', 1, 4, 0, None, None),
        ('fw_major', 'u8', 5, 1, 0, None, None),
        ('fw_minor', 'u8', 6, 1, 0, None, None),
        ('fw_patch', 'u8', 7, 1, 0, None, None),
        ('build_id', 'u32', 8, 4, 0, None, None),
        ('board', 'u8', 12, 1, 0, 'board', None),
        ('mcu_signature', 'u32', 13, 4, 0, None, None),
        ('control_period_us', 'u32', 17, 4, 0, None, None),
        ('table_capacity_bytes', 'u16', 21, 2, 0, None, None),
        ('rx_window_bytes', 'u16', 23, 2, 0, None, None),
        ('max_frame_bytes', 'u8', 25, 1, 0, None, None),
        ('ack_delay_max_ms', 'u16', 26, 2, 0, None, None),
        ('param_count', 'u8', 28, 1, 0, None, None),
        ('session_ok', 'u8', 29, 1, 0, None, None),
    )),
    'STATUS': (0x43, 'REPLY', None, 25, 25, (
        ('state', 'u8', 0, 1, 0, 'state', None),
        ('fault_bits', 'u16', 1, 2, 0, None, 'fault'),
        ('table_len', 'u16', 3, 2, 0, None, None),
        ('table_crc32', 'u32', 5, 4, 0, None, None),
        ('run_tick', 'u32', 9, 4, 0, None, None),
        ('uptime_ms', 'u32', 13, 4, 0, None, None),
        ('rx_bad_crc', 'u16', 17, 2, 0, None, None),
        ('rx_bad_frame', 'u16', 19, 2, 0, None, None),
        ('rx_overflow', 'u16', 21, 2, 0, None, None),
        ('seq_gaps', 'u16', 23, 2, 0, None, None),
    )),
    'PARAM_VALUE': (0x44, 'REPLY', None, 5, 5, (
        ('param_id', 'u8', 0, 1, 0, None, None),
        ('value', 'i32', 1, 4, 0, None, None),
    )),
    'TELEMETRY': (0x80, 'ASYNC', None, 42, 42, (
        ('tick', 'u32', 0, 4, 0, None, None),
        ('state', 'u8', 4, 1, 0, 'state', None),
        ('flags', 'u8', 5, 1, 0, None, 'telemetry'),
        ('left_ref_counts', 'i32', 6, 4, 0, None, None),
        ('left_meas_counts', 'i32', 10, 4, 0, None, None),
        ('left_ref_rate_q16', 'i32', 14, 4, 0, None, None),
        ('left_meas_rate_q16', 'i32', 18, 4, 0, None, None),
        ('left_pwm', 'i16', 22, 2, 0, None, None),
        ('right_ref_counts', 'i32', 24, 4, 0, None, None),
        ('right_meas_counts', 'i32', 28, 4, 0, None, None),
        ('right_ref_rate_q16', 'i32', 32, 4, 0, None, None),
        ('right_meas_rate_q16', 'i32', 36, 4, 0, None, None),
        ('right_pwm', 'i16', 40, 2, 0, None, None),
    )),
    'EVENT': (0x81, 'ASYNC', None, 12, 12, (
        ('code', 'u8', 0, 1, 0, 'event', None),
        ('state', 'u8', 1, 1, 0, 'state', None),
        ('fault_bits', 'u16', 2, 2, 0, None, 'fault'),
        ('tick', 'u32', 4, 4, 0, None, None),
        ('detail', 'i32', 8, 4, 0, None, None),
    )),
}

# (id, name, type, unit, min, max, default, format)
PARAMS = (
    (1, 'kp', 'i32', 'PWM per (count/tick)', 0, 16777216, 524288, 'Q16.16'),
    (2, 'ki', 'i32', 'PWM per count', 0, 4194304, 32768, 'Q16.16'),
    (3, 'kx', 'i32', 'PWM per count', 0, 4194304, 131072, 'Q16.16'),
    (4, 'ff_left', 'i32', 'PWM per (count/tick)', 0, 67108864, 1966080, 'Q16.16'),
    (5, 'ff_right', 'i32', 'PWM per (count/tick)', 0, 67108864, 1966080, 'Q16.16'),
    (6, 'deadband_left', 'u16', 'PWM', 0, 1024, 80, None),
    (7, 'deadband_right', 'u16', 'PWM', 0, 1024, 80, None),
    (8, 'pwm_limit', 'u16', 'PWM', 0, 1024, 1024, None),
    (9, 'stop_ramp', 'u32', 'counts/tick per tick', 1, 16777216, 32768, 'Q16.16'),
    (10, 'stall_pwm', 'u16', 'PWM', 0, 1024, 700, None),
    (11, 'stall_time_ms', 'u16', 'ms', 0, 10000, 500, None),
    (12, 'link_timeout_ms', 'u16', 'ms', 0, 60000, 0, None),
    (13, 'counts_per_rev', 'u16', 'counts', 1, 65535, 1440, None),
    (14, 'telemetry_divider', 'u8', 'ticks', 0, 255, 1, None),
    (15, 'polarity', 'u8', 'bits', 0, 15, 0, None),
)

# request name -> outcome per State value: 'ok', 'noop' or an ErrorCode name
LEGALITY = {
    'HELLO': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'PING': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'STATUS_GET': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'UPLOAD_BEGIN': (
        'ok', 'ok', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
    ),
    'UPLOAD_DATA': (
        'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
    ),
    'UPLOAD_COMMIT': (
        'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
    ),
    'UPLOAD_ABORT': (
        'noop', 'ok', 'noop', 'noop', 'noop', 'noop',
    ),
    'RUN': (
        'NO_TABLE', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
    ),
    'STOP': (
        'noop', 'noop', 'noop', 'ok', 'noop', 'noop',
    ),
    'ESTOP': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'CLEAR_FAULT': (
        'noop', 'noop', 'noop', 'noop', 'noop', 'ok',
    ),
    'PARAM_GET': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'PARAM_SET': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ok',
    ),
    'PARAM_DEFAULTS': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ok',
    ),
}
