"""`uktool calibrate`: identify each wheel's motor from purpose-built runs and suggest gains.

    model.py     the first-order motor model in the controller's units, simulated per tick
    fit.py       pure fitting: steady levels, sweep line, step time constant, full model fit
    experiment.py the PWM sequences that are run and their trajectory tables
    direction.py encoder and motor direction from a one-wheel-at-a-time run
    gains.py     PI gains (and kx) from the identified model, with the rule stated
    umbmark.py   UMBmark: wheel-diameter ratio, track and scale from squares driven both ways
    odometry.py  `calibrate odometry`: the runs, their measured ends, the fit, the robot file
    odometry_runs.py  device I/O: drive the runs and collect the ends (typed, filed or true)
    procedure_odometry.py  `calibrate odometry` in order: check, drive or read, fit, write
    document.py  the calibration as a robot file document (uktool.mission.robot writes it)
    session.py   device I/O: back up, configure, run, collect telemetry, restore
    procedure.py the steps in order, as `uktool calibrate` runs them

Everything but session.py and procedure.py is pure and tested with numbers alone.

May import: uktool.errors, uktool.wire, uktool.mission, uktool.trajectory, uktool.device,
uktool.world.truth (the truth CSV an odometry calibration may read its end positions from).
"""
