"""Subcommands of ``eda-ros``: each module has ``add_arguments(parser)`` and ``run(args) -> int``."""
