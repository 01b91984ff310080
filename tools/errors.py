"""Errors the command line turns into one line and an exit code."""


class InputError(Exception):
    """Bad user input (file, key, value): printed as one line, exit code 2."""
