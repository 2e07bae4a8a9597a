"""The one exception type for bad input: the CLI prints it as a single line and exits 2."""

__all__ = ["InputError"]


class InputError(ValueError):
    """Input that names what is wrong and what is allowed (a file, a key, a range)."""
