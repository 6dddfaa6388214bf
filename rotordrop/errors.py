"""Error types shared by the readers and the command line.

``InputError`` (and its subclasses) means *the user's input is wrong*: the command line
prints its one-line message and exits with status 2.  Anything else is a failure of the
tool (status 1).  It is the orchestrator's own ``InputError``, re-exported, so that the
orchestrator's bad-input errors (FMU archives, SSP files, systems, masters) take the same
exit.
"""
from orchestrator.errors import InputError

__all__ = ["InputError"]
