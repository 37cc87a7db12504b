"""
Options shared by the ``ved-bridge`` subcommands and the scenario they describe.

``--bridge`` is a preset name (``paper_bridge_1``, ``paper_bridge_2``) or a scenario YAML file
(see :func:`ved_bridge_sim.physics.scenario.scenario_from_mapping`); ``--train`` an HSLM-A name
or a train file; ``--convention`` the damper reading for a preset (``consistent`` default).
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass, replace
import json
import math
from pathlib import Path
import sys
from typing import Any, Iterable, Mapping, Optional, Sequence

from ...physics.bridge import BRIDGE_PRESETS
from ...physics.scenario import CONVENTIONS, load_scenario, paper_scenario, Scenario
from ...physics.trains import get_train, HSLM_A_NAMES, Train


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """``--bridge``, ``--dampers/--no-dampers``, ``--convention``, ``--modes``, stiffness."""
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
        '--modes', default=None, type=_modes,
        help='number of bending modes, or "eurocode" for the EN 1990 A2 cut-off (default 1 for '
             'a preset, the file\'s solver.n_modes for a scenario file)')
    parser.add_argument(
        '--model', choices=('linearised', 'fractional'), default=None,
        help='damper model: linearised (Eq 8, default) or fractional (Eq 6 in the time domain; '
             'default for a scenario file: its solver.model)')
    parser.add_argument(
        '--damper-stiffness', action=argparse.BooleanOptionalAction, default=None,
        help='include P^T K_D P (default: on for the consistent reading, off for paper/printed '
             "as in the paper's tables)")


def add_out_argument(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out``: directory for CSV/JSON/PNG files."""
    parser.add_argument('--out', default=default,
                        help=f'output directory for CSV, JSON and PNG files (default {default})')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG files')


def _modes(text: str) -> Any:
    if text == 'eurocode':
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'--modes must be a positive integer or "eurocode", got {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'--modes must be >= 1, got {value}')
    return value


def positive_speed_kmh(text: str) -> float:
    """argparse type: a positive finite speed [km/h]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'speed must be a number in km/h, got {text!r}') from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f'speed must be positive and finite, got {text!r} km/h')
    return value


def positive_float(text: str) -> float:
    """argparse type: a positive finite number."""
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
        return f'{self.bridge_label}: {dampers}{extra}, {s.n_modes} mode(s), {s.model} model'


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
        scenario = load_scenario(bridge)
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
    if modes is not None:
        n_modes = scenario.bridge.eurocode_mode_count() if modes == 'eurocode' else int(modes)
        scenario = replace(scenario, n_modes=n_modes)
    return ScenarioChoice(scenario, label, convention, stiffness)


def trains_from_args(names: Optional[Sequence[str]]) -> list[Train]:
    """The trains named (HSLM-A names or files); all HSLM-A when none are named."""
    if not names:
        return [get_train(name) for name in HSLM_A_NAMES]
    return [get_train(name) for name in names]


def out_dir(path: str) -> Path:
    """Create (if needed) and return the output directory."""
    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise ValueError(f'--out {path!r} exists and is not a directory')
    directory.mkdir(parents=True, exist_ok=True)
    return directory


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
    A progress callback ``(done, total)`` for stderr.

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
    """A line on stderr (what was written, where)."""
    print(message, file=sys.stderr)
