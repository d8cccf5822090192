"""The error types a user sees: bad input (exit 2) and a run stopped by a signal."""


def _one_line(text) -> str:
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class CaseError(ValueError):
    """Bad case or model input. ``str(err)`` is the message the CLI prints before exiting with 2."""

    def __init__(self, path, key, reason):
        self.path = str(path)
        self.key = key
        self.reason = reason
        # one line whatever the input held: a key, path or reason with a line break or another
        # control character (a --set text, a file name) is shown escaped
        where = f"{_one_line(self.path)}: {_one_line(key)}" if key else _one_line(self.path)
        super().__init__(f"{where}: {_one_line(str(reason))}")


class Interrupted(Exception):
    """A SIGINT or SIGTERM stopped the work after what was computed was saved (the CLI exits
    with 128 + the signal's number). ``signal_name``: "SIGINT" or "SIGTERM"."""

    def __init__(self, signal_name, message):
        self.signal_name = signal_name or "SIGINT"
        super().__init__(message)


class WriteError(Exception):
    """An output file could not be written (a full disk, a file-size limit, a directory that went
    away). ``str(err)`` is the one line the CLI prints before exiting with 1; the files hold what
    was written whole before the failure."""

    def __init__(self, path, error: OSError, kept="the rows up to the last whole row are kept"):
        self.path = str(path)
        reason = error.strerror or str(error)
        super().__init__(f"cannot write {self.path} ({reason}): {kept}")
