"""``ved-bridge reproduce``: placeholder until the command lands."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``reproduce`` (none yet)."""


def run(args: argparse.Namespace) -> int:
    """Not implemented yet."""
    print('ved-bridge reproduce: not implemented yet')
    return 1
