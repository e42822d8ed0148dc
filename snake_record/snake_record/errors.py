"""The exception types of snake_record: one root, so callers can catch everything we raise."""


class BagError(Exception):
    """Root of every error snake_record raises on purpose."""


class DefinitionNotFoundError(BagError):
    """No .msg or .idl file for a type in any package share directory."""


class BagWriteError(BagError):
    """The bag could not be written (disk full, path not writable, ...); earlier files are kept."""


class BagReadError(BagError):
    """The bag does not exist or cannot be parsed."""


class BagConfigError(BagError):
    """An option (topic list, regex, compression, split size...) is invalid."""
