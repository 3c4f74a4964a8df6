"""Trials: whole missions flown on an emulated robot standing on a world, in this process.

    odometry.py odometry calibration trials: a robot with a wrong geometry calibrated (UMBmark)
                from its truth, flown before and after
    flights.py  plan, compile, upload and run a mission on either emulator over a world file,
                and read back the truth and the report (the benches and the truth tests use it)

May import every stage below the commands: uktool, errors, source_tree, wire, mission, planning,
trajectory, device, sim, world, report, calibrate. Only benches, tests and commands import it.
"""
