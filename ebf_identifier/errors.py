"""Errors a user can cause, reported as one line, never as a traceback."""


class UserError(Exception):
    """Something the user gave is wrong (a file, a path, an option); the message says what."""
