"""Native (C) builds of the backup-bearing and AMB FMUs, for hosts without Python.

The Python FMUs stay the default and the reference: ``fmus/backup_bearing/model.py`` and
``fmus/amb/model.py`` are the source of truth, and ``c/`` is a port held to them by
tests/test_native_*.py.  One port table serves both faces: ``ports.py`` generates the
native modelDescription.xml and the C value-reference header from the Python faces'
declarations; ``build.py`` compiles and packs the FMUs (docs/other_tools.md).
"""
