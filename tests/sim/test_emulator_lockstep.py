"""Lockstep against the firmware: the same host bytes and encoder counts, tick by tick, into the
portable firmware core (built natively with its native HAL) and into the Python device; every
TELEMETRY and EVENT frame they send must be the same, byte for byte."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests.sim.emu_helpers import PERIOD_US, table_crc, trapezoid
from uktool.sim.emulator import SimDevice
from uktool.sim.options import parse_url
from uktool.wire import codec
from uktool.wire import generated as g

REPO = Path(__file__).resolve().parents[2]
EV = g.EventCode
FW = REPO / "firmware"

DRIVER = r"""
#include <cstdio>
#include <cstring>
#include "core/device.h"
#include "core/proto.h"
#include "hal/hal.h"
#include "hal/native/hal_native.h"
// stdin: "B <hex>" host bytes, then loop; "T <left> <right>" latch counts and run one tick.
// stdout: "O <hex>" for everything the device sent after each command.
static uk::Device dev;
static void drain() {
    unsigned char buf[4096];
    size_t n = uk::native::tx_take(buf, sizeof buf);
    printf("O ");
    for (size_t i = 0; i < n; ++i) printf("%02x", buf[i]);
    printf("\n");
}
int main() {
    uk::native::reset_all();
    uk::native::set_eeprom_busy_polls(0);
    uk::native::set_tx_capacity(100000);
    uk::hal::init();
    uk::Identity id = {static_cast<uint8_t>(uk::proto::Board::NATIVE), 0, 0, 256};
    dev.boot(id);
    for (int i = 0; i < 4; ++i) dev.loop_once();
    drain();
    char cmd[2];
    while (scanf("%1s", cmd) == 1) {
        if (cmd[0] == 'B') {
            char hex[8192];
            if (scanf("%8191s", hex) != 1) return 1;
            unsigned char bytes[4096];
            size_t n = strlen(hex) / 2;
            for (size_t i = 0; i < n; ++i) sscanf(hex + 2 * i, "%2hhx", &bytes[i]);
            uk::native::rx_push(bytes, n);
            for (int i = 0; i < 400; ++i) dev.loop_once();
        } else {
            long l, r;
            if (scanf("%ld %ld", &l, &r) != 2) return 1;
            uk::native::set_counts(0, (int32_t)l);
            uk::native::set_counts(1, (int32_t)r);
            uk::native::tick(1);
            for (int i = 0; i < 4; ++i) dev.loop_once();
        }
        drain();
    }
    return 0;
}
"""


# Build the firmware core with the native HAL and the driver above.
def _build(tmp_path: Path) -> Path:
    src = tmp_path / "lockstep.cpp"
    src.write_text(DRIVER)
    exe = tmp_path / "lockstep"
    sources = sorted((FW / "src" / "core").glob("*.cpp"))
    sources.append(FW / "src" / "hal" / "native" / "hal_native.cpp")
    cmd = [
        "g++",
        "-std=c++11",
        "-O1",
        f"-I{FW / 'src'}",
        f"-I{FW / 'include'}",
        str(src),
        *map(str, sources),
        "-o",
        str(exe),
    ]
    try:
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"cannot build the firmware core natively: {exc}")
    return exe


# A scripted run: (host bytes, encoder counts latched for the tick) per control period.
# "stop": a run stopped by STOP; "stall": wiring polarity bits and a right wheel that stops turning.
def _script(table: bytes, variant: str) -> list[tuple[bytes, tuple[int, int]]]:
    seq = 7
    msgs = [g.UploadBegin(len(table), table_crc(table))]
    msgs += [g.UploadData(table[i : i + 58]) for i in range(0, len(table), 58)]
    msgs.append(g.UploadCommit())
    msgs.append(g.ParamSet(14, 3))  # telemetry every third tick
    if variant == "stall":
        msgs += [g.ParamSet(15, 5), g.ParamSet(10, 100), g.ParamSet(11, 200)]
    msgs.append(g.Run(table_crc(table)))
    steps = [(codec.encode(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH), seq), (0, 0))]
    steps += [(codec.encode(m, seq + 1 + i), (0, 0)) for i, m in enumerate(msgs)]
    seq += 1 + len(msgs)
    left = right = 0
    for k in range(260):  # an imperfect robot: uneven counts
        left += (5 + (k * 7) % 4 - (k % 11 == 0)) * (-1 if variant == "stall" else 1)
        if variant != "stall" or k < 80:
            right += 4 + (k * 5) % 3
        host = codec.encode(g.Stop(), seq) if (k == 150 and variant == "stop") else b""
        steps.append((host, (left, right)))
    return steps


# Run the script on the native firmware; returns its async frames (wire bytes) in order.
def _run_firmware(exe: Path, steps) -> list[bytes]:
    lines = []
    for host, counts in steps:
        lines.append(f"T {counts[0]} {counts[1]}")
        if host:
            lines.append(f"B {host.hex()}")
    out = subprocess.run(
        [str(exe)],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    data = b"".join(bytes.fromhex(line[2:]) for line in out.splitlines() if line.startswith("O"))
    return _async_frames(data)


# Run the same script on the Python device with the counts injected at each tick.
def _run_python(steps) -> list[bytes]:
    dev = SimDevice(parse_url("emu://lockstep?eeprom_ms=0&state=none&realtime=0"), None)
    latched = [0, 0]
    dev._counts = lambda: (latched[0], latched[1])
    out = bytearray(dev.host_read())
    for k, (host, counts) in enumerate(steps, start=1):
        latched[:] = counts
        dev.run_until(k * PERIOD_US)  # tick k reads the latched counts
        if host:
            dev.host_write(host)
        dev.run_until(k * PERIOD_US + PERIOD_US - 1)
        out += dev.host_read()
    return _async_frames(bytes(out))


# The TELEMETRY and EVENT frames in a byte stream, as wire bytes.
def _async_frames(data: bytes) -> list[bytes]:
    frames = [f + b"\x00" for f in data.split(b"\x00") if f]
    return [f for f in frames if codec.decode_frame(f).type in (0x80, 0x81)]


@pytest.fixture(scope="module")
def firmware_exe(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("lockstep"))


@pytest.mark.parametrize("variant", ["stop", "stall"])
def test_python_device_matches_the_firmware_core_tick_for_tick(firmware_exe, variant):
    steps = _script(trapezoid(hold=60), variant)
    fw = [codec.decode(f) for f in _run_firmware(firmware_exe, steps)]
    py = [codec.decode(f) for f in _run_python(steps)]
    kinds = [type(m).__name__ for _, m in fw]
    assert kinds.count("Telemetry") > 20  # the run was long enough to mean something
    codes = [m.code for _, m in fw if isinstance(m, g.Event)]
    expected = EV.FAULT_RAISED if variant == "stall" else EV.STOPPED
    assert expected in codes
    for i, (a, b) in enumerate(zip(fw, py, strict=False)):
        assert a == b, f"async frame {i}: firmware {a} python {b}"
    assert len(fw) == len(py)
