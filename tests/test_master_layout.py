"""The compiled master loop's structures, enumerations and constants come from one table
(orchestrator/native_master/layout.py, orchestrator/masters/step_control.py): the C
source restates none of them, the ctypes structures are laid out as gcc lays out the
generated header, and the build's cache key follows the header."""
from __future__ import annotations

import ctypes
import dataclasses
import re
import shutil
import subprocess

import pytest

from orchestrator.masters import step_control
from orchestrator.masters.base import EVENT_EPSILON
from orchestrator.masters.step_control import STEP_CONSTANTS, StepControl, growth_factor
from orchestrator.native_master import build, layout


def c_code_without_comments() -> str:
    text = build.SOURCE.read_text()
    return re.sub(r"//[^\n]*", "", re.sub(r"/\*.*?\*/", "", text, flags=re.S))


def test_master_loop_c_declares_no_structure_enumeration_or_step_constant_of_its_own():
    code = c_code_without_comments()
    assert "typedef struct" not in code and not re.search(r"\benum\s*\{", code)
    assert not re.search(r"#define\s+(STEP_\w+|EVENT_EPSILON|SAFETY|MAX_GROWTH|MIN_SHRINK|DEFECT_ORDER)\b", code)
    literals = {float(x) for x in re.findall(r"(?<![\w.])(\d+\.\d*(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)", code)}
    constants = {value for _, value, _ in STEP_CONSTANTS.c_macros()} | {EVENT_EPSILON}
    assert literals & constants == set()   # e.g. no 0.999 or 0.9 written out in C
    for name, _, _ in STEP_CONSTANTS.c_macros():
        assert re.search(rf"\b{name}\b", code), f"{name} is in the table but master_loop.c does not use it"


def test_the_header_writes_every_constant_back_to_the_same_double():
    text = layout.header()
    for name, value, _ in STEP_CONSTANTS.c_macros():
        written = re.search(rf"#define {name} \(?([^\s)]+)", text).group(1)
        assert float(written) == value
    assert float(re.search(r"#define EVENT_EPSILON (\S+)", text).group(1)) == EVENT_EPSILON


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_ctypes_structures_have_the_c_layout_field_by_field(tmp_path):
    """gcc's offsetof and sizeof of every field of the generated header against the
    ctypes structures made from the same table."""
    (tmp_path / layout.HEADER_NAME).write_text(layout.header())
    lines = ["#include <stddef.h>", "#include <stdio.h>", f'#include "{layout.HEADER_NAME}"', "int main(void) {"]
    for struct in layout.STRUCTS:
        lines.append(f'    printf("{struct.name} %zu\\n", sizeof({struct.name}));')
        lines += [f'    printf("{struct.name}.{f.name} %zu\\n", offsetof({struct.name}, {f.name}));'
                  for f in struct.fields]
    (tmp_path / "offsets.c").write_text("\n".join(lines + ["    return 0;", "}", ""]))
    program = tmp_path / "offsets"
    subprocess.run(["gcc", "-std=c99", f"-I{tmp_path}", f"-I{build.fmi2_headers()}", str(tmp_path / "offsets.c"),
                    "-o", str(program)], check=True, capture_output=True)
    measured = dict(line.split() for line in subprocess.run([str(program)], capture_output=True, text=True,
                                                             check=True).stdout.splitlines())
    structures = layout.ctypes_structures()
    expected = {}
    for struct in layout.STRUCTS:
        made = structures[struct.name]
        expected[struct.name] = str(ctypes.sizeof(made))
        expected.update({f"{struct.name}.{f.name}": str(getattr(made, f.name).offset) for f in struct.fields})
    assert measured == expected


def test_a_changed_step_constant_is_a_new_header_and_a_new_build(monkeypatch):
    before_header, before_key = layout.header(), build.source_hash()
    changed = dataclasses.replace(STEP_CONSTANTS, onset_aim=0.99)
    monkeypatch.setattr(layout, "STEP_CONSTANTS", changed)
    assert "#define STEP_ONSET_AIM 0.99 " in layout.header() and layout.header() != before_header
    assert build.source_hash() != before_key


def test_the_growth_factor_follows_the_defect_law_between_its_bounds():
    c = STEP_CONSTANTS
    assert growth_factor(0.0) == c.max_growth
    assert growth_factor(1.0) == pytest.approx(c.safety)            # at the tolerance: the safety margin
    assert growth_factor(8.0) == pytest.approx(c.safety / 2.0)      # defect ~ h^3: 8x the defect, half the step
    assert growth_factor(1e6) == c.min_shrink and growth_factor(1e-9) == c.max_growth


def test_step_control_options_replace_the_given_ones_and_unknown_ones_are_named():
    base = StepControl(tolerance=1e-8, max_step=1e-4)
    assert StepControl.of(base, min_step=1e-9) == StepControl(tolerance=1e-8, max_step=1e-4, min_step=1e-9)
    assert StepControl.of() == StepControl() and StepControl().tolerance == step_control.DEFAULT_TOLERANCE
    with pytest.raises(TypeError, match="no option 'tolerence'"):
        StepControl.of(tolerence=1e-8)
