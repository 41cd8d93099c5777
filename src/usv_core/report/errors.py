"""Errors of the report tool."""
from usv_core.errors import UsvError


class ReportError(UsvError, ValueError):
    """A run directory, bag or CSV cannot be reported; the message names the file and the problem."""
