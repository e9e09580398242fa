"""The error the command line turns into one line on stderr and exit code 2."""


class UsageError(Exception):
    """Bad input: reported as one line on stderr, exit code 2, nothing written."""
