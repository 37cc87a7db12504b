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
Write config/fe_export_example/ (docs/FE_EXPORT.md) from a closed form, then read it back.

The deck: two equal continuous spans of 20 m, EI = 3.0e10 N m^2, m = 15,000 kg/m, 1 %
damping. Its first four modes in closed form (Euler-Bernoulli, pinned at the three
supports): the antisymmetric ones sin(n pi x / L) over both spans (beta L = n pi), the
symmetric ones sin(beta u) - (sin(beta L) / sinh(beta L)) sinh(beta u) on each span, u the
distance from the end support (tan(beta L) = tanh(beta L): beta L = 3.9266, 7.0686). Each
shape scaled to a largest |value| of 1 (as an FE program's "max displacement 1" export), its
modal mass m times the integral of phi^2 (Gauss-Legendre), the frequency from
omega = beta^2 sqrt(EI / m). Exported at 41 stations (1 m apart) with displacement and
rotation (rotation_sign: 1, rotation = dw/dx).

Run: ``PYTHONPATH=. python bench/make_fe_export_example.py [--check]``: writes the two files
(``--check``: compares them with the written ones instead) and prints the fitted deck's
frequencies, modal masses and stated errors.

``--accuracy`` prints what rotations and declared changes of section buy: a 30 m simply
supported beam with EI tripled on [10.47, 17.97] m (a numpy FE of 192 Hermite elements, its
own shape the truth between nodes), exported at 25 to 193 stations, fitted with or without
rotations and with the changes declared or not: the true error on 4,000 points beside the
stated bound, per mode, relative to max |phi|.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys

import numpy as np
from scipy.optimize import brentq
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import eigsh

from ved_bridge_sim.physics.fe_modes import fit_shape, FORMAT, load_fe_modes, stated_error_bound

DIRECTORY = Path(__file__).resolve().parents[1] / 'config' / 'fe_export_example'
SPAN_M = 20.0
EI_N_M2 = 3.0e10
MASS_KG_PER_M = 15_000.0
DAMPING_RATIO = 0.01
N_STATIONS = 41


def _mode(kind: str, lam: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return phi and phi' of one mode of the two equal spans (lam = beta L)."""
    beta = lam / SPAN_M
    if kind == 'antisymmetric':
        return np.sin(beta * x), beta * np.cos(beta * x)
    ratio = math.sin(lam) / math.sinh(lam)
    u = np.where(x <= SPAN_M, x, 2.0 * SPAN_M - x)
    sign = np.where(x <= SPAN_M, 1.0, -1.0)
    return (np.sin(beta * u) - ratio * np.sinh(beta * u),
            sign * beta * (np.cos(beta * u) - ratio * np.cosh(beta * u)))


def _modes() -> list[tuple[str, float]]:
    symmetric = [brentq(lambda z: math.tan(z) - math.tanh(z), a, b)
                 for a, b in ((3.8, 4.0), (7.0, 7.1))]
    return sorted([('antisymmetric', math.pi), ('antisymmetric', 2.0 * math.pi)]
                  + [('symmetric', lam) for lam in symmetric], key=lambda mode: mode[1])


def export_texts() -> tuple[str, str]:
    """Return the YAML and the CSV of the example."""
    x = np.linspace(0.0, 2.0 * SPAN_M, N_STATIONS)
    dense = np.linspace(0.0, 2.0 * SPAN_M, 40_001)
    nodes, weights = np.polynomial.legendre.leggauss(40)
    yaml_lines = [
        '# Written by bench/make_fe_export_example.py from the closed form of two equal',
        '# continuous spans (docs/FE_EXPORT.md): what an FE program would export.',
        f'format: {FORMAT}',
        'name: two continuous 20 m spans (FE export example)',
        'shapes_csv: shapes.csv',
        f'support_positions_m: [0.0, {SPAN_M!r}, {2.0 * SPAN_M!r}]',
        f'sensor_positions_m: [{0.5 * SPAN_M!r}, {1.5 * SPAN_M!r}]',
        'section:',
        f'  bending_stiffness_n_m2: {EI_N_M2:.6e}',
        f'  mass_per_length_kg_per_m: {MASS_KG_PER_M!r}',
        'rotation_sign: 1',
        'max_relative_fit_error: 0.001',
        'modes:',
    ]
    columns = [x]
    header = ['station_m']
    for i, (kind, lam) in enumerate(_modes(), start=1):
        beta = lam / SPAN_M
        scale = float(np.max(np.abs(_mode(kind, lam, dense)[0])))
        w, slope = (v / scale for v in _mode(kind, lam, x))
        integral = 0.0
        for a in (0.0, SPAN_M):
            u = a + 0.5 * SPAN_M * (nodes + 1.0)
            integral += 0.5 * SPAN_M * float(weights @ (_mode(kind, lam, u)[0] / scale) ** 2)
        frequency = beta ** 2 * math.sqrt(EI_N_M2 / MASS_KG_PER_M) / (2.0 * math.pi)
        yaml_lines += [f'  - label: {kind}, beta L = {lam:.4f}',
                       f'    frequency_hz: {frequency!r}',
                       f'    damping_ratio: {DAMPING_RATIO!r}',
                       f'    modal_mass_kg: {MASS_KG_PER_M * integral:.10g}']
        header += [f'mode_{i}_displacement_m', f'mode_{i}_rotation_rad']
        columns += [w, slope]
    rows = [','.join(header)] + [','.join(f'{c[r]:.15e}' for c in columns)
                                 for r in range(x.size)]
    csv_text = ('# Written by bench/make_fe_export_example.py: mode shapes at the stations\n'
                + '\n'.join(rows) + '\n')
    return '\n'.join(yaml_lines) + '\n', csv_text


def _stepped_beam(n_elements: int = 192, length_m: float = 30.0, steps: tuple = (67, 115),
                  ratio: float = 3.0, n_modes: int = 3):
    """Return nodes, w, theta (max |w| = 1) and the Hermite shape of a stepped-EI beam's FE."""
    h = length_m / n_elements
    nodes = np.linspace(0.0, length_m, n_elements + 1)
    k_e = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                    [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h ** 3
    m_e = MASS_KG_PER_M * h / 420.0 * np.array(
        [[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
         [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    size = 2 * (n_elements + 1)
    stiffness, mass = np.zeros((size, size)), np.zeros((size, size))
    for e in range(n_elements):
        dofs = slice(2 * e, 2 * e + 4)
        stiffness[dofs, dofs] += EI_N_M2 * (ratio if steps[0] <= e < steps[1] else 1.0) * k_e
        mass[dofs, dofs] += m_e
    free = np.setdiff1d(np.arange(size), [0, size - 2])
    values, vectors = eigsh(csc_matrix(stiffness[np.ix_(free, free)]), k=n_modes,
                            M=csc_matrix(mass[np.ix_(free, free)]), sigma=0.0, which='LM')
    full = np.zeros((size, n_modes))
    full[free] = vectors[:, np.argsort(values)]
    full /= np.max(np.abs(full[0::2]), axis=0)
    w, theta = full[0::2], full[1::2]

    def shape_at(points, mode):
        e = np.clip((points // h).astype(int), 0, n_elements - 1)
        s = (points - nodes[e]) / h
        return ((1 - 3 * s ** 2 + 2 * s ** 3) * w[e, mode]
                + h * (s - 2 * s ** 2 + s ** 3) * theta[e, mode]
                + (3 * s ** 2 - 2 * s ** 3) * w[e + 1, mode]
                + h * (s ** 3 - s ** 2) * theta[e + 1, mode])

    frequencies = np.sqrt(np.sort(values)) / (2.0 * math.pi)
    return nodes, w, theta, frequencies, shape_at


def accuracy() -> None:
    """Print the true and stated errors of the stepped beam's fits."""
    steps = (67, 115)
    nodes, w, theta, frequencies, shape_at = _stepped_beam(steps=steps)
    points = np.random.default_rng(11).uniform(0.0, nodes[-1], 4000)
    # beta from the mean section, as a user would give it
    betas = (4.0 * math.pi ** 2 * frequencies ** 2 * MASS_KG_PER_M / EI_N_M2) ** 0.25
    print('stepped beam, EI x3 on [10.47, 17.97] m: true error / stated bound, modes 1-3, '
          'relative to max |phi|')
    for n_stations in (25, 49, 97, 193):
        pick = np.union1d(np.arange(0, 193, 192 // (n_stations - 1)), steps)
        x = nodes[pick]
        for rotations in (True, False):
            for declared in (True, False):
                joints = [int(np.searchsorted(pick, j)) for j in steps] if declared else []
                cells = []
                for i in range(3):
                    slopes = theta[pick, i] if rotations else None
                    try:
                        shape = fit_shape(x, w[pick, i], betas[i], slopes, joints)
                        bound = stated_error_bound(x, w[pick, i], betas[i], slopes, joints)
                    except ValueError:
                        cells.append('     refused      ')
                        continue
                    error = np.max(np.abs(shape.values(points) - shape_at(points, i)))
                    cells.append(f'{error:.1e} / {bound:.1e}')
                print(f'  {x.size:4d} stations, {"rotations   " if rotations else "no rotations"}'
                      f', changes {"declared    " if declared else "not declared"}: '
                      + '   '.join(cells))


def main(argv: list[str] | None = None) -> int:
    """Write (or check) the example and print the fitted deck."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--check', action='store_true', help='compare, do not write')
    parser.add_argument('--accuracy', action='store_true',
                        help='print the fit errors of a stepped beam (rotations or not)')
    arguments = parser.parse_args(argv)
    if arguments.accuracy:
        accuracy()
        return 0
    yaml_text, csv_text = export_texts()
    files = {DIRECTORY / 'deck.yaml': yaml_text, DIRECTORY / 'shapes.csv': csv_text}
    if arguments.check:
        stale = [str(p) for p, text in files.items()
                 if not p.is_file() or p.read_text(encoding='utf-8') != text]
        if stale:
            print('differs from what the script writes:', ', '.join(stale))
            return 1
    else:
        DIRECTORY.mkdir(parents=True, exist_ok=True)
        for path, text in files.items():
            path.write_text(text, encoding='utf-8')
    fe = load_fe_modes(DIRECTORY / 'deck.yaml')
    deck = fe.deck_modes
    print(f'{deck.name}: {deck.n_modes} modes, {deck.breaks_m.size - 1} pieces')
    for i in range(deck.n_modes):
        print(f'  mode {i + 1}: {deck.frequencies_hz[i]:8.4f} Hz, M = '
              f'{deck.modal_masses_kg[i]:10.1f} kg, beta = '
              f'{deck.shapes[i].wavenumber_per_m:.6f} 1/m, stated error '
              f'{fe.fit_error.relative_error_bounds[i]:.1e} of max |phi|')
    print(f'source: {deck.source}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
