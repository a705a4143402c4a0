"""User-facing errors: the CLI prints these as one line, without a traceback."""


class OlafError(Exception):
    """A problem with the user's input (arguments, files, configs) that the user can fix."""


class DatasetError(OlafError):
    """A dataset file is missing, malformed or fails validation."""
