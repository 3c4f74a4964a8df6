"""Reports: a run log compared with its plan, as numbers, HTML and figures.

    analysis.py  the run against the plan: tracking errors, laps (pure; odometry)
    truth.py     one lap against the chassis' true pose from a truth CSV: true lap, path and
                 final position errors, odometry drift (pure)
    html.py      the field report: JSON and a self-contained HTML page
    provenance.py  whether a run log and a mission belong together (table CRC, mission SHA-256)
    run_figures.py  figures of a run against its plan (and the true path, given truth)
    plan_figures.py figures of a plan alone

May import: uktool.errors, uktool.wire, uktool.planning, uktool.device.runlog (the run log
format only, never a device session), uktool.world.truth (the truth CSV format only, never the
world model or its physics).
"""
