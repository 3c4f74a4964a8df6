"""The live view of `uktool run --live`: a local web page that follows the run as it happens.

    model.py     the run as the page sees it: planned path, odometry pose, wheel rates, PWM, lap
                 progress, events, the outcome, and the STOP request (thread-safe, pure host data)
    planned.py   the planned path: the stored table replayed and dead-reckoned with its geometry
    server.py    the page's HTTP server on 127.0.0.1 (stdlib http.server in a thread): the page,
                 a server-sent event stream of the run, and POST /stop
    view.py      `uktool run --live`: the run loop with the page beside it, the browser opened
    page/        the page itself (HTML, JavaScript, CSS, hand-written, no network needed)

May import: uktool.errors, uktool.wire, uktool.device (view.py runs the table with
uktool.device.run; the rest reads the run log header only), uktool.trajectory (the table
replayed), uktool.report.analysis (its pure odometry and planned pose). Never click: the command
(uktool.commands.run) parses `--live` and calls view.run_live.
"""
