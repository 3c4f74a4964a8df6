"""Terminal bytes to keys: arrows (ESC [ A..D and ESC O A..D), WASD, speed keys, space, quit."""

from __future__ import annotations

from enum import Enum


class Key(Enum):
    """What a key press asks for."""

    FORWARD = "forward"
    BACKWARD = "backward"
    LEFT = "left"  # turn left (counter-clockwise seen from above)
    RIGHT = "right"
    FASTER = "faster"
    SLOWER = "slower"
    STOP = "stop"  # space
    QUIT = "quit"  # q, Q, Ctrl-C, Ctrl-D, ESC alone is not quit (it starts an arrow)
    SUSPEND = "suspend"  # Ctrl-Z
    LEVEL = "level"  # 1..9: the speed level, in KeyPress.level


MOTION_KEYS = (Key.FORWARD, Key.BACKWARD, Key.LEFT, Key.RIGHT)

SINGLE: dict[int, Key] = {
    **{ord(c): Key.FORWARD for c in "wW"},
    **{ord(c): Key.BACKWARD for c in "sS"},
    **{ord(c): Key.LEFT for c in "aA"},
    **{ord(c): Key.RIGHT for c in "dD"},
    **{ord(c): Key.FASTER for c in "+="},
    **{ord(c): Key.SLOWER for c in "-_"},
    ord(" "): Key.STOP,
    ord("q"): Key.QUIT,
    ord("Q"): Key.QUIT,
    0x03: Key.QUIT,  # Ctrl-C (the terminal's ISIG is off while driving)
    0x04: Key.QUIT,  # Ctrl-D
    0x1A: Key.SUSPEND,  # Ctrl-Z
}
ARROWS: dict[int, Key] = {
    ord("A"): Key.FORWARD,
    ord("B"): Key.BACKWARD,
    ord("C"): Key.RIGHT,
    ord("D"): Key.LEFT,
}
ESC = 0x1B


class KeyDecoder:
    """Turns the bytes read from the terminal into key presses; an escape sequence split across
    reads is completed by the next read. Unknown bytes and sequences are ignored."""

    def __init__(self) -> None:
        self._pending = b""

    # The key presses in `data` (with whatever the last call left unfinished), as (key, level).
    def feed(self, data: bytes) -> list[tuple[Key, int]]:
        buf, out, i = self._pending + data, [], 0
        self._pending = b""
        while i < len(buf):
            b = buf[i]
            if b == ESC:
                if i + 2 >= len(buf):  # an unfinished sequence: wait for the rest
                    self._pending = buf[i:]
                    break
                if buf[i + 1] in (ord("["), ord("O")) and buf[i + 2] in ARROWS:
                    out.append((ARROWS[buf[i + 2]], 0))
                i += 3 if buf[i + 1] in (ord("["), ord("O")) else 1
                continue
            if ord("1") <= b <= ord("9"):
                out.append((Key.LEVEL, b - ord("0")))
            elif b in SINGLE:
                out.append((SINGLE[b], 0))
            i += 1
        return out
