"""Reports: a run log compared with its plan, as numbers, HTML and figures.

    analysis.py  the run against the plan: tracking errors, laps (pure)
    html.py      the field report: JSON and a self-contained HTML page
    run_figures.py  figures of a run against its plan
    plan_figures.py figures of a plan alone

May import: uktool.errors, uktool.wire, uktool.planning, uktool.device.runlog (the run log
format only, never a device session).
"""
