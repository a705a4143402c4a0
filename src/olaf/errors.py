"""User-facing errors: the CLI prints these as one line, without a traceback."""


class OlafError(Exception):
    """A problem with the user's input (arguments, files, configs) that the user can fix."""


class DatasetError(OlafError):
    """A dataset file is missing, malformed or fails validation."""


class ConfigError(OlafError, ValueError):
    """A setting of a config (a dataclass checked in ``__post_init__``, a JSON config, a CLI option) is
    out of range or unknown. An :class:`OlafError`, so the CLI prints it as one line; also a
    ``ValueError``, for callers that check settings as values."""
