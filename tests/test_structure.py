"""The house: no import circles, no command imported by another module, no module over 500 lines, no
function over 80 lines. Read from the source with ``ast`` (imports inside functions count too)."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rwam_drake"


def modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = f.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def imports(name: str, path: Path, known) -> set[str]:
    """The package modules ``name`` imports (``from a import b`` counts a.b when that is a module)."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                out.add(full if full in known else base)
    return {m for m in out if m in known and m != name}


def is_command(path: Path) -> bool:
    return 'if __name__ == "__main__":' in path.read_text()


def test_no_module_imports_a_command():
    mods = modules()
    commands = {m for m, p in mods.items() if is_command(p)}
    assert {"rwam_drake.simulate", "rwam_drake.collect", "rwam_drake.train", "rwam_drake.evaluate"} <= commands
    bad = [(m, c) for m, p in mods.items() for c in imports(m, p, mods) if c in commands]
    assert bad == []


def test_the_package_has_no_import_circle():
    mods = modules()
    graph = {m: imports(m, p, mods) - {m.rpartition(".")[0]} for m, p in mods.items()}  # a package's face aside
    state, circles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                circles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n, stack + [n])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert circles == []


def test_modules_and_functions_stay_small():
    long_modules, long_functions = [], []
    for m, p in modules().items():
        src = p.read_text()
        if len(src.splitlines()) > 500:
            long_modules.append(m)
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 80:
                long_functions.append(f"{m}.{node.name}")
    assert long_modules == [] and long_functions == []


def test_user_commands_are_top_level_and_the_rest_have_a_home():
    mods = modules()
    top = {m for m, p in mods.items() if is_command(p) and m.count(".") == 1}
    assert top == {"rwam_drake.simulate", "rwam_drake.collect", "rwam_drake.train", "rwam_drake.evaluate"}
    assert all(m.startswith(("rwam_drake.tools.", "rwam_drake.experiments.")) for m, p in mods.items()
               if is_command(p) and m not in top)
