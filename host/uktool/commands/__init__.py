"""One module per CLI command; each defines `command`, a click command that parses and delegates.

Modules here must import only click and the standard library at top level: heavy libraries
(numpy, scipy, matplotlib) are imported inside the command body so that start-up stays fast.

May import: any uktool package (commands are the top of the graph; only they and uktool.cli
import click).
"""
