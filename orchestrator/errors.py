"""The orchestrator's error contract.

``InputError`` (and its subclasses: ``FmuArchiveError``, ``SystemError_``, ``SspError``,
``masters.UnknownMaster``) means *the input is wrong*: a file, port, parameter or option that is
missing, malformed or out of range.  Its message names the file and what is wrong, on one
line, so a command line can print it as it is (and exit with status 2).  Anything else
raised by the orchestrator is a failure of the tool or of an FMU (``fmi.FmuError``).
"""


class InputError(ValueError):
    """Bad input: a file, key, port or option that is missing, malformed or out of range.
    The message names the file and what is wrong, on one line."""
