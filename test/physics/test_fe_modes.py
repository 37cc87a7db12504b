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

"""FE exports read and fitted into DeckModes, against closed forms and a numpy FE."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import eigsh

from ved_bridge_sim.physics.bridge import Bridge
from ved_bridge_sim.physics.deck_modes import simply_supported_modes
from ved_bridge_sim.physics.fe_modes import (FORMAT, load_fe_modes, MAX_BETA_H,
                                             stated_error_bound)

ROOT = Path(__file__).resolve().parents[2]
SPAN_M = 20.0
EI_N_M2 = 1.0e10
MASS_KG_PER_M = 1.5e4


def _write_export(directory, stations_m, displacements, rotations=None, *, frequencies_hz,
                  modal_masses_kg, supports_m, sensors_m, section=True, betas=None,
                  extra_yaml='', max_error=None, rotation_sign=1):
    """Write an export in the documented format (the test's own writer)."""
    n_modes = displacements.shape[1]
    header = ['station_m']
    columns = [stations_m]
    for i in range(n_modes):
        header.append(f'mode_{i + 1}_displacement_m')
        columns.append(displacements[:, i])
        if rotations is not None:
            header.append(f'mode_{i + 1}_rotation_rad')
            columns.append(rotations[:, i])
    rows = [','.join(header)] + [','.join(repr(float(c[r])) for c in columns)
                                 for r in range(stations_m.size)]
    (directory / 'shapes.csv').write_text('# written by the test\n' + '\n'.join(rows) + '\n')
    lines = [f'format: {FORMAT}', 'name: test deck', 'shapes_csv: shapes.csv',
             f'support_positions_m: {[float(s) for s in supports_m]}',
             f'sensor_positions_m: {[float(s) for s in sensors_m]}']
    if rotations is not None:
        lines.append(f'rotation_sign: {rotation_sign}')
    if max_error is not None:
        lines.append(f'max_relative_fit_error: {max_error!r}')
    if section:
        lines += ['section:', f'  bending_stiffness_n_m2: {EI_N_M2!r}',
                  f'  mass_per_length_kg_per_m: {MASS_KG_PER_M!r}']
    lines.append('modes:')
    for i in range(n_modes):
        lines += [f'  - frequency_hz: {float(frequencies_hz[i])!r}',
                  '    damping_ratio: 0.02',
                  f'    modal_mass_kg: {float(modal_masses_kg[i])!r}']
        if betas is not None:
            lines.append(f'    wavenumber_per_m: {float(betas[i])!r}')
    path = directory / 'deck.yaml'
    path.write_text('\n'.join(lines) + '\n' + extra_yaml)
    return path


def _beam_frequency_hz(beta_per_m):
    # omega = beta^2 sqrt(EI / m)
    return beta_per_m ** 2 * math.sqrt(EI_N_M2 / MASS_KG_PER_M) / (2.0 * math.pi)


def _integral(shape, order=12):
    """Integral of phi over the deck by Gauss-Legendre on every piece (not the basis' form)."""
    nodes, weights = np.polynomial.legendre.leggauss(order)
    breaks = shape.breaks_m
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        x = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        total += 0.5 * (b - a) * float(weights @ shape.values(x))   # nodes inside (a, b)
    return total


# ------------------------------------------------------------------ simply supported

@pytest.mark.parametrize('n_stations', [11, 21, 41])
@pytest.mark.parametrize('with_rotations', [True, False])
def test_simply_supported_export_is_fitted_back_exactly(tmp_path, n_stations, with_rotations):
    bridge = Bridge('test', SPAN_M, EI_N_M2, MASS_KG_PER_M, 0.02)
    n_modes = 3
    reference = simply_supported_modes(bridge, n_modes)
    x = np.linspace(0.0, SPAN_M, n_stations)
    i = np.arange(1, n_modes + 1)
    beta = i * math.pi / SPAN_M
    # phi_i = sin(i pi x / L), phi_i' = (i pi / L) cos(i pi x / L)
    w = np.sin(np.outer(x, beta))
    theta = beta * np.cos(np.outer(x, beta)) if with_rotations else None
    path = _write_export(tmp_path, x, w, theta, frequencies_hz=reference.frequencies_hz,
                         modal_masses_kg=reference.modal_masses_kg, supports_m=[0.0, SPAN_M],
                         sensors_m=[0.5 * SPAN_M])
    fe = load_fe_modes(path)
    deck = fe.deck_modes
    points = np.random.default_rng(7).uniform(0.0, SPAN_M, 1000)
    assert np.max(np.abs(deck.shape_matrix(points) - reference.shape_matrix(points))) < 1e-12
    for n, shape in enumerate(deck.shapes, start=1):
        # integral_0^L sin(n pi x / L) dx = L (1 - cos n pi) / (n pi)
        exact = SPAN_M * (1.0 - math.cos(n * math.pi)) / (n * math.pi)
        assert abs(_integral(shape) - exact) < 1e-12
        assert abs(shape.wavenumber_per_m - n * math.pi / SPAN_M) < 1e-14 * n
    np.testing.assert_allclose(deck.frequencies_hz, reference.frequencies_hz, rtol=1e-15)
    np.testing.assert_allclose(deck.modal_masses_kg, reference.modal_masses_kg, rtol=1e-15)
    assert deck.n_modes == n_modes and deck.breaks_m.size == n_stations
    assert np.array_equal(deck.span_lengths_m, [SPAN_M])
    assert fe.fit_error.rotations_given == (with_rotations,) * n_modes
    # exact to rounding: the stated error is the rounding floor
    assert np.all(fe.fit_error.relative_error_bounds < 1e-12)
    assert 'FE export' in deck.source and 'stated error' in deck.source


# ------------------------------------------------------------------ two-span continuous

def _two_span_modes(x, span_m):
    """Return the first two modes of two equal continuous spans and slopes (closed form)."""
    # antisymmetric: each span as simply supported, beta L = pi, phi = sin(beta x)
    beta_1 = math.pi / span_m
    w1, s1 = np.sin(beta_1 * x), beta_1 * np.cos(beta_1 * x)
    # symmetric: propped cantilever on each span, tan(beta L) = tanh(beta L)
    lam = brentq(lambda z: math.tan(z) - math.tanh(z), 3.8, 4.0)
    assert abs(lam - 3.9266) < 1e-4
    beta_2 = lam / span_m
    ratio = math.sin(lam) / math.sinh(lam)
    u = np.where(x <= span_m, x, 2.0 * span_m - x)        # mirrored on the second span
    sign = np.where(x <= span_m, 1.0, -1.0)
    w2 = np.sin(beta_2 * u) - ratio * np.sinh(beta_2 * u)
    s2 = sign * beta_2 * (np.cos(beta_2 * u) - ratio * np.cosh(beta_2 * u))
    return np.array([beta_1, beta_2]), np.stack([w1, w2], 1), np.stack([s1, s2], 1)


@pytest.mark.parametrize('with_rotations', [True, False])
@pytest.mark.parametrize('use_section', [True, False])
def test_two_span_continuous_export_is_fitted_back(tmp_path, with_rotations, use_section):
    x = np.linspace(0.0, 2.0 * SPAN_M, 41)
    betas, w, theta = _two_span_modes(x, SPAN_M)
    path = _write_export(tmp_path, x, w, theta if with_rotations else None,
                         frequencies_hz=_beam_frequency_hz(betas), modal_masses_kg=[1e5, 1e5],
                         supports_m=[0.0, SPAN_M, 2.0 * SPAN_M],
                         sensors_m=[0.5 * SPAN_M, 1.5 * SPAN_M], section=use_section,
                         betas=None if use_section else betas)
    deck = load_fe_modes(path).deck_modes
    points = np.random.default_rng(3).uniform(0.0, 2.0 * SPAN_M, 1000)
    _, truth, truth_slope = _two_span_modes(points, SPAN_M)
    assert np.max(np.abs(deck.shape_matrix(points) - truth)) < 1e-10
    assert np.max(np.abs(deck.shape_matrix(points, 1) - truth_slope)) < 1e-10
    np.testing.assert_allclose(deck.span_lengths_m, [SPAN_M, SPAN_M])


# ------------------------------------------------------------------ a non-uniform beam

def _stepped_beam_fe(n_elements, length_m, step_nodes, stiffness_ratio, n_modes):
    """
    Simply supported beam with EI stepped on [step_nodes], Hermite cubic elements (numpy).

    Return the nodes [m], the mode shapes and slopes at the nodes (max |w| = 1), the
    frequencies [Hz], the modal masses [kg] and a function giving a mode's w at any points
    (the elements' Hermite interpolation).
    """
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
        ei = EI_N_M2 * (stiffness_ratio if step_nodes[0] <= e < step_nodes[1] else 1.0)
        dofs = slice(2 * e, 2 * e + 4)
        stiffness[dofs, dofs] += ei * k_e
        mass[dofs, dofs] += m_e
    free = np.setdiff1d(np.arange(size), [0, size - 2])     # w = 0 at both supports
    # the lowest modes by shift-invert about 0 (the banded matrices as sparse)
    eigenvalues, vectors = eigsh(csc_matrix(stiffness[np.ix_(free, free)]), k=n_modes,
                                 M=csc_matrix(mass[np.ix_(free, free)]), sigma=0.0,
                                 which='LM')
    order = np.argsort(eigenvalues)
    eigenvalues, vectors = eigenvalues[order], vectors[:, order]
    full = np.zeros((size, n_modes))
    full[free] = vectors
    w, theta = full[0::2], full[1::2]
    scale = np.max(np.abs(w), axis=0)
    w, theta, full = w / scale, theta / scale, full / scale
    modal_masses = np.einsum('ij,ik,kj->j', full, mass, full)

    def shape_at(points, mode):
        e = np.clip((points // h).astype(int), 0, n_elements - 1)
        s = (points - nodes[e]) / h
        n1, n2 = 1 - 3 * s ** 2 + 2 * s ** 3, h * (s - 2 * s ** 2 + s ** 3)
        n3, n4 = 3 * s ** 2 - 2 * s ** 3, h * (s ** 3 - s ** 2)
        return (n1 * w[e, mode] + n2 * theta[e, mode] + n3 * w[e + 1, mode]
                + n4 * theta[e + 1, mode])

    return nodes, w, theta, np.sqrt(eigenvalues) / (2 * math.pi), modal_masses, shape_at


def _stepped_exports(tmp_path, steps, stiffness_ratio, with_rotations, declared,
                     station_counts):
    """Export the stepped beam's modes at coarse stations; the fits and the dense errors."""
    length = 30.0
    n_elements = 192
    nodes, w, theta, frequencies, masses, shape_at = _stepped_beam_fe(
        n_elements, length, steps, stiffness_ratio, 3)
    points = np.random.default_rng(11).uniform(0.0, length, 4000)
    stated, true = [], []
    for n_stations in station_counts:
        # a regular grid and a station at each change of section (an FE has a node there)
        pick = np.union1d(np.arange(0, n_elements + 1, n_elements // (n_stations - 1)), steps)
        directory = tmp_path / str(n_stations)
        directory.mkdir()
        changes = f'section_change_positions_m: {[float(nodes[j]) for j in steps]}\n'
        path = _write_export(directory, nodes[pick], w[pick],
                             theta[pick] if with_rotations else None,
                             frequencies_hz=frequencies, modal_masses_kg=masses,
                             supports_m=[0.0, length], sensors_m=[0.5 * length],
                             max_error=0.5, extra_yaml=changes if declared else '')
        fe = load_fe_modes(path)
        stated.append(fe.fit_error.error_bounds)
        true.append([np.max(np.abs(fe.deck_modes.shapes[i].values(points)
                                   - shape_at(points, i))) for i in range(3)])
    return np.array(stated), np.array(true)


@pytest.mark.parametrize('steps, stiffness_ratio', [((67, 115), 3.0), ((20, 150), 0.4),
                                                    ((33, 97), 5.0)])
@pytest.mark.parametrize('with_rotations', [True, False])
def test_stepped_beam_error_bound_holds_is_tight_and_shrinks(tmp_path, steps, stiffness_ratio,
                                                             with_rotations):
    # EI stepped between two FE nodes off the regular grid, the changes declared
    counts = (13, 25, 49, 97) if with_rotations else (49, 97, 193)
    stated, true = _stepped_exports(tmp_path, steps, stiffness_ratio, with_rotations, True,
                                    counts)
    # the shapes are not in the basis (no single beta fits them)...
    assert np.all(true > 1e-11)
    # ...the stated bound holds on the dense points and is not vacuous...
    assert np.all(true <= stated), (true, stated)
    assert np.all(stated < 100.0 * true), (true, stated)
    # ...and both shrink as stations are added (O(h^4): 16 times a halving)
    assert np.all(stated[1:] < stated[:-1]) and np.all(true[1:] < true[:-1])
    assert np.all(stated[-1] < stated[0] / 30.0) and np.all(true[-1] < true[0] / 30.0)


@pytest.mark.parametrize('steps, stiffness_ratio', [((67, 115), 3.0), ((20, 150), 0.4),
                                                    ((101, 103), 10.0)])
@pytest.mark.parametrize('with_rotations', [True, False])
def test_stepped_beam_error_bound_holds_when_the_changes_are_not_declared(
        tmp_path, steps, stiffness_ratio, with_rotations):
    stated, true = _stepped_exports(tmp_path, steps, stiffness_ratio, with_rotations, False,
                                    (13, 25, 49, 97))
    assert np.all(true > 1e-11)
    assert np.all(true <= stated), (true, stated)
    # conservative (the coarse fit may straddle a change of section), never growing
    assert np.all(stated[1:] <= stated[:-1]) and stated[-1, 0] < stated[0, 0]


def test_stated_error_of_a_shape_with_the_wrong_wavenumber_holds():
    # sin(pi x / L) fitted with beta 1.5 times its own: not in the basis, a smooth error
    x = np.linspace(0.0, SPAN_M, 21)
    beta = math.pi / SPAN_M
    points = np.linspace(0.0, SPAN_M, 5001)
    from ved_bridge_sim.physics.fe_modes import fit_shape
    for slopes in (beta * np.cos(beta * x), None):
        shape = fit_shape(x, np.sin(beta * x), 1.5 * beta, slopes)
        error = np.max(np.abs(shape.values(points) - np.sin(beta * points)))
        bound = stated_error_bound(x, np.sin(beta * x), 1.5 * beta, slopes)
        assert 1e-9 < error <= bound < 100.0 * error


# ------------------------------------------------------------------ the example

def test_the_shipped_example_is_the_closed_form_it_documents():
    fe = load_fe_modes(ROOT / 'config' / 'fe_export_example' / 'deck.yaml')
    deck = fe.deck_modes
    assert deck.n_modes == 4 and np.allclose(deck.span_lengths_m, [20.0, 20.0])
    assert np.all(fe.fit_error.relative_error_bounds < 1e-12)
    # the example's first two modes are the test's closed forms, scaled
    points = np.random.default_rng(5).uniform(0.0, 40.0, 1000)
    _, truth, _ = _two_span_modes(points, 20.0)
    values = deck.shape_matrix(points)[:, :2]
    k = np.argmax(np.abs(truth), axis=0)
    scale = values[k, [0, 1]] / truth[k, [0, 1]]
    assert np.all(np.abs(scale) > 0.5)
    assert np.max(np.abs(values - scale * truth)) < 1e-10
    # antisymmetric mode: M = m (2 L) / 2 with max |phi| = 1
    assert abs(deck.modal_masses_kg[0] - 15_000.0 * 20.0) < 1e-6


# ------------------------------------------------------------------ refusals

def _valid(tmp_path, **changes):
    x = np.linspace(0.0, SPAN_M, 11)
    beta = np.array([1.0, 2.0]) * math.pi / SPAN_M
    w = np.sin(np.outer(x, beta))
    arguments = {'frequencies_hz': _beam_frequency_hz(beta), 'modal_masses_kg': [1.5e5, 1.5e5],
                 'supports_m': [0.0, SPAN_M], 'sensors_m': [0.5 * SPAN_M]}
    arguments.update(changes)
    return _write_export(tmp_path, x, w, beta * np.cos(np.outer(x, beta)), **arguments)


def _edit(path, old, new, count=1):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))


def _refused(path, *fragments):
    with pytest.raises(ValueError) as error:
        load_fe_modes(path)
    message = str(error.value)
    assert '\n' not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    return message


def test_the_valid_export_of_the_refusal_tests_loads(tmp_path):
    assert load_fe_modes(_valid(tmp_path)).deck_modes.n_modes == 2


def _csv_line(tmp_path, number):
    return (tmp_path / 'shapes.csv').read_text().splitlines()[number - 1]


@pytest.mark.parametrize('spelling', ['nan', 'inf', '-inf', 'NaN'])
def test_not_finite_in_the_csv_is_refused_at_its_line_and_column(tmp_path, spelling):
    path = _valid(tmp_path)
    line = _csv_line(tmp_path, 5)
    fields = line.split(',')
    fields[3] = spelling
    _edit(tmp_path / 'shapes.csv', line, ','.join(fields))
    _refused(path, 'shapes.csv line 5, column 4 (mode_2_displacement_m)', 'finite')


def test_not_finite_in_the_yaml_is_refused_at_its_line_and_column(tmp_path):
    path = _valid(tmp_path)
    _edit(path, 'damping_ratio: 0.02', 'damping_ratio: .nan')
    _refused(path, 'deck.yaml line', 'column 20 (modes[0].damping_ratio)', 'finite')


def test_stations_not_increasing_are_refused(tmp_path):
    path = _valid(tmp_path)
    _edit(tmp_path / 'shapes.csv', '\n8.0,', '\n3.0,')
    _refused(path, 'shapes.csv line 7, column 1 (station_m)', "below line 6's 6.0",
             'strictly increasing')


def test_duplicate_stations_are_refused(tmp_path):
    path = _valid(tmp_path)
    _edit(tmp_path / 'shapes.csv', '\n8.0,', '\n6.0,')
    _refused(path, 'shapes.csv line 7, column 1 (station_m)', 'duplicate station 6.0',
             'also at line 6')


def test_a_missing_column_is_refused(tmp_path):
    path = _valid(tmp_path)
    text = (tmp_path / 'shapes.csv').read_text().splitlines()
    # drop the second mode's displacement column everywhere
    kept = [','.join(f for k, f in enumerate(line.split(',')) if k != 3) if k_line else line
            for k_line, line in enumerate(text)]
    (tmp_path / 'shapes.csv').write_text('\n'.join(kept) + '\n')
    _refused(path, 'shapes.csv line 2', "column 'mode_2_displacement_m' is missing")


def test_an_extra_column_is_refused(tmp_path):
    path = _valid(tmp_path)
    lines = (tmp_path / 'shapes.csv').read_text().splitlines()
    lines[1] += ',mode_3_displacement_m'
    lines[2:] = [line + ',0.0' for line in lines[2:]]
    (tmp_path / 'shapes.csv').write_text('\n'.join(lines) + '\n')
    _refused(path, 'shapes.csv line 2, column 6', "unknown column 'mode_3_displacement_m'",
             '2 modes')


def test_a_row_with_a_missing_field_is_refused(tmp_path):
    path = _valid(tmp_path)
    line = _csv_line(tmp_path, 7)
    _edit(tmp_path / 'shapes.csv', line, line.rsplit(',', 1)[0])
    _refused(path, 'shapes.csv line 7: 4 fields, the header (line 2) has 5')


def test_a_mode_with_zero_shape_is_refused(tmp_path):
    path = _valid(tmp_path)
    lines = (tmp_path / 'shapes.csv').read_text().splitlines()
    for k in range(2, len(lines)):
        fields = lines[k].split(',')
        fields[3] = fields[4] = '0.0'
        lines[k] = ','.join(fields)
    (tmp_path / 'shapes.csv').write_text('\n'.join(lines) + '\n')
    _refused(path, 'shapes.csv column 4 (mode_2_displacement_m)', 'mode 2 is zero at every '
             'station (lines 3-13)')


@pytest.mark.parametrize('value', ['0.0', '-3.1'])
def test_a_non_positive_frequency_is_refused(tmp_path, value):
    path = _valid(tmp_path)
    text = path.read_text()
    first = text.split('frequency_hz: ')[1].split('\n')[0]
    _edit(path, f'frequency_hz: {first}', f'frequency_hz: {value}')
    _refused(path, 'column 19 (modes[0].frequency_hz)', 'must be positive')


@pytest.mark.parametrize('value', ['0.0', '-1.0e5'])
def test_a_non_positive_modal_mass_is_refused(tmp_path, value):
    path = _valid(tmp_path)
    _edit(path, 'modal_mass_kg: 150000.0', f'modal_mass_kg: {value}', 2)
    _refused(path, 'column 20 (modes[0].modal_mass_kg)', 'must be positive')


def test_frequencies_not_ascending_are_refused(tmp_path):
    path = _valid(tmp_path, frequencies_hz=[4.0, 3.0])
    message = _refused(path, 'column 19 (modes[1].frequency_hz)', "below modes[0]'s 4.0 Hz",
                       'ascending')
    line = int(message.split(' line ')[1].split(',')[0])
    assert path.read_text().splitlines()[line - 1].strip() == '- frequency_hz: 3.0'


@pytest.mark.parametrize('sensor', [-0.5, SPAN_M + 0.1])
def test_a_sensor_off_the_deck_is_refused(tmp_path, sensor):
    path = _valid(tmp_path, sensors_m=[10.0, sensor])
    _refused(path, 'deck.yaml line 5, column 28 (sensor_positions_m[1])', 'off the deck')


def test_a_truncated_file_is_refused(tmp_path):
    path = _valid(tmp_path)
    text = (tmp_path / 'shapes.csv').read_text()
    # cut inside the last line: no newline at the end
    (tmp_path / 'shapes.csv').write_text(text[:-7])
    _refused(path, 'shapes.csv line 13', 'ends without a newline (truncated?)')
    # cut after a whole line: the stations stop before the last support
    (tmp_path / 'shapes.csv').write_text('\n'.join(text.splitlines()[:-2]) + '\n')
    _refused(path, 'shapes.csv line 11', 'before the last support 20.0 m (truncated?)')


def test_rotations_of_the_wrong_sign_fail_the_error_bound(tmp_path):
    path = _valid(tmp_path, rotation_sign=-1)
    _refused(path, 'modes[0]', 'mode 1', 'above max_relative_fit_error 0.01',
             'column 2, mode_1_displacement_m')


def test_too_few_stations_per_half_wave_are_refused(tmp_path):
    x = np.linspace(0.0, SPAN_M, 5)
    beta = np.array([4.0]) * math.pi / SPAN_M
    path = _write_export(tmp_path, x, np.sin(np.outer(x, beta)) + 0.1,
                         frequencies_hz=_beam_frequency_hz(beta), modal_masses_kg=[1e5],
                         supports_m=[0.0, SPAN_M], sensors_m=[10.0])
    _refused(path, 'modes[0]', f'above {MAX_BETA_H}', 'export more stations')


def test_a_support_at_no_station_is_refused(tmp_path):
    path = _valid(tmp_path, supports_m=[0.0, 9.0, 20.0])
    _refused(path, 'support 2 at 9.0 m is at no station', 'line 7')


@pytest.mark.parametrize('text, fragment', [
    ('modez: []\n', "unknown key 'modez'"),
    ('name: again\n', 'duplicate key'),
])
def test_unknown_and_duplicate_yaml_keys_are_refused(tmp_path, text, fragment):
    path = _valid(tmp_path, extra_yaml=text)
    _refused(path, fragment)


def test_rotation_columns_without_their_sign_are_refused(tmp_path):
    path = _valid(tmp_path)
    _edit(path, 'rotation_sign: 1\n', '')
    _refused(path, 'deck.yaml', 'rotation columns', 'rotation_sign')


def test_a_word_in_the_csv_is_refused_at_its_line_and_column(tmp_path):
    path = _valid(tmp_path)
    line = _csv_line(tmp_path, 4)
    fields = line.split(',')
    fields[2] = 'abc'
    _edit(tmp_path / 'shapes.csv', line, ','.join(fields))
    _refused(path, 'shapes.csv line 4, column 3 (mode_1_rotation_rad)',
             "must be a number, got 'abc'")


def test_a_change_of_section_at_no_station_is_refused(tmp_path):
    path = _valid(tmp_path, extra_yaml='section_change_positions_m: [7.0]\n')
    _refused(path, 'column 30 (section_change_positions_m[0])', '7.0 m is at no station',
             'nearest 6.0 m, line 6')


def test_a_run_too_short_for_slopes_from_displacements_is_refused(tmp_path):
    x = np.linspace(0.0, 2.0 * SPAN_M, 41)
    betas, w, _ = _two_span_modes(x, SPAN_M)
    # a change of section at 2 m: three stations before it, slopes need four
    path = _write_export(tmp_path, x, w, frequencies_hz=_beam_frequency_hz(betas),
                         modal_masses_kg=[1e5, 1e5], supports_m=[0.0, SPAN_M, 2.0 * SPAN_M],
                         sensors_m=[10.0], extra_yaml='section_change_positions_m: [2.0]\n')
    _refused(path, 'modes[0]', 'mode 1', 'the run of stations 0.0 m to 2.0 m has 3 stations; '
             'without rotations every span needs at least 4')


def test_an_unknown_section_key_is_refused(tmp_path):
    path = _valid(tmp_path)
    _edit(path, '  mass_per_length_kg_per_m:', '  mass_per_length_kg_m:')
    _refused(path, "unknown key 'section.mass_per_length_kg_m'",
             "did you mean 'mass_per_length_kg_per_m'")


def test_mass_normalised_shapes_have_unit_modal_mass(tmp_path):
    path = _valid(tmp_path)
    text = path.read_text().replace('    modal_mass_kg: 150000.0\n', '')
    path.write_text(text + 'shapes_mass_normalised: true\n')
    assert np.array_equal(load_fe_modes(path).deck_modes.modal_masses_kg, [1.0, 1.0])
    path.write_text(text)
    _refused(path, 'modes[0]', "'modal_mass_kg' is missing", 'shapes_mass_normalised')


def test_a_spreadsheet_byte_order_mark_and_crlf_lines_are_read(tmp_path):
    path = _valid(tmp_path)
    csv_path = tmp_path / 'shapes.csv'
    text = csv_path.read_text()
    csv_path.write_bytes(b'\xef\xbb\xbf' + text.replace('\n', '\r\n').encode())
    (tmp_path / 'plain').mkdir()
    reference = load_fe_modes(_valid(tmp_path / 'plain'))
    read = load_fe_modes(path)
    assert np.array_equal(read.deck_modes.shapes[1].coefficients,
                          reference.deck_modes.shapes[1].coefficients)
