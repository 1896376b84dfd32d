"""The one error type of :mod:`ebf_identifier.io.bag`."""

from ebf_identifier.core.errors import UserError


class BagError(UserError):
    """A bag (file or directory) cannot be written or read; the message names it and why.

    Messages are one line, ``<path>: <problem>``, so that the command line prints them as they
    are (:mod:`ebf_identifier.cli`).
    """
