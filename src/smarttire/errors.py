"""Exceptions that the command line turns into one clear line and exit status 1."""

from __future__ import annotations


class SmarttireError(Exception):
    """Base of every error smarttire raises on purpose."""


class DataError(SmarttireError, ValueError):
    """The data (a recording, a campaign, a model file) is not what it must be.

    Parameters
    ----------
    message : str
        What is wrong, in one line.
    source : str, optional
        The file or object the data came from; it is put in front of the
        message so the user knows where to look.
    """

    def __init__(self, message: str, source: str | None = None) -> None:
        self.message = message
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)

    def with_source(self, source: str) -> DataError:
        """Return the same error naming ``source``, unless it names one already."""
        if self.source:
            return self
        return type(self)(self.message, source)


class MissingInputError(DataError):
    """An estimate needs an input (a channel or a constant) that the data lacks."""


class ModelFileError(DataError):
    """A model file is not JSON, is of another format or version, or lacks a field."""
