"""The errors the command line turns into one line on stderr: bad input (exit 2), a run that
failed (exit 1), Ctrl-C (130)."""


class UsageError(Exception):
    """Bad input: reported as one line on stderr, exit code 2, nothing written."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C with what it left behind (e.g. "logs/x is incomplete"): `interrupted: <text>`, exit 130."""


class RunFailure(Exception):
    """A run that could not finish (an identification or a plan of a new aircraft that fails):
    one line on stderr naming the aircraft, the stage and the point, exit code 1."""
