"""Register `uktool.emulator` with pyserial so `serial_for_url("emu://...")` finds protocol_emu."""

from __future__ import annotations


# Add this package to pyserial's URL handler search path (idempotent, cheap: no device import).
def register() -> None:
    import serial

    if "uktool.emulator" not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append("uktool.emulator")
