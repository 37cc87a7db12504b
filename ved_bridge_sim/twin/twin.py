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
The twin over a sequence of passages: detectors -> train -> prediction -> fit -> health.

:class:`Twin` holds the scenario (its design values), the settings and the health filter;
:meth:`Twin.process` runs one passage (its pulses and its samples) and returns a
:class:`PassageResult`; :func:`split_passages` cuts a long record into passages at gaps of
the detector pulses. Nothing here blocks on I/O or imports ROS: the live node and the
offline command call the same functions.

Two checks keep bad data out of the health: a passage whose sample stamps leave their grid
(:func:`ved_bridge_sim.physics.stamps.check_stamps`: a clock step, a gap, a rate change,
duplicate stamps; found by the reader in acquisition order, or here on the passage's own
samples) is refused with the faults named, never fitted across them (the live stream cutter
runs the same check first, with a tighter gap limit, and hands on only passages without a
fault: what it names is never named here again); and an identified
damping clearly above the design (the added damping "lost" below ``-ABOVE_DESIGN_LOSS`` by
more than ``ABOVE_DESIGN_SIGMAS`` of its sigma: dampers cannot add damping they were not
designed with) is not folded into the health, which says WARN for that passage. A passage's
samples end ``PASSAGE_TAIL_TIME_CONSTANTS`` design decay time constants after its last axle
has left: what a record holds after that is no part of the passage (its residuals, its cost).

A deck with a tuned mass damper (a scenario with ``tmd``, linearised): the free vibration is two
close modes, fitted by :func:`.tmd_identification.fit_tmd_decay`; the TMD's frequency ratio
and damping go to :class:`.health.TmdHealth` and the deck mode's own n0 and xi (the 2-DOF
inference) fill the passage's :class:`.identification.DecayFit` (method ``'two-mode (TMD)'``).
With VEDs as well, that deck-alone xi is the VEDs' xi_T and feeds the damper health as usual;
without VEDs there is no added damping to track and the health is the TMD's alone. The joint
estimator, the model-form bias and the model check are first-mode tools: not run with a TMD
(the passage's ``assessment`` is None).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .compliance_grid import ComplianceGrid
from .detectors import Detector, DetectorOptions, FAILED, identify_train, TrainIdentification
from .health import (DamperHealth, ERROR, HealthOptions, HealthState, predicted_compliance,
                     WARN)
from .health import (predicted_tmd_compliance, PredictedCompliance, TmdHealth,
                     TmdHealthOptions, TmdHealthState, updated_scenario)
from .identification import (BIAS_TREATMENTS, DecayFit, DecayOptions, eq8_total_damping_ratio,
                             ESTIMATORS, fit_free_decay, fit_passage_joint, form_is_exact,
                             joint_as_decay_fit, model_form_bias, NOT_IDENTIFIED,
                             with_model_form_bias)
from .model_check import assess_passage, PassageAssessment
from .prediction import check_displacement, DisplacementCheck, predict_passage, Prediction
from .tmd_identification import coupled_modes, design_two_dof, fit_tmd_decay, TmdFit

from ..physics.scenario import Scenario
from ..physics.stamps import check_stamps, faults_text, StampFault
from ..physics.trains import hslm_a_trains, Train

PASSAGE_GAP_S = 20.0
ABOVE_DESIGN_SIGMAS = 3.0     # xi_T this many sigma above the design ...
ABOVE_DESIGN_LOSS = 0.05      # ... and the added damping "lost" below -5 %: not believed
# a passage ends this many design decay time constants after its last axle has left: its
# free vibration is then below exp(-10) = 5e-5 of where it started, nothing of it remains
PASSAGE_TAIL_TIME_CONSTANTS = 10.0


@dataclass(frozen=True)
class TwinSettings:
    """Everything the twin is configured with besides the scenario."""

    detectors: tuple[Detector, ...]
    detector_options: DetectorOptions = DetectorOptions()
    decay_options: DecayOptions = DecayOptions()
    health_options: HealthOptions = HealthOptions()
    clock_offset_s: float = 0.0
    measure_clock_offset: bool = True
    library: tuple[Train, ...] = field(default_factory=lambda: tuple(hslm_a_trains()))
    # the model-form bias of xi_T (fractional damper, several modes): correct, widen or off
    bias_treatment: str = 'correct'
    # 'free decay' (default) or 'joint' (the whole passage through the model: narrower, but
    # biased where the model's modes or loads are wrong; docs/TWIN.md)
    estimator: str = 'free decay'
    # the TMD's filter and detuning thresholds (a scenario with a tmd only)
    tmd_health_options: TmdHealthOptions = TmdHealthOptions()

    def __post_init__(self) -> None:
        names = [d.name for d in self.detectors]
        chainages = [d.chainage_m for d in self.detectors]
        if len(set(names)) != len(names):
            raise ValueError(f'detector names must differ (each is a source of pulses), got '
                             f'{names}')
        if len(set(chainages)) != len(chainages):
            raise ValueError(f'detector chainages must differ (the speed is their distance over '
                             f'the time between their pulses), got {chainages} m')
        if self.estimator not in ESTIMATORS:
            raise ValueError(f'estimator must be one of {ESTIMATORS}, got {self.estimator!r}')
        if self.bias_treatment not in BIAS_TREATMENTS:
            raise ValueError(f'bias_treatment must be one of {BIAS_TREATMENTS}, got '
                             f'{self.bias_treatment!r}')


@dataclass(frozen=True, eq=False)
class PassageResult:
    """One passage through the twin."""

    index: int
    train: TrainIdentification
    fit: DecayFit
    prediction: Optional[Prediction]
    health: HealthState
    displacement: Optional[DisplacementCheck] = None    # None: no displacement measured
    assessment: Optional[PassageAssessment] = None      # model check, informative (identified)
    tmd: Optional[TmdFit] = None                        # the two-mode fit (a TMD scenario)
    tmd_health: Optional[TmdHealthState] = None         # the TMD's tracked state (idem)


@dataclass(frozen=True, eq=False)
class PassageData:
    """The pulses of each detector and the samples of one passage (displacement optional)."""

    pulses_s: tuple[NDArray[np.float64], ...]
    time_s: NDArray[np.float64]
    acceleration_m_per_s2: NDArray[np.float64]
    end_time_s: float
    displacement_time_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    # where the reader found the stamps off their grid (acquisition order), inside the passage
    stamp_faults: tuple[StampFault, ...] = ()


def split_passages(pulses_s: Sequence[NDArray], time_s: NDArray,
                   acceleration_m_per_s2: NDArray,
                   gap_s: float = PASSAGE_GAP_S,
                   displacement_time_s: Optional[NDArray] = None,
                   displacement_m: Optional[NDArray] = None,
                   stamp_faults: Sequence[StampFault] = ()) -> list[PassageData]:
    """
    Cut a record at gaps of more than ``gap_s`` between detector pulses (any detector).

    A passage's samples (and displacement samples, when given) run from 1 s before its first
    pulse to the next passage's first pulse (the end of the record for the last); it gets the
    ``stamp_faults`` of the record (a reader's, in acquisition order) that lie inside that.

    """
    td = np.zeros(0) if displacement_time_s is None else np.asarray(displacement_time_s, float)
    xd = np.zeros(0) if displacement_m is None else np.asarray(displacement_m, float)
    if td.shape != xd.shape:
        raise ValueError(f'displacement_time_s ({td.size}) and displacement_m ({xd.size}) '
                         'must have the same length')
    every = np.sort(np.concatenate([np.asarray(p, float) for p in pulses_s])) if pulses_s else []
    if len(every) == 0:
        return []
    breaks = np.flatnonzero(np.diff(every) > gap_s)
    starts = np.concatenate([[every[0]], every[breaks + 1]])
    ends = np.concatenate([every[breaks], [every[-1]]])
    result = []
    for k, (start, last) in enumerate(zip(starts, ends)):
        stop = starts[k + 1] - 1.0 if k + 1 < starts.size else math.inf
        inside = (time_s >= start - 1.0) & (time_s < stop)
        pulses = tuple(np.asarray(p, float)[(np.asarray(p) >= start) & (np.asarray(p) <= last)]
                       for p in pulses_s)
        end = float(time_s[inside][-1]) if np.any(inside) else float(last)
        inside_d = (td >= start - 1.0) & (td < stop)
        faults = tuple(f for f in stamp_faults if f.within(start - 1.0, stop))
        result.append(PassageData(pulses, time_s[inside], acceleration_m_per_s2[inside], end,
                                  td[inside_d], xd[inside_d], faults))
    return result


def check_tracked_scenario(scenario: Scenario) -> None:
    """
    Check that the twin can track the scenario's dampers (VEDs and/or one TMD), else ValueError.

    A viaduct (the twin reads one accelerometer on one span) or fluid dampers would make the
    free-decay fit, the updated model and the model-form check wrong, so such a scenario is
    refused rather than fitted blind. A TMD is tracked by its two-mode fit (one deck mode
    with it: the window holds the deck's first mode and the TMD only).

    """
    if scenario.deck is not None:
        name = scenario.deck_file or scenario.deck.name
        raise ValueError(f'the twin tracks a simply supported span and its dampers; the '
                         f'scenario names a deck by its modes (deck: {name}): identify its '
                         f'first mode offline with ved-bridge identify FILE.csv --deck {name}')
    if len(scenario.spans) > 1:
        raise ValueError(f'the twin tracks one span; the scenario is a viaduct of '
                         f'{len(scenario.spans)} spans (run a twin per span, each with its '
                         'own span as the scenario)')
    if scenario.fluid_dampers is not None:
        raise ValueError('the twin tracks VEDs and a TMD; a scenario with fluid_dampers is not '
                         'supported (its first-mode fit would be wrong)')
    if scenario.retrofit is None and scenario.tmd is None:
        raise ValueError('the twin tracks dampers; the scenario has none')


class Twin:
    """The digital twin of one deck (scenario = its design)."""

    def __init__(self, scenario: Scenario, settings: TwinSettings) -> None:
        check_tracked_scenario(scenario)
        self.scenario = scenario
        self.settings = settings
        design = scenario.modal_system()
        self.system = scenario.solver_system()
        self.design_frequency_hz = design.first_frequency_hz
        self.design_damping_ratio = design.total_damping_ratio
        self.tmd_health: Optional[TmdHealth] = None
        if scenario.tmd is not None:
            if settings.estimator != 'free decay':
                raise ValueError(f'estimator {settings.estimator!r} fits one first mode; a '
                                 'deck with a TMD is fitted by its two-mode free decay '
                                 "(estimator 'free decay')")
            self.tmd_health = TmdHealth(design.tmd_damping_ratio, settings.tmd_health_options)
            # the window lasts as the lighter damped coupled mode decays (design xi_T); the
            # VEDs' health, if any, compares the deck-alone xi (a decay's: C_11 / (2 sqrt(K_11
            # M_11))) with the host's same
            host_damping = design_two_dof(design).deck_damping_ratio
        if scenario.model == 'fractional' and scenario.retrofit is not None:
            # the fractional deck rings at its resonance with the damper storage (Eq 6), not
            # at the linearised sqrt(K/M); its design xi_T is Eq 8 there, the value the
            # corrected estimate is compared with
            self.design_frequency_hz = self.system.first_frequency_hz
            self.design_damping_ratio = eq8_total_damping_ratio(scenario,
                                                                self.design_frequency_hz)
        if scenario.tmd is not None and scenario.retrofit is None:
            self.health = self.tmd_health
        elif scenario.tmd is not None:
            self.health = DamperHealth(self.design_frequency_hz, host_damping,
                                       scenario.bridge.damping_ratio, settings.health_options)
        else:
            self.health = DamperHealth(self.design_frequency_hz, self.design_damping_ratio,
                                       scenario.bridge.damping_ratio, settings.health_options)
        self.count = 0
        # the predicted compliance at the tracked estimates, from envelopes at grid nodes
        # around them (the same verdict, peaks within compliance_grid.PEAK_TOLERANCE)
        self.compliance_grid = ComplianceGrid(
            lambda xi, n0: updated_scenario(scenario, xi, n0).modal_system(),
            reference_frequency_hz=(design.first_frequency_hz
                                    if scenario.n_modes == 1 and scenario.tmd is None else None))

    def process(self, data: PassageData) -> PassageResult:
        """
        Identify the train, predict, fit, check the fit's model and update the health.

        With a TMD, every result carries the TMD's tracked state (a passage refused before
        its fit too: the state as it was).

        """
        result = self._process(data)
        if self.tmd_health is not None and result.tmd_health is None:
            result = replace(result, tmd_health=self.tmd_health.state())
        return result

    def _process(self, data: PassageData) -> PassageResult:
        self.count += 1
        s = self.settings
        train = identify_train(s.detectors, data.pulses_s, self.scenario.bridge.span_m,
                               s.library, s.detector_options)
        if train.status == FAILED:
            fit = DecayFit(NOT_IDENTIFIED, reason=f'no train: {train.summary()}')
            return PassageResult(self.count, train, fit, None, self.health_state())
        data = self._within_window(data, train)
        faults = data.stamp_faults or check_stamps(data.time_s)
        if faults:
            fit = DecayFit(NOT_IDENTIFIED, reason=f'{faults_text(faults)}: the passage is not '
                                                  'fitted across it')
            return PassageResult(self.count, train, fit, None, self.health_state())
        prediction = None
        offset = s.clock_offset_s
        if data.time_s.size:
            prediction = predict_passage(self.system, train, data.time_s,
                                         data.acceleration_m_per_s2, s.clock_offset_s,
                                         s.measure_clock_offset)
            if s.measure_clock_offset:
                offset = s.clock_offset_s + prediction.timing_offset_s
        options = replace(s.decay_options, clock_offset_s=offset)
        displacement = None
        if data.displacement_m.size:
            displacement = check_displacement(self.system, train, data.displacement_time_s,
                                              data.displacement_m, offset)
        if self.tmd_health is not None:
            return self._process_tmd(data, train, prediction, displacement, options)
        fit = fit_free_decay(data.time_s, data.acceleration_m_per_s2, train.last_exit_time_s,
                             self.design_frequency_hz, self.design_damping_ratio, options,
                             data.end_time_s)
        if fit.status == NOT_IDENTIFIED:
            return PassageResult(self.count, train, fit, prediction, self.health_state(),
                                 displacement)
        joint = None
        if s.estimator == 'joint':
            joint = fit_passage_joint(self.scenario.modal_system(), train, data.time_s,
                                      data.acceleration_m_per_s2, self.design_frequency_hz,
                                      self.design_damping_ratio, options, data.end_time_s,
                                      start=fit)
            fit = joint_as_decay_fit(fit, joint)
            if fit.status == NOT_IDENTIFIED:
                return PassageResult(self.count, train, fit, prediction, self.health_state(),
                                     displacement)
        elif not form_is_exact(self.scenario):
            bias, why = model_form_bias(self.scenario, self.system, train, data.time_s,
                                        self.design_frequency_hz, self.design_damping_ratio,
                                        options, data.end_time_s)
            fit = with_model_form_bias(fit, bias, s.bias_treatment, why)
        assessment = assess_passage(self.scenario, train, data.time_s, data.acceleration_m_per_s2,
                                    fit, joint, self.design_frequency_hz,
                                    self.design_damping_ratio, self.health.damping.variance,
                                    self.health.damping.process_variance, options,
                                    data.end_time_s)
        if not assessment.moves_health:     # the model does not explain the passage
            return PassageResult(self.count, train, fit, prediction, self.health_state(),
                                 displacement, assessment)
        above = self._above_design(fit)
        if above:
            fit = replace(fit, reason=above)
            state = self.health_state()
            state = replace(state, level=state.level if state.level == ERROR else WARN,
                            message=f'{state.message}; passage {self.count}: {above}')
            return PassageResult(self.count, train, fit, prediction, state, displacement,
                                 assessment)
        state = self.health.update(fit.first_frequency_hz, fit.first_frequency_sigma_hz,
                                   fit.total_damping_ratio, fit.total_damping_sigma)
        return PassageResult(self.count, train, fit, prediction, state, displacement, assessment)

    def free_vibration_s(self) -> float:
        """
        Return how long after the last axle's exit the fit reads the free vibration [s].

        The end of the free-decay window (``start_periods`` periods, then ``time_constants``
        design decay time constants; with a TMD, of the lighter damped coupled mode, as
        :func:`.tmd_identification.fit_tmd_decay` places it): a live cutter that closes a
        passage sooner fits fewer samples than the offline twin on the same record.

        """
        o = self.settings.decay_options
        if self.tmd_health is not None:
            period = 2.0 * math.pi / self.system.first_circular_frequency_rad_per_s
            slowest = float(np.min(-coupled_modes(self.system).real))
            return o.start_periods * period + o.time_constants / slowest
        return (o.start_periods / self.design_frequency_hz + o.time_constants
                / (self.design_damping_ratio * 2.0 * math.pi * self.design_frequency_hz))

    def health_state(self) -> HealthState:
        """
        Return the health as a passage reports it (:class:`.health.HealthState`).

        The damper health's state; with a TMD, its level is the worse of the two and its
        message carries the TMD's; a TMD without VEDs: the TMD's level and message.

        """
        if self.tmd_health is None:
            return self.health.state()
        tmd = self.tmd_health.state()
        if self.health is self.tmd_health:
            return _tmd_as_health_state(tmd, DecayFit(NOT_IDENTIFIED))
        state = self.health.state()
        return replace(state, level=max(state.level, tmd.level, key=_level_rank),
                       message=f'{state.message}; {tmd.message}')

    def _process_tmd(self, data: PassageData, train: TrainIdentification,
                     prediction: Optional[Prediction], displacement: Optional[DisplacementCheck],
                     options: DecayOptions) -> PassageResult:
        """Fit the two modes, infer the TMD and the deck alone, update the health(s)."""
        tmd = fit_tmd_decay(data.time_s, data.acceleration_m_per_s2, train.last_exit_time_s,
                            self.system, options, data.end_time_s)
        fit = DecayFit(tmd.status, tmd.deck_frequency_hz, tmd.deck_frequency_sigma_hz,
                       tmd.deck_damping_ratio, tmd.deck_damping_sigma, tmd.residual_rms_m_per_s2,
                       tmd.window_start_s, tmd.window_end_s, tmd.n_samples,
                       tmd.reason and f'two-mode fit: {tmd.reason}',
                       fitted_damping_ratio=tmd.deck_damping_ratio,
                       fitted_damping_sigma=tmd.deck_damping_sigma, method='two-mode (TMD)')
        if tmd.status == NOT_IDENTIFIED:
            tmd_state = self.tmd_health.state()
        else:
            tmd_state = self.tmd_health.update(tmd.frequency_ratio, tmd.frequency_ratio_sigma,
                                               tmd.tmd_damping_ratio, tmd.tmd_damping_sigma)
        if self.health is self.tmd_health:
            state = _tmd_as_health_state(tmd_state, fit)
        else:
            if tmd.status == NOT_IDENTIFIED:
                state = self.health.state()
            else:
                state = self.health.update(fit.first_frequency_hz, fit.first_frequency_sigma_hz,
                                           fit.total_damping_ratio, fit.total_damping_sigma)
            state = replace(state, level=max(state.level, tmd_state.level, key=_level_rank),
                            message=f'{state.message}; {tmd_state.message}')
        return PassageResult(self.count, train, fit, prediction, state, displacement, None,
                             tmd, tmd_state)

    def _within_window(self, data: PassageData, train: TrainIdentification) -> PassageData:
        """Return the passage's samples up to PASSAGE_TAIL_TIME_CONSTANTS after the last exit."""
        o = self.settings.decay_options
        n0, xi = self.design_frequency_hz, self.design_damping_ratio
        tail = max(PASSAGE_TAIL_TIME_CONSTANTS, o.start_periods * 2.0 * math.pi * xi
                   + o.time_constants) / (xi * 2.0 * math.pi * n0)
        end = train.last_exit_time_s + self.settings.clock_offset_s + tail
        if not math.isfinite(end):
            return data
        faults = tuple(f for f in data.stamp_faults if f.within(-math.inf, end))
        if not (data.time_s.size and data.time_s[-1] > end):
            return replace(data, stamp_faults=faults)
        keep, keep_d = data.time_s <= end, data.displacement_time_s <= end
        return replace(data, time_s=data.time_s[keep],
                       acceleration_m_per_s2=data.acceleration_m_per_s2[keep],
                       end_time_s=min(data.end_time_s, end),
                       displacement_time_s=data.displacement_time_s[keep_d],
                       displacement_m=data.displacement_m[keep_d], stamp_faults=faults)

    def _above_design(self, fit: DecayFit) -> str:
        """Why an identified xi_T is not believed (clearly above the design), else ''."""
        added = self.design_damping_ratio - self.scenario.bridge.damping_ratio
        loss = 1.0 - (fit.total_damping_ratio - self.scenario.bridge.damping_ratio) / added
        sigma = fit.total_damping_sigma / added
        if not loss < -ABOVE_DESIGN_LOSS - ABOVE_DESIGN_SIGMAS * sigma:
            return ''
        sigmas = f'{-loss / sigma:.0f}' if sigma > 0.0 else 'inf'
        return (f'xi_T {100 * fit.total_damping_ratio:.2f} +- {100 * fit.total_damping_sigma:.2f}'
                f' % is above the design {100 * self.design_damping_ratio:.2f} % (added damping '
                f'"lost" {100 * loss:.0f} %, {sigmas} sigma below 0): dampers cannot '
                'add damping, so the data are suspect (a clock, a sensor); not folded into the '
                'health')

    def prefetch_compliance(self) -> int:
        """
        Compute one grid node the next passage's compliance may need (between passages).

        Returns the node envelopes computed (0: nothing left to prefetch, a TMD, or no
        estimate yet); see :meth:`.compliance_grid.ComplianceGrid.prefetch`.
        """
        if self.tmd_health is not None:
            return 0
        state = self.health.state()
        if not math.isfinite(state.total_damping_ratio):
            return 0
        try:
            return self.compliance_grid.prefetch(state.total_damping_ratio,
                                                 state.first_frequency_hz)
        except ValueError:          # a node outside the model's range (xi_T near 1)
            return 0

    def compliance(self, speeds_kmh: Optional[Sequence[float]] = None
                   ) -> Optional[PredictedCompliance]:
        """
        Return the envelope at the tracked estimates (None before the first estimate).

        VEDs on the default speeds: interpolated between envelopes at grid nodes
        (:class:`.compliance_grid.ComplianceGrid`: the direct envelope's verdict, its peaks
        within ``PEAK_TOLERANCE`` of its worst); a TMD or other speeds: the envelope itself.

        """
        if self.tmd_health is not None:
            tmd = self.tmd_health.state()
            if not math.isfinite(tmd.frequency_ratio):
                return None
            return predicted_tmd_compliance(self.scenario, tmd.frequency_ratio,
                                            tmd.tmd_damping_ratio, speeds_kmh)
        state = self.health.state()
        if not math.isfinite(state.total_damping_ratio):
            return None
        if speeds_kmh is None:
            try:
                return self.compliance_grid.compliance(state.total_damping_ratio,
                                                       state.first_frequency_hz)
            except ValueError:      # a node outside the model's range (xi_T near 1): exact
                pass
        return predicted_compliance(self.scenario, state.total_damping_ratio,
                                    state.first_frequency_hz, speeds_kmh)


def _level_rank(level: str) -> int:
    return {'STALE': -1, 'OK': 0, 'WARN': 1, 'ERROR': 2}.get(level, -1)


def _tmd_as_health_state(tmd: TmdHealthState, fit: DecayFit) -> HealthState:
    """Return a deck without VEDs' state: the TMD's level and message, this passage's deck fit."""
    return HealthState(tmd.level, fit.first_frequency_hz, fit.first_frequency_sigma_hz,
                       fit.total_damping_ratio, fit.total_damping_sigma, math.nan, math.nan,
                       tmd.accepted, tmd.rejected_total, tmd.message)
