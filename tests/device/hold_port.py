"""Hold a port open until stdin closes: `python tests/device/hold_port.py PORT [raw]`.

Opens PORT the way every uktool command does (a Device session; `raw`: the port alone, without a
handshake, for a device that does not answer), prints "held" and waits for stdin to close."""

from __future__ import annotations

import sys

from uktool.device.ports import open_stream
from uktool.device.session import Device


# Open the port, say so, keep it until the parent closes our stdin.
def main(port: str, raw: bool) -> None:
    held = open_stream(port) if raw else Device.open(port)
    print("held", flush=True)
    sys.stdin.read()
    held.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:] == ["raw"])
