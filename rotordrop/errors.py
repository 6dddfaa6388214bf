"""Error types shared by the readers and the command line.

``InputError`` (and its subclasses) means *the user's input is wrong*: the command line
prints its one-line message and exits with status 2.  Anything else is a failure of the
tool (status 1).
"""


class InputError(ValueError):
    """Bad input: a file, key, column or option that is missing, malformed or out of range.
    The message names the file and what is wrong, on one line."""
