"""The exception family of objsearch.

Every error a user can cause derives from :class:`ObjsearchError`; the command line turns it into
one line on stderr and exit code 1. Subclasses also inherit the matching builtin so that library
callers can catch ``ValueError`` or ``OSError`` as usual (the pattern of ``rasterio/errors.py``).
"""


class ObjsearchError(Exception):
    """Base class of every error objsearch raises on bad input."""


class InputError(ObjsearchError, ValueError):
    """A value in a file or argument is malformed; the message names the file and the field."""


class MissingFileError(ObjsearchError, FileNotFoundError):
    """A file that an input names does not exist."""


class OutputExistsError(ObjsearchError, FileExistsError):
    """An output file exists and overwriting was not asked for."""


def field_error(path, field, message):
    """Build an :class:`InputError` whose text is ``PATH: FIELD: MESSAGE``."""
    where = f"{path}: {field}" if field else f"{path}"
    return InputError(f"{where}: {message}")
