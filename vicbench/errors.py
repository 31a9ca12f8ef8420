"""The one exception root of vicbench and its few specialisations.

Every error vicbench raises on purpose derives from :class:`VicbenchError`, so
a caller can catch the whole family with one ``except``. Messages name the
offending field, the value received and the allowed range or alternatives.
"""

from __future__ import annotations


class VicbenchError(Exception):
    """Root of every error raised on purpose by vicbench."""


class ConfigError(VicbenchError, ValueError):
    """A parameter, config file field or argument is out of its allowed range."""


class DataFormatError(VicbenchError, ValueError):
    """A file on disk (demonstrations, model, results) is malformed."""


class NotImplementedModeError(VicbenchError, NotImplementedError):
    """A mode that vicbench names but does not implement was requested."""
