"""Who may import whom (ARCHITECTURE.md), read from the source: the abacus returns physical
quantities only and knows nothing of USD, Mitsuba or lightsim; scenes and capture_pipeline
take from lightsim only the foundation every command shares."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOUNDATION = {"lightsim.atomic", "lightsim.output", "lightsim.errors", "lightsim.display",
              "lightsim.exr", "lightsim.ranges", "lightsim.mitsuba.variant", "lightsim.progress"}


def _imports(package: str) -> dict[str, set[str]]:
    found = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        found[str(path.relative_to(ROOT))] = names
    return found


def test_the_abacus_imports_no_usd_no_mitsuba_and_no_lightsim():
    bad = {f: sorted(n for n in names if n.split(".")[0] in ("pxr", "mitsuba", "drjit",
                                                              "lightsim", "scenes"))
           for f, names in _imports("abacus").items()}
    assert {f: n for f, n in bad.items() if n} == {}


@pytest.mark.parametrize("package", ["scenes", "capture_pipeline"])
def test_scenes_and_capture_take_only_the_foundation_from_lightsim(package):
    bad = {f: sorted(n for n in names if n.startswith("lightsim") and n not in FOUNDATION)
           for f, names in _imports(package).items()}
    assert {f: n for f, n in bad.items() if n} == {}
