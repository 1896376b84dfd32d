"""Errors a user can cause, reported as one line, never as a traceback.

ROS-free and numpy-free: the core raises :class:`ConfigError`, the commands and nodes catch
:class:`UserError` (which it is) and print its one line.
"""

__all__ = ['ConfigError', 'UserError']


class UserError(Exception):
    """Something the user gave is wrong (a file, a path, an option); the message says what."""


class ConfigError(UserError, ValueError):
    """A configuration value is invalid: one line naming it, what was expected and what was given.

    The name is carried, not written into the text by hand: ``str(error)`` is
    ``'<source>: <parameter or field>: <detail>'`` (parts that are ``None`` left out), e.g.
    ``'bad.yaml: identifier.P: expected positive definite ...'``.

    :param detail: what is wrong, ``'expected ..., got ...'``.
    :param field: the argument of the core object that refused the value (``'Gamma'``,
        ``'eps1'``, ``'schedules.gamma_11.lower'``), as a Python caller names it.
    :param parameter: the scenario parameter(s) the value came from (``'identifier.Gamma'``),
        set by the builder that maps fields to parameters; it names the value in ``str()``
        in place of ``field``. A rule that ties two parameters names both, comma-separated.
    :param source: where the parameters came from (a file, a bag's stored scenario).
    """

    def __init__(self, detail: str, *, field: str | None = None,
                 parameter: str | None = None, source: str | None = None):
        self.detail = detail
        self.field = field
        self.parameter = parameter
        self.source = source
        super().__init__(': '.join(str(part) for part in (source, parameter or field, detail)
                                   if part))

    def __reduce__(self):
        # keyword-only arguments: pickle (multiprocessing) must pass them as keywords
        return _rebuild, (self.detail, self.field, self.parameter, self.source)

    def named(self, parameter: str) -> 'ConfigError':
        """The same error, naming the scenario parameter ``parameter``."""
        return ConfigError(self.detail, field=self.field, parameter=parameter,
                           source=self.source)

    def at(self, source: str) -> 'ConfigError':
        """The same error, saying it came from ``source`` (a file, a bag)."""
        return ConfigError(self.detail, field=self.field, parameter=self.parameter,
                           source=source)


def _rebuild(detail, field, parameter, source) -> ConfigError:
    return ConfigError(detail, field=field, parameter=parameter, source=source)
