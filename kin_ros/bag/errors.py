"""The one error type of MCAP input and output, and the warning of a recording read in part."""


class BagError(Exception):
    """A recording cannot be read or written; the message names the file and the fix."""

    def __init__(self, message: str, path: object | None = None):
        text = f'{path}: {message}' if path is not None else message
        super().__init__(text)
        self.path = path


class BagWarning(UserWarning):
    """A recording was read only in part (truncated, damaged, a channel not decodable)."""
