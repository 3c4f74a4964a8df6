"""Run logs for other tools: `uktool export RUN.csv --mcap RUN.mcap` for Foxglove.

    schemas.json  the message schemas: Foxglove's published ones (poses, paths, transforms) and
                  the run's plot messages (uktool.Wheel, uktool.DeviceState)
    schemas.py    the schemas as self-contained JSON Schemas (MCAP's `jsonschema` encoding)
    messages.py   the run as timestamped messages: topics, frames, log times (pure)
    mcap_file.py  the messages into an MCAP file (the optional `mcap` package, `pip install
                  uktool[logs]`)

May import: uktool.errors, uktool.wire, uktool.planning, uktool.device.runlog (the run log
format only), uktool.report (the planned pose, the truth run selection), uktool.world.truth (the
truth CSV format only).
"""
