# Expected outcome of every file of the bad-input corpus: the one line uktool prints on stderr
# (after "uktool: "; PORT stands for the --port URL) and the exit status. Each mission is given to
# `uktool plan`, `uktool compile` and `uktool upload`, each table to `uktool upload`; none may
# send an upload frame to the device (`commands` limits the commands tried). `plan: infeasible` marks a mission that parses and plans
# but that the robot cannot follow: `plan` prints it and exits 4 (infeasible), compile and upload refuse.
missions:
  wrong_type_track_width.yaml:
    exit: 2
    message: "wrong_type_track_width.yaml: robot.track_width: must be a number in m, got 'wide'"
  string_for_number.yaml:
    exit: 2
    message: "string_for_number.yaml: speed.accel: must be a number in m/s^2, got '0.2 m/s2'"
  exponent_as_text.yaml:
    exit: 2
    message: "exponent_as_text.yaml: speed.accel: must be a number in m/s^2, got '2e-1' (YAML reads an exponent as text unless the number has a dot and a signed exponent, e.g. 1.0e+9)"
  list_for_section.yaml:
    exit: 2
    message: "list_for_section.yaml: speed: must be a mapping, got ['trapezoid', 0.15]"
  not_a_mapping.yaml:
    exit: 2
    message: "not_a_mapping.yaml: (top level): must be a mapping, got ['robot', 'path']"
  syntax_error.yaml:
    exit: 2
    message: "syntax_error.yaml: line 18: did not find expected ',' or ']'"
  missing_robot.yaml:
    exit: 2
    message: "missing_robot.yaml: robot: is required"
  missing_path_radius.yaml:
    exit: 2
    message: "missing_path_radius.yaml: path.radius: is required"
  unknown_field.yaml:
    exit: 2
    message: "unknown_field.yaml: robot.mas: unknown field (value 1.2)"
  unknown_speed_law.yaml:
    exit: 2
    message: "unknown_speed_law.yaml: speed.law: must be one of constant, trapezoid, got 'warp'"
  negative_radius.yaml:
    exit: 2
    message: "negative_radius.yaml: path.radius: must be > 0 m, got -0.5"
  negative_wheel_radius.yaml:
    exit: 2
    message: "negative_wheel_radius.yaml: robot.wheel_radius: must be > 0 m, got -0.0325"
  negative_laps.yaml:
    exit: 2
    message: "negative_laps.yaml: laps: must be > 0, got -2"
  zero_counts_per_rev.yaml:
    exit: 2
    message: "zero_counts_per_rev.yaml: robot.counts_per_rev: must be an integer >= 1, got 0"
  huge_sample_rate.yaml:
    exit: 2
    message: "huge_sample_rate.yaml: sample_rate: must be <= 100000 Hz, got 1e+09"
  impossible_speed.yaml:
    exit: 2
    plan: infeasible
    message: "impossible_speed.yaml: left.speed: infeasible profile: left wheel speed 0.9408 m/s at t = 2.980 s exceeds the robot's limit 0.5 m/s"
  tight_circle.yaml:
    exit: 2
    plan: infeasible
    message: "tight_circle.yaml: right.speed: infeasible profile: right wheel speed 0.75 m/s at t = 0.510 s exceeds the robot's limit 0.5 m/s"
  paper_model_on_an_ellipse.yaml:
    exit: 2
    message: "paper_model_on_an_ellipse.yaml: path.kind: the paper model follows only a circle, got 'ellipse'"
  huge_duration.yaml:
    exit: 2
    message: "huge_duration.yaml: duration: gives a 1e+09 s run, more than the 3600 s a mission may last, got 1e+09"
  alias_bomb.yaml:
    exit: 2
    message: "alias_bomb.yaml: notes.a5: line 23: expands (each alias counted as a copy) to 597871 values, over the 100000 a mission may hold"
  unknown_field_long_value.yaml:
    exit: 2
    message: "unknown_field_long_value.yaml: notes: unknown field (value {'a0': ['lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol'], 'a1': [['lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol'], ['lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol', 'lol'…)"
  recursive_alias.yaml:
    exit: 2
    message: "recursive_alias.yaml: notes[1]: line 16: an alias refers to itself"
  nan_in_points.yaml:
    exit: 2
    message: "nan_in_points.yaml: path.points[1]: must be finite numbers within ±1e+06 m, got [nan, -0.2]"
  huge_counts_per_rev.yaml:
    exit: 2
    message: "huge_counts_per_rev.yaml: robot.counts_per_rev: must be an integer in [1, 65535] (the device parameter and the table's u16), got 1000000"
  inf_speed.yaml:
    exit: 2
    message: "inf_speed.yaml: speed.speed: must be a finite number > 0 and within ±100 m/s, got inf"
  huge_track_width.yaml:
    exit: 2
    message: "huge_track_width.yaml: robot.track_width: must be in [1e-06, 4294.967295] m (the table stores it in whole µm as a u32), got 5000"
  huge_centre.yaml:
    exit: 2
    message: "huge_centre.yaml: path.centre: must be finite numbers within ±1e+06 m, got [1e+300, 0.0]"
  controller_out_of_range.yaml:
    exit: 2
    message: "controller_out_of_range.yaml: controller.kx: must be in [0, 64] PWM per count, got 1000"
  control_rate_not_whole_us.yaml:
    exit: 2
    message: "control_rate_not_whole_us.yaml: control.rate: must be a whole number of µs per tick (1e6 / rate), got 3000 Hz"
  too_many_waypoints.yaml:
    exit: 2
    message: "too_many_waypoints.yaml: path.points: must be at most 1000 points (planning takes about 10 ms a point), got 1001 points"
  too_many_samples.yaml:
    exit: 2
    message: "too_many_samples.yaml: duration: gives a 3600 s run of 3.6e+06 samples at sample_rate 1000 Hz, more than the 500000 a mission may hold (lower sample_rate), got 3600"
tables:
  empty.ukt:
    exit: 2
    message: "empty.ukt: size: 0 bytes, a table has at least 20"
  truncated.ukt:
    exit: 2
    message: "truncated.ukt: size: 19 bytes, a table has at least 20"
  bad_magic.ukt:
    exit: 2
    message: "bad_magic.ukt: magic: expected b'UKTB', got b'UKTX'"
  garbage.ukt:
    exit: 2
    message: "garbage.ukt: magic: expected b'UKTB', got b'DDDD'"
  wrong_version.ukt:
    exit: 2
    message: "wrong_version.ukt: version: format 9, expected 1, 2 or 3"
  bad_crc.ukt:
    exit: 2
    message: "bad_crc.ukt: crc: CRC32 is 0x17c7c293, the table says 0x4d9d98c9"
  wrong_period.ukt:
    exit: 3
    message: "wrong_period.ukt: table is for a 5000 µs control period, PORT runs at 10000 µs; set control.rate to 100 Hz and recompile"
  too_big_for_an_uno.ukt:
    exit: 3
    message: "too_big_for_an_uno.ukt: table of 2000 bytes exceeds PORT's capacity of 846 bytes"
  wrong_counts_per_rev.ukt:
    exit: 3
    message: "wrong_counts_per_rev.ukt: table is compiled for 360 counts/rev, PORT is set to 1440; recompile it, or `uktool config set counts_per_rev 360`"
