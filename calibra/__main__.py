"""`python -m calibra` is the calibra command."""

from calibra.cli.entry import run

run()
