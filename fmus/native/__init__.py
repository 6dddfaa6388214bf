"""Native (C) builds of the rotor, backup-bearing and AMB FMUs, for hosts without Python.

The Python physics stays the reference: ``fmus/*/model.py`` are the source of truth, and
``c/`` is a port held to them by tests/test_native_*.py.  One port table serves both
faces: ``ports.py`` generates the native modelDescription.xml and the C value-reference
header from the Python faces' declarations; ``rotor_tables.py`` generates the rotor's
modal reduction (made by the Python ``RotorModel``) as C tables; ``build.py`` compiles
and packs the FMUs (docs/other_tools.md, docs/rotor.md "Native rotor"), FMI 2.0 or FMI
3.0 (``fmi3_description.py``: the FMI 3.0 model description from the same port table;
``c/fmi2_face.c`` and ``c/fmi3_face.c`` with ``c/fmi3_state.c``: one face per version,
sharing ``c/face_common.c``).
"""
