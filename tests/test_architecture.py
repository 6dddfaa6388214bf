"""The import rules of docs/architecture.md, read from the source with ``ast``:

- the orchestrator is generic: it imports nothing of ``rotordrop`` or ``fmus``;
- no module imports another that (directly or not) imports it back;
- nothing imports the command-line room (``rotordrop.commands``) but ``rotordrop.cli``;
- an import inside a function of the orchestrator or rotordrop says why on its line (a
  ``#`` comment);
- no module is longer than 500 lines;
- no module is longer than 400 lines and no function takes more than 8 parameters (self
  and cls not counted), but those on the allow-lists below, which are being reduced.
"""
import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("orchestrator", "rotordrop", "fmus")
MAX_LINES = 500
AIMED_LINES = 400
MAX_PARAMETERS = 8
# being reduced in 0.5.0: the lead empties these lists as the reductions land
PARAMETERS_ALLOWED_OVER: set = set()   # emptied in 0.5.0: no function takes more than 8 parameters
LINES_ALLOWED_OVER: set = set()       # emptied in 0.5.0: no module is longer than 400 lines


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files():
    for package in PACKAGES:
        yield from sorted((REPO / package).rglob("*.py"))


MODULES = {module_name(p): p for p in source_files()}


def _absolute(node: ast.ImportFrom, importer: str, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = importer.split(".")
    base = base if is_package else base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str) -> list[tuple[str, ast.stmt, bool]]:
    """(imported module, statement, at top level) for every import of module ``name``;
    ``from package import submodule`` counts as an import of the submodule."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node, id(node) in top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _absolute(node, name, path.name == "__init__.py")
            for alias in node.names:
                submodule = f"{target}.{alias.name}"
                found.append((submodule if submodule in MODULES else target, node, id(node) in top))
    return found


def graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    edges = {}
    for name in MODULES:
        edges[name] = {target for target, _, _ in imports_of(name) if target in MODULES and target != name}
    return edges


def test_the_orchestrator_imports_nothing_of_rotordrop_or_fmus():
    offending = [(name, target) for name in MODULES if name.split(".")[0] == "orchestrator"
                 for target, _, _ in imports_of(name) if target.split(".")[0] in ("rotordrop", "fmus")]
    assert offending == []


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph as a list of modules (first == last), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(edges):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def test_the_cycle_finder_finds_a_circle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_circles():
    assert find_cycle(graph()) is None


def test_nothing_imports_the_command_line_but_the_cli():
    offending = [(name, target) for name, targets in graph().items() for target in targets
                 if target.startswith("rotordrop.commands") and not
                 (name == "rotordrop.cli" or name.startswith("rotordrop.commands"))]
    assert offending == []


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.split(".")[0] in ("orchestrator", "rotordrop")))
def test_imports_inside_functions_say_why(name):
    lines = MODULES[name].read_text().splitlines()
    silent = [f"{MODULES[name].name}:{node.lineno}: {lines[node.lineno - 1].strip()}"
              for _, node, at_top in imports_of(name) if not at_top
              and "#" not in "".join(lines[node.lineno - 1:node.end_lineno])]
    assert silent == []


def test_no_module_is_longer_than_500_lines():
    long = {name: n for name, path in MODULES.items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_every_doc_the_code_cites_exists():
    cited = {match for path in MODULES.values() for match in re.findall(r"docs/[\w-]+\.md", path.read_text())}
    assert cited and {doc for doc in cited if not (REPO / doc).is_file()} == set()


def test_architecture_md_names_every_module():
    """docs/architecture.md, "Every module": a module added without its line there fails."""
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    missing = sorted(str(path.relative_to(REPO)) for path in MODULES.values()
                     if path.name != "__init__.py" and f"`{path.relative_to(REPO)}`" not in text)
    assert missing == []


def parameter_count(function: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) -> int:
    """What a caller may pass: ``*args`` and ``**kwargs`` count one each, a method's first
    ``self`` or ``cls`` none."""
    a = function.args
    names = [x.arg for x in (*a.posonlyargs, *a.args)]
    if names and names[0] in ("self", "cls"):
        names = names[1:]
    return len(names) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)


def parameter_counts() -> dict[str, int]:
    """{module.qualified.name: parameter_count} of every function (and method, nested
    function, lambda) of the three packages."""
    counts = {}

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                name = f"{prefix}.{getattr(child, 'name', f'<lambda:{child.lineno}>')}"
                counts[name] = parameter_count(child)
                visit(child, name)
            else:
                visit(child, f"{prefix}.{child.name}" if isinstance(child, ast.ClassDef) else prefix)

    for module, path in MODULES.items():
        visit(ast.parse(path.read_text(), str(path)), module)
    return counts


def test_the_parameter_count_is_what_a_caller_passes():
    tree = ast.parse("class C:\n    def m(self, a, *b, c, **d): pass\n"
                     "def f(x, /, y=1, *, z): pass\ng = lambda cls, u: u")
    functions = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.Lambda))]
    assert sorted(parameter_count(f) for f in functions) == [1, 3, 4]
    assert parameter_counts()["orchestrator.masters.adaptive.AdaptiveMaster.__init__"] == 8   # system ... **control_options


def test_no_function_takes_more_than_8_parameters():
    over = {name: n for name, n in parameter_counts().items() if n > MAX_PARAMETERS}
    assert {name: n for name, n in over.items() if name not in PARAMETERS_ALLOWED_OVER} == {}


def test_no_module_is_longer_than_400_lines():
    long = {name: n for name, path in MODULES.items() if (n := len(path.read_text().splitlines())) > AIMED_LINES}
    assert {name: n for name, n in long.items() if name not in LINES_ALLOWED_OVER} == {}


def test_the_allow_lists_name_only_what_is_still_over():
    """An entry whose function or module is back within the limit (or gone) is removed."""
    counts = parameter_counts()
    assert {name for name in PARAMETERS_ALLOWED_OVER if counts.get(name, 0) <= MAX_PARAMETERS} == set()
    assert {name for name in LINES_ALLOWED_OVER
            if name not in MODULES or len(MODULES[name].read_text().splitlines()) <= AIMED_LINES} == set()
