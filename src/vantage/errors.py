"""The one exception type the CLI turns into a one-line message and exit code 2."""


class VantageError(Exception):
    """Bad input or an impossible request, described in one line with its fix.

    Everything user-facing raises this (or a subclass) instead of letting a
    library traceback escape; ``vantage.cli.main`` prints ``vantage: error: <msg>``.
    """
