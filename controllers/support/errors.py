"""The exception every rejected user input raises (CLI: one line on stderr, exit status 2)."""


class InputError(ValueError):
    """Bad input from a user or a file; the message is one line naming the problem."""
