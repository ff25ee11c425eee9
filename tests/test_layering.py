"""The import contract: robots <- transfer core <- plugins <- apps, and only apps compose Hydra configs.

Layers, by where a module lives:
- robots: `robots/`;
- core: `transfer/` less its plugins and apps (sim, env, terrain, targets, episodes, logs, ...);
- plugins: `transfer/dr`, `transfer/residual`, `transfer/adapt`, `sysid/`, `policies/`;
- apps: `transfer/apps/` and `transfer/cli.py`.
A module imports only from its own layer and the layers below; no module outside the
apps imports both `policies` and `sysid`, or composes a Hydra config. Every import
counts, the ones inside functions too. `make check` runs this file.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = ("transfer.dr", "transfer.residual", "transfer.adapt", "sysid", "policies")
APPS = ("transfer.apps", "transfer.cli")
RANK = {"robots": 0, "core": 1, "plugin": 2, "app": 3}
COMPOSE = ("compose", "initialize", "initialize_config_dir", "initialize_config_module", "main")


def layer(module: str) -> str | None:
    """The layer of a project module ('transfer.env' -> 'core'); None for third-party ones."""
    top = module.split(".")[0]
    if top == "robots":
        return "robots"
    if any(module == a or module.startswith(a + ".") for a in APPS):
        return "app"
    if any(module == p or module.startswith(p + ".") for p in PLUGINS):
        return "plugin"
    if top == "transfer":
        return "core"
    return None


def modules() -> dict[str, Path]:
    out = {}
    for top in ("robots", "transfer", "policies", "sysid"):
        for path in (ROOT / top).rglob("*.py"):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = path
    return out


def imports(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, imported module) for every import in path, relative ones resolved."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names]
    return found


def violations() -> list[str]:
    out = []
    for module, path in sorted(modules().items()):
        mine = layer(module)
        assert mine is not None
        seen = imports(path, module)
        for line, target in seen:
            theirs = layer(target)
            if theirs is not None and RANK[theirs] > RANK[mine]:
                out.append(f"{path.relative_to(ROOT)}:{line}: {mine} module imports {theirs} {target}")
        tops = {t.split(".")[0] for _, t in seen}
        if mine != "app" and {"policies", "sysid"} <= tops | {module.split(".")[0]}:
            out.append(f"{path.relative_to(ROOT)}: imports policies and sysid together (only apps may)")
        if mine != "app":
            out += [f"{path.relative_to(ROOT)}:{line}: composes a Hydra config ({target})" for line, target in seen
                    if target in {f"hydra.{c}" for c in COMPOSE}]
    return out


def test_every_import_runs_down_the_layers():
    bad = violations()
    assert not bad, "layering violations:\n" + "\n".join(bad)


def test_the_contract_sees_an_upward_import(tmp_path, monkeypatch):
    """A core module importing a plugin, or an app, is reported (the check is not blind)."""
    assert layer("transfer.env") == "core" and layer("transfer.dr.build") == "plugin"
    assert layer("transfer.apps.train") == "app" and layer("policies.training") == "plugin"
    assert layer("robots.graph") == "robots" and layer("numpy") is None
    fake = tmp_path / "fake.py"
    fake.write_text("import numpy\nfrom transfer.dr import build_dr\n\ndef f():\n    from transfer.apps.common import hydra_app\n")
    targets = [t for _, t in imports(fake, "transfer.fake")]
    assert "transfer.dr" in targets and "transfer.apps.common" in targets
    assert RANK[layer("transfer.dr")] > RANK["core"] and RANK[layer("transfer.apps.common")] > RANK["plugin"]
