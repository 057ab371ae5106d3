"""`python -m calibra` is the calibra command."""

from calibra.cli.main import run

run()
