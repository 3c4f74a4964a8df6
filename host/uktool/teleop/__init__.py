"""Keyboard teleop (`uktool drive`): keys to setpoints in real units, the dead-man rule, the
status screen (pure: `keys.py`, `control.py`, `screen.py`), the terminal's raw mode and signals
(`terminal.py`) and the loop that streams DRIVE to a device (`loop.py`).

May import `errors`, `wire`, `mission` and `device` (the robot only through `device.session`);
never `sim`; no click (that stays in `commands/drive.py`).
"""
