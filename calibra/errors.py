"""One root exception and the narrow kinds the CLI turns into a one-line message and exit code 3."""


class CalibraError(Exception):
    """Anything Calibra reports to the user instead of a traceback."""


class BadInput(CalibraError):
    """The source cannot be used: missing, unknown format, unreadable, or without actions."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class QueryError(CalibraError):
    """A user's SQL failed; the message is DuckDB's own."""


class UnknownDataset(CalibraError):
    """A name that matches no landed dataset in the workspace."""
