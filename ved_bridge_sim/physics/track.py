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
Distribution of axle loads by the rails, sleepers and ballast (EN 1991-2 6.3.6).

Two exact refinements of the moving point load, both solved in the event framework of
:mod:`.solver` (no sampling):

``sleepers``
    EN 1991-2 6.3.6.1, Figure 6.4: the rail spreads each axle load over three sleepers,
    Q/4, Q/2, Q/4 at a spacing a: exactly three point loads per axle.
``sleepers_ballast``
    The same three sleeper loads, each spread further through the ballast at 4:1 (EN 1991-2
    6.3.6.2, Figure 6.5) to the deck (the reference plane): uniformly over
    b = sleeper_width + 2 h / 4 below a sleeper of that width on a ballast depth h. A uniform
    patch is the mean of point loads over its length, so its modal force is exactly a
    sum of exponentials piecewise (:func:`.solver.patch_residues`).

``none`` keeps the point loads of Eq 5f.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from .plausibility import BALLAST_DEPTH_M, short, SLEEPER_SPACING_M, SLEEPER_WIDTH_M
from .trains import Train

DISTRIBUTIONS = ('none', 'sleepers', 'sleepers_ballast')
SLEEPER_SHARES = (0.25, 0.5, 0.25)           # EN 1991-2 6.3.6.1, Figure 6.4
BALLAST_SPREAD_RATIO = 4.0                  # EN 1991-2 6.3.6.2, Figure 6.5: 4 down to 1 across
DEFAULT_SLEEPER_SPACING_M = 0.6
TRACK_KEYS = ('load_distribution', 'sleeper_spacing_m', 'ballast_depth_m', 'sleeper_width_m')


@dataclass(frozen=True)
class LoadDistribution:
    """
    How the track spreads each axle load on the deck (EN 1991-2 6.3.6).

    Parameters
    ----------
    kind : {'none', 'sleepers', 'sleepers_ballast'}
    sleeper_spacing_m : float
        a, the distance between sleepers [m] (Figure 6.4).
    ballast_depth_m : float
        h, the ballast below the sleepers down to the deck [m] (Figure 6.5);
        ``sleepers_ballast`` only.
    sleeper_width_m : float
        Width of a sleeper's bearing face along the track [m] where the 4:1 spreading starts;
        0 (default) spreads from the sleeper's axis, the narrower (less smoothing) reading.

    """

    kind: str = 'none'
    sleeper_spacing_m: float = DEFAULT_SLEEPER_SPACING_M
    ballast_depth_m: float = 0.0
    sleeper_width_m: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise ValueError(f'load_distribution must be one of {", ".join(DISTRIBUTIONS)}, '
                             f'got {short(self.kind)}')
        SLEEPER_SPACING_M.check(self.sleeper_spacing_m)
        if self.kind == 'sleepers_ballast':
            BALLAST_DEPTH_M.check(self.ballast_depth_m)
        SLEEPER_WIDTH_M.check(self.sleeper_width_m)

    @property
    def patch_length_m(self) -> float:
        """Length b = sleeper width + 2 h / 4 [m] (Figure 6.5); 0 unless ``sleepers_ballast``."""
        if self.kind != 'sleepers_ballast':
            return 0.0
        return self.sleeper_width_m + 2.0 * self.ballast_depth_m / BALLAST_SPREAD_RATIO

    @property
    def reach_m(self) -> float:
        """
        How far ahead of an axle (and behind it) its spread load reaches [m]: a + b / 2.

        The first load of a train reaches the span reach / v before its first axle, the last
        one leaves reach / v after its last axle (0 for point loads).

        """
        if self.kind == 'none':
            return 0.0
        return self.sleeper_spacing_m + 0.5 * self.patch_length_m

    def describe(self) -> str:
        """One line for reports."""
        if self.kind == 'none':
            return 'point axle loads'
        text = f'axle loads over 3 sleepers 1/4-1/2-1/4 at {self.sleeper_spacing_m:g} m'
        if self.kind == 'sleepers_ballast':
            text += (f', each spread 4:1 through {self.ballast_depth_m:g} m of ballast over '
                     f'{self.patch_length_m:.3g} m')
        return text

    def apply(self, train: Train) -> Train:
        """
        Compute the loads this track puts on the deck for ``train``.

        ``sleepers``: each axle Q becomes Q/4, Q/2, Q/4 at -a, 0, +a (offsets from the first
        of them, so that t = 0 is still the first load reaching the span, a / v before the
        first axle); ``sleepers_ballast``: the same loads, each a uniform patch of
        :attr:`patch_length_m` starting b / 2 before its sleeper (then t = 0 is that patch's
        front edge reaching the span). ``none``: the train itself.

        """
        if self.kind == 'none':
            return train
        a = self.sleeper_spacing_m
        shifts = np.array([-a, 0.0, a])
        offsets = (train.axle_offsets_m[:, None] + shifts[None, :]).ravel()
        loads = (train.axle_loads_n[:, None] * np.array(SLEEPER_SHARES)[None, :]).ravel()
        order = np.argsort(offsets, kind='stable')
        return replace(train, axle_offsets_m=offsets[order], axle_loads_n=loads[order],
                       patch_length_m=self.patch_length_m)


NO_DISTRIBUTION = LoadDistribution()


def distribution_from_mapping(data: Any, source: str = 'scenario') -> LoadDistribution:
    """
    Read the ``track`` section of a scenario.

    ``{load_distribution: none|sleepers|sleepers_ballast, sleeper_spacing_m, ballast_depth_m,
    sleeper_width_m}``; absent or null: none.

    Raises ValueError with one line naming the key, its value and the rule.
    """
    from .yamlio import check_keys

    if data is None:
        return NO_DISTRIBUTION
    if not isinstance(data, Mapping):
        raise ValueError(f'{source}: track must be a mapping, got {short(data)}')
    check_keys(data, TRACK_KEYS, 'track', source)
    kind = data.get('load_distribution', 'none')
    if kind not in DISTRIBUTIONS:
        raise ValueError(f'{source}: track.load_distribution must be one of '
                         f'{", ".join(DISTRIBUTIONS)}, got {short(kind)}')
    if kind == 'sleepers_ballast' and 'ballast_depth_m' not in data:
        raise ValueError(f'{source}: track.ballast_depth_m is missing (needed by '
                         f'load_distribution sleepers_ballast)')
    if kind != 'sleepers_ballast':
        for key in ('ballast_depth_m', 'sleeper_width_m'):
            if key in data:
                raise ValueError(f'{source}: track.{key} needs load_distribution '
                                 f'sleepers_ballast, got load_distribution {kind}')
    values = {}
    for key, bound in (('sleeper_spacing_m', SLEEPER_SPACING_M),
                       ('ballast_depth_m', BALLAST_DEPTH_M),
                       ('sleeper_width_m', SLEEPER_WIDTH_M)):
        if key in data:
            values[key] = bound.check(data[key], f'{source}: track.{key}')
    return LoadDistribution(kind, **values)


__all__ = ['DISTRIBUTIONS', 'distribution_from_mapping', 'LoadDistribution', 'NO_DISTRIBUTION',
           'SLEEPER_SHARES', 'TRACK_KEYS']
