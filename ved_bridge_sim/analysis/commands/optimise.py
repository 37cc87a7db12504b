"""``ved-bridge optimise``: placeholder until the command lands."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``optimise`` (none yet)."""


def run(args: argparse.Namespace) -> int:
    """Not implemented yet."""
    print('ved-bridge optimise: not implemented yet')
    return 1
