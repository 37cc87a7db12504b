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
``ved-bridge identify``: the twin on measured data, a row per passage, CSV and a trend plot.

The input is a measured CSV (:mod:`ved_bridge_sim.twin.measured_csv`, docs/TWIN.md) or an MCAP
recording of the twin's topics (:mod:`ved_bridge_sim.recording.measured_topics`: every record
checked, a damaged file refused, the sample stamps checked; detectors, topics, axis, clock
offset and scenario from the recorded ``twin`` parameters unless given). The scenario (the
design the twin compares with) comes from the usual ``--bridge``/``--convention`` options (for
a recording, default the recorded twin's ``scenario_file``).
Every passage gets a row, the failed ones with their reason; the trend plot shows n0 and xi_T
with their 1-sigma intervals, the tracked estimate, the design values and the truth where the
file gives it.

``--deck FILE`` (a deck file as ``ved-bridge deck`` reads it): the twin of a deck given by its
modes (:mod:`ved_bridge_sim.twin.deck_identification`) instead of a scenario: the deck's first
mode per passage from the multi-mode free decay (which modes were fitted is printed), its
health against the design first mode, and the deck's envelope at the identified first mode;
rows in ``identify_deck_<file>.csv`` (:data:`DECK_COLUMNS`), no trend plot.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .common import (add_out_argument, add_scenario_arguments, file_part, note, Outputs,
                     scenario_from_args, write_csv)

from ...config_files import resolve_config_file
from ...recording.twin_summary import COLUMNS as BASE_COLUMNS, plot_trend
from ...twin.deck_identification import DeckTwin, DeckTwinSettings
from ...twin.detectors import Detector
from ...twin.measured_csv import MeasuredData
from ...twin.measured_csv import read_measured_csv
from ...twin.twin import (check_tracked_scenario, PASSAGE_GAP_S, split_passages, Twin,
                          TwinSettings)

# the first columns and the trend plot are a recording's report's (recording/twin_summary.py)
__all__ = ['add_arguments', 'COLUMNS', 'plot_trend', 'run']
COLUMNS = BASE_COLUMNS + (
    'displacement_residual_rms_m', 'measured_peak_displacement_m',
    'predicted_peak_displacement_m', 'displacement_limit_m', 'displacement_within_limit',
    'estimator', 'xi_total_fitted', 'xi_total_fitted_sigma', 'xi_model_form_bias',
    'bias_treatment', 'model_check', 'informative')
DECK_COLUMNS = (
    'passage', 'train', 'train_status', 'speed_kmh', 'first_frequency_hz',
    'first_frequency_sigma_hz', 'first_mode_damping_ratio', 'first_mode_damping_sigma', 'status',
    'candidate_modes', 'fitted_modes', 'fitted_frequencies_hz', 'method',
    'residual_rms_m_per_s2', 'prediction_residual_rms_m_per_s2', 'peak_ratio', 'health',
    'tracked_first_frequency_hz',
    'tracked_first_mode_damping_ratio', 'damping_loss', 'true_first_frequency_hz',
    'true_first_mode_damping_ratio', 'reasons')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``identify``."""
    parser.add_argument('measured', help='measured CSV (format in docs/TWIN.md) or MCAP '
                                         "recording of the twin's topics (.mcap), a path or "
                                         'a name in config/')
    add_scenario_arguments(parser)
    parser.set_defaults(bridge=None)   # paper_bridge_1, or a recording's twin scenario_file
    parser.add_argument('--clock-offset-s', type=float, default=None,
                        help='known accelerometer minus detector clock offset [s] (default 0, '
                             "or the recorded twin's; the twin measures the rest)")
    parser.add_argument('--detectors', default=None, metavar='NAME:CHAINAGE,...',
                        help='MCAP input: detector names and chainages [m] (default: the '
                             "recorded twin's detector_names / detector_chainages_m)")
    parser.add_argument('--acceleration-topic', default=None,
                        help="MCAP input: measured Imu topic (default: the recorded twin's, "
                             'else /twin/measured/acceleration)')
    parser.add_argument('--detector-topic', default=None,
                        help='MCAP input: TimeReference pulse topic (default: the recorded '
                             "twin's, else /twin/wheel_detectors)")
    parser.add_argument('--acceleration-axis', choices=('x', 'y', 'z'), default=None,
                        help="MCAP input: Imu axis pointing up (default: the recorded twin's, "
                             'else z)')
    parser.add_argument('--passage-gap-s', type=float, default=None,
                        help=f'pulse gap that separates passages [s] (default {PASSAGE_GAP_S:g};'
                             " for a recording the twin's quiet_s, which it cut by live)")
    parser.add_argument('--estimator', choices=('free-decay', 'joint'), default='free-decay',
                        help='n0 and xi_T from the free decay (default) or from the whole '
                             'passage through the model (joint: narrower, but biased where the '
                             "model lacks the deck's modes; docs/TWIN.md)")
    parser.add_argument('--no-compliance', action='store_true',
                        help='skip the envelope at the identified damping')
    parser.add_argument('--deck', default=None, metavar='FILE',
                        help='instead of a scenario: a deck file (as ved-bridge deck reads it, '
                             'e.g. deck_two_span.yaml) or an FE export (docs/FE_EXPORT.md, e.g. '
                             'fe_export_example/deck.yaml): its first mode identified, its health '
                             'and its envelope at the identified first mode (docs/TWIN.md)')
    parser.add_argument('--sensor-m', type=float, default=None,
                        help='--deck: where the accelerometer is [m along the deck] (default '
                             "the longest span's mid-span)")
    parser.add_argument('--compliance-step-kmh', type=float, default=5.0,
                        help='--deck: speed step of the envelope at the identified first mode '
                             '[km/h] (default 5, 100-420 km/h)')
    add_out_argument(parser, 'results/identify')


def _cell(value: float, digits: int = 5) -> str:
    return f'{value:.{digits}g}' if math.isfinite(value) else '-'


def _parse_detectors(text: str) -> tuple[Detector, ...]:
    out = []
    for entry in text.split(','):
        name, sep, chainage = entry.strip().partition(':')
        try:
            out.append(Detector(name.strip(), float(chainage)))
        except ValueError:
            raise ValueError(f'--detectors entry {entry!r} must be NAME:CHAINAGE (chainage in '
                             'm, negative ahead of the span)') from None
    if len(out) < 2:
        raise ValueError(f'--detectors needs at least two detectors, got {text!r}')
    return tuple(out)


def _read_recording(path: Path, args: argparse.Namespace) -> tuple[MeasuredData, dict, list]:
    """Read the measured data of an MCAP file, the recorded twin parameters and notes."""
    from ...recording.errors import RecordingInputError
    from ...recording.measured_topics import read_measured_recording

    try:
        recorded = read_measured_recording(path, args.acceleration_topic, args.detector_topic,
                                           args.acceleration_axis)
    except RecordingInputError as err:
        raise ValueError(str(err)) from None
    twin = recorded.twin_parameters
    if args.detectors:
        detectors = _parse_detectors(args.detectors)
    elif twin.get('detector_names') and twin.get('detector_chainages_m'):
        names, chainages = twin['detector_names'], twin['detector_chainages_m']
        if len(names) != len(chainages):
            raise ValueError(f'{path}: the recorded twin has {len(names)} detector names and '
                             f'{len(chainages)} chainages; give --detectors')
        detectors = tuple(Detector(str(n), float(x)) for n, x in zip(names, chainages))
    else:
        raise ValueError(f'{path}: no recorded twin parameters name the detectors; give '
                         '--detectors NAME:CHAINAGE,... (e.g. D1:-150,D2:-50)')
    names = {d.name for d in detectors}
    notes = [f'  {len(times)} pulses from detector {name!r} ignored: not one of '
             f'{sorted(names)}' for name, times in sorted(recorded.pulses_s.items())
             if name not in names]
    empty = np.zeros(0)
    data = MeasuredData(detectors, recorded.time_s, recorded.acceleration_m_per_s2,
                        tuple(recorded.pulses_s.get(d.name, empty) for d in detectors),
                        recorded.truth, stamp_faults=recorded.stamp_faults,
                        duplicates_dropped=recorded.duplicates_dropped)
    notes.insert(0, f'  read {recorded.time_s.size} samples of {recorded.acceleration_topic} '
                    f'(axis {recorded.axis}) and '
                    f'{sum(p.size for p in data.pulses_s)} pulses of {recorded.detector_topic} '
                    f'(every record checked, the stamps in their receive order)')
    return data, twin, notes


def _displacement_cells(check) -> str:
    """Residual RMS [mm], measured/predicted peak [mm], the L/600 check of the measured peak."""
    if check is None:
        return f' {"-":>7} {"no displacement":>21} {"-":>5}'
    peaks = f'{_cell(1e3 * check.measured_peak_m, 4)}/{_cell(1e3 * check.predicted_peak_m, 4)}'
    return (f' {_cell(1e3 * check.residual_rms_m, 3):>7} {peaks:>21} '
            f'{"ok" if check.within_limit else "OVER":>5}')


def run(args: argparse.Namespace) -> int:
    """Run the twin over every passage of the file; print, write CSV and PNG."""
    is_mcap = str(args.measured).lower().endswith('.mcap')
    path = resolve_config_file(args.measured, 'MCAP recording' if is_mcap else 'measured CSV')
    input_notes: list[str] = []
    twin_parameters: dict = {}
    if is_mcap:
        data, twin_parameters, input_notes = _read_recording(Path(path), args)
    else:
        for option in ('detectors', 'acceleration_topic', 'detector_topic',
                       'acceleration_axis'):
            if getattr(args, option) is not None:
                raise ValueError(f'--{option.replace("_", "-")} applies to an MCAP recording; '
                                 'a measured CSV declares its detectors and axis')
        data = read_measured_csv(path)
    if args.passage_gap_s is None:
        args.passage_gap_s = float(twin_parameters.get('quiet_s', PASSAGE_GAP_S))
    if args.deck is None:
        for option in ('sensor_m',):
            if getattr(args, option) is not None:
                raise ValueError(f'--{option.replace("_", "-")} applies with --deck')
    if not (math.isfinite(args.passage_gap_s) and 0.1 <= args.passage_gap_s <= 3600.0):
        raise ValueError(f'--passage-gap-s must be in [0.1, 3600] s, got {args.passage_gap_s!r}')
    if args.clock_offset_s is None:
        args.clock_offset_s = float(twin_parameters.get('clock_offset_s', 0.0))
    if not (math.isfinite(args.clock_offset_s) and abs(args.clock_offset_s) <= 10.0):
        raise ValueError(f'--clock-offset-s must be within +-10 s, got {args.clock_offset_s!r}')
    if args.deck is not None:
        return _run_deck(args, data, Path(path), input_notes)
    if args.bridge is None:
        args.bridge = twin_parameters.get('scenario_file') or 'paper_bridge_1'
    choice = scenario_from_args(args)
    try:
        check_tracked_scenario(choice.scenario)
    except ValueError as error:
        raise ValueError(f'identify: {error} (--dampers, --bridge)') from None
    twin = Twin(choice.scenario, TwinSettings(
        data.detectors, clock_offset_s=args.clock_offset_s,
        estimator=args.estimator.replace('-', ' ')))
    passages = split_passages(data.pulses_s, data.time_s, data.acceleration_m_per_s2,
                              args.passage_gap_s, data.displacement_time_s, data.displacement_m,
                              data.stamp_faults)
    if data.duplicates_dropped:
        input_notes.append(f'  {data.duplicates_dropped} samples repeated exactly (same stamp, '
                           'same value) dropped')
    with_displacement = data.displacement_m.size > 0
    if not passages:
        raise ValueError(f'{path}: no detector pulse, so no passage')
    print(f'# {choice.summary}')
    print(f'# design n0 {twin.design_frequency_hz:.4f} Hz, xi_T '
          f'{100 * twin.design_damping_ratio:.2f} %; {len(passages)} passages in {path}; '
          f'estimator: {twin.settings.estimator}')
    for line in input_notes:
        print(f'#{line}')
    displacement_header = (f' {"d RMS mm":>7} {"d peak (mm) meas/pred":>21} {"L/600":>5}'
                           if with_displacement else '')
    print(f'{"#":>3} {"train":<22} {"km/h":>6} {"n0 (Hz)":>17} {"xi_T (%)":>14} '
          f'{"RMS":>7} {"peak":>6} {"dt (ms)":>7} {"health":>6}{displacement_header}')
    rows, notes = [], []
    for passage in passages:
        result = twin.process(passage)
        train, fit, pred, health = result.train, result.fit, result.prediction, result.health
        truth = data.truth.get(result.index, (math.nan, math.nan))
        name = train.matched or (train.train.name if train.train else 'none')
        speed = train.speed_m_per_s * 3.6
        n0 = (f'{fit.first_frequency_hz:.4f} +- {fit.first_frequency_sigma_hz:.4f}'
              if fit.status == 'identified' else 'not identified')
        xi = (f'{100 * fit.total_damping_ratio:.2f} +- {100 * fit.total_damping_sigma:.2f}'
              if fit.status == 'identified' else '-')
        rms = pred.residual_rms_m_per_s2 if pred else math.nan
        ratio = pred.peak_ratio if pred else math.nan
        offset = pred.timing_offset_s if pred else math.nan
        check = result.displacement
        displacement = _displacement_cells(check) if with_displacement else ''
        print(f'{result.index:>3} {name[:22]:<22} {_cell(speed, 4):>6} {n0:>17} {xi:>14} '
              f'{_cell(rms, 3):>7} {_cell(ratio, 3):>6} {_cell(1e3 * offset, 3):>7} '
              f'{health.level:>6}{displacement}')
        reasons = list(train.reasons) + ([fit.reason] if fit.reason else [])
        checked = result.assessment    # the model check, the informativeness (identified only)
        reasons += list(checked.reasons) if checked else []
        if result.tmd is not None and result.tmd.status == 'identified':
            notes.append(f'  passage {result.index}: {result.tmd.summary()} (n0 and xi_T above: '
                         'the deck mode alone, from the two-mode fit; docs/TWIN.md)')
        notes += [f'  passage {result.index}: {r}' for r in reasons]
        if fit.status == 'identified' and fit.bias_treatment == 'corrected':
            notes.append(f'  passage {result.index}: xi_T corrected for the model-form bias '
                         f'{100 * fit.model_form_bias:+.2f} % (the fit gave '
                         f'{100 * fit.fitted_damping_ratio:.2f} %; docs/TWIN.md)')
        rows.append((result.index, name, train.status, speed, fit.first_frequency_hz,
                     fit.first_frequency_sigma_hz, fit.total_damping_ratio,
                     fit.total_damping_sigma, fit.status, rms, ratio, offset, health.level,
                     health.first_frequency_hz, health.total_damping_ratio,
                     health.added_damping_loss, truth[0], truth[1], ' | '.join(reasons),
                     *((check.residual_rms_m, check.measured_peak_m, check.predicted_peak_m,
                        check.limit_m, str(check.within_limit).lower()) if check else
                       (math.nan,) * 4 + ('',)),
                     fit.method, fit.fitted_damping_ratio, fit.fitted_damping_sigma,
                     fit.model_form_bias, fit.bias_treatment,
                     ('-' if not checked else 'passed' if checked.model.passed else 'FAILED'),
                     ('-' if not (checked and checked.information) else
                      str(checked.information.informative).lower())))
    for line in notes:
        print(line)
    final = twin.health.state()
    print(f'health {final.level}: {final.message}')
    if not args.no_compliance:
        compliance = twin.compliance()
        print(compliance.sentence() if compliance else
              'predicted compliance: no identified passage, nothing to predict')
    stem = f'identify_{file_part(Path(path).stem)}'
    outputs = Outputs(args.out)
    with outputs:
        outputs.write(f'{stem}.csv', lambda p: write_csv(p, COLUMNS, rows))
        if not args.no_plots:
            outputs.write(f'{stem}_trend.png', lambda p: plot_trend(
                rows, twin.design_frequency_hz, twin.design_damping_ratio, p))
        for written in outputs.commit():
            note(f'wrote {written}')
    return 0


def _run_deck(args: argparse.Namespace, data: MeasuredData, path: Path,
              input_notes: list) -> int:
    """Run the deck twin over every passage of the file; print, write CSV."""
    from ...physics.sweep import default_speeds_kmh
    from ...twin.deck_identification import load_deck_modes

    if args.bridge is not None or args.estimator != 'free-decay':
        raise ValueError('--deck takes the design from the deck file: --bridge does not apply, '
                         'and the first mode is fitted from the free decay (no --estimator '
                         'joint)')
    deck = load_deck_modes(resolve_config_file(args.deck, 'deck file'))
    twin = DeckTwin(deck, DeckTwinSettings(data.detectors, sensor_m=args.sensor_m,
                                           clock_offset_s=args.clock_offset_s))
    passages = split_passages(data.pulses_s, data.time_s, data.acceleration_m_per_s2,
                              args.passage_gap_s, stamp_faults=data.stamp_faults)
    if not passages:
        raise ValueError(f'{path}: no detector pulse, so no passage')
    print(f'# {deck.name}: spans {" + ".join(f"{x:g}" for x in deck.span_lengths_m)} m, '
          f'{deck.n_modes} modes {", ".join(f"{f:.3f}" for f in deck.frequencies_hz)} Hz '
          f'({deck.source})')
    print(f'# design first mode n1 {twin.design_frequency_hz:.4f} Hz, xi_1 '
          f'{100 * twin.design_damping_ratio:.2f} %; sensor at {twin.sensor_m:g} m; '
          f'{len(passages)} passages in {path}; free decay, the modes the data need (BIC)')
    for line in input_notes:
        print(f'#{line}')
    print(f'{"#":>3} {"train":<22} {"km/h":>6} {"n1 (Hz)":>17} {"xi_1 (%)":>15} '
          f'{"modes":>8} {"fit RMS":>7} {"RMS":>7} {"peak":>6} {"health":>6}')
    rows, notes = [], []
    for passage in passages:
        result = twin.process(passage)
        train, fit, health = result.train, result.fit, result.health
        truth = data.truth.get(result.index, (math.nan, math.nan))
        name = train.matched or (train.train.name if train.train else 'none')
        speed = train.speed_m_per_s * 3.6
        ok = fit.status == 'identified'
        n1 = (f'{fit.first_frequency_hz:.4f} +- {fit.first_frequency_sigma_hz:.4f}' if ok
              else 'not identified')
        xi = f'{100 * fit.damping_ratio:.3f} +- {100 * fit.damping_sigma:.3f}' if ok else '-'
        modes = ','.join(map(str, fit.fitted_modes)) if ok else '-'
        pred = result.prediction
        rms = pred.residual_rms_m_per_s2 if pred else math.nan
        ratio = pred.peak_ratio if pred else math.nan
        print(f'{result.index:>3} {name[:22]:<22} {_cell(speed, 4):>6} {n1:>17} {xi:>15} '
              f'{modes:>8} {_cell(fit.residual_rms_m_per_s2, 3):>7} {_cell(rms, 3):>7} '
              f'{_cell(ratio, 3):>6} {health.level:>6}')
        reasons = list(train.reasons) + ([fit.reason] if fit.reason else [])
        if ok:
            notes.append(f'  passage {result.index}: {fit.method()} (modes the sensor sees: '
                         f'{", ".join(map(str, fit.candidate_modes))}; fitted at '
                         f'{", ".join(f"{f:.3f}" for f in fit.frequencies_hz)} Hz)')
        notes += [f'  passage {result.index}: {r}' for r in reasons]
        rows.append((result.index, name, train.status, speed, fit.first_frequency_hz,
                     fit.first_frequency_sigma_hz, fit.damping_ratio, fit.damping_sigma,
                     fit.status, ' '.join(map(str, fit.candidate_modes)),
                     ' '.join(map(str, fit.fitted_modes)),
                     ' '.join(f'{f:.6g}' for f in fit.frequencies_hz), fit.method(),
                     fit.residual_rms_m_per_s2, rms, ratio, health.level,
                     health.first_frequency_hz,
                     health.total_damping_ratio, health.added_damping_loss, truth[0], truth[1],
                     ' | '.join(reasons)))
    for line in notes:
        print(line)
    final = twin.health_state()
    message = final.message
    for old, new in (('added damping lost', 'damping lost'), ('xi_T', 'xi_1'), ('n0', 'n1')):
        message = message.replace(old, new)
    print(f'health {final.level}: {message} (a bare deck: the whole first-mode damping is '
          'tracked, loss = 1 - xi_1 / xi_1,design)')
    if not args.no_compliance:
        speeds = default_speeds_kmh(100.0, 420.0, args.compliance_step_kmh)
        compliance = twin.compliance(speeds)
        print(compliance.sentence() if compliance else
              'predicted compliance: no identified passage, nothing to predict')
    stem = f'identify_deck_{file_part(path.stem)}'
    with Outputs(args.out) as outputs:
        outputs.write(f'{stem}.csv', lambda p: write_csv(p, DECK_COLUMNS, rows))
        for written in outputs.commit():
            note(f'wrote {written}')
    return 0
