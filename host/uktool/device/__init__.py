"""The host's side of a real (or emulated) robot: sessions, uploads, runs and their logs.

    session.py   Device: one checked session over a port (handshake, upload, run, parameters)
    capacity.py  the one rule for whether a table fits the device
    upload.py    a mission or .ukt prepared into a checked table, checked against a device
    run.py       running the stored table, collecting telemetry into a run log
    runlog.py    the run log file format (pure reading and writing)
    backup.py    the parameter backup file of `uktool config backup` and `uktool calibrate`
    ports.py     finding serial ports, opening them (port URLs included)
    flash.py     building and flashing the firmware with make and avrdude

May import: uktool (its version), uktool.errors, uktool.progress, uktool.holders,
uktool.source_tree, uktool.wire, uktool.mission, uktool.planning, uktool.trajectory. Never
uktool.sim (emu:// and faulty:// are reached through pyserial's URL handlers), uktool.report or
uktool.calibrate.
"""
