"""GENERATED from protocol/uktool-protocol.yaml by tools/ukgen/codegen.py; do not edit."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import Any, ClassVar

PROTOCOL_VERSION = 1
SCHEMA_HASH = 0x8D582F78
PROTOCOL: dict[str, Any] = {'name': 'uktool',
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
LINK: dict[str, int] = {'seq_modulo': 256,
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
STOP_RAMP_TICKS = 64
DRIVE_RATE_MAX_Q16 = 4194304
DRIVE_HOLD_MS_MAX = 2000
STOP_DEADLINE_TICKS = 100
STREAM_QUEUE_BYTES = 80
STREAM_MAX_BYTES = 65535
UPLOAD_IDLE_TIMEOUT_MS = 30000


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
    DRIVING = 6


class DriveMode(IntEnum):
    """How DRIVE.left and DRIVE.right are read."""

    RATE = 0
    PWM = 1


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
    STREAM_FULL = 19


class EventCode(IntEnum):
    """Codes of asynchronous EVENT messages."""

    BOOT = 0
    FAULT_RAISED = 1
    RUN_STARTED = 2
    TABLE_DONE = 3
    STOPPED = 4
    FAULT_CLEARED = 5
    DRIVE_TIMEOUT = 6
    UPLOAD_TIMEOUT = 7
    ESTOP_CLEARED = 8
    STREAM_UNDERRUN = 9
    STREAM_DONE = 10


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
    STREAM_BEGIN = 0x14
    STREAM_DATA = 0x15
    RUN = 0x20
    STOP = 0x21
    ESTOP = 0x22
    CLEAR_FAULT = 0x23
    DRIVE = 0x24
    ESTOP_CLEAR = 0x25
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
    """Fault bits (STATUS.fault_bits, EVENT.fault_bits); run-time bits (0-4, 8-11) latch FAULT,
    boot-time bits (5-7) only report."""

    ESTOP = 1
    STALL_LEFT = 2
    STALL_RIGHT = 4
    LINK_TIMEOUT = 8
    TICK_OVERRUN = 16
    WATCHDOG_RESET = 32
    TABLE_CORRUPT = 64
    PARAMS_CORRUPT = 128
    FOLLOWING_ERROR = 256
    STOP_TIMEOUT = 512
    ENCODER_OVERRUN = 1024
    UNDERRUN = 2048


class TelemetryFlag(IntFlag):
    """TELEMETRY.flags."""

    SAT_LEFT = 1
    SAT_RIGHT = 2
    TABLE_END = 4
    TX_DROPPED = 8


# name -> (id, kind, reply, min_len, max_len, fields, read_only,
#         sessionless); field = (name, type, offset, size, min_len, enum, flags)
MESSAGES = {
    'HELLO': (0x01, 'REQUEST', 'INFO', 5, 5, (
        ('protocol_version', 'u8', 0, 1, 0, None, None),
        ('schema_hash', 'u32', 1, 4, 0, None, None),
    ), True, True),
    'PING': (0x02, 'REQUEST', 'ACK', 0, 0, (
    ), True, True),
    'STATUS_GET': (0x03, 'REQUEST', 'STATUS', 0, 0, (
    ), True, True),
    'UPLOAD_BEGIN': (0x10, 'REQUEST', 'ACK', 6, 6, (
        ('total_len', 'u16', 0, 2, 0, None, None),
        ('crc32', 'u32', 2, 4, 0, None, None),
    ), False, False),
    'UPLOAD_DATA': (0x11, 'REQUEST', 'ACK', 1, 58, (
        ('data', 'bytes', 0, 58, 1, None, None),
    ), False, False),
    'UPLOAD_COMMIT': (0x12, 'REQUEST', 'ACK', 0, 0, (
    ), False, False),
    'UPLOAD_ABORT': (0x13, 'REQUEST', 'ACK', 0, 0, (
    ), False, False),
    'STREAM_BEGIN': (0x14, 'REQUEST', 'ACK', 8, 8, (
        ('total_len', 'u32', 0, 4, 0, None, None),
        ('crc32', 'u32', 4, 4, 0, None, None),
    ), False, False),
    'STREAM_DATA': (0x15, 'REQUEST', 'ACK', 5, 58, (
        ('offset', 'u32', 0, 4, 0, None, None),
        ('data', 'bytes', 4, 54, 1, None, None),
    ), False, False),
    'RUN': (0x20, 'REQUEST', 'ACK', 4, 4, (
        ('table_crc32', 'u32', 0, 4, 0, None, None),
    ), False, False),
    'STOP': (0x21, 'REQUEST', 'ACK', 0, 0, (
    ), False, True),
    'ESTOP': (0x22, 'REQUEST', 'ACK', 0, 0, (
    ), False, True),
    'CLEAR_FAULT': (0x23, 'REQUEST', 'ACK', 0, 0, (
    ), False, False),
    'DRIVE': (0x24, 'REQUEST', 'ACK', 11, 11, (
        ('mode', 'u8', 0, 1, 0, 'drive_mode', None),
        ('left', 'i32', 1, 4, 0, None, None),
        ('right', 'i32', 5, 4, 0, None, None),
        ('hold_ms', 'u16', 9, 2, 0, None, None),
    ), False, False),
    'ESTOP_CLEAR': (0x25, 'REQUEST', 'ACK', 0, 0, (
    ), False, False),
    'PARAM_GET': (0x30, 'REQUEST', 'PARAM_VALUE', 1, 1, (
        ('param_id', 'u8', 0, 1, 0, None, None),
    ), True, False),
    'PARAM_SET': (0x31, 'REQUEST', 'PARAM_VALUE', 5, 5, (
        ('param_id', 'u8', 0, 1, 0, None, None),
        ('value', 'i32', 1, 4, 0, None, None),
    ), False, False),
    'PARAM_DEFAULTS': (0x32, 'REQUEST', 'ACK', 0, 0, (
    ), False, False),
    'ACK': (0x40, 'REPLY', None, 0, 0, (
    ), False, False),
    'NAK': (0x41, 'REPLY', None, 2, 2, (
        ('error', 'u8', 0, 1, 0, 'error', None),
        ('next_seq', 'u8', 1, 1, 0, None, None),
    ), False, False),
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
    ), False, False),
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
    ), False, False),
    'PARAM_VALUE': (0x44, 'REPLY', None, 5, 5, (
        ('param_id', 'u8', 0, 1, 0, None, None),
        ('value', 'i32', 1, 4, 0, None, None),
    ), False, False),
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
    ), False, False),
    'EVENT': (0x81, 'ASYNC', None, 12, 12, (
        ('code', 'u8', 0, 1, 0, 'event', None),
        ('state', 'u8', 1, 1, 0, 'state', None),
        ('fault_bits', 'u16', 2, 2, 0, None, 'fault'),
        ('tick', 'u32', 4, 4, 0, None, None),
        ('detail', 'i32', 8, 4, 0, None, None),
    ), False, False),
}


@dataclass(frozen=True)
class Hello:
    """HELLO: Open a session: resets the device's expected seq to this frame's seq + 1 (accepted
    with any seq)."""

    TYPE: ClassVar[int] = 0x01
    NAME: ClassVar[str] = 'HELLO'
    KIND: ClassVar[str] = 'REQUEST'
    protocol_version: int
    schema_hash: int


@dataclass(frozen=True)
class Ping:
    """PING: Liveness and round-trip check; also refreshes the link timeout."""

    TYPE: ClassVar[int] = 0x02
    NAME: ClassVar[str] = 'PING'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class StatusGet:
    """STATUS_GET: Ask for the device state."""

    TYPE: ClassVar[int] = 0x03
    NAME: ClassVar[str] = 'STATUS_GET'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class UploadBegin:
    """UPLOAD_BEGIN: Start staging a table of total_len bytes into the spare slot; the stored table
    stays valid until COMMIT."""

    TYPE: ClassVar[int] = 0x10
    NAME: ClassVar[str] = 'UPLOAD_BEGIN'
    KIND: ClassVar[str] = 'REQUEST'
    total_len: int
    crc32: int


@dataclass(frozen=True)
class UploadData:
    """UPLOAD_DATA: Next chunk of the table; its offset is the number of bytes accepted since
    UPLOAD_BEGIN (in-order link delivery). ACKed only once stored."""

    TYPE: ClassVar[int] = 0x11
    NAME: ClassVar[str] = 'UPLOAD_DATA'
    KIND: ClassVar[str] = 'REQUEST'
    data: bytes


@dataclass(frozen=True)
class UploadCommit:
    """UPLOAD_COMMIT: Verify length, CRC-32 and table header of the staged bytes and make them the
    stored table atomically."""

    TYPE: ClassVar[int] = 0x12
    NAME: ClassVar[str] = 'UPLOAD_COMMIT'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class UploadAbort:
    """UPLOAD_ABORT: Discard the staged bytes; the previously stored table (if any) stays."""

    TYPE: ClassVar[int] = 0x13
    NAME: ClassVar[str] = 'UPLOAD_ABORT'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class StreamBegin:
    """STREAM_BEGIN: Start a streamed run of a table that is sent as it runs and never stored (the
    stored table stays untouched): RUNNING with an empty stream queue, motors off. The
    table's bytes follow in STREAM_DATA; the device checks them as they arrive (its header
    against the device before anything moves) and starts the run (EVENT RUN_STARTED) once
    the queue is full or holds the whole table. Waits for EEPROM writes still in progress
    (the queue shares their buffer)."""

    TYPE: ClassVar[int] = 0x14
    NAME: ClassVar[str] = 'STREAM_BEGIN'
    KIND: ClassVar[str] = 'REQUEST'
    total_len: int
    crc32: int


@dataclass(frozen=True)
class StreamData:
    """STREAM_DATA: The next bytes of a streamed table. ACK: every byte was taken and checked;
    STREAM_FULL: none was (no room yet, or not the next offset): send them again later. A
    chunk that fails the table checks (TABLE_INVALID, PERIOD_MISMATCH, CRC_MISMATCH;
    OVERFLOW past total_len) ends the stream: before motion the device returns to
    READY/IDLE, after it the STOP ramp runs."""

    TYPE: ClassVar[int] = 0x15
    NAME: ClassVar[str] = 'STREAM_DATA'
    KIND: ClassVar[str] = 'REQUEST'
    offset: int
    data: bytes


@dataclass(frozen=True)
class Run:
    """RUN: Start replaying the stored table from tick 0; refused unless table_crc32 names the
    stored table."""

    TYPE: ClassVar[int] = 0x20
    NAME: ClassVar[str] = 'RUN'
    KIND: ClassVar[str] = 'REQUEST'
    table_crc32: int


@dataclass(frozen=True)
class Stop:
    """STOP: Controlled stop: ramp both wheel references to zero at stop_ramp (faster when needed
    to end within STOP_RAMP_TICKS), then motors off. Always accepted."""

    TYPE: ClassVar[int] = 0x21
    NAME: ClassVar[str] = 'STOP'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class Estop:
    """ESTOP: Emergency stop: motors off at once, FAULT with ESTOP. Acted on before any seq check,
    in every state. The latch is then written to EEPROM from the main loop (after the motors
    are off), so it survives a reset and a power cycle until ESTOP_CLEAR."""

    TYPE: ClassVar[int] = 0x22
    NAME: ClassVar[str] = 'ESTOP'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class ClearFault:
    """CLEAR_FAULT: Leave FAULT (to READY if a valid table is stored, else IDLE) and clear the
    fault bits. Refused FAULT_ACTIVE (nothing changes) while the ESTOP is latched: that
    takes ESTOP_CLEAR."""

    TYPE: ClassVar[int] = 0x23
    NAME: ClassVar[str] = 'CLEAR_FAULT'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class Drive:
    """DRIVE: Stream wheel setpoints (see drive_mode). From IDLE or READY it enters DRIVING with
    tick, telemetry tick and measured counts from 0, as RUN does; in DRIVING it replaces the
    setpoints (a DRIVE of the other mode is refused ILLEGAL_STATE: STOP first). The
    setpoints hold for hold_ms; when no DRIVE follows in time the device stops the wheels
    itself with EVENT DRIVE_TIMEOUT. Values out of bounds are refused OUT_OF_RANGE and
    change nothing."""

    TYPE: ClassVar[int] = 0x24
    NAME: ClassVar[str] = 'DRIVE'
    KIND: ClassVar[str] = 'REQUEST'
    mode: int
    left: int
    right: int
    hold_ms: int


@dataclass(frozen=True)
class EstopClear:
    """ESTOP_CLEAR: Release the ESTOP latch (RAM and EEPROM; ACK once the EEPROM byte is written
    and read back, STORAGE_ERROR if not) and leave FAULT as CLEAR_FAULT does, clearing every
    fault bit; EVENT ESTOP_CLEARED. The only request that releases a latched ESTOP."""

    TYPE: ClassVar[int] = 0x25
    NAME: ClassVar[str] = 'ESTOP_CLEAR'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class ParamGet:
    """PARAM_GET: Read one parameter."""

    TYPE: ClassVar[int] = 0x30
    NAME: ClassVar[str] = 'PARAM_GET'
    KIND: ClassVar[str] = 'REQUEST'
    param_id: int


@dataclass(frozen=True)
class ParamSet:
    """PARAM_SET: Write one parameter to RAM and EEPROM; the reply echoes the stored value."""

    TYPE: ClassVar[int] = 0x31
    NAME: ClassVar[str] = 'PARAM_SET'
    KIND: ClassVar[str] = 'REQUEST'
    param_id: int
    value: int


@dataclass(frozen=True)
class ParamDefaults:
    """PARAM_DEFAULTS: Restore every parameter to its default (RAM and EEPROM)."""

    TYPE: ClassVar[int] = 0x32
    NAME: ClassVar[str] = 'PARAM_DEFAULTS'
    KIND: ClassVar[str] = 'REQUEST'


@dataclass(frozen=True)
class Ack:
    """ACK: The request with this seq (and every earlier one) was executed successfully."""

    TYPE: ClassVar[int] = 0x40
    NAME: ClassVar[str] = 'ACK'
    KIND: ClassVar[str] = 'REPLY'


@dataclass(frozen=True)
class Nak:
    """NAK: The request with this seq was refused (error), or for SEQ_GAP: frames from next_seq on
    must be resent."""

    TYPE: ClassVar[int] = 0x41
    NAME: ClassVar[str] = 'NAK'
    KIND: ClassVar[str] = 'REPLY'
    error: int
    next_seq: int


@dataclass(frozen=True)
class Info:
    """INFO: Answer to HELLO. Its layout is frozen for every protocol version so a mismatch can
    always be reported."""

    TYPE: ClassVar[int] = 0x42
    NAME: ClassVar[str] = 'INFO'
    KIND: ClassVar[str] = 'REPLY'
    protocol_version: int
    schema_hash: int
    fw_major: int
    fw_minor: int
    fw_patch: int
    build_id: int
    board: int
    mcu_signature: int
    control_period_us: int
    table_capacity_bytes: int
    rx_window_bytes: int
    max_frame_bytes: int
    ack_delay_max_ms: int
    param_count: int
    session_ok: int


@dataclass(frozen=True)
class Status:
    """STATUS: Answer to STATUS_GET."""

    TYPE: ClassVar[int] = 0x43
    NAME: ClassVar[str] = 'STATUS'
    KIND: ClassVar[str] = 'REPLY'
    state: int
    fault_bits: int
    table_len: int
    table_crc32: int
    run_tick: int
    uptime_ms: int
    rx_bad_crc: int
    rx_bad_frame: int
    rx_overflow: int
    seq_gaps: int


@dataclass(frozen=True)
class ParamValue:
    """PARAM_VALUE: Answer to PARAM_GET and PARAM_SET."""

    TYPE: ClassVar[int] = 0x44
    NAME: ClassVar[str] = 'PARAM_VALUE'
    KIND: ClassVar[str] = 'REPLY'
    param_id: int
    value: int


@dataclass(frozen=True)
class Telemetry:
    """TELEMETRY: Sent every telemetry_divider ticks while RUNNING, STOPPING or DRIVING, and once
    on the tick that ends the run or the drive. In PWM-mode DRIVING the reference rates are
    0 and the reference counts equal the measured counts."""

    TYPE: ClassVar[int] = 0x80
    NAME: ClassVar[str] = 'TELEMETRY'
    KIND: ClassVar[str] = 'ASYNC'
    tick: int
    state: int
    flags: int
    left_ref_counts: int
    left_meas_counts: int
    left_ref_rate_q16: int
    left_meas_rate_q16: int
    left_pwm: int
    right_ref_counts: int
    right_meas_counts: int
    right_ref_rate_q16: int
    right_meas_rate_q16: int
    right_pwm: int


@dataclass(frozen=True)
class Event:
    """EVENT: Something happened (see event codes); faults are also latched in STATUS, so a lost
    EVENT is never lost information."""

    TYPE: ClassVar[int] = 0x81
    NAME: ClassVar[str] = 'EVENT'
    KIND: ClassVar[str] = 'ASYNC'
    code: int
    state: int
    fault_bits: int
    tick: int
    detail: int


MESSAGE_CLASSES: dict[int, type] = {
    0x01: Hello,
    0x02: Ping,
    0x03: StatusGet,
    0x10: UploadBegin,
    0x11: UploadData,
    0x12: UploadCommit,
    0x13: UploadAbort,
    0x14: StreamBegin,
    0x15: StreamData,
    0x20: Run,
    0x21: Stop,
    0x22: Estop,
    0x23: ClearFault,
    0x24: Drive,
    0x25: EstopClear,
    0x30: ParamGet,
    0x31: ParamSet,
    0x32: ParamDefaults,
    0x40: Ack,
    0x41: Nak,
    0x42: Info,
    0x43: Status,
    0x44: ParamValue,
    0x80: Telemetry,
    0x81: Event,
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
    (15, 'polarity', 'u8', 'bits', 0, 63, 0, None),
    (16, 'following_error_max', 'u16', 'counts', 0, 16384, 720, None),
    (17, 'driver', 'u8', '', 0, 2, 0, None),
    (18, 'baud', 'u32', 'bit/s', 9600, 115200, 115200, None),
)

# parameter name -> {symbolic name: raw value}, where values have names
PARAM_VALUES: dict[str, dict[str, int]] = {
    'driver': {'l298n': 0, 'tb6612fng': 1, 'pwm_dir': 2},
}

# request name -> outcome per State value: 'ok', 'noop' or an ErrorCode name
LEGALITY = {
    'HELLO': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'PING': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'STATUS_GET': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'UPLOAD_BEGIN': (
        'ok', 'ok', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE', 'ILLEGAL_STATE',
    ),
    'UPLOAD_DATA': (
        'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ILLEGAL_STATE',
        'FAULT_ACTIVE', 'ILLEGAL_STATE',
    ),
    'UPLOAD_COMMIT': (
        'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ILLEGAL_STATE',
        'FAULT_ACTIVE', 'ILLEGAL_STATE',
    ),
    'UPLOAD_ABORT': (
        'noop', 'ok', 'noop', 'noop', 'noop', 'noop', 'noop',
    ),
    'STREAM_BEGIN': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
        'ILLEGAL_STATE',
    ),
    'STREAM_DATA': (
        'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE',
        'FAULT_ACTIVE', 'ILLEGAL_STATE',
    ),
    'RUN': (
        'NO_TABLE', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE',
        'ILLEGAL_STATE',
    ),
    'STOP': (
        'noop', 'noop', 'noop', 'ok', 'noop', 'noop', 'ok',
    ),
    'ESTOP': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'CLEAR_FAULT': (
        'noop', 'noop', 'noop', 'noop', 'noop', 'ok', 'noop',
    ),
    'ESTOP_CLEAR': (
        'noop', 'noop', 'noop', 'noop', 'noop', 'ok', 'noop',
    ),
    'DRIVE': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'FAULT_ACTIVE', 'ok',
    ),
    'PARAM_GET': (
        'ok', 'ok', 'ok', 'ok', 'ok', 'ok', 'ok',
    ),
    'PARAM_SET': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE',
    ),
    'PARAM_DEFAULTS': (
        'ok', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE', 'ILLEGAL_STATE', 'ok', 'ILLEGAL_STATE',
    ),
}
