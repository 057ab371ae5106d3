"""`python -m calibra` is the calibra command."""

from calibra.cli.entry import run

if __name__ == "__main__":  # not when a worker process imports the main module (calibra serve's SQL)
    run()
