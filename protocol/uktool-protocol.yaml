# The uktool wire contract: the one machine-readable definition.
#
# Everything the host and the firmware must agree on lives here. `./dev gen`
# (tools/gen.py) turns it into firmware/include/uk_protocol.h and host/uktool/wire/generated.py; a test fails
# when either is stale. protocol/spec.md explains it in prose.
#
# Schema hash: CRC-32 (IEEE 802.3, as zlib.crc32) of the canonical form of this file = the parsed
# document with every `doc` key removed, serialised as JSON with sorted keys, no spaces, ASCII only.
# Editing a `doc` text does not change the hash; changing anything the wire depends on does.
#
# Messages: `read_only: true` requests change nothing and are executed again when duplicated;
# `sessionless: true` requests are served before a matching HELLO (without sequence checks).
#
# Field types: u8 u16 u32 i8 i16 i32 (little-endian, two's complement) and `bytes` (variable length,
# only as the last field, up to `max` bytes). Offsets are counted from the first payload byte.

protocol:
  name: uktool
  version: 1
  baud: 115200
  byte_format: 8N1
  max_frame_bytes: 64          # on the wire, including the 0x00 delimiter
  max_body_bytes: 62           # header + payload + CRC before COBS (COBS adds 1 byte up to 254)
  header_bytes: 2              # type, seq
  crc_bytes: 2
  max_payload_bytes: 58
  delimiter: 0
  crc16: {name: CRC-16/MCRF4XX, poly_reflected: 0x8408, init: 0xFFFF, xorout: 0x0000, check: 0x6F91}
  crc32: {name: CRC-32/ISO-HDLC, poly_reflected: 0xEDB88320, init: 0xFFFFFFFF, xorout: 0xFFFFFFFF, check: 0xCBF43926}

link:
  seq_modulo: 256
  max_window_frames: 8         # the host never has more than this many requests unacknowledged
  rto_min_ms: 25
  rto_max_ms: 5000
  retries: 5                   # retransmissions of one request before the host gives up
  boot_wait_ms: 2000           # wait after opening a port that resets the board (DTR)
  hello_retry_ms: 250          # HELLO retry interval during the handshake
  hello_attempts: 12           # HELLO attempts before the handshake fails (after boot_wait_ms)

constants:
  - {name: PWM_FULL_SCALE, value: 1024, doc: "PWM command units for 100 % duty; telemetry pwm and PWM parameters use it"}
  - {name: GAIN_FRAC_BITS, value: 16, doc: "Controller gains are Q16.16: real gain = value / 65536"}
  - {name: RATE_FRAC_BITS, value: 16, doc: "Wheel rates on the wire are Q16.16 counts per control tick"}
  - {name: STOP_RAMP_TICKS, value: 64, doc: "A STOP or end-of-table ramp reaches zero within this many ticks from any rate: each wheel's step is max(stop_ramp, 4 x ((|rate_q16| >> 8) + 1)) in Q16, more than |rate| / 64"}
  - {name: DRIVE_RATE_MAX_Q16, value: 4194304, doc: "Largest |left| and |right| of a RATE-mode DRIVE: 64 counts per tick in Q16.16"}
  - {name: DRIVE_HOLD_MS_MAX, value: 2000, doc: "Largest DRIVE.hold_ms (the smallest is 1)"}
  - {name: STOP_DEADLINE_TICKS, value: 100, doc: "Ticks in STOPPING after which the device cuts the motors itself with STOP_TIMEOUT (1 s at 100 Hz)"}
  - {name: STREAM_QUEUE_BYTES, value: 80, doc: "Bytes a device's stream queue holds (every board: the EEPROM writer's buffer, idle during a run); a streamed run starts once it is full"}
  - {name: STREAM_MAX_BYTES, value: 65535, doc: "Largest STREAM_BEGIN.total_len: a streamed table is at most this long (the device's table checks count bytes in 16 bits); a v3 figure-eight of 6 bytes a second streams for about three hours"}
  - {name: UPLOAD_IDLE_TIMEOUT_MS, value: 30000, doc: "RECEIVING with no upload frame (new, duplicate or damaged) for longer than this, and no upload request waiting on the EEPROM: the device drops the staged bytes, returns to READY/IDLE with the stored table intact and sends EVENT UPLOAD_TIMEOUT. A live host leaves at most 5 s (rto_max_ms) between resends, 7.7 s when one is lost (spec section 3): about 4 times that, for a device clock running ahead of the host's, as the firmware on simavr does"}

enums:
  msg_kind:
    type: u8
    doc: "How a message travels (not on the wire; used by generators and tables)"
    values:
      - {name: REQUEST, value: 0, doc: "host to device, sequenced, answered by exactly one reply"}
      - {name: REPLY, value: 1, doc: "device to host, carries the seq of the request it answers"}
      - {name: ASYNC, value: 2, doc: "device to host, unsolicited, carries the device's async counter"}
  state:
    type: u8
    doc: "Device state machine"
    values:
      - {name: IDLE, value: 0, doc: "motors off, no valid table stored"}
      - {name: RECEIVING, value: 1, doc: "an upload is being staged into the spare EEPROM slot; motors off"}
      - {name: READY, value: 2, doc: "motors off, a valid table is stored and may be run"}
      - {name: RUNNING, value: 3, doc: "the executor replays the table (the stored one, or a streamed one: STREAM_BEGIN) and the controller drives the motors; a streamed run first fills its queue with the motors off and the tick at 0, and moves from EVENT RUN_STARTED on"}
      - {name: STOPPING, value: 4, doc: "controlled ramp of both wheel references to zero (STOP, end of table)"}
      - {name: FAULT, value: 5, doc: "motors off and latched until CLEAR_FAULT (an ESTOP: until ESTOP_CLEAR, through resets and power cycles); fault bits say why"}
      - {name: DRIVING, value: 6, doc: "streamed DRIVE setpoints drive the wheels; no table is replayed"}
  drive_mode:
    type: u8
    doc: "How DRIVE.left and DRIVE.right are read"
    values:
      - {name: RATE, value: 0, doc: "closed loop: left/right are wheel rates in Q16.16 counts per control tick, within +-DRIVE_RATE_MAX_Q16; the controller with all its gains tracks them. The reference rate slews toward the setpoint by at most stop_ramp per tick and the reference position integrates the reference rate, so the following-error and stall checks work as in a run"}
      - {name: PWM, value: 1, doc: "open loop: left/right are PWM commands in PWM_FULL_SCALE units (within +-PWM_FULL_SCALE), clamped to +-pwm_limit, motor polarity and swap applied, no controller; stall detection applies, the following-error check does not"}
  error:
    type: u8
    doc: "Result codes carried by NAK (OK is never sent in a NAK; an ACK means OK)"
    values:
      - {name: OK, value: 0, doc: "success"}
      - {name: BAD_LENGTH, value: 1, doc: "payload length does not match the message layout"}
      - {name: UNKNOWN_MESSAGE, value: 2, doc: "message type is not a request this device knows"}
      - {name: SEQ_GAP, value: 3, doc: "link: seq is ahead of the expected one; resend from next_seq (does not consume a seq)"}
      - {name: NO_SESSION, value: 4, doc: "no HELLO received since reset; only HELLO, PING, STATUS_GET, STOP and ESTOP are served"}
      - {name: SCHEMA_MISMATCH, value: 5, doc: "the host's HELLO carried another protocol version or schema hash"}
      - {name: ILLEGAL_STATE, value: 6, doc: "the message is not legal in the current state"}
      - {name: NO_TABLE, value: 7, doc: "RUN without a valid stored table"}
      - {name: FAULT_ACTIVE, value: 8, doc: "refused while in FAULT; send CLEAR_FAULT first (ESTOP_CLEAR while the ESTOP is latched: CLEAR_FAULT itself is refused FAULT_ACTIVE then)"}
      - {name: TOO_LARGE, value: 9, doc: "UPLOAD_BEGIN total_len is 0 or above the table capacity"}
      - {name: OVERFLOW, value: 10, doc: "UPLOAD_DATA would go beyond the total_len given in UPLOAD_BEGIN"}
      - {name: LENGTH_MISMATCH, value: 11, doc: "UPLOAD_COMMIT before total_len bytes were received"}
      - {name: CRC_MISMATCH, value: 12, doc: "CRC-32 of the staged bytes differs from UPLOAD_BEGIN's crc32"}
      - {name: TABLE_INVALID, value: 13, doc: "the staged table's header is malformed (magic, version, sizes)"}
      - {name: PERIOD_MISMATCH, value: 14, doc: "the table was compiled for another control period than the device's"}
      - {name: TABLE_MISMATCH, value: 15, doc: "RUN's table_crc32 is not the stored table's CRC-32"}
      - {name: BAD_PARAM_ID, value: 16, doc: "no parameter with this id"}
      - {name: OUT_OF_RANGE, value: 17, doc: "parameter value outside [min, max]"}
      - {name: STORAGE_ERROR, value: 18, doc: "EEPROM read-back differs from what was written"}
      - {name: STREAM_FULL, value: 19, doc: "STREAM_DATA not taken, nothing changed: the stream queue has no room for the chunk yet, or its offset is not the next byte the device expects (an earlier chunk was not taken). Flow control, not a failure: send the bytes from that offset again later"}
  event:
    type: u8
    doc: "Codes of asynchronous EVENT messages"
    values:
      - {name: BOOT, value: 0, doc: "the device (re)started; detail = MCU reset cause register (MCUSR on AVR)"}
      - {name: FAULT_RAISED, value: 1, doc: "a fault bit was set and the device entered FAULT; detail = the new bits"}
      - {name: RUN_STARTED, value: 2, doc: "RUN accepted; detail = table CRC-32 (as i32)"}
      - {name: TABLE_DONE, value: 3, doc: "the executor reached the end of the table; detail = ticks run"}
      - {name: STOPPED, value: 4, doc: "a STOP ramp (or the end-of-table ramp) finished, motors off; detail = ticks run"}
      - {name: FAULT_CLEARED, value: 5, doc: "CLEAR_FAULT accepted; detail = the bits that were cleared"}
      - {name: DRIVE_TIMEOUT, value: 6, doc: "no DRIVE arrived within the last one's hold_ms: the device stopped the wheels itself (RATE: the STOP ramp; PWM: motors off at once); detail = ticks driven. Not a fault: nothing latches"}
      - {name: UPLOAD_TIMEOUT, value: 7, doc: "an upload went quiet for longer than UPLOAD_IDLE_TIMEOUT_MS: the staged bytes were dropped, the stored table stays; detail = bytes received. Not a fault: nothing latches"}
      - {name: ESTOP_CLEARED, value: 8, doc: "ESTOP_CLEAR accepted: the ESTOP latch is released (in RAM and EEPROM) and FAULT left; detail = the bits that were cleared"}
      - {name: STREAM_UNDERRUN, value: 9, doc: "a streamed run's executor needed a segment whose bytes had not arrived: the STOP ramp runs from this tick's rates, then FAULT with UNDERRUN (EVENT FAULT_RAISED); detail = the table bytes received"}
      - {name: STREAM_DONE, value: 10, doc: "the last byte of a streamed table arrived and the table passed every check (its CRC-32 included); detail = the fewest bytes the stream queue held from RUN_STARTED until then"}
  board:
    type: u8
    doc: "Board identifiers reported by INFO"
    values:
      - {name: UNKNOWN, value: 0, doc: "not identified"}
      - {name: UNO, value: 1, doc: "Arduino Uno (ATmega328P)"}
      - {name: NANO, value: 2, doc: "Arduino Nano (ATmega328P)"}
      - {name: MEGA2560, value: 3, doc: "Arduino Mega 2560 (ATmega2560)"}
      - {name: SIMAVR, value: 4, doc: "the AVR firmware running in the simavr virtual robot"}
      - {name: NATIVE, value: 5, doc: "the portable firmware core built for the host"}
      - {name: EMULATOR, value: 6, doc: "the Python simulated device (emu://)"}

flags:
  fault:
    type: u16
    doc: "Fault bits (STATUS.fault_bits, EVENT.fault_bits); run-time bits (0-4, 8-11) latch FAULT, boot-time bits (5-7) only report"
    bits:
      - {name: ESTOP, bit: 0, doc: "ESTOP received; latched in EEPROM: it survives a reset and a power cycle (the device boots in FAULT with it) and only ESTOP_CLEAR releases it (CLEAR_FAULT does not)"}
      - {name: STALL_LEFT, bit: 1, doc: "left |pwm| >= stall_pwm with no encoder count for stall_time_ms"}
      - {name: STALL_RIGHT, bit: 2, doc: "right wheel stall, as above"}
      - {name: LINK_TIMEOUT, bit: 3, doc: "no valid frame from the host for link_timeout_ms while RUNNING, STOPPING or DRIVING"}
      - {name: TICK_OVERRUN, bit: 4, doc: "a control tick did not finish before the next one was due"}
      - {name: WATCHDOG_RESET, bit: 5, doc: "the last reset was caused by the hardware watchdog"}
      - {name: TABLE_CORRUPT, bit: 6, doc: "the stored table failed its CRC-32 at boot and was discarded"}
      - {name: PARAMS_CORRUPT, bit: 7, doc: "stored parameters failed their check at boot; defaults loaded"}
      - {name: FOLLOWING_ERROR, bit: 8, doc: "a wheel's |reference - measured| position exceeded following_error_max counts while RUNNING, STOPPING or DRIVING in RATE mode"}
      - {name: STOP_TIMEOUT, bit: 9, doc: "a STOP or end-of-table ramp was still running at its deadline (STOP_DEADLINE_TICKS); the device cut the motors itself"}
      - {name: ENCODER_OVERRUN, bit: 10, doc: "while RUNNING, STOPPING or DRIVING, a wheel's encoder stepped faster than the device samples it (both channels changed between two samples): its counts can no longer be trusted"}
      - {name: UNDERRUN, bit: 11, doc: "a streamed run starved: its executor needed a segment that had not arrived (the host stalled, the cable was pulled). The wheels ramp to a stop as for STOP, then FAULT"}
  telemetry:
    type: u8
    doc: "TELEMETRY.flags"
    bits:
      - {name: SAT_LEFT, bit: 0, doc: "left PWM was clamped to pwm_limit this tick"}
      - {name: SAT_RIGHT, bit: 1, doc: "right PWM was clamped this tick"}
      - {name: TABLE_END, bit: 2, doc: "the executor is past the last segment (references ramp to zero)"}
      - {name: TX_DROPPED, bit: 3, doc: "at least one earlier TELEMETRY was skipped because the TX buffer was full"}

messages:
  # ---- requests (host -> device) ----
  - name: HELLO
    sessionless: true
    read_only: true
    id: 0x01
    kind: REQUEST
    reply: INFO
    doc: "Open a session: resets the device's expected seq to this frame's seq + 1 (accepted with any seq)."
    fields:
      - {name: protocol_version, type: u8, doc: "the host's protocol.version"}
      - {name: schema_hash, type: u32, doc: "the host's schema hash"}
  - name: PING
    sessionless: true
    read_only: true
    id: 0x02
    kind: REQUEST
    reply: ACK
    doc: "Liveness and round-trip check; also refreshes the link timeout."
    fields: []
  - name: STATUS_GET
    sessionless: true
    read_only: true
    id: 0x03
    kind: REQUEST
    reply: STATUS
    doc: "Ask for the device state."
    fields: []
  - name: UPLOAD_BEGIN
    id: 0x10
    kind: REQUEST
    reply: ACK
    doc: "Start staging a table of total_len bytes into the spare slot; the stored table stays valid until COMMIT."
    fields:
      - {name: total_len, type: u16, unit: bytes, doc: "table length, 1 .. INFO.table_capacity_bytes"}
      - {name: crc32, type: u32, doc: "the table's CRC-32 (over all bytes but its last four, which hold it: trajectory.md §1), checked at UPLOAD_COMMIT"}
  - name: UPLOAD_DATA
    id: 0x11
    kind: REQUEST
    reply: ACK
    doc: "Next chunk of the table; its offset is the number of bytes accepted since UPLOAD_BEGIN (in-order link delivery). ACKed only once stored."
    fields:
      - {name: data, type: bytes, min: 1, max: 58, doc: "1..58 table bytes"}
  - name: UPLOAD_COMMIT
    id: 0x12
    kind: REQUEST
    reply: ACK
    doc: "Verify length, CRC-32 and table header of the staged bytes and make them the stored table atomically."
    fields: []
  - name: UPLOAD_ABORT
    id: 0x13
    kind: REQUEST
    reply: ACK
    doc: "Discard the staged bytes; the previously stored table (if any) stays."
    fields: []
  - name: STREAM_BEGIN
    id: 0x14
    kind: REQUEST
    reply: ACK
    doc: "Start a streamed run of a table that is sent as it runs and never stored (the stored table stays untouched): RUNNING with an empty stream queue, motors off. The table's bytes follow in STREAM_DATA; the device checks them as they arrive (its header against the device before anything moves) and starts the run (EVENT RUN_STARTED) once the queue is full or holds the whole table. Waits for EEPROM writes still in progress (the queue shares their buffer)."
    fields:
      - {name: total_len, type: u32, unit: bytes, doc: "the table's length, 20 .. STREAM_MAX_BYTES (TOO_LARGE otherwise)"}
      - {name: crc32, type: u32, doc: "the table's CRC-32 (as UPLOAD_BEGIN's), checked when its last byte arrives; EVENT RUN_STARTED carries it"}
  - name: STREAM_DATA
    id: 0x15
    kind: REQUEST
    reply: ACK
    doc: "The next bytes of a streamed table. ACK: every byte was taken and checked; STREAM_FULL: none was (no room yet, or not the next offset): send them again later. A chunk that fails the table checks (TABLE_INVALID, PERIOD_MISMATCH, CRC_MISMATCH; OVERFLOW past total_len) ends the stream: before motion the device returns to READY/IDLE, after it the STOP ramp runs."
    fields:
      - {name: offset, type: u32, unit: bytes, doc: "table offset of data[0]: the number of bytes the device has taken so far"}
      - {name: data, type: bytes, min: 1, max: 54, doc: "1..54 table bytes"}
  - name: RUN
    id: 0x20
    kind: REQUEST
    reply: ACK
    doc: "Start replaying the stored table from tick 0; refused unless table_crc32 names the stored table."
    fields:
      - {name: table_crc32, type: u32, doc: "CRC-32 of the table the host means to run (STATUS.table_crc32)"}
  - name: STOP
    sessionless: true
    id: 0x21
    kind: REQUEST
    reply: ACK
    doc: "Controlled stop: ramp both wheel references to zero at stop_ramp (faster when needed to end within STOP_RAMP_TICKS), then motors off. Always accepted."
    fields: []
  - name: ESTOP
    sessionless: true
    id: 0x22
    kind: REQUEST
    reply: ACK
    doc: "Emergency stop: motors off at once, FAULT with ESTOP. Acted on before any seq check, in every state. The latch is then written to EEPROM from the main loop (after the motors are off), so it survives a reset and a power cycle until ESTOP_CLEAR."
    fields: []
  - name: CLEAR_FAULT
    id: 0x23
    kind: REQUEST
    reply: ACK
    doc: "Leave FAULT (to READY if a valid table is stored, else IDLE) and clear the fault bits. Refused FAULT_ACTIVE (nothing changes) while the ESTOP is latched: that takes ESTOP_CLEAR."
    fields: []
  - name: DRIVE
    id: 0x24
    kind: REQUEST
    reply: ACK
    doc: "Stream wheel setpoints (see drive_mode). From IDLE or READY it enters DRIVING with tick, telemetry tick and measured counts from 0, as RUN does; in DRIVING it replaces the setpoints (a DRIVE of the other mode is refused ILLEGAL_STATE: STOP first). The setpoints hold for hold_ms; when no DRIVE follows in time the device stops the wheels itself with EVENT DRIVE_TIMEOUT. Values out of bounds are refused OUT_OF_RANGE and change nothing."
    fields:
      - {name: mode, type: u8, enum: drive_mode, doc: "RATE or PWM"}
      - {name: left, type: i32, doc: "left setpoint: Q16.16 counts/tick (RATE, within +-DRIVE_RATE_MAX_Q16) or PWM_FULL_SCALE units (PWM, within +-PWM_FULL_SCALE)"}
      - {name: right, type: i32, doc: "right setpoint, as left"}
      - {name: hold_ms, type: u16, unit: ms, doc: "how long the setpoints hold, 1..DRIVE_HOLD_MS_MAX"}
  - name: ESTOP_CLEAR
    id: 0x25
    kind: REQUEST
    reply: ACK
    doc: "Release the ESTOP latch (RAM and EEPROM; ACK once the EEPROM byte is written and read back, STORAGE_ERROR if not) and leave FAULT as CLEAR_FAULT does, clearing every fault bit; EVENT ESTOP_CLEARED. The only request that releases a latched ESTOP."
    fields: []
  - name: PARAM_GET
    read_only: true
    id: 0x30
    kind: REQUEST
    reply: PARAM_VALUE
    doc: "Read one parameter."
    fields:
      - {name: param_id, type: u8, doc: "parameter id (see params)"}
  - name: PARAM_SET
    id: 0x31
    kind: REQUEST
    reply: PARAM_VALUE
    doc: "Write one parameter to RAM and EEPROM; the reply echoes the stored value."
    fields:
      - {name: param_id, type: u8, doc: "parameter id"}
      - {name: value, type: i32, doc: "new value in the parameter's own units, within [min, max]"}
  - name: PARAM_DEFAULTS
    id: 0x32
    kind: REQUEST
    reply: ACK
    doc: "Restore every parameter to its default (RAM and EEPROM)."
    fields: []
  # ---- replies (device -> host) ----
  - name: ACK
    id: 0x40
    kind: REPLY
    doc: "The request with this seq (and every earlier one) was executed successfully."
    fields: []
  - name: NAK
    id: 0x41
    kind: REPLY
    doc: "The request with this seq was refused (error), or for SEQ_GAP: frames from next_seq on must be resent."
    fields:
      - {name: error, type: u8, enum: error, doc: "why"}
      - {name: next_seq, type: u8, doc: "the seq the device expects next"}
  - name: INFO
    id: 0x42
    kind: REPLY
    doc: "Answer to HELLO. Its layout is frozen for every protocol version so a mismatch can always be reported."
    fields:
      - {name: protocol_version, type: u8, doc: "the device's protocol.version"}
      - {name: schema_hash, type: u32, doc: "the device's schema hash"}
      - {name: fw_major, type: u8, doc: "firmware version, major"}
      - {name: fw_minor, type: u8, doc: "firmware version, minor"}
      - {name: fw_patch, type: u8, doc: "firmware version, patch"}
      - {name: build_id, type: u32, doc: "build identifier (e.g. first 8 hex digits of the source commit)"}
      - {name: board, type: u8, enum: board, doc: "board id"}
      - {name: mcu_signature, type: u32, doc: "MCU signature bytes as 0x00SSSSSS (ATmega328P 0x1E950F, ATmega2560 0x1E9801; 0 if none)"}
      - {name: control_period_us, type: u32, unit: us, doc: "control tick period"}
      - {name: table_capacity_bytes, type: u16, unit: bytes, doc: "largest table UPLOAD_BEGIN accepts"}
      - {name: rx_window_bytes, type: u16, unit: bytes, doc: "receive ring size: the host keeps at most this many wire bytes of unacknowledged requests in flight"}
      - {name: max_frame_bytes, type: u8, unit: bytes, doc: "largest frame on the wire, delimiter included"}
      - {name: ack_delay_max_ms, type: u16, unit: ms, doc: "longest time from the arrival of a request to its reply (EEPROM writes included)"}
      - {name: param_count, type: u8, doc: "number of parameters"}
      - {name: session_ok, type: u8, doc: "1 if the host's protocol version and schema hash match, else 0"}
  - name: STATUS
    id: 0x43
    kind: REPLY
    doc: "Answer to STATUS_GET."
    fields:
      - {name: state, type: u8, enum: state, doc: "current state"}
      - {name: fault_bits, type: u16, flags: fault, doc: "latched fault bits"}
      - {name: table_len, type: u16, unit: bytes, doc: "length of the stored table, 0 if none"}
      - {name: table_crc32, type: u32, doc: "CRC-32 of the stored table, 0 if none"}
      - {name: run_tick, type: u32, unit: ticks, doc: "ticks since the last RUN or the DRIVE that began DRIVING (kept after it ends)"}
      - {name: uptime_ms, type: u32, unit: ms, doc: "time since reset"}
      - {name: rx_bad_crc, type: u16, doc: "frames dropped for a wrong CRC (saturating)"}
      - {name: rx_bad_frame, type: u16, doc: "frames dropped for bad COBS, too short or too long (saturating)"}
      - {name: rx_overflow, type: u16, doc: "bytes lost because the receive ring was full (saturating)"}
      - {name: seq_gaps, type: u16, doc: "SEQ_GAP NAKs sent (saturating)"}
  - name: PARAM_VALUE
    id: 0x44
    kind: REPLY
    doc: "Answer to PARAM_GET and PARAM_SET."
    fields:
      - {name: param_id, type: u8, doc: "parameter id"}
      - {name: value, type: i32, doc: "current value"}
  # ---- asynchronous (device -> host) ----
  - name: TELEMETRY
    id: 0x80
    kind: ASYNC
    doc: "Sent every telemetry_divider ticks while RUNNING, STOPPING or DRIVING, and once on the tick that ends the run or the drive. In PWM-mode DRIVING the reference rates are 0 and the reference counts equal the measured counts."
    fields:
      - {name: tick, type: u32, unit: ticks, doc: "ticks since RUN (or since the DRIVE that entered DRIVING)"}
      - {name: state, type: u8, enum: state, doc: "current state"}
      - {name: flags, type: u8, flags: telemetry, doc: "telemetry flags"}
      - {name: left_ref_counts, type: i32, unit: counts, doc: "left reference position (integer part of the executor accumulator)"}
      - {name: left_meas_counts, type: i32, unit: counts, doc: "left encoder position since RUN"}
      - {name: left_ref_rate_q16, type: i32, unit: counts/tick Q16.16, doc: "left reference rate"}
      - {name: left_meas_rate_q16, type: i32, unit: counts/tick Q16.16, doc: "left measured rate as used by the controller"}
      - {name: left_pwm, type: i16, unit: PWM_FULL_SCALE, doc: "left command, signed, -pwm_limit..pwm_limit"}
      - {name: right_ref_counts, type: i32, unit: counts, doc: "right reference position"}
      - {name: right_meas_counts, type: i32, unit: counts, doc: "right encoder position since RUN"}
      - {name: right_ref_rate_q16, type: i32, unit: counts/tick Q16.16, doc: "right reference rate"}
      - {name: right_meas_rate_q16, type: i32, unit: counts/tick Q16.16, doc: "right measured rate"}
      - {name: right_pwm, type: i16, unit: PWM_FULL_SCALE, doc: "right command"}
  - name: EVENT
    id: 0x81
    kind: ASYNC
    doc: "Something happened (see event codes); faults are also latched in STATUS, so a lost EVENT is never lost information."
    fields:
      - {name: code, type: u8, enum: event, doc: "event code"}
      - {name: state, type: u8, enum: state, doc: "state when the EVENT is sent"}
      - {name: fault_bits, type: u16, flags: fault, doc: "latched fault bits when the EVENT is sent"}
      - {name: tick, type: u32, unit: ticks, doc: "the run tick the event happened in (ticks since RUN; 0 before the first run)"}
      - {name: detail, type: i32, doc: "event-specific value"}

# What each request does in each state: `ok` = executed (ACK or its reply), `noop` = acknowledged
# without effect, or the error it is NAKed with. Rules that come before this table: ESTOP always acts;
# before the first HELLO only HELLO, PING, STATUS_GET, STOP and ESTOP are served (NO_SESSION);
# after a HELLO with a mismatching schema the same five are served (SCHEMA_MISMATCH).
legality:
  #                IDLE             RECEIVING        READY            RUNNING          STOPPING         FAULT            DRIVING
  HELLO:          [ok,              ok,              ok,              ok,              ok,              ok,              ok]
  PING:           [ok,              ok,              ok,              ok,              ok,              ok,              ok]
  STATUS_GET:     [ok,              ok,              ok,              ok,              ok,              ok,              ok]
  UPLOAD_BEGIN:   [ok,              ok,              ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  UPLOAD_DATA:    [ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  UPLOAD_COMMIT:  [ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  UPLOAD_ABORT:   [noop,            ok,              noop,            noop,            noop,            noop,            noop]
  STREAM_BEGIN:   [ok,              ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  STREAM_DATA:    [ILLEGAL_STATE,   ILLEGAL_STATE,   ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  RUN:            [NO_TABLE,        ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ILLEGAL_STATE]
  STOP:           [noop,            noop,            noop,            ok,              noop,            noop,            ok]
  ESTOP:          [ok,              ok,              ok,              ok,              ok,              ok,              ok]
  CLEAR_FAULT:    [noop,            noop,            noop,            noop,            noop,            ok,              noop]
  ESTOP_CLEAR:    [noop,            noop,            noop,            noop,            noop,            ok,              noop]
  DRIVE:          [ok,              ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   FAULT_ACTIVE,    ok]
  PARAM_GET:      [ok,              ok,              ok,              ok,              ok,              ok,              ok]
  PARAM_SET:      [ok,              ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   ok,              ILLEGAL_STATE]
  PARAM_DEFAULTS: [ok,              ILLEGAL_STATE,   ok,              ILLEGAL_STATE,   ILLEGAL_STATE,   ok,              ILLEGAL_STATE]

# Device parameters. Every value travels as i32 in PARAM_GET/SET; `type` is the storage type.
# Gains are Q16.16 (value / 65536). Rates are in encoder counts per control tick; PWM in units of
# PWM_FULL_SCALE (1024 = 100 % duty). The velocity controller, per wheel, per tick:
#   e_rate = ref_rate - meas_rate; e_pos = ref_counts - meas_counts; I += e_rate (anti-windup: held
#   while the output is saturated in the same direction)
#   pwm = ff * ref_rate + sign(ref_rate) * deadband + kp * e_rate + ki * I + kx * e_pos, clamped to pwm_limit
params:
  - {id: 1, name: kp, type: i32, format: Q16.16, unit: "PWM per (count/tick)", min: 0, max: 16777216, default: 524288, doc: "proportional gain on the wheel rate error (default 8.0)"}
  - {id: 2, name: ki, type: i32, format: Q16.16, unit: "PWM per count", min: 0, max: 4194304, default: 32768, doc: "integral gain on the accumulated rate error (default 0.5)"}
  - {id: 3, name: kx, type: i32, format: Q16.16, unit: "PWM per count", min: 0, max: 4194304, default: 131072, doc: "gain on the position error, reference minus measured counts (default 2.0)"}
  - {id: 4, name: ff_left, type: i32, format: Q16.16, unit: "PWM per (count/tick)", min: 0, max: 67108864, default: 1966080, doc: "left feed-forward gain: PWM per unit of reference rate (default 30.0)"}
  - {id: 5, name: ff_right, type: i32, format: Q16.16, unit: "PWM per (count/tick)", min: 0, max: 67108864, default: 1966080, doc: "right feed-forward gain (default 30.0)"}
  - {id: 6, name: deadband_left, type: u16, unit: PWM, min: 0, max: 1024, default: 80, doc: "left dead-band compensation added in the direction of the reference rate"}
  - {id: 7, name: deadband_right, type: u16, unit: PWM, min: 0, max: 1024, default: 80, doc: "right dead-band compensation"}
  - {id: 8, name: pwm_limit, type: u16, unit: PWM, min: 0, max: 1024, default: 1024, doc: "largest |pwm| the controller may command"}
  - {id: 9, name: stop_ramp, type: u32, format: Q16.16, unit: "counts/tick per tick", min: 1, max: 16777216, default: 32768, doc: "STOP ramp: reference rate decrease per tick (default 0.5); a faster one is used when this one would not reach zero within STOP_RAMP_TICKS"}
  - {id: 10, name: stall_pwm, type: u16, unit: PWM, min: 0, max: 1024, default: 700, doc: "|pwm| at or above which a wheel without counts is stalling"}
  - {id: 11, name: stall_time_ms, type: u16, unit: ms, min: 0, max: 10000, default: 500, doc: "stall duration that raises STALL_LEFT/RIGHT (0 = stall detection off)"}
  - {id: 12, name: link_timeout_ms, type: u16, unit: ms, min: 0, max: 60000, default: 0, doc: "while RUNNING, STOPPING or DRIVING, fault LINK_TIMEOUT after this long without a valid frame from the host (0 = off: the robot keeps driving if the host goes away or the cable is pulled; right only for untethered runs, docs/field-trial.md; `uktool upload`/`run` warn about 0 on a serial port)"}
  - {id: 13, name: counts_per_rev, type: u16, unit: counts, min: 1, max: 65535, default: 1440, doc: "encoder counts per wheel revolution (quadrature edges counted); a table compiled for another value is refused (TABLE_INVALID)"}
  - {id: 14, name: telemetry_divider, type: u8, unit: ticks, min: 0, max: 255, default: 1, doc: "send TELEMETRY every N ticks while running or driving (0 = never); below 57600 baud one TELEMETRY a tick no longer fits the line: use 2 or more"}
  - {id: 15, name: polarity, type: u8, unit: bits, min: 0, max: 63, default: 0, doc: "wiring fixes (pins per board: docs/wiring.md). bit0: invert the left wheel's counts (as if its encoder's A and B wires were swapped); bit1: the same for the right wheel; bit2: invert the left wheel's motor command (as if its two motor wires were swapped); bit3: the same for the right wheel; bit4: swap the motor outputs: the left wheel's command drives the right-hand channel's pins (right PWM and right IN1/IN2, Uno D10, D11, D12) and the right wheel's the left-hand ones (Uno D9, D8, D7); bit5: swap the encoders: the left wheel's counts come from the right encoder inputs (Uno D3, D5) and the right wheel's from the left ones (Uno D2, D4). Bits 0-3 name wheels, not connectors: they apply after the swap"}
  - {id: 16, name: following_error_max, type: u16, unit: counts, min: 0, max: 16384, default: 720, doc: "largest |reference - measured| position of a wheel, in counts, before FOLLOWING_ERROR stops the motors (default 720: half a revolution at the default counts_per_rev; 0 = off, for open-loop runs)"}
  - {id: 17, name: driver, type: u8, unit: "", min: 0, max: 2, default: 0, values: {l298n: 0, tb6612fng: 1, pwm_dir: 2}, doc: "motor driver wiring (docs/wiring.md): l298n = ENA/ENB PWM and IN1..IN4 direction pins; tb6612fng = the same pins as PWMA/PWMB and AIN/BIN; pwm_dir = one PWM pin and one DIR pin per motor (DRV8871 PWM+DIR, Cytron MD10 style): DIR on IN1 (left) / IN3 (right), IN2/IN4 held low. For every driver the STBY pin (D6) is driven high while the motors are enabled and low when they are off (on an L298N board it is unconnected), so no choice leaves a TB6612FNG's motors dead. Takes effect at once (motors are off whenever it may be set)"}
  - {id: 18, name: baud, type: u32, unit: "bit/s", min: 9600, max: 115200, default: 115200, doc: "UART rate used after the next reset (read from the stored parameters at boot, before the serial port starts; the divisor is computed then, with U2X). The host must then open the port with --baud at this rate. Corrupt stored parameters boot at the default 115200"}
