"""The command line: ``ridax run|compare|sweep|reproduce|walker ...`` (:mod:`.app`), and the
walker's subcommands (:mod:`.walker`)."""

from ridax.cli.app import main

__all__ = ["main"]
