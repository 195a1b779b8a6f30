"""The package's layers point one way: no import cycle between its modules, no torch in the analysis layer,
and each shared constant defined once. (The layers contract itself is import-linter's, run by .ci/run:
`lint-imports`, configured in pyproject.toml.)"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "replication"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """Module → the package modules it imports at any level (functions included), read from the source."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                candidates = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            elif isinstance(node, ast.Import):
                candidates = [alias.name for alias in node.names]
            else:
                continue
            targets.update(c for c in candidates if c in modules and c != name)
        graph[name] = targets
    return graph


def test_the_import_graph_has_no_cycle():
    graph = _import_graph()
    assert (
        "replication.experiments.runs" in graph["replication.experiments.batch"]
        and "replication.experiments.runs" in graph["replication.analysis.paper"]
    )
    state: dict[str, int] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph[module]):
            # a package imports its submodules' parent implicitly; only module-to-module edges count
            if state.get(target) == 1:
                pytest.fail("import cycle: " + " → ".join([*path, module, target]))
            if target not in state:
                visit(target, [*path, module])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [])


@pytest.mark.parametrize(
    "modules",
    [
        sorted(m for m in _import_graph() if m.startswith("replication.analysis")),
        [
            "replication.domain.metrics",
            "replication.publish.figures",
            "replication.publish.tables",
            "replication.publish.words",
        ],
        [
            "replication.experiments.runs",
            "replication.experiments.readings",
            "replication.experiments.profiles",
            "replication.experiments.constants",
            "replication.experiments.seeds",
            "replication.publish.configs",
            "replication.domain.env",
        ],
    ],
)
def test_the_analysis_layer_imports_no_torch(modules):
    code = "import sys\n" + "".join(f"import {m}\n" for m in modules) + "print('torch' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.strip() == "False", f"importing {modules} imports torch"


def test_the_notebooks_of_the_analysis_import_no_torch():
    """Every report notebook's code imports only modules that stay clear of torch (00 and 01 use the
    kinematics and the environment, whose single-pose code needs none either)."""
    import json

    imported = set()
    for path in sorted((PACKAGE.parent / "notebooks").glob("[0-9]*.ipynb")):
        for cell in json.loads(path.read_text())["cells"]:
            if cell["cell_type"] != "code":
                continue
            for node in ast.walk(ast.parse("".join(cell["source"]))):
                if isinstance(node, ast.ImportFrom) and node.module:
                    imported.add(node.module)
                    imported.update(
                        f"{node.module}.{a.name}" for a in node.names if node.module.startswith("replication")
                    )
                elif isinstance(node, ast.Import):
                    imported.update(a.name for a in node.names)
    assert "torch" not in imported
    modules = set(_import_graph())
    ours = sorted(m for m in imported if m in modules)
    assert {"replication.analysis.paper", "replication.analysis.evidence", "replication.publish.figures"} <= set(ours)
    code = "import sys\n" + "".join(f"import {m}\n" for m in ours) + "print('torch' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.strip() == "False", f"the notebooks' imports {ours} import torch"


def test_algorithm_names_are_defined_once_and_agree_with_the_agents():
    from replication.common.names import ALGORITHM_NAMES, BASELINES
    from replication.domain.agents.algorithms import ALGORITHMS
    from replication.publish.figures import ALGORITHM_COLORS, ALGORITHM_LABELS

    assert tuple(ALGORITHMS) == ALGORITHM_NAMES
    assert set(BASELINES) == set(ALGORITHM_NAMES) - {"atrtd3"}
    assert set(ALGORITHM_COLORS) == set(ALGORITHM_LABELS) == set(ALGORITHM_NAMES)
