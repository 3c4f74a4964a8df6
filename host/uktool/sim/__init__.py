"""Everything emulated: robots without hardware, simulated lines and the test transports.

    emulator.py  the Python emulator of the firmware (SimDevice): protocol, tables, controller
    controller.py, drive.py, plant.py  the controller twin, the drive loop and the plant model
    options.py, state.py, server.py   emu:// options, persisted state, serving over PTY/TCP
    avr.py       the simavr virtual robot running the real firmware ELF
    uart.py      one direction of a UART in simulated time
    responder.py, simline.py, pipe.py  protocol test doubles: a scripted device, a virtual-time
                 line, an in-memory stream pair
    faulty.py    seeded line faults behind faulty://
    urlhandler.py, protocol_emu.py, protocol_faulty.py  pyserial's emu:// and faulty:// handlers
                 (pyserial imports uktool.sim.protocol_<scheme>)

    body.py      the plant under the emulator: ideal, or a world's MuJoCo physics; the truth log

May import: uktool (its version), uktool.errors, uktool.progress, uktool.holders,
uktool.source_tree, uktool.wire, uktool.trajectory, uktool.world. Never uktool.device: the host
side reaches a simulated robot only through a port URL.
"""
