"""Emulated robots: the plant model shared by both emulators and the simavr virtual robot."""
