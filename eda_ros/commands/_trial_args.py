"""Arguments shared by ``eda-ros trial`` and ``eda-ros sweep``: shape, sequence and ``--set key=value``
overrides of the sequence's parameters."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from eda_ros.sequencer import SEQUENCES
from eda_ros.trial.runner import SHAPES


def add_shape_and_overrides(
    parser: argparse.ArgumentParser, sequence_default: str | None = "algorithm1", shape_required: bool = True
) -> None:
    """--shape, --sequence (``sequence_default`` None: the caller's config decides) and --set."""
    parser.add_argument("--shape", required=shape_required, choices=SHAPES, help="workpiece")
    parser.add_argument(
        "--sequence",
        choices=tuple(SEQUENCES),
        default=sequence_default,
        help="algorithm1 (the paper's Algorithm 1) or protocol (the authors' real-robot campaign protocol, "
        f"config/campaign_protocol.yaml); default: {sequence_default or 'the campaign config'}",
    )
    add_overrides(parser)


def add_overrides(parser: argparse.ArgumentParser) -> None:
    """--set KEY=VALUE (repeatable) into ``overrides``: parameters of the sequence, checked by
    :func:`parse_overrides`."""
    keys = {name: ", ".join(sorted(params.schema().params)) for name, (_, params) in SEQUENCES.items()}
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter of the sequence (YAML value syntax; repeatable); keys: "
        + "; ".join(f"{name}: {k}" for name, k in keys.items()),
    )
    parser.add_argument(
        "--params",
        dest="params_file",
        type=Path,
        default=None,
        metavar="FILE",
        help="parameters of the sequence from a YAML file of key: value pairs (e.g. a file of eda-ros "
        "recommend); --set applies over it",
    )


def add_sim_settings(parser: argparse.ArgumentParser) -> None:
    """--calibrated and --sim KEY=VALUE: simulator settings over config/sim_bridge.yaml."""
    parser.add_argument(
        "--calibrated",
        action="store_true",
        help="the campaign's simulator settings (the `simulator:` of config/campaign.yaml: the drive and "
        "peg friction calibrated against the real iiwa) over config/sim_bridge.yaml; --sim applies over them",
    )
    parser.add_argument(
        "--sim",
        dest="sim_settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a simulator setting over config/sim_bridge.yaml (flat key of SimConfig, YAML value; "
        "repeatable), e.g. joint_coulomb_friction=[2.6,2.6,1.4,1.4,1.3,0.5,0.5]",
    )


def sim_config(items: list[str], calibrated: bool = False) -> Any:
    """``SimConfig`` of config/sim_bridge.yaml, with the campaign's ``simulator:`` settings if
    ``calibrated``, then the ``--sim`` settings; ValueError names the key."""
    from sim_bridge.config import SimConfig

    config = SimConfig.from_yaml()
    if calibrated:
        from eda_ros.learn import CampaignConfig

        try:
            config = config.replaced(CampaignConfig.from_yaml().simulator)
        except ValueError as exc:
            raise ValueError(f"--calibrated: {exc}") from None
    try:
        return config.replaced(SimConfig.schema().parse_overrides(items))
    except ValueError as exc:
        raise ValueError(f"--sim: {exc}") from None


def parse_overrides(
    items: list[str], sequence: str = "algorithm1", params_file: Path | None = None
) -> dict[str, Any]:
    """Checked overrides of ``sequence``'s parameters: those of ``params_file`` (``--params``), then the
    ``--set`` ``items`` over them; ValueError names the key (and the file)."""
    params = SEQUENCES[sequence][1]
    overrides: dict[str, Any] = {}
    if params_file is not None:
        try:
            overrides = params.schema().load_yaml(params_file, overrides_only=True)
        except ValueError as exc:
            raise ValueError(f"--params: {exc}") from None
    overrides.update(params.schema().parse_overrides(items))
    params.from_values(overrides)
    return overrides
