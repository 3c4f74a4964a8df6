"""Missions: the YAML files that say which robot drives which path how fast, validated and typed.

    model.py     the frozen Mission and its sections
    load.py      YAML -> Mission: schema validation (errors name file and field), includes
    robot.py     the robot file that `uktool calibrate` writes and a mission includes
    source.py    reading a YAML source, showing its values in messages

May import: uktool.errors, uktool.wire.params (the device parameters a mission's `controller:`
values are checked against).
"""
