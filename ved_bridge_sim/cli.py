# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Command line front end: ``ved-bridge <subcommand> [options]``.

Each subcommand is one module exposing ``add_arguments(parser)`` and ``run(args) -> int``. The
modules are listed in :data:`SUBCOMMANDS` and imported only when their subcommand runs, so
``ved-bridge passage`` never imports ROS or the recording code. To add a subcommand, append a
``(name, module path, one-line help)`` entry to the table.

Errors in the input (unknown train, negative speed, bad YAML, a value that would make the work
unbounded, a full disk, ...) end the run with one line on stderr and exit code 2, never a
traceback; the line is cut to :data:`MESSAGE_CHARS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType
from typing import NoReturn, Optional, Sequence

# (name, module path, one-line help). Append entries here; keep the names unique.
SUBCOMMANDS: list[tuple[str, str, str]] = [
    ('passage', 'ved_bridge_sim.analysis.commands.passage_command',
     'time history of one train passage (CSV/JSON, PNG with limit lines)'),
    ('sweep', 'ved_bridge_sim.analysis.commands.sweep_command',
     'envelope of peaks over trains x speeds (CSV/JSON, PNG per train)'),
    ('deck', 'ved_bridge_sim.analysis.commands.deck_command',
     'envelope of exact peaks on a continuous deck (deck file), per sensor, with verdicts'),
    ('coverage', 'ved_bridge_sim.analysis.commands.coverage_command',
     'real trains against the HSLM-A envelope, speed by speed (EN 1991-2 E.1 intent)'),
    ('optimise', 'ved_bridge_sim.analysis.commands.optimise_command',
     'damper layout maximising the added damping (Fig 3), then N_d and A sizing'),
    ('study', 'ved_bridge_sim.analysis.commands.study_command',
     'fleet study: bridges x damper designs x temperatures on Dask, Parquet results, report'),
    ('reproduce', 'ved_bridge_sim.analysis.commands.reproduce_command',
     "the paper's Tables 4-8 side by side with ours, with relative errors"),
    ('report', 'ved_bridge_sim.recording.report',
     'summary table, plots and CSV of an MCAP recording'),
    ('info', 'ved_bridge_sim.recording.info',
     'what ros2 bag info shows: duration, topics, counts, rates, QoS, metadata, index, CRCs'),
    ('recover', 'ved_bridge_sim.recording.recover',
     'rebuild a readable, indexed MCAP from a truncated or unindexed one'),
    ('play', 'ved_bridge_sim.nodes.mcap_player',
     'republish an MCAP recording with its timing, a rate factor and optional /clock'),
    ('identify', 'ved_bridge_sim.analysis.commands.identify_command',
     'the twin on measured data (CSV): train, n0, xi_T, residuals, damper health per passage'),
    ('demo', 'ved_bridge_sim.demo',
     'the digital twin end to end: bridge 1, HSLM-A8 at resonance, without and with VEDs'),
]

EXIT_USAGE = 2
MESSAGE_CHARS = 500


class InputError(ValueError):
    """Bad user input; reported as one line on stderr with exit code 2."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def _load(module_path: str) -> ModuleType:
    return importlib.import_module(module_path)


def _selected(argv: Sequence[str]) -> Optional[str]:
    names = {name for name, _, _ in SUBCOMMANDS}
    for token in argv:
        if token in names:
            return token
        if not token.startswith('-'):
            return None
    return None


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """
    Build the parser; only the subcommand named in ``argv`` gets its options (lazy import).

    Parameters
    ----------
    argv : sequence of str
        The command line without the program name.

    """
    parser = _Parser(prog='ved-bridge', description=__doc__.strip().splitlines()[0],
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                parser_class=_Parser)
    chosen = _selected(argv)
    for name, module_path, help_text in SUBCOMMANDS:
        command = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            module = _load(module_path)
            module.add_arguments(command)
            command.set_defaults(_run=module.run)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Entry point of ``ved-bridge``.

    Returns
    -------
    int
        0 on success, 2 for bad input, otherwise what the subcommand returns.

    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(args_list)
        try:
            args = parser.parse_args(args_list)
        except SystemExit as stop:          # --help (0) or a usage error (2), already printed
            return int(stop.code or 0)
        return int(args._run(args))
    except (InputError, ValueError, OSError) as error:
        print(f'ved-bridge: error: {_one_line(error)}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('ved-bridge: interrupted', file=sys.stderr)
        return 130


def _one_line(error: BaseException) -> str:
    """Put the error on one line of at most MESSAGE_CHARS (+ 5): head and tail if longer."""
    text = ' '.join(str(error).split()) or type(error).__name__
    if len(text) <= MESSAGE_CHARS:
        return text
    # the head says what and where, the tail what to do (a refusal's last clause, `run
    # ved-bridge recover ...`): a long path must not cut those off, the middle is elided
    tail = MESSAGE_CHARS * 2 // 5
    return f'{text[:MESSAGE_CHARS - tail]} ... {text[-tail:]}'


if __name__ == '__main__':
    sys.exit(main())
