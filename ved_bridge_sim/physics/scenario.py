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
Scenarios: a deck, its dampers and the solver options, from presets or a YAML mapping.

The paper's two bridges ship as presets (Table 1, Table 3, Section 3.1), with and without VEDs,
under three damper conventions:

``consistent``
    The dimensionally consistent reading of Eq 8-10 (default): xi_T about 7.5 % / 8.4 %.
``paper``
    The paper calibration: the dashpot scaled so that xi_T is the paper's reported 3.86 % /
    3.89 % at its reference layout (N_d = 4, A = 0.12 m^2), the same scale for other layouts.
``printed``
    Eq 5e/9 as printed (c_D = G_C A / (h omega_b)), dimensionally inconsistent.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from .bridge import Bridge, bridge_preset, BRIDGE_PRESETS
from .continuous_beam import load_deck_file
from .dampers import symmetric_retrofit, VedMaterial, VedRetrofit
from .deck_modes import DeckModes
from .fe_modes import FORMAT as FE_FORMAT, load_fe_modes
from .fluid_dampers import (add_fluid_dampers, fluid_added_damping_ratio, FluidViscousDampers,
                            require_linear, symmetric_fluid_dampers)
from .fractional import fractional_system
from .interaction import AxleVehicle, vehicle_preset
from .modal import (build_modal_system, calibration_scale, Linearisation, ModalModel,
                    PAPER_INCLUDES_DAMPER_STIFFNESS)
from .plausibility import (BENDING_STIFFNESS_N_M2, FIRST_CIRCULAR_FREQUENCY_RAD_PER_S,
                           MASS_PER_LENGTH_KG_PER_M, N_MODES, short, SPAN_M)
from .tmd import build_tmd_system, check_station, TunedMassDamper, TUNINGS
from .track import distribution_from_mapping, LoadDistribution, NO_DISTRIBUTION
from .trains import Train
from .viaduct import MAX_SPANS, Viaduct
from .yamlio import check_keys, load_yaml
from ..config_files import resolve_config_file

CONVENTIONS = ('consistent', 'paper', 'printed')
MODELS = ('linearised', 'fractional')
# a deck scenario's refusal where a simply supported span's modal model would be built
DECK_REFUSAL = ('the scenario names a deck by its modes (deck: {name}): its modes are not a '
                'simply supported span; run it live (ved_bridge_graph --scenario) or offline '
                'with ved-bridge deck --deck {name}')


@dataclass(frozen=True)
class PaperDamperCase:
    """The paper's VED data for one bridge (Section 3.1, Table 3)."""

    eccentricity_m: float
    position_m: float
    inclination_rad: float
    loss_factor: float
    reported_total_damping_ratio: float
    storage_modulus_pa: float = 2.152e6
    fractional_order: float = 0.6
    shear_thickness_m: float = 0.025
    shear_area_m2: float = 0.12
    n_dampers: int = 4


PAPER_DAMPERS: dict[str, PaperDamperCase] = {
    'paper_bridge_1': PaperDamperCase(1.5, 2.4, 1.05, 1.14, 0.0386),
    'paper_bridge_2': PaperDamperCase(0.36, 0.776, 1.13, 1.19, 0.0389),
}


def paper_retrofit(bridge_name: str, n_dampers: Optional[int] = None,
                   shear_area_m2: Optional[float] = None) -> VedRetrofit:
    """Return the paper's optimal VED layout for a preset bridge (Table 3), G_C = eta G_E."""
    if bridge_name not in PAPER_DAMPERS:
        raise ValueError(f'no paper dampers for {bridge_name!r}: expected {list(PAPER_DAMPERS)}')
    case = PAPER_DAMPERS[bridge_name]
    bridge = bridge_preset(bridge_name)
    material = VedMaterial(case.storage_modulus_pa, case.loss_factor, case.fractional_order)
    return symmetric_retrofit(
        material, case.n_dampers if n_dampers is None else n_dampers, case.position_m,
        case.inclination_rad, case.shear_area_m2 if shear_area_m2 is None else shear_area_m2,
        case.shear_thickness_m, case.eccentricity_m, bridge.span_m)


def paper_linearisation(bridge_name: str, convention: str = 'consistent',
                        include_damper_stiffness: bool = PAPER_INCLUDES_DAMPER_STIFFNESS
                        ) -> Linearisation:
    """
    Damper linearisation of a paper bridge under one of :data:`CONVENTIONS`.

    ``paper`` computes the scale at the reference layout, so that the same scale applies to
    other shear areas and damper counts (Tables 7 and 8).

    """
    if convention not in CONVENTIONS:
        raise ValueError(f'convention must be one of {CONVENTIONS}, got {convention!r}')
    if convention == 'printed':
        return Linearisation(reading='printed', include_damper_stiffness=include_damper_stiffness)
    if convention == 'consistent':
        return Linearisation(include_damper_stiffness=include_damper_stiffness)
    scale = calibration_scale(bridge_preset(bridge_name), paper_retrofit(bridge_name),
                              PAPER_DAMPERS[bridge_name].reported_total_damping_ratio)
    return Linearisation(include_damper_stiffness=include_damper_stiffness, damping_scale=scale)


@dataclass(frozen=True)
class Scenario:
    """
    A deck with (or without) dampers, its track and how to solve it.

    Build the solver input with :meth:`modal_system`; the loads a train puts on the deck
    through the track with :meth:`deck_loads`. Beside (or instead of) the VEDs of
    ``retrofit``: a tuned mass damper ``tmd`` (:mod:`.tmd`) and fluid viscous dampers
    ``fluid_dampers`` (:mod:`.fluid_dampers`), both with the linearised model only; nonlinear
    fluid dampers (velocity_exponent < 1) have no modal model and are refused by
    :meth:`modal_system` (integrate a passage with
    :func:`.fluid_dampers.nonlinear_fluid_passage`).

    """

    bridge: Bridge
    retrofit: Optional[VedRetrofit] = None
    linearisation: Linearisation = field(default_factory=Linearisation)
    n_modes: int = 1
    model: str = 'linearised'
    description: str = ''
    track: LoadDistribution = NO_DISTRIBUTION
    vehicle: Optional[AxleVehicle] = None
    tmd: Optional[TunedMassDamper] = None
    fluid_dampers: Optional[FluidViscousDampers] = None
    # a viaduct of spans (each a Scenario, span 1 the fields above); None: one span
    viaduct: Optional[Viaduct] = None
    # a deck by its modes (continuous or an FE export): the live engine of physics.
    # deck_streaming at each sensor; ``bridge`` is then its length, n0 and section, no model
    deck: Optional[DeckModes] = None
    deck_file: str = ''

    def __post_init__(self) -> None:
        N_MODES.check(self.n_modes)
        if self.deck is not None:
            check_deck_scenario(self)
        if self.model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {short(self.model)}')
        if self.vehicle is not None and self.model != 'linearised':
            raise ValueError('vehicle: interaction needs solver.model linearised, '
                             f'got {short(self.model)}')
        for name in ('tmd', 'fluid_dampers'):
            if getattr(self, name) is not None and self.model != 'linearised':
                raise ValueError(f'{name}: needs solver.model linearised (not built with the '
                                 f'fractional damper), got {short(self.model)}')
        if self.tmd is not None:
            check_station(self.tmd.station_m, self.bridge.span_m)
            if self.vehicle is not None:
                raise ValueError('tmd: vehicle-bridge interaction is not built with a TMD '
                                 '(remove vehicle or tmd)')
        if self.fluid_dampers is not None:
            self.fluid_dampers.participation_matrix(self.bridge.span_m, 1)   # mounts checked
            if self.vehicle is not None and not self.fluid_dampers.is_linear:
                raise ValueError('fluid_dampers: vehicle-bridge interaction needs linear fluid '
                                 'dampers (velocity_exponent 1)')

    @property
    def spans(self) -> tuple['Scenario', ...]:
        """Return the spans of the deck: the viaduct's, else this scenario alone."""
        return (self,) if self.viaduct is None else tuple(self.viaduct.spans)

    @property
    def span_starts_m(self) -> tuple[float, ...]:
        """Distance from the entrance to the start of each span [m] ((0.0,) for one span)."""
        return (0.0,) if self.viaduct is None else self.viaduct.starts_m

    @property
    def has_supplementary_dampers(self) -> bool:
        """Tell whether a TMD or fluid dampers stand beside (or instead of) the VEDs."""
        return self.tmd is not None or self.fluid_dampers is not None

    def modal_system(self) -> ModalModel:
        """
        Build the linearised modal model (Eq 4 with Eq 8), with the fluid dampers and the TMD.

        Without ``tmd`` and ``fluid_dampers``: :func:`.modal.build_modal_system`. Linear fluid
        dampers add c P^T P to C (:func:`.fluid_dampers.add_fluid_dampers`); an imposed total
        damping ratio then counts their share (the VEDs' scale makes up the rest). A TMD
        couples to that model (:class:`.tmd.TmdModalSystem`, the state [q, q', u, u']).

        Raises
        ------
        ValueError
            For nonlinear fluid dampers (no modal model is exact for them).

        """
        if self.deck is not None:
            raise ValueError(DECK_REFUSAL.format(name=self.deck_file or self.deck.name))
        lin = self.linearisation
        fluid = self.fluid_dampers
        if fluid is not None:
            require_linear(fluid)
        if fluid is not None and lin.imposed_total_damping_ratio is not None and \
                self.retrofit is not None:
            p = fluid.participation_matrix(self.bridge.span_m, 1)
            share = fluid_added_damping_ratio(self.bridge.modal_mass_kg,
                                              self.bridge.circular_frequency_rad_per_s(1),
                                              fluid, p)
            rest = lin.imposed_total_damping_ratio - share
            if rest < self.bridge.damping_ratio:
                raise ValueError(
                    f'imposed_total_damping_ratio {lin.imposed_total_damping_ratio} is below '
                    f'the structural damping ratio {self.bridge.damping_ratio} plus the fluid '
                    f"dampers' {share:.4g}")
            lin = replace(lin, imposed_total_damping_ratio=rest)
        system = build_modal_system(self.bridge, self.retrofit, lin, self.n_modes)
        if fluid is not None:
            system = add_fluid_dampers(system, fluid)
        if self.tmd is not None:
            return build_tmd_system(system, self.tmd)
        return system

    def solver_system(self) -> ModalModel:
        """
        Build the system the solvers integrate for this scenario's ``model``.

        ``linearised``: :meth:`modal_system` (with a TMD and fluid dampers if any).
        ``fractional``: the modal model augmented with the diffusive representation of
        c D^alpha (:mod:`.fractional`); every function of :mod:`.solver` (peaks, time
        histories, envelopes, the streaming engine) accepts both.

        """
        if self.model == 'fractional':
            return fractional_system(self)
        return self.modal_system()

    @property
    def span_lengths_m(self) -> tuple[float, ...]:
        """Return the length of every span [m]: the deck's spans, else each span's."""
        if self.deck is not None:
            return tuple(float(x) for x in self.deck.span_lengths_m)
        return tuple(float(s.bridge.span_m) for s in self.spans)

    def deck_loads(self, train: Train) -> Train:
        """``train``'s loads as the track spreads them on the deck (:mod:`.track`)."""
        return self.track.apply(train)

    def without_dampers(self) -> 'Scenario':
        """Return the same deck before retrofitting (no VEDs, no TMD, no fluid dampers)."""
        suffix = ' (no dampers)' if self.has_supplementary_dampers else ' (no VEDs)'
        return replace(self, retrofit=None, tmd=None, fluid_dampers=None,
                       description=self.description + suffix)


def check_deck_scenario(scenario: Scenario) -> None:
    """
    Refuse what a deck scenario cannot take, with a one-line reason (ValueError).

    The DeckModes solvers (:mod:`.deck_solver`, :mod:`.deck_streaming`) take the bare deck
    under point loads: no VEDs, TMD or fluid dampers, no fractional model, no vehicle, no
    viaduct, no load distribution; every damping ratio in (0, 1) (the live engine's
    particular solutions); one sensor per span, sensor k on span k (each span's stream is
    judged with that span's limits).

    """
    deck = scenario.deck
    name = scenario.deck_file or deck.name
    for field_name, what in (('retrofit', 'VEDs (dampers)'), ('tmd', 'a TMD'),
                             ('fluid_dampers', 'fluid dampers')):
        if getattr(scenario, field_name) is not None:
            raise ValueError(f'deck {name}: {what} are not built on a deck given by its modes '
                             '(its solvers take the bare deck): remove them or use a simply '
                             'supported bridge')
    if scenario.vehicle is not None:
        raise ValueError(f'deck {name}: vehicle-bridge interaction is not built for a deck '
                         'given by its modes: remove vehicle')
    if scenario.viaduct is not None:
        raise ValueError(f'deck {name}: a viaduct is of simply supported spans; a continuous '
                         'deck is one deck file: remove viaduct or deck')
    if scenario.model != 'linearised':
        raise ValueError(f'deck {name}: solver.model must be linearised (the fractional '
                         f'damper is not built on a DeckModes deck), got {short(scenario.model)}')
    if scenario.track.kind != 'none':
        raise ValueError(f'deck {name}: track.load_distribution must be none (the DeckModes '
                         f'solvers take point loads), got {short(scenario.track.kind)}')
    xi = deck.damping_ratios
    if not all(0.0 < x < 1.0 for x in xi):
        raise ValueError(f'deck {name}: every damping ratio must be in (0, 1) for the exact '
                         f'live engine, got {[float(x) for x in xi]}')
    spans = np.asarray(deck.span_lengths_m, dtype=float)
    supports = deck.breaks_m[0] + np.concatenate([[0.0], np.cumsum(spans)])
    sensors = deck.sensor_positions_m
    if sensors.size != spans.size or not np.all(
            (sensors >= supports[:-1]) & (sensors <= supports[1:])):
        raise ValueError(f'deck {name}: one sensor per span, sensor k on span k (each span is '
                         f'judged with its own limits): spans between supports '
                         f'{supports.tolist()} m, sensors {sensors.tolist()} m')


def paper_scenario(bridge_name: str, with_dampers: bool = True, convention: str = 'paper',
                   n_modes: int = 1,
                   include_damper_stiffness: bool = PAPER_INCLUDES_DAMPER_STIFFNESS,
                   n_dampers: Optional[int] = None,
                   shear_area_m2: Optional[float] = None) -> Scenario:
    """
    One of the paper's cases: bridge 1 or 2 of Table 1, with its Table 3 VEDs or without.

    Defaults follow the paper's tables: first mode only, damper stiffness left out.

    """
    bridge = bridge_preset(bridge_name)
    if not with_dampers:
        return Scenario(bridge, None, Linearisation(), n_modes, description=f'{bridge_name}')
    retrofit = paper_retrofit(bridge_name, n_dampers, shear_area_m2)
    lin = paper_linearisation(bridge_name, convention, include_damper_stiffness)
    return Scenario(bridge, retrofit, lin, n_modes,
                    description=f'{bridge_name} with {retrofit.n_dampers} VEDs ({convention})')


# ---------------------------------------------------------------------------- YAML / mappings

_BRIDGE_FIELDS = {
    'span_m': float, 'bending_stiffness_n_m2': float, 'mass_per_length_kg_per_m': float,
    'damping_ratio': float, 'first_circular_frequency_rad_per_s': float, 'deck_type': str,
    'name': str,
}
_BRIDGE_BOUNDS = {'span_m': SPAN_M, 'bending_stiffness_n_m2': BENDING_STIFFNESS_N_M2,
                  'mass_per_length_kg_per_m': MASS_PER_LENGTH_KG_PER_M,
                  'first_circular_frequency_rad_per_s': FIRST_CIRCULAR_FREQUENCY_RAD_PER_S}
_FREQUENCY_FIELDS = ('span_m', 'bending_stiffness_n_m2', 'mass_per_length_kg_per_m')
_TOP_KEYS = ('description', 'bridge', 'damping', 'dampers', 'solver', 'track', 'vehicle', 'tmd',
             'fluid_dampers', 'viaduct', 'deck')
# what a deck scenario may set beside ``deck`` (the deck file gives the deck and its damping)
_DECK_SCENARIO_KEYS = ('description', 'deck', 'track')
# a viaduct's own keys, and what each of its spans may set (the rest is shared)
_VIADUCT_KEYS = ('spans', 'gaps_m')
_SPAN_KEYS = ('bridge', 'damping', 'dampers', 'solver', 'tmd', 'fluid_dampers')
_TMD_KEYS = ('station_m', 'mass_ratio', 'mass_kg', 'tuning', 'frequency_ratio', 'damping_ratio')
_TMD_TUNINGS = TUNINGS + ('optimised',)
_FLUID_KEYS = ('n_dampers', 'position_m', 'inclination_rad', 'eccentricity_m',
               'damping_coefficient_n_s_per_m', 'velocity_exponent')
_FLUID_REQUIRED = _FLUID_KEYS[:-1]
_DAMPING_KEYS = ('source', 'with_interaction')
_SOLVER_KEYS = ('n_modes', 'model', 'convention', 'include_damper_stiffness',
                'include_fractional_storage', 'imposed_total_damping_ratio')
_DAMPER_KEYS = ('n_dampers', 'position_m', 'inclination_rad', 'shear_area_m2',
                'shear_thickness_m', 'eccentricity_m', 'storage_modulus_pa', 'loss_factor',
                'fractional_order')
_VEHICLE_FIELDS = ('wheel_mass_kg', 'bogie_mass_kg', 'body_mass_kg', 'primary_stiffness_n_per_m',
                   'primary_damping_n_s_per_m', 'secondary_stiffness_n_per_m',
                   'secondary_damping_n_s_per_m')
_VEHICLE_KEYS = ('model',) + _VEHICLE_FIELDS


def scenario_from_mapping(data: Mapping[str, Any], source: str = 'scenario') -> Scenario:
    """
    Build a scenario from a mapping (a parsed YAML file).

    Keys
    ----
    ``bridge``: a preset name, or a mapping with ``preset`` and/or the :class:`Bridge` fields;
    ``damping``: ``{source: given|en1991, with_interaction: bool}`` (default given);
    ``dampers``: absent or null for none, ``paper`` for the paper's layout, or a mapping with
    ``n_dampers, position_m, inclination_rad, shear_area_m2, shear_thickness_m,
    eccentricity_m, storage_modulus_pa, loss_factor, fractional_order`` (optionally
    ``loss_modulus_pa``); ``solver``: ``{n_modes: int | 'eurocode', convention:
    consistent|paper|printed, include_damper_stiffness, include_fractional_storage,
    imposed_total_damping_ratio, model: linearised|fractional}``; ``track``:
    ``{load_distribution: none|sleepers|sleepers_ballast, sleeper_spacing_m, ballast_depth_m,
    sleeper_width_m}`` (EN 1991-2 6.3.6, :func:`.track.distribution_from_mapping`; default
    none); ``vehicle``: absent or null for moving forces, else ``{model: ice3|moving_force}``
    with optional per-axle overrides (``wheel_mass_kg``, ``bogie_mass_kg``, ``body_mass_kg``,
    ``primary_stiffness_n_per_m``, ...) for vehicle-bridge interaction (:mod:`.interaction`;
    offline commands only; the wheels are point contacts, so not with a load distribution);
    ``tmd``: absent or null for none, else ``{station_m, mass_ratio | mass_kg, tuning:
    den_hartog|given, frequency_ratio, damping_ratio}`` (:class:`.tmd.TunedMassDamper`;
    den_hartog, the default, takes no ratios, given takes both; ``optimised`` is refused with
    how to get it); ``fluid_dampers``: absent or null for none, else ``{n_dampers,
    position_m, inclination_rad, eccentricity_m, damping_coefficient_n_s_per_m,
    velocity_exponent}`` (the VEDs' symmetric layout, :mod:`.fluid_dampers`; exponent default
    1, linear). Both need solver.model linearised and no vehicle (linear fluid dampers do
    take a vehicle).

    ``viaduct``: absent or null for one span, else ``{spans: [...], gaps_m: [...]}``: spans
    end to end (:class:`.viaduct.Viaduct`), each a preset name or a mapping of its own
    ``bridge, damping, dampers, solver, tmd, fluid_dampers`` (the top-level ``damping`` and
    ``solver`` are the defaults of every span, ``track`` is shared); ``gaps_m`` one clear
    distance >= 0 [m] between each two spans (default 0). Not with a top-level ``bridge``,
    ``dampers``, ``tmd``, ``fluid_dampers`` or a ``vehicle``. The scenario is span 1's, with
    the viaduct in :attr:`Scenario.viaduct`.

    ``deck``: absent or null for a simply supported span, else the name or path of a deck
    file (beside the scenario file, else :func:`..config_files.resolve_config_file`): a
    continuous-beam deck file (:func:`.continuous_beam.load_deck_file`) or an FE export
    (``format: ved-bridge fe modes v1``, :func:`.fe_modes.load_fe_modes`). The scenario then
    holds its DeckModes (:attr:`Scenario.deck`) and takes only ``description`` and
    ``track`` (none) beside it; :func:`check_deck_scenario` says what else it refuses.

    Every key is checked: an unknown one (a typo) is an error naming the nearest valid key.

    Raises
    ------
    ValueError
        Naming the unknown, missing or ill-typed field, its value and the source.

    """
    if not isinstance(data, Mapping):
        raise ValueError(f'{source}: expected a mapping, got {type(data).__name__}')
    check_keys(data, _TOP_KEYS, '', source)
    if data.get('deck') is not None:
        return _deck_scenario_from(data, source)
    if data.get('viaduct') is not None:
        return _viaduct_from(data, source)
    bridge = _bridge_from(data.get('bridge', 'paper_bridge_1'), source)
    damping = _section(data, 'damping', _DAMPING_KEYS, source)
    damping_source = damping.get('source', 'given')
    if damping_source == 'en1991':
        bridge = bridge.with_damping_ratio(bridge.en1991_damping_ratio(_bool(
            damping.get('with_interaction', True), 'damping.with_interaction', source)))
    elif damping_source != 'given':
        raise ValueError(f'{source}: damping.source must be given or en1991, '
                         f'got {short(damping_source)}')
    solver = _section(data, 'solver', _SOLVER_KEYS, source)
    n_modes = solver.get('n_modes', 1)
    if n_modes == 'eurocode':
        n_modes = N_MODES.check(bridge.eurocode_mode_count(),
                                f'{source}: solver.n_modes (eurocode cut-off of this bridge)')
    elif (isinstance(n_modes, bool) or not isinstance(n_modes, int)
          or not N_MODES.low <= n_modes <= N_MODES.high):
        raise ValueError(f'{source}: solver.n_modes must be a positive integer '
                         f'{N_MODES.rule()} or "eurocode", got {short(n_modes)}')
    model = solver.get('model', 'linearised')
    if model not in MODELS:
        raise ValueError(f'{source}: solver.model must be linearised or fractional, '
                         f'got {short(model)}')
    convention = solver.get('convention', 'consistent')
    if convention not in CONVENTIONS:
        raise ValueError(f'{source}: solver.convention must be one of {CONVENTIONS}, '
                         f'got {short(convention)}')
    stiffness = _bool(solver.get('include_damper_stiffness',
                                 Linearisation().include_damper_stiffness),
                      'solver.include_damper_stiffness', source)
    storage = _bool(solver.get('include_fractional_storage', False),
                    'solver.include_fractional_storage', source)
    imposed = solver.get('imposed_total_damping_ratio')
    if imposed is not None:
        imposed = _float(imposed, 'solver.imposed_total_damping_ratio', source)

    dampers = data.get('dampers')
    retrofit = None
    if dampers == 'paper':
        retrofit = paper_retrofit(bridge.name if bridge.name in PAPER_DAMPERS else
                                  _require_preset(data, source))
    elif isinstance(dampers, Mapping):
        retrofit = _retrofit_from(dampers, bridge, source)
    elif dampers not in (None, False, 'none'):
        raise ValueError(f'{source}: dampers must be null, "paper" or a mapping, '
                         f'got {short(dampers)}')

    if retrofit is not None and convention == 'paper':
        preset = bridge.name if bridge.name in PAPER_DAMPERS else _require_preset(data, source)
        lin = replace(paper_linearisation(preset, 'paper', stiffness),
                      include_fractional_storage=storage)
    else:
        lin = Linearisation(reading='printed' if convention == 'printed' else 'consistent',
                            include_damper_stiffness=stiffness,
                            include_fractional_storage=storage,
                            imposed_total_damping_ratio=imposed)
    if imposed is not None:
        lin = replace(lin, imposed_total_damping_ratio=imposed)
    description = data.get('description', source)
    if not isinstance(description, str):
        raise ValueError(f'{source}: description must be text, got {short(description)}')
    track = distribution_from_mapping(data.get('track'), source)
    vehicle = _vehicle_from(data.get('vehicle'), source)
    if vehicle is not None and model != 'linearised':
        raise ValueError(f'{source}: vehicle needs solver.model linearised (interaction is not '
                         f'built for the fractional damper), got {short(model)}')
    if vehicle is not None and track.kind != 'none':
        raise ValueError(f'{source}: vehicle needs track.load_distribution none (the '
                         f'interaction model has point wheel contacts), got '
                         f'{short(track.kind)}')
    tmd = _tmd_from(data.get('tmd'), bridge, source)
    fluid = _fluid_from(data.get('fluid_dampers'), bridge, source)
    for name, value in (('tmd', tmd), ('fluid_dampers', fluid)):
        if value is not None and model != 'linearised':
            raise ValueError(f'{source}: {name} needs solver.model linearised (not built with '
                             f'the fractional damper), got {short(model)}')
    if tmd is not None and vehicle is not None:
        raise ValueError(f'{source}: tmd: vehicle-bridge interaction is not built with a TMD '
                         '(remove vehicle or tmd)')
    if fluid is not None and vehicle is not None and not fluid.is_linear:
        raise ValueError(f'{source}: fluid_dampers.velocity_exponent must be 1 with a vehicle '
                         f'(interaction is linear), got {short(fluid.velocity_exponent)}')
    return Scenario(bridge, retrofit, lin, n_modes, model, description=description[:200],
                    track=track, vehicle=vehicle, tmd=tmd, fluid_dampers=fluid)


def _viaduct_from(data: Mapping[str, Any], source: str) -> Scenario:
    """Build the scenario of a ``viaduct`` section: span 1's, with every span in its viaduct."""
    spec = data['viaduct']
    if not isinstance(spec, Mapping):
        raise ValueError(f'{source}: viaduct must be a mapping with spans and gaps_m, '
                         f'got {short(spec)}')
    check_keys(spec, _VIADUCT_KEYS, 'viaduct', source)
    for key in ('bridge', 'dampers', 'tmd', 'fluid_dampers', 'vehicle'):
        if data.get(key) is not None:
            raise ValueError(f'{source}: {key} is per span with a viaduct (viaduct.spans), or '
                             f'refused (vehicle: interaction is not built for a viaduct); '
                             f'remove the top-level {key}')
    spans = spec.get('spans')
    if not isinstance(spans, list) or not 1 <= len(spans) <= MAX_SPANS:
        raise ValueError(f'{source}: viaduct.spans must be a list of 1 to {MAX_SPANS} spans, '
                         f'got {short(spans)}')
    gaps = spec.get('gaps_m', [0.0] * (len(spans) - 1))
    if not isinstance(gaps, list) or len(gaps) != len(spans) - 1:
        raise ValueError(f'{source}: viaduct.gaps_m must be a list of {len(spans) - 1} '
                         f'gaps [m] (one between each two spans), got {short(gaps)}')
    gaps_m = tuple(_float(g, f'viaduct.gaps_m[{k}]', source) for k, g in enumerate(gaps))
    description = data.get('description', source)
    if not isinstance(description, str):
        raise ValueError(f'{source}: description must be text, got {short(description)}')
    shared = {key: data[key] for key in ('damping', 'solver', 'track') if key in data}
    built = []
    for k, span in enumerate(spans, start=1):
        where = f'{source}: viaduct.spans[{k - 1}]'
        if isinstance(span, str):
            span = {'bridge': span}
        if not isinstance(span, Mapping):
            raise ValueError(f'{where} must be a preset name or a mapping, got {short(span)}')
        check_keys(span, _SPAN_KEYS, f'viaduct.spans[{k - 1}]', source)
        mapping = {**shared, **span, 'description': f'{description[:150]}: span {k}'}
        built.append(scenario_from_mapping(mapping, where))
    try:
        viaduct = Viaduct(tuple(built), gaps_m)
    except ValueError as error:
        raise ValueError(f'{source}: viaduct: {error}') from None
    return replace(built[0], description=description[:200], viaduct=viaduct)


def _deck_file_path(name: Any, source: str) -> Path:
    """Return the deck file of a scenario: beside the scenario file, else a config file."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f'{source}: deck must be the name or path of a deck file (a '
                         f'continuous-beam deck file or an FE export), got {short(name)}')
    beside = Path(source).parent / name
    if Path(source).is_file() and not Path(name).is_absolute() and beside.is_file():
        return beside
    try:
        return resolve_config_file(name, 'deck file')
    except ValueError as error:
        raise ValueError(f'{source}: deck: {error}') from None


def _deck_scenario_from(data: Mapping[str, Any], source: str) -> Scenario:
    """Build the scenario of a ``deck`` key: the deck by its modes, its bridge its summary."""
    for key in _TOP_KEYS:
        if key not in _DECK_SCENARIO_KEYS and data.get(key) is not None:
            why = {'bridge': 'the deck file gives the deck', 'damping': 'the deck file gives '
                   'its damping', 'solver': 'the deck file gives its modes; the model is the '
                   'linear one', 'vehicle': 'interaction is not built for a deck given by its '
                   'modes', 'viaduct': 'a viaduct is of simply supported spans; a continuous '
                   'deck is one deck file'}.get(key, 'not built on a deck given by its modes: '
                                                'its solvers take the bare deck')
            raise ValueError(f'{source}: {key} is not taken with deck ({why}): remove {key}')
    path = _deck_file_path(data['deck'], source)
    spec = load_yaml(path, 'deck file')
    try:
        if isinstance(spec, Mapping) and spec.get('format') == FE_FORMAT:
            deck = load_fe_modes(path).deck_modes
            section = spec.get('section') or {}
            ei = section.get('bending_stiffness_n_m2')
            mass = section.get('mass_per_length_kg_per_m')
            deck_type = 'prestressed_concrete'
        else:
            deck_file = load_deck_file(path)
            deck = deck_file.deck_modes()
            ei, mass = deck_file.bending_stiffness_n_m2, deck_file.mass_per_length_kg_per_m
            deck_type = deck_file.deck_type
    except ValueError as error:
        text = str(error)
        raise ValueError(text if str(path) in text else f'{source}: deck: {text}') from None
    description = data.get('description', source)
    if not isinstance(description, str):
        raise ValueError(f'{source}: description must be text, got {short(description)}')
    track = distribution_from_mapping(data.get('track'), source)
    length = deck.length_m
    omega_1 = float(deck.circular_frequencies_rad_per_s[0])
    if mass is None:            # no section: the uniform beam of the first mode's modal mass
        mass = 2.0 * float(deck.modal_masses_kg[0]) / length
    if ei is None:
        ei = mass * (omega_1 * float(max(deck.span_lengths_m)) ** 2 / math.pi ** 2) ** 2
    bridge = Bridge(name=deck.name[:100], span_m=length, bending_stiffness_n_m2=float(ei),
                    mass_per_length_kg_per_m=float(mass),
                    damping_ratio=float(deck.damping_ratios[0]),
                    first_circular_frequency_rad_per_s=omega_1, deck_type=deck_type)
    try:
        return Scenario(bridge, n_modes=min(deck.n_modes, N_MODES.high),
                        description=description[:200], track=track, deck=deck,
                        deck_file=str(data['deck']))
    except ValueError as error:
        raise ValueError(f'{source}: {error}') from None


def load_scenario(path: str | Path) -> Scenario:
    """
    Read a scenario YAML file (see :func:`scenario_from_mapping`).

    The file is read by :func:`.yamlio.load_yaml` (YAML 1.2 numbers, bounded aliases, no
    duplicate keys); every error is one line naming the file.

    """
    return scenario_from_mapping(load_yaml(path, 'scenario file'), str(path))


def _section(data: Mapping[str, Any], name: str, keys: tuple[str, ...],
             source: str) -> Mapping[str, Any]:
    section = data.get(name) or {}
    if not isinstance(section, Mapping):
        raise ValueError(f'{source}: {name} must be a mapping, got {short(section)}')
    check_keys(section, keys, name, source)
    return section


def _require_preset(data: Mapping[str, Any], source: str) -> str:
    bridge = data.get('bridge')
    name = bridge.get('preset') if isinstance(bridge, Mapping) else bridge
    if name not in PAPER_DAMPERS:
        raise ValueError(f'{source}: the paper dampers/convention need a paper bridge preset')
    return str(name)


def _preset(name: Any, what: str, source: str) -> Bridge:
    if not isinstance(name, str) or name not in BRIDGE_PRESETS:
        raise ValueError(f'{source}: {what} must be one of {", ".join(BRIDGE_PRESETS)}, '
                         f'got {short(name)}')
    return bridge_preset(name)


def _bridge_from(spec: Any, source: str) -> Bridge:
    if isinstance(spec, str):
        return _preset(spec, 'bridge', source)
    if not isinstance(spec, Mapping):
        raise ValueError(f'{source}: bridge must be a preset name or a mapping, '
                         f'got {short(spec)}')
    check_keys(spec, (*_BRIDGE_FIELDS, 'preset'), 'bridge', source)
    values: dict[str, Any] = {}
    if 'preset' in spec:
        base = _preset(spec['preset'], 'bridge.preset', source)
        values = {k: getattr(base, k) for k in _BRIDGE_FIELDS}
    for key, kind in _BRIDGE_FIELDS.items():
        if key in spec:
            values[key] = (_text(spec[key], f'bridge.{key}', source) if kind is str
                           else _float(spec[key], f'bridge.{key}', source))
    for key, bound in _BRIDGE_BOUNDS.items():
        if values.get(key) is not None:
            bound.check(values[key], f'{source}: bridge.{key}')
    omega = values.get('first_circular_frequency_rad_per_s')
    if 'preset' in spec and 'first_circular_frequency_rad_per_s' not in spec and \
            omega is not None and any(key in spec for key in _FREQUENCY_FIELDS):
        # the preset's omega_1 is its own (Table 1), which beam theory would not reproduce: a
        # changed span, EI or m scales it as omega_1 ~ sqrt(EI / m) / L^2 (else the override
        # would change nothing)
        values['first_circular_frequency_rad_per_s'] = omega * (
            base.span_m / values['span_m']) ** 2 * math.sqrt(
            values['bending_stiffness_n_m2'] / base.bending_stiffness_n_m2
            * base.mass_per_length_kg_per_m / values['mass_per_length_kg_per_m'])
        FIRST_CIRCULAR_FREQUENCY_RAD_PER_S.check(
            values['first_circular_frequency_rad_per_s'],
            f'{source}: bridge.first_circular_frequency_rad_per_s (from the overrides)')
    for key in ('span_m', 'bending_stiffness_n_m2', 'mass_per_length_kg_per_m', 'damping_ratio'):
        if key not in values:
            raise ValueError(f'{source}: bridge.{key} is missing')
    values.setdefault('name', 'custom_bridge')
    return Bridge(**values)


def _vehicle_from(spec: Any, source: str) -> Optional[AxleVehicle]:
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ValueError(f'{source}: vehicle must be null or a mapping with model, '
                         f'got {short(spec)}')
    check_keys(spec, _VEHICLE_KEYS, 'vehicle', source)
    if 'model' not in spec:
        raise ValueError(f'{source}: vehicle.model is required (ice3 or moving_force)')
    try:
        base = vehicle_preset(_text(spec['model'], 'vehicle.model', source))
        overrides = {k: _float(spec[k], f'vehicle.{k}', source)
                     for k in _VEHICLE_FIELDS if k in spec}
        return replace(base, **overrides) if overrides else base
    except ValueError as error:
        text = str(error)
        raise ValueError(text if text.startswith(source) else f'{source}: {text}') from None


def _mapping_or_none(spec: Any, name: str, source: str) -> Optional[Mapping[str, Any]]:
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ValueError(f'{source}: {name} must be null or a mapping, got {short(spec)}')
    return spec


def _named(error: ValueError, name: str, keys: tuple[str, ...], source: str) -> ValueError:
    """Prefix the record's own message with its section: ``source: name.field must ...``."""
    text = str(error)
    field_name = text.split(' ', 1)[0]
    return ValueError(f'{source}: {name}.{text}' if field_name in keys
                      else f'{source}: {name}: {text}')


def _tmd_from(spec: Any, bridge: Bridge, source: str) -> Optional[TunedMassDamper]:
    spec = _mapping_or_none(spec, 'tmd', source)
    if spec is None:
        return None
    check_keys(spec, _TMD_KEYS, 'tmd', source)
    if 'station_m' not in spec:
        raise ValueError(f'{source}: tmd.station_m is missing')
    tuning = spec.get('tuning', 'den_hartog')
    if tuning not in _TMD_TUNINGS:
        raise ValueError(f'{source}: tmd.tuning must be one of {_TMD_TUNINGS}, '
                         f'got {short(tuning)}')
    if tuning == 'optimised':
        raise ValueError(f'{source}: tmd.tuning optimised is a search over envelopes, not a '
                         'scenario setting: run physics.tmd.optimised_tmd_tuning and write its '
                         'frequency_ratio and damping_ratio here with tuning given')
    values = {key: _float(spec[key], f'tmd.{key}', source)
              for key in ('station_m', 'mass_ratio', 'mass_kg', 'frequency_ratio',
                          'damping_ratio') if key in spec}
    try:
        tmd = TunedMassDamper(tuning=tuning, **values)
        check_station(tmd.station_m, bridge.span_m)
    except ValueError as error:
        raise _named(error, 'tmd', _TMD_KEYS, source) from None
    return tmd


def _fluid_from(spec: Any, bridge: Bridge, source: str) -> Optional[FluidViscousDampers]:
    spec = _mapping_or_none(spec, 'fluid_dampers', source)
    if spec is None:
        return None
    check_keys(spec, _FLUID_KEYS, 'fluid_dampers', source)
    for key in _FLUID_REQUIRED:
        if key not in spec:
            raise ValueError(f'{source}: fluid_dampers.{key} is missing')
    n = spec['n_dampers']
    if isinstance(n, bool) or not isinstance(n, int):
        raise ValueError(f'{source}: fluid_dampers.n_dampers must be an integer, got {short(n)}')
    values = {key: _float(spec[key], f'fluid_dampers.{key}', source)
              for key in _FLUID_KEYS[1:] if key in spec}
    try:
        return symmetric_fluid_dampers(
            values['damping_coefficient_n_s_per_m'], n, values['position_m'],
            values['inclination_rad'], values['eccentricity_m'], bridge.span_m,
            values.get('velocity_exponent', 1.0))
    except ValueError as error:
        raise _named(error, 'fluid_dampers', _FLUID_KEYS, source) from None


def _retrofit_from(spec: Mapping[str, Any], bridge: Bridge, source: str) -> VedRetrofit:
    check_keys(spec, (*_DAMPER_KEYS, 'loss_modulus_pa'), 'dampers', source)
    for key in _DAMPER_KEYS:
        if key not in spec:
            raise ValueError(f'{source}: dampers.{key} is missing')
    n = spec['n_dampers']
    if isinstance(n, bool) or not isinstance(n, int):
        raise ValueError(f'{source}: dampers.n_dampers must be an integer, got {short(n)}')
    gc = spec.get('loss_modulus_pa')
    material = VedMaterial(_float(spec['storage_modulus_pa'], 'dampers.storage_modulus_pa',
                                  source),
                           _float(spec['loss_factor'], 'dampers.loss_factor', source),
                           _float(spec['fractional_order'], 'dampers.fractional_order', source),
                           None if gc is None else _float(gc, 'dampers.loss_modulus_pa', source))
    return symmetric_retrofit(
        material, n, _float(spec['position_m'], 'dampers.position_m', source),
        _float(spec['inclination_rad'], 'dampers.inclination_rad', source),
        _float(spec['shear_area_m2'], 'dampers.shear_area_m2', source),
        _float(spec['shear_thickness_m'], 'dampers.shear_thickness_m', source),
        _float(spec['eccentricity_m'], 'dampers.eccentricity_m', source), bridge.span_m)


def _float(value: Any, what: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{source}: {what} must be a finite number, got {short(value)}')
    return float(value)


def _bool(value: Any, what: str, source: str) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f'{source}: {what} must be true or false, got {short(value)}')
    return value


def _text(value: Any, what: str, source: str) -> str:
    if not isinstance(value, str) or not 0 < len(value) <= 100:
        raise ValueError(f'{source}: {what} must be a text of 1 to 100 characters, '
                         f'got {short(value)}')
    return value


__all__ = ['BRIDGE_PRESETS', 'check_deck_scenario', 'CONVENTIONS', 'DECK_REFUSAL',
           'PAPER_DAMPERS', 'Scenario', 'load_scenario',
           'paper_linearisation', 'paper_retrofit', 'paper_scenario', 'scenario_from_mapping']
