"""Subcommands of ``eda-ros``: each module has ``add_arguments(parser)`` and ``run(args) -> int``.

The trial options they share (``_trial_args``) are public here, for the benchmarks in ``bench/``."""

from eda_ros.commands._trial_args import (
    add_overrides,
    add_shape_and_overrides,
    add_sim_settings,
    parse_overrides,
    sim_config,
)

__all__ = ["add_overrides", "add_shape_and_overrides", "add_sim_settings", "parse_overrides", "sim_config"]
