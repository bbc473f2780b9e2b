"""The exceptions the master raises: ``MasterError`` for user errors, ``Interrupted`` for
an interrupted run that kept its rows so far."""


class MasterError(Exception):
    """A user-facing error: ``str(e)`` is one line naming the file, element or
    variable at fault and what is wrong with it."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


def uninterrupted(action, tries: int = 3) -> None:
    """``action()`` (a clean-up: freeing the FMUs, removing a temporary folder) to its end
    though a KeyboardInterrupt comes: run again, up to ``tries`` times, until it ends
    without one (``action`` must be repeatable, what it did staying done), and the
    interrupt raised then."""
    caught = None
    for _ in range(tries):
        try:
            action()
            break
        except KeyboardInterrupt as e:
            caught = caught or e
    if caught is not None:
        raise caught


class Interrupted(KeyboardInterrupt):
    """A KeyboardInterrupt (Ctrl-C, or a stop signal its handler turned into one) that
    stopped a run which kept something: ``str(e)`` says what, in one line."""
