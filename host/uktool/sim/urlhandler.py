"""Register `uktool.sim` with pyserial: `serial_for_url` then finds protocol_emu (emu://) and
protocol_faulty (faulty://) here."""

from __future__ import annotations

PACKAGE = __name__.rpartition(".")[0]  # uktool.sim


# Add this package to pyserial's URL handler search path (idempotent, cheap: no device import).
def register() -> None:
    import serial

    if PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(PACKAGE)


# The URL a pyserial handler is opening (`port`), refusing a port already open or not configured.
def url_to_open(is_open: bool, port: str | None) -> str:
    from serial import SerialException

    if is_open:
        raise SerialException("Port is already open.")
    if port is None:
        raise SerialException("Port must be configured before it can be used.")
    return port
