"""The one exception type for errors a user can cause (bad files, bad fields, bad folders)."""


class SeaterBenchError(Exception):
    """A user-facing error; its message names the file, the field and what was expected."""
