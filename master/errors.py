"""The exceptions the master raises: ``MasterError`` for user errors, ``Interrupted`` for
an interrupted run that kept its rows so far."""


class MasterError(Exception):
    """A user-facing error: ``str(e)`` is one line naming the file, element or
    variable at fault and what is wrong with it."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class Interrupted(KeyboardInterrupt):
    """A KeyboardInterrupt (Ctrl-C, or a stop signal its handler turned into one) that
    stopped a run which kept something: ``str(e)`` says what, in one line."""
