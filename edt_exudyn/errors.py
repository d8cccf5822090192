"""The one error type for bad input: it names the file, the key and the reason."""


class CaseError(ValueError):
    """Bad case or model input. ``str(err)`` is the message the CLI prints before exiting with 2."""

    def __init__(self, path, key, reason):
        self.path = str(path)
        self.key = key
        self.reason = reason
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(f"{where}: {reason}")
