#!/usr/bin/env python3
"""Worst-case stack depth of an AVR image, from its disassembly, against the board's RAM.

The image is built with -flto and -mcall-prologues, so the compiler's -fstack-usage files do not
describe the functions that end up in it: this reads the final ELF instead (avr-objdump -d).

Frame of a function: every `push` in it, each `rcall .+0` (reserves a return address's bytes),
the stack pointer moved down through Y (`in r28, SPL` ... `sbiw r28, N` or `subi r28, lo` /
`sbci r29, hi` ... `out SPL, r28`; Y moved for addressing alone is not a frame),
and with -mcall-prologues the jump into `__prologue_saves__ + k` (the pushes from that entry on
plus the frame size loaded into r27:r26). Counting every push, not only the prologue's, can
only overstate. Hand-written assembly (wheel_avr.S) is measured the same way, from its code.

Edges: `call`/`rcall` (plus the return address: 2 bytes, 3 on devices with a 22-bit PC),
`jmp`/`rjmp` out of the function (a tail call, counted on top of the caller's frame), and a
fall-through into the next symbol. `__epilogue_restores__` (returns) and `__tablejump2__`
(a switch inside the function) are not calls. An indirect call (`icall`/`eicall`) is allowed
only in a function listed in INDIRECT_TARGETS, and stands for a call of each function whose name
matches the stated pattern; any other indirect call or jump fails the check, as does recursion.

Contexts: main (called by the start-up code with a return address) and each interrupt vector
(the hardware pushes the return address). AVR interrupts do not nest unless a handler
re-enables them, so the worst case is the deepest main path plus the deepest handler; a `sei`
reachable from any handler fails the check. Budget: static RAM + main + handler + margin must
not exceed the RAM.

Usage: checkstack.py ELF --mcu atmega328p [--static-ram BYTES] [--margin 64] [-v]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from dataclasses import dataclass, field

# RAM bytes and return-address bytes per MCU.
MCUS = {"atmega328p": (2048, 2), "atmega2560": (8192, 3)}
MARGIN = 64  # bytes kept free on top of the worst case

# Functions whose indirect calls are known, and the pattern their targets' names match.
# ByteSource::at calls the source's read function: the EEPROM reader or the RAM reader.
INDIRECT_TARGETS = {
    "_ZNK2uk10ByteSource2atEj": re.compile(r"(eeprom|ram)_source_read"),
}
# Library routines reached by a jump that are not calls of another function.
NOT_CALLS = ("__epilogue_restores__", "__tablejump2__", "__tablejump__")
# Library routines that end in an indirect jump by design (return into the caller, switch).
IJMP_OK = ("__prologue_saves__", "__tablejump2__", "__tablejump__")

LINE = re.compile(r"^\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(\S+)\s*([^;]*)(?:;\s*(.*))?$")
LABEL = re.compile(r"^([0-9a-f]+) <(.+)>:$")
TARGET = re.compile(r"0x([0-9a-f]+)(?: <([^>+]+)(?:\+0x([0-9a-f]+))?>)?")


class StackError(Exception):
    """The image cannot be bounded (recursion, unknown indirect call, nesting interrupts)."""


@dataclass
class Insn:
    addr: int
    op: str
    args: str
    comment: str


@dataclass
class Function:
    name: str
    addr: int
    insns: list[Insn] = field(default_factory=list)
    frame: int = 0
    calls: list[tuple[str, int]] = field(default_factory=list)  # (callee, return-address bytes)
    indirect: bool = False
    sei: bool = False


# Parse avr-objdump -d text into functions in address order.
def parse(text: str) -> list[Function]:
    funcs: list[Function] = []
    for raw in text.splitlines():
        m = LABEL.match(raw)
        if m:
            name = m.group(2)
            if name.startswith(".") and funcs:
                continue  # a local label: part of the function before it
            funcs.append(Function(name, int(m.group(1), 16)))
            continue
        m = LINE.match(raw)
        if m and funcs:
            funcs[-1].insns.append(Insn(int(m.group(1), 16), m.group(2), m.group(3).strip(),
                                        m.group(4) or ""))
    return funcs


# Target address of a call or jump from its objdump comment (or its operand).
def target_of(insn: Insn) -> int | None:
    m = TARGET.search(insn.comment) or TARGET.search(insn.args)
    return int(m.group(1), 16) if m else None


# The function containing an address (None outside every function).
def owner(funcs: list[Function], addr: int) -> Function | None:
    best = None
    for f in funcs:
        if f.addr <= addr:
            best = f
        else:
            break
    return best


# Bytes __prologue_saves__ pushes when entered at `entry`.
def prologue_pushes(funcs: list[Function], entry: int) -> int:
    ps = next((f for f in funcs if f.name == "__prologue_saves__"), None)
    if ps is None:
        raise StackError("a jump into __prologue_saves__ but no such routine")
    return sum(1 for i in ps.insns if i.op == "push" and i.addr >= entry)


# The 16-bit value an `ldi` loads, or None.
def ldi_value(insn: Insn, reg: str) -> int | None:
    parts = [p.strip() for p in insn.args.split(",")]
    if insn.op == "ldi" and len(parts) == 2 and parts[0] == reg:
        return int(parts[1], 0) & 0xFF
    return None


# Frame size and edges of one function, from its instructions.
def analyse_function(funcs: list[Function], f: Function, ret_bytes: int) -> None:
    if f.name in ("__prologue_saves__", "__epilogue_restores__"):
        return  # counted where they are entered (prologue_pushes) / not a call
    r26 = r27 = 0
    sub_lo: int | None = None
    sp_delta: int | None = None  # bytes Y was moved down since `in r28, SPL` (None: not from SP)
    for k, i in enumerate(f.insns):
        v26, v27 = ldi_value(i, "r26"), ldi_value(i, "r27")
        r26 = v26 if v26 is not None else r26
        r27 = v27 if v27 is not None else r27
        a = i.args.replace(" ", "")
        if i.op == "push":
            f.frame += 1
        elif i.op == "sei":
            f.sei = True
        elif i.op == "in" and a == "r28,0x3d":
            sp_delta = 0
        elif i.op == "out" and a == "0x3d,r28":
            if sp_delta is not None and 0 < sp_delta < 0x8000:
                f.frame += sp_delta  # a frame allocated (an epilogue's release is negative)
            sp_delta = None
        elif sp_delta is not None and i.op in ("sbiw", "adiw") and a.startswith("r28,"):
            n = int(a.split(",")[1], 0)
            sp_delta += n if i.op == "sbiw" else -n
        elif sp_delta is not None and i.op == "subi" and a.startswith("r28,"):
            sub_lo = int(a.split(",")[1], 0) & 0xFF
        elif sp_delta is not None and sub_lo is not None and (
                (i.op == "sbci" and a.startswith("r29,")) or (i.op == "sbc" and a == "r29,r1")):
            hi = int(a.split(",")[1], 0) & 0xFF if i.op == "sbci" else 0  # r1: the zero register
            value = sub_lo | (hi << 8)
            sp_delta += value if value < 0x8000 else value - 0x10000
            sub_lo = None
        elif sp_delta is not None and a.split(",")[0] in ("r28", "r29") and i.op not in ("in",):
            raise StackError(f"{f.name}: stack pointer arithmetic not understood at "
                             f"0x{i.addr:x} ({i.op} {i.args})")
        elif i.op in ("icall", "eicall"):
            f.indirect = True
        elif i.op in ("ijmp", "eijmp") and f.name not in IJMP_OK:
            raise StackError(f"{f.name}: indirect jump at 0x{i.addr:x}")
        elif i.op in ("call", "rcall", "jmp", "rjmp"):
            add_edge(funcs, f, i, k, ret_bytes, r26 | (r27 << 8))
    last = f.insns[-1] if f.insns else None
    if last and last.op not in ("ret", "reti", "jmp", "rjmp", "ijmp", "eijmp"):
        nxt = next((g for g in funcs if g.addr > f.addr), None)
        if nxt is not None:
            f.calls.append((nxt.name, 0))  # falls through into the next symbol


# Record the call or jump `i` (instruction k of f).
def add_edge(funcs: list[Function], f: Function, i: Insn, k: int, ret_bytes: int,
             frame_reg: int) -> None:
    to = target_of(i)
    if to is None:
        raise StackError(f"{f.name}: unresolved target at 0x{i.addr:x}")
    is_call = i.op in ("call", "rcall")
    if to == 0 and is_call and weak_null_guard(f.insns[max(0, k - 5):k]):
        return  # an undefined weak function (serialEventRun): its address is tested first
    nxt = f.insns[k + 1].addr if k + 1 < len(f.insns) else None
    if is_call and to == nxt:
        f.frame += ret_bytes  # rcall .+0: reserves stack
        return
    g = owner(funcs, to)
    if g is None:
        raise StackError(f"{f.name}: call outside the image at 0x{i.addr:x}")
    if g.name == "__prologue_saves__":
        f.frame += prologue_pushes(funcs, to) + frame_reg
        return
    if g.name in NOT_CALLS or (g is f and not is_call):
        return
    if g is f:
        raise StackError(f"{f.name}: calls itself (recursion)")
    f.calls.append((g.name, ret_bytes if is_call else 0))


# Whether the instructions before a `call 0` skip it whenever they reach it: ldi a, 0; ldi b, 0;
# or a, b; then a branch on the (always zero) result, and possibly a jump away.
def weak_null_guard(before: list[Insn]) -> bool:
    ops = [(i.op, [a.strip() for a in i.args.split(",")]) for i in before]
    if ops and ops[-1][0] == "rjmp":
        ops = ops[:-1]
    ops = ops[-4:]
    if [op for op, _ in ops][:3] != ["ldi", "ldi", "or"] or ops[3][0] not in ("brne", "breq"):
        return False
    (_, a), (_, b), (_, o) = ops[0], ops[1], ops[2]
    return int(a[1], 0) == 0 and int(b[1], 0) == 0 and sorted(o) == sorted([a[0], b[0]])


@dataclass
class Path:
    depth: int
    chain: list[str]
    sei: bool


# Deepest path from function `name` (its frame and the deepest callee), failing on recursion.
def deepest(by_name: dict[str, Function], name: str, on_path: tuple[str, ...],
            memo: dict[str, Path]) -> Path:
    if name in on_path:
        raise StackError("recursion: " + " -> ".join(on_path + (name,)))
    if name in memo:
        return memo[name]
    f = by_name[name]
    calls = list(f.calls)
    if f.indirect:
        pattern = INDIRECT_TARGETS.get(f.name)
        if pattern is None:
            raise StackError(f"{f.name}: indirect call with no stated target set")
        targets = [g for g in by_name if pattern.search(g)]
        if not targets:
            raise StackError(f"{f.name}: no function matches its indirect target set")
        calls += [(t, by_name["__ret_bytes__"].frame) for t in targets]
    best = Path(0, [], False)
    sei = f.sei
    for callee, ret in calls:
        p = deepest(by_name, callee, on_path + (name,), memo)
        sei = sei or p.sei
        if ret + p.depth > best.depth or not best.chain:
            best = Path(ret + p.depth, p.chain, p.sei)
    result = Path(f.frame + best.depth, [f"{name} ({f.frame})"] + best.chain, sei)
    memo[name] = result
    return result


# Handlers in the vector table (entries other than the reset vector and __bad_interrupt).
def vectors(funcs: list[Function]) -> list[str]:
    table = next((f for f in funcs if f.name == "__vectors"), None)
    names = []
    for i in table.insns if table else []:
        if i.op in ("jmp", "rjmp") and i.addr != 0:
            g = owner(funcs, target_of(i) or 0)
            if g and g.name != "__bad_interrupt" and g.name not in names:
                names.append(g.name)
    return names


@dataclass
class Report:
    main: Path
    isr: Path
    isr_name: str
    ret_bytes: int
    handlers: dict[str, int] = field(default_factory=dict)  # every handler's depth

    # Worst stack in bytes: main called with a return address, the handler entered with one.
    @property
    def worst(self) -> int:
        return self.ret_bytes + self.main.depth + self.ret_bytes + self.isr.depth


# Analyse a disassembly for an MCU; raises StackError when the depth cannot be bounded.
def analyse(text: str, mcu: str) -> Report:
    ret_bytes = MCUS[mcu][1]
    funcs = parse(text)
    for f in funcs:
        analyse_function(funcs, f, ret_bytes)
    by_name = {f.name: f for f in funcs}
    by_name["__ret_bytes__"] = Function("__ret_bytes__", -1, frame=ret_bytes)
    if "main" not in by_name:
        raise StackError("no main")
    memo: dict[str, Path] = {}
    main = deepest(by_name, "main", (), memo)
    worst_isr, worst_name = Path(0, [], False), "-"
    handlers = {}
    for name in vectors(funcs):
        p = deepest(by_name, name, (), memo)
        handlers[name] = ret_bytes + p.depth
        if p.sei:
            raise StackError(f"{name} re-enables interrupts (sei): handlers may nest")
        if p.depth > worst_isr.depth:
            worst_isr, worst_name = p, name
    return Report(main, worst_isr, worst_name, ret_bytes, handlers)


# Disassembly of an ELF.
def disassemble(elf: str) -> str:
    return subprocess.run(["avr-objdump", "-d", elf], check=True, capture_output=True,
                          text=True).stdout


# Static RAM (.data + .bss + .noinit) of an ELF.
def static_ram(elf: str) -> int:
    out = subprocess.run(["avr-size", "-A", elf], check=True, capture_output=True, text=True).stdout
    sizes = {p[0]: int(p[1]) for p in (ln.split() for ln in out.splitlines())
             if len(p) >= 2 and p[1].isdigit()}
    return sizes.get(".data", 0) + sizes.get(".bss", 0) + sizes.get(".noinit", 0)


# Check an ELF: (report, total bytes, RAM bytes, problems).
def check(elf: str, mcu: str, ram_static: int | None = None,
          margin: int = MARGIN) -> tuple[Report | None, int, int, list[str]]:
    ram = MCUS[mcu][0]
    ram_static = static_ram(elf) if ram_static is None else ram_static
    try:
        rep = analyse(disassemble(elf), mcu)
    except StackError as e:
        return None, 0, ram, [f"stack depth not bounded: {e}"]
    total = ram_static + rep.worst + margin
    problems = []
    if total > ram:
        problems.append(f"static RAM {ram_static} B + worst stack {rep.worst} B + margin "
                        f"{margin} B = {total} B exceeds the {ram} B of RAM")
    return rep, total, ram, problems


# Command-line entry.
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf")
    ap.add_argument("--mcu", required=True, choices=sorted(MCUS))
    ap.add_argument("--static-ram", type=int, help="override the ELF's .data + .bss + .noinit")
    ap.add_argument("--margin", type=int, default=MARGIN)
    ap.add_argument("-v", "--verbose", action="store_true", help="print the deepest paths")
    args = ap.parse_args()
    rep, total, ram, problems = check(args.elf, args.mcu, args.static_ram, args.margin)
    if rep is not None:
        print(f"stack {rep.worst} B (main {rep.ret_bytes + rep.main.depth} B + {rep.isr_name} "
              f"{rep.ret_bytes + rep.isr.depth} B), static RAM + stack + {args.margin} B margin "
              f"= {total} / {ram} B")
        if args.verbose:
            print("main path: " + " -> ".join(rep.main.chain))
            print(f"{rep.isr_name} path: " + " -> ".join(rep.isr.chain))
            print("handlers: " + ", ".join(f"{n} {d} B" for n, d in rep.handlers.items()))
    for p in problems:
        print(f"checkstack: FAIL: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
