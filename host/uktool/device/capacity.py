"""Whether a table fits a device: the one capacity rule, used before and during an upload.

The device reports the free EEPROM beside its stored table (INFO.table_capacity_bytes): a new
table must coexist with the stored one until commit, and the store always keeps
SPARE_TABLE_BYTES free beside its largest table. Swapping the stored table for a stand-still
table (smaller than that spare room) first frees all but the spare room (`upload --replace`).
"""

from __future__ import annotations

from dataclasses import dataclass

from uktool.trajectory.standstill import SPARE_TABLE_BYTES


@dataclass(frozen=True)
class Capacity:
    """A device's room for a table: free bytes beside the stored table, and that table's size."""

    free_bytes: int  # INFO.table_capacity_bytes
    stored_bytes: int  # STATUS.table_len (0: no table)

    @property
    def most_bytes(self) -> int:
        """The largest table the device takes: beside the stored one, or in its place."""
        return self.free_bytes + max(self.stored_bytes - SPARE_TABLE_BYTES, 0)

    # True when a table of `size` bytes fits beside the stored table as it is.
    def fits_beside(self, size: int) -> bool:
        return size <= self.free_bytes

    # True when a table of `size` bytes fits once the stored table is a stand-still one.
    def fits_replacing(self, size: int) -> bool:
        return size <= self.most_bytes
