"""Every third-party package the code imports is declared in pyproject, and the lock pins all of it."""

from __future__ import annotations

import ast
import functools
import re
import sys
import tomllib
from importlib.metadata import PackageNotFoundError, packages_distributions, requires
from pathlib import Path

from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("robots", "transfer", "policies", "sysid", "configs")
LOCAL = {*LIBRARY, "tests", "benchmarks"}
# import names whose wheels do not record them (cmeel installs pinocchio outside the dist's file list)
UNLISTED = {"pinocchio": "pin"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(req: str) -> str:
    return _norm(re.split(r"[\s\[<>=!~;]", req, maxsplit=1)[0])


def _declared() -> dict[str, set[str]]:
    """Requirement names per group: 'core' and each extra."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    groups = {"core": {_requirement_name(r) for r in project["dependencies"]}}
    for extra, reqs in project["optional-dependencies"].items():
        groups[extra] = {_requirement_name(r) for r in reqs}
    return groups


def _imports(folders, root: Path = ROOT) -> dict[str, set[Path]]:
    """Top-level module name -> files that import it (absolute imports only)."""
    found: dict[str, set[Path]] = {}
    for folder in folders:
        for path in (root / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    found.setdefault(name.split(".")[0], set()).add(path.relative_to(root))
    return found


def _third_party(found: dict[str, set[Path]]) -> dict[str, set[Path]]:
    test_helpers = {p.stem for p in (ROOT / "tests").glob("*.py")}
    return {m: f for m, f in found.items()
            if m not in LOCAL and m not in sys.stdlib_module_names and m not in test_helpers}


@functools.cache
def _installed() -> dict[str, list[str]]:
    return packages_distributions()


def _distributions(module: str) -> set[str]:
    if module in UNLISTED:
        return {UNLISTED[module]}
    return {_norm(d) for d in _installed().get(module, [])}


def test_every_imported_package_is_declared():
    groups = _declared()
    declared = set().union(*groups.values())
    missing = []
    for module, files in sorted(_third_party(_imports([*LIBRARY, "tests", "benchmarks"])).items()):
        dists = _distributions(module)
        assert dists, f"{module} (imported by {sorted(map(str, files))[0]}) is not installed"
        if not dists & declared:
            missing.append(f"{module} ({'/'.join(sorted(dists))}) imported by {sorted(map(str, files))[0]}")
    assert not missing, "imported but not declared in pyproject.toml: " + "; ".join(missing)


def test_the_library_needs_no_test_tool():
    """Library modules import only core dependencies and extras, never a dev-only tool."""
    groups = _declared()
    dev_only = groups["dev"] - set().union(*(v for k, v in groups.items() if k != "dev"))
    for module, files in _third_party(_imports(LIBRARY)).items():
        assert not _distributions(module) & dev_only, f"{sorted(map(str, files))} import the dev tool {module}"


def test_the_checker_sees_an_undeclared_import(tmp_path):
    """pip is installed but not declared: a module importing it inside a function is caught."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "mod.py").write_text("import os\n\ndef f():\n    from pip._internal import main\n")
    found = _third_party(_imports(["pkg"], tmp_path))
    assert set(found) == {"pip"}
    assert _distributions("pip") == {"pip"}
    assert not _distributions("pip") & set().union(*_declared().values())
    assert _distributions("pinocchio") == {"pin"}


def _lock_pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith("-"):
            name, _, version = line.partition("==")
            pins[_norm(name)] = version.split(";")[0].strip()
    return pins


def test_the_lock_pins_every_declared_package_and_its_dependencies():
    pins = _lock_pins()
    assert all(v for v in pins.values()), "every line of requirements.lock is an exact pin (name==version)"
    wanted = {n for k, v in _declared().items() if k in ("core", "dev", "robots", "export") for n in v}
    assert wanted - set(pins) == set(), f"declared but not locked: {sorted(wanted - set(pins))}"
    assert pins["torch"].endswith("+cpu"), "the lock pins torch's CPU build"
    # the transitive closure: each locked package's own requirements are locked too
    for name in pins:
        try:
            reqs = requires(name) or []
        except PackageNotFoundError:
            continue
        for text in reqs:
            req = Requirement(text)
            # the lock is for CPython 3.11 on x86_64 Linux, with no extras of the locked packages
            if req.marker is not None and not req.marker.evaluate({"extra": ""}):
                continue
            assert _norm(req.name) in pins, f"{name} needs {req.name}, which requirements.lock does not pin"
