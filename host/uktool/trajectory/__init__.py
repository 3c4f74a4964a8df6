"""Trajectory tables: the `.ukt` format, the greedy compiler and the bit-exact reference executor.

See protocol/trajectory.md for the format and the executor's integer semantics.

May import: uktool.errors, uktool.progress, uktool.planning (the motion profile that is
compiled).
"""

from uktool.trajectory.compiler import CompileOptions, CompileResult, compile_profile
from uktool.trajectory.executor import TableExecutor, WheelExecutor, replay
from uktool.trajectory.format import (
    Segment,
    Table,
    TableError,
    TableHeader,
    decode_table,
    encode_table,
)

__all__ = [
    "CompileOptions",
    "CompileResult",
    "Segment",
    "Table",
    "TableError",
    "TableExecutor",
    "TableHeader",
    "WheelExecutor",
    "compile_profile",
    "decode_table",
    "encode_table",
    "replay",
]
