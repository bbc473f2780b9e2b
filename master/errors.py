"""The one exception the master raises for user errors."""


class MasterError(Exception):
    """A user-facing error: ``str(e)`` is one line naming the file, element or
    variable at fault and what is wrong with it."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))
