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
Options shared by the ``ved-bridge`` subcommands and the scenario they describe.

``--bridge`` is a preset name (``paper_bridge_1``, ``paper_bridge_2``) or a scenario YAML file
(see :func:`ved_bridge_sim.physics.scenario.scenario_from_mapping`); ``--train`` an HSLM-A name
or a train file; ``--convention`` the damper reading for a preset (``consistent`` default).
Files are found as the nodes find them (:func:`ved_bridge_sim.config_files.resolve_config_file`:
the path, else the package's ``config/``). Numeric options are bounded by
:mod:`ved_bridge_sim.physics.plausibility` (argparse refuses what would make the work
unbounded, with the rule). The outputs of a command are written by :class:`Outputs`: to
temporary names, renamed into place together at the end, and removed on any error.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass, replace
import json
import math
import os
from pathlib import Path
import re
import sys
from types import TracebackType
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from ...config_files import CONFIG_SUFFIXES, resolve_config_file
from ...physics.bridge import BRIDGE_PRESETS
from ...physics.comfort import COMFORT_NAMES
from ...physics.interaction import AxleVehicle, ICE3_COACH, vehicle_preset, VEHICLES
from ...physics.plausibility import (arg_type, BALLAST_DEPTH_M, N_MODES, SLEEPER_SPACING_M,
                                     SLEEPER_WIDTH_M, SPEED_KMH, STEP_KMH)
from ...physics.scenario import CONVENTIONS, load_scenario, paper_scenario, Scenario
from ...physics.track import distribution_from_mapping, DISTRIBUTIONS
from ...physics.trains import get_train, HSLM_A_NAMES, Train


def add_scenario_arguments(parser: argparse.ArgumentParser, converged: bool = False) -> None:
    """
    ``--bridge``, ``--dampers/--no-dampers``, ``--convention``, ``--modes``, stiffness.

    ``converged``: ``--modes`` also takes ``converged`` (the command raises the count itself;
    :func:`scenario_from_args` keeps the scenario's count as the start).

    """
    parser.add_argument(
        '--bridge', default='paper_bridge_1',
        help=f'bridge preset ({", ".join(BRIDGE_PRESETS)}) or scenario YAML file '
             '(default paper_bridge_1)')
    parser.add_argument(
        '--dampers', action=argparse.BooleanOptionalAction, default=True,
        help='with the VEDs of the preset or scenario (default) or without')
    parser.add_argument(
        '--convention', choices=CONVENTIONS, default=None,
        help='damper reading of Eq 8-10 for a preset: consistent (default), paper '
             "(the paper's xi_T imposed), printed (Eq 5e as printed)")
    parser.add_argument(
        '--modes', default=None, type=_modes_or_converged if converged else _modes,
        help='number of bending modes, or "eurocode" for the EN 1990 A2 cut-off'
             f'{", or converged (see --convergence-tolerance)" if converged else ""} '
             "(default 1 for a preset, the file's solver.n_modes for a scenario file)")
    parser.add_argument(
        '--model', choices=('linearised', 'fractional'), default=None,
        help='damper model: linearised (Eq 8, default) or fractional (Eq 6 in the time domain; '
             'default for a scenario file: its solver.model)')
    parser.add_argument(
        '--damper-stiffness', action=argparse.BooleanOptionalAction, default=None,
        help='include P^T K_D P (default: on for the consistent reading, off for paper/printed '
             "as in the paper's tables)")
    parser.add_argument(
        '--load-distribution', choices=DISTRIBUTIONS, default=None,
        help='axle loads on the deck (EN 1991-2 6.3.6): none (point loads), sleepers '
             '(1/4-1/2-1/4 over three sleepers) or sleepers_ballast (each also spread 4:1 '
             "through the ballast); default none, or a scenario file's track section")
    parser.add_argument('--sleeper-spacing-m', type=arg_type(SLEEPER_SPACING_M), default=None,
                        help='sleeper spacing a [m] (default 0.6)')
    parser.add_argument('--ballast-depth-m', type=arg_type(BALLAST_DEPTH_M), default=None,
                        help='ballast depth below the sleepers [m] (sleepers_ballast)')
    parser.add_argument('--sleeper-width-m', type=arg_type(SLEEPER_WIDTH_M), default=None,
                        help='sleeper bearing width where the 4:1 spreading starts [m] '
                             '(sleepers_ballast, default 0)')


def add_interaction_arguments(parser: argparse.ArgumentParser) -> None:
    """``--interaction``, ``--vehicle``, ``--comfort-level`` (physics/interaction.py)."""
    parser.add_argument(
        '--interaction', action='store_true',
        help='vehicle-bridge interaction: every axle a wheel, bogie and car body on primary and '
             'secondary suspension (DOP853 between axle events, compiled, about 5 ms a passage); '
             'adds the car-body acceleration and the EN 1990 A2.4.4.3 comfort checks (on by '
             'itself for a scenario file with a vehicle section)')
    parser.add_argument(
        '--vehicle', choices=tuple(VEHICLES), default=None,
        help="vehicle model with --interaction (default: the scenario file's vehicle, else "
             'ice3, the AVE S-103 / ICE 3 coach)')
    parser.add_argument(
        '--comfort-level', choices=COMFORT_NAMES, default='very_good',
        help='EN 1990 Table A2.9 level for the Figure A2.3 deflection limit (default very_good)')


def vehicle_from_args(args: argparse.Namespace, scenario: Scenario) -> Optional[AxleVehicle]:
    """Return the vehicle of ``--interaction`` / ``--vehicle`` or the scenario's; None for none."""
    wanted = bool(getattr(args, 'interaction', False)) or scenario.vehicle is not None
    name = getattr(args, 'vehicle', None)
    if name is not None and not wanted:
        raise ValueError('--vehicle applies with --interaction (or a scenario file with a '
                         'vehicle section)')
    if not wanted:
        return None
    if scenario.model != 'linearised':
        raise ValueError(f'--interaction needs the linearised damper model, got --model '
                         f'{scenario.model}')
    if scenario.track.kind != 'none':
        raise ValueError(f'--interaction needs point axle loads (its wheels are point contacts),'
                         f' got --load-distribution {scenario.track.kind}')
    if name is not None:
        return vehicle_preset(name)
    return scenario.vehicle or ICE3_COACH


def add_out_argument(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out``: directory for CSV/JSON/PNG files."""
    parser.add_argument('--out', default=default,
                        help=f'output directory for CSV, JSON and PNG files (default {default})')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG files')


def add_speed_arguments(parser: argparse.ArgumentParser, refine: bool = True) -> None:
    """``--min-kmh``, ``--max-kmh``, ``--step-kmh`` (and ``--refine-step-kmh``): the speeds."""
    parser.add_argument('--min-kmh', type=positive_speed_kmh, default=100.0,
                        help='lowest speed [km/h] (default 100)')
    parser.add_argument('--max-kmh', type=positive_speed_kmh, default=420.0,
                        help='highest speed [km/h] (default 420 = 1.2 x 350)')
    parser.add_argument('--step-kmh', type=arg_type(STEP_KMH), default=1.0,
                        help='speed step [km/h] (default 1)')
    if refine:
        parser.add_argument('--refine-step-kmh', type=arg_type(STEP_KMH, 'refine_step_kmh'),
                            default=0.1, help='step of the refinement around each maximum '
                                              '[km/h] (default 0.1)')


_N_MODES = arg_type(N_MODES, '--modes')


def _modes(text: str) -> Any:
    if text == 'eurocode':
        return text
    try:
        int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'--modes must be an integer {N_MODES.rule()} or "eurocode", got {text!r}') from None
    return _N_MODES(text)


def _modes_or_converged(text: str) -> Any:
    return text if text == 'converged' else _modes(text)


positive_speed_kmh = arg_type(SPEED_KMH, 'speed')
positive_speed_kmh.__doc__ = 'argparse type: a speed [km/h] within plausibility.SPEED_KMH.'


def positive_float(text: str) -> float:
    """Parse a positive finite number (an argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f'expected a positive finite number, got {text!r}')
    return value


@dataclass(frozen=True)
class ScenarioChoice:
    """The scenario a command line describes, with a one-line summary for the output."""

    scenario: Scenario
    bridge_label: str
    convention: str
    include_damper_stiffness: bool

    @property
    def summary(self) -> str:
        """One line: bridge, dampers, convention, modes."""
        s = self.scenario
        dampers = (f'{s.retrofit.n_dampers} VEDs, A = {s.retrofit.shear_area_m2:g} m^2'
                   if s.retrofit is not None else 'no VEDs')
        extra = ''
        if s.retrofit is not None:
            system = s.modal_system()
            extra = (f', convention {self.convention}, xi_T = '
                     f'{100.0 * system.total_damping_ratio:.3f} %, damper stiffness '
                     f'{"on" if self.include_damper_stiffness else "off"}')
        track = '' if s.track.kind == 'none' else f'; {s.track.describe()}'
        return (f'{self.bridge_label}: {dampers}{extra}, {s.n_modes} mode(s), {s.model} '
                f'model{track}')


def scenario_from_args(args: argparse.Namespace) -> ScenarioChoice:
    """
    Build the scenario of ``--bridge``, ``--dampers``, ``--convention``, ``--modes``.

    Raises
    ------
    ValueError
        Unknown preset, unreadable or invalid scenario file, options that do not apply.

    """
    bridge = str(args.bridge)
    if bridge in BRIDGE_PRESETS:
        convention = args.convention or 'consistent'
        stiffness = (convention == 'consistent' if args.damper_stiffness is None
                     else bool(args.damper_stiffness))
        scenario = paper_scenario(bridge, bool(args.dampers), convention, 1, stiffness)
        label = bridge
    elif bridge.lower().endswith(('.yaml', '.yml')) or Path(bridge).exists():
        if args.convention is not None:
            raise ValueError('--convention applies to a preset; for a scenario file set '
                             'solver.convention in the file')
        scenario = load_scenario(resolve_config_file(bridge, 'scenario file'))
        if scenario.deck is not None:
            raise ValueError(f'{bridge}: names the deck {scenario.deck_file} by its modes: the '
                             'offline commands here take a simply supported span (ved-bridge '
                             f'deck --deck {scenario.deck_file} has its envelope and verdicts; '
                             f'run it live: ved_bridge_graph --scenario {bridge})')
        if len(scenario.spans) > 1:
            raise ValueError(f'{bridge}: a viaduct of {len(scenario.spans)} spans: the offline '
                             'commands take one deck (run it live: ved_bridge_graph --scenario '
                             f'{bridge}; physics.viaduct has its peaks, histories, envelope)')
        if not args.dampers:
            scenario = scenario.without_dampers()
        lin = scenario.linearisation
        if args.damper_stiffness is not None:
            scenario = replace(scenario, linearisation=replace(
                lin, include_damper_stiffness=bool(args.damper_stiffness)))
        convention = lin.reading if lin.imposed_total_damping_ratio is None else 'imposed'
        if lin.damping_scale != 1.0:
            convention = 'paper'
        stiffness = scenario.linearisation.include_damper_stiffness
        label = Path(bridge).name
    else:
        raise ValueError(f'unknown bridge {bridge!r}: expected one of '
                         f'{", ".join(BRIDGE_PRESETS)} or a scenario .yaml file')
    if getattr(args, 'model', None):
        scenario = replace(scenario, model=args.model)
    modes = args.modes
    if modes is not None and modes != 'converged':
        n_modes = (N_MODES.check(scenario.bridge.eurocode_mode_count(),
                                 '--modes eurocode (the cut-off of this bridge)')
                   if modes == 'eurocode' else int(modes))
        scenario = replace(scenario, n_modes=n_modes)
    track = _track_from_args(args, scenario)
    if track is not None:
        scenario = replace(scenario, track=track)
    return ScenarioChoice(scenario, label, convention, stiffness)


def _track_from_args(args: argparse.Namespace, scenario: Scenario) -> Any:
    """Return the track of ``--load-distribution`` and its options over the scenario's, or None."""
    options = {key: getattr(args, key, None) for key in
               ('sleeper_spacing_m', 'ballast_depth_m', 'sleeper_width_m')}
    kind = getattr(args, 'load_distribution', None)
    if kind is None and all(value is None for value in options.values()):
        return None
    base = scenario.track
    values = {'load_distribution': kind or base.kind,
              'sleeper_spacing_m': base.sleeper_spacing_m}
    if values['load_distribution'] == 'sleepers_ballast' and base.kind == 'sleepers_ballast':
        values.update(ballast_depth_m=base.ballast_depth_m,
                      sleeper_width_m=base.sleeper_width_m)
    values.update({key: value for key, value in options.items() if value is not None})
    return distribution_from_mapping(values, 'command line (--load-distribution and options)')


def trains_from_args(names: Optional[Sequence[str]]) -> list[Train]:
    """
    Get the trains named (HSLM-A, HSLM-B, real train names or files, found as the nodes find them).

    All HSLM-A.
    """
    if not names:
        return [get_train(name) for name in HSLM_A_NAMES]
    return [get_train(resolve_config_file(name, 'train file')
                      if name.lower().endswith(CONFIG_SUFFIXES) else name) for name in names]


def file_part(name: str) -> str:
    """
    ``name`` (a train's or a bridge's, from a user file) made safe as part of a file name.

    Anything but letters, digits and ``+-_.`` becomes ``_``, as does a run of dots, so that
    ``x/../../ESCAPED`` stays inside ``--out``; at most 80 characters.

    """
    text = re.sub(r'[^A-Za-z0-9+_.-]+', '_', str(name))
    text = re.sub(r'_+', '_', re.sub(r'\.{2,}', '_', text)).strip('.')
    return text[:80] if text.strip('_') else 'unnamed'


class OutputError(OSError):
    """A file of the outputs could not be written; the message names the file."""

    def __str__(self) -> str:
        return f'cannot write {self.filename}: {self.strerror}'


class Outputs:
    """
    The files of one command, all or nothing.

    Each file is written to a temporary name next to its final one (``write``); ``commit``
    renames them all into place. On an error (a full disk: ``OSError`` ENOSPC), the temporary
    files are removed, and so are the directories this run created, and the error names the
    file being written: no partial CSV is left behind.

    Use as ``with Outputs(args.out) as outputs: ...; outputs.commit()``.

    """

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        if self.directory.exists() and not self.directory.is_dir():
            raise ValueError(f'--out {str(directory)!r} exists and is not a directory')
        self._pending: list[tuple[Path, Path]] = []
        self._created: list[Path] = []
        self.written: list[Path] = []

    def __enter__(self) -> 'Outputs':
        return self

    def __exit__(self, kind: Optional[type], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        if kind is not None:
            self.discard()

    def _mkdir(self, directory: Path) -> None:
        missing = []
        for parent in (directory, *directory.parents):
            if parent.exists():
                break
            missing.append(parent)
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputError(error.errno, error.strerror, str(directory)) from None
        self._created.extend(p for p in missing if p not in self._created)

    def write(self, name: str | Path, writer: Callable[[Path], Any]) -> Path:
        """
        Call ``writer(temporary_path)`` for the file ``name`` (relative to the directory).

        Returns the final path. ``name`` is a file name built by the command; user-given
        parts must have gone through :func:`file_part`.

        """
        final = self.directory / name
        if final.resolve().parent != self.directory.resolve() / Path(name).parent:
            raise ValueError(f'output name {str(name)!r} leaves {str(self.directory)!r}')
        self._mkdir(final.parent)
        temporary = final.with_name(f'.{final.stem}.{os.getpid()}.tmp{final.suffix}')
        self._pending.append((temporary, final))
        try:
            writer(temporary)
        except OSError as error:
            raise OutputError(error.errno, error.strerror or str(error), str(final)) from None
        return final

    def commit(self) -> list[Path]:
        """Rename every file into place; returns the final paths."""
        for temporary, final in self._pending:
            try:
                os.replace(temporary, final)
            except OSError as error:
                raise OutputError(error.errno, error.strerror, str(final)) from None
            self.written.append(final)
        self._pending = []
        self._created = []
        return self.written

    def discard(self) -> None:
        """Remove the temporary files, then the directories this run created if empty."""
        for temporary, _ in self._pending:
            try:
                temporary.unlink(missing_ok=True)
            except OSError:
                pass
        self._pending = []
        for directory in sorted(self._created, key=lambda p: len(p.parts), reverse=True):
            try:
                directory.rmdir()
            except OSError:
                pass
        self._created = []


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    """Write rows under a header; floats with 10 significant digits."""
    with path.open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f'{v:.10g}' if isinstance(v, float) else v for v in row])
    return path


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    """Write a JSON document (NaN written as null)."""
    path.write_text(json.dumps(_clean(data), indent=2) + '\n')
    return path


def _clean(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, 'tolist'):
        return _clean(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def progress_printer(label: str, enabled: bool = True):
    """
    Return a progress callback ``(done, total)`` for stderr.

    On a terminal one line is updated in place; otherwise a line is written at every tenth.

    """
    interactive = sys.stderr.isatty()
    shown = {'tenth': -1}

    def report(done: int, total: int) -> None:
        if not enabled:
            return
        if interactive:
            end = '\n' if done >= total else ''
            sys.stderr.write(f'\r{label}: {done}/{total}{end}')
        else:
            tenth = (10 * done) // max(total, 1)
            if tenth == shown['tenth']:
                return
            shown['tenth'] = tenth
            sys.stderr.write(f'{label}: {done}/{total}\n')
        sys.stderr.flush()
    return report


def note(message: str) -> None:
    """Print a line on stderr (what was written, where)."""
    print(message, file=sys.stderr)
