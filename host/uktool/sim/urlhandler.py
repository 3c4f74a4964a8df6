"""Register `uktool.sim` with pyserial: `serial_for_url` then finds protocol_emu (emu://) and
protocol_faulty (faulty://) here."""

from __future__ import annotations

PACKAGE = __name__.rpartition(".")[0]  # uktool.sim


# Add this package to pyserial's URL handler search path (idempotent, cheap: no device import).
def register() -> None:
    import serial

    if PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(PACKAGE)
