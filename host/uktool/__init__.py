"""uktool: Udwadia-Kalaba path planning to closed-loop wheel control on an Arduino robot."""

__version__ = "0.1.0"
