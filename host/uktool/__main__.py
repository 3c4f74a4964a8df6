"""`python -m uktool` runs the command-line tool."""

from uktool.cli import main

main()
