"""The recording package's typed error."""
from usv_core.errors import UsvError


class RecordingError(UsvError):
    """A bag cannot be written, recovered or read; the message names the file, topic or type."""
