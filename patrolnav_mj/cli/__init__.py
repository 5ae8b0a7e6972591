"""The ``patrolnav`` command: the parser (:mod:`.parser`) and the subcommands (:mod:`.commands`)."""

from patrolnav_mj.cli.parser import main

__all__ = ["main"]
