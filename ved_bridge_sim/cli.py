"""Command line front end: ``ved-bridge <subcommand>``."""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog='ved-bridge', description=__doc__)
    parser.add_subparsers(dest='command', required=True)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    parser = build_parser()
    parser.parse_args(argv)
    return 0


if __name__ == '__main__':
    sys.exit(main())
