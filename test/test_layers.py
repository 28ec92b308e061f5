"""The import contracts of pyproject.toml ([tool.importlinter], checked by ``lint-imports`` in ``./run test``)
describe the whole tree, and docs/developing.md's layer table is their ``stack`` contract.

ROS-free and fast: reads pyproject.toml, docs/developing.md and the file names of eda_ros/ and sim_bridge/.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("eda_ros", "sim_bridge")
ROS_FREE_LAYERS = range(7, 17)  # rows of the table, 1-based: the ROS-free trial down to the utilities


def contracts() -> dict[str, dict[str, Any]]:
    config = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    assert config["root_packages"] == list(PACKAGES)
    return {c["id"]: c for c in config["contracts"]}


def layer_modules(layer: str) -> list[str]:
    return [m.strip() for m in re.split(r"[:|]", layer)]


def tree_modules() -> list[str]:
    """Every Python module of the packages, by dotted name (a package by its own name)."""
    out = []
    for package in PACKAGES:
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            parts = path.relative_to(REPO_ROOT).with_suffix("").parts
            out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def docs_layers() -> list[str]:
    text = (REPO_ROOT / "docs" / "developing.md").read_text(encoding="utf-8")
    section = text.split("\n## Layers\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if re.match(r"\| \d+ \|", line)]
    assert rows, "docs/developing.md: no rows in the layer table"
    layers = []
    for i, row in enumerate(rows, start=1):
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
        assert cells[0] == str(i), f"docs/developing.md: layer row {cells[0]} where {i} belongs"
        layers.append(cells[2].strip("`").replace("\\|", "|"))
    return layers


def test_the_docs_layer_table_is_the_stack_contract_top_to_bottom() -> None:
    assert docs_layers() == contracts()["stack"]["layers"]


def test_every_module_of_the_tree_sits_in_one_layer() -> None:
    layers = [layer_modules(layer) for layer in contracts()["stack"]["layers"]]
    listed = [m for layer in layers for m in layer]
    assert len(listed) == len(set(listed)), "a module is listed in two layers"
    for module in tree_modules():
        homes = [m for m in listed if within(module, m)]
        if not homes:  # a package whose modules sit in different layers: only its __init__ is unlisted
            assert any(within(m, module) for m in listed), f"{module} is in no layer of the stack contract"
        assert len(homes) <= 1, f"{module} is in more than one layer: {homes}"


def test_the_ros_free_contract_covers_the_layers_below_the_ros_layer_and_learning() -> None:
    layers = contracts()["stack"]["layers"]
    assert layers[ROS_FREE_LAYERS[0] - 1].startswith("eda_ros.trial.runner")
    assert len(layers) == ROS_FREE_LAYERS[-1]
    below = [m for i in ROS_FREE_LAYERS for m in layer_modules(layers[i - 1])] + ["eda_ros.learn"]
    sources = contracts()["ros-free"]["source_modules"]
    listed = [m for layer in layers for m in layer_modules(layer)]
    modules = [m for m in tree_modules() if any(within(m, x) for x in listed)]  # not a split package's init
    assert {m for m in modules if any(within(m, b) for b in below)} == {
        m for m in modules if any(within(m, s) for s in sources)
    }


def test_every_private_module_is_protected_for_its_own_package() -> None:
    protected = {
        m: c["allowed_importers"]
        for c in contracts().values()
        if c["type"] == "protected"
        for m in c["protected_modules"]
    }
    for module in tree_modules():
        parts = module.split(".")
        private = [i for i, p in enumerate(parts) if p.startswith("_") and not p.startswith("__")]
        if not private:
            continue
        owner = ".".join(parts[: private[0]])
        top = ".".join(parts[: private[0] + 1])
        assert protected.get(top) == [owner], f"{top}: no protected contract that allows {owner} alone"
