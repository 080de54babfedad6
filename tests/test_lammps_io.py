"""LAMMPS interop: data files in and out, the fault input script (no LAMMPS needed; the tests
that run LAMMPS are in test_lammps_runner.py)."""

import math

import numpy as np
import pytest

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.lammps import (
    demo_fault,
    fault_input_script,
    gamma_n_from_restitution,
    read_data,
    write_data,
)

KN = 2000.0


def _system(n=50, seed=1):
    """Random spheres, two bodies, with floats needing all 17 digits."""
    rng = np.random.default_rng(seed)
    return {
        "positions": np.column_stack([rng.uniform(-1, 11, n), rng.uniform(0, 10, n), rng.uniform(0.5, 9.5, n)]),
        "radii": rng.uniform(0.45, 0.55, n),
        "masses": rng.uniform(0.8, 1.2, n),
        "body_ids": rng.integers(-1, 2, n),
        "box": (10.0, 10.0 / 3.0, 0.0, 10.0),
        "velocities": rng.normal(size=(n, 3)),
        "omegas": rng.normal(size=(n, 3)),
    }


def test_data_round_trip_is_exact(tmp_path):
    system = _system()
    path = tmp_path / "x.data"
    write_data(path, **system)
    back = read_data(path)
    for key in ("positions", "radii", "body_ids", "velocities", "omegas"):
        np.testing.assert_array_equal(back[key], system[key], err_msg=key)
    # the mass goes through the density column: exact where a float density allows it
    ulps = np.abs(back["masses"] - system["masses"]) / np.spacing(system["masses"])
    assert ulps.max() <= 1 and np.mean(ulps == 0) > 0.7
    assert back["box"] == system["box"]
    np.testing.assert_array_equal(back["ids"], np.arange(1, 51))
    np.testing.assert_array_equal(back["types"], np.where(system["body_ids"] < 0, 1, system["body_ids"] + 2))
    assert back["ntypes"] == 3 and back["images"] is None


def test_unit_grains_round_trip_exactly(tmp_path):
    fault = demo_fault(plate_per_side=3, grains_per_side=2, grain_layers=2)
    write_data(tmp_path / "x.data", **fault)
    back = read_data(tmp_path / "x.data")
    np.testing.assert_array_equal(back["masses"], 1.0)
    np.testing.assert_array_equal(back["positions"], fault["positions"])
    assert back["velocities"] is None


def test_density_column_is_mass_over_volume(tmp_path):
    system = _system(n=5)
    path = tmp_path / "x.data"
    write_data(path, **system)
    lines = path.read_text().split("Atoms # sphere\n\n")[1].splitlines()[:5]
    diameter = np.array([float(line.split()[2]) for line in lines])
    density = np.array([float(line.split()[3]) for line in lines])
    np.testing.assert_array_equal(diameter, 2 * system["radii"])
    np.testing.assert_allclose(density, system["masses"] / (math.pi / 6 * diameter ** 3), rtol=1e-15)


def test_data_without_velocities_and_bad_input(tmp_path):
    system = _system(n=3)
    del system["velocities"], system["omegas"]
    path = tmp_path / "x.data"
    write_data(path, **system)
    assert "Velocities" not in path.read_text()
    assert read_data(path)["velocities"] is None
    with pytest.raises(InvalidTypeError, match="positions"):
        write_data(path, **{**system, "positions": system["positions"][:, :2]})
    with pytest.raises(InvalidTypeError, match="radii"):
        write_data(path, **{**system, "radii": system["radii"][:2]})
    with pytest.raises(InvalidParameterError, match="zlo, zhi"):
        write_data(path, **{**system, "box": (10.0, 10.0, 0.0, 1.0)})
    with pytest.raises(InvalidTypeError, match="body_ids"):
        write_data(path, **{**system, "body_ids": [0.5, 0, 0]})


def test_reads_other_atom_styles_as_error(tmp_path):
    path = tmp_path / "atomic.data"
    path.write_text("title\n\n1 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n"
                    "Masses\n\n1 1.0\n\nAtoms # atomic\n\n1 1 0.5 0.5 0.5\n")
    with pytest.raises(InvalidParameterError, match="atomic"):
        read_data(path)


def test_gamma_n_gives_the_restitution():
    gamma = gamma_n_from_restitution(KN, 0.5, 0.8)
    beta, omega0 = gamma / 2, math.sqrt(KN / 0.5)
    assert math.exp(-math.pi * beta / math.sqrt(omega0 ** 2 - beta ** 2)) == pytest.approx(0.8, rel=1e-12)
    assert gamma_n_from_restitution(KN, 0.5, 1.0) == 0.0
    with pytest.raises(InvalidParameterError, match="restitution"):
        gamma_n_from_restitution(KN, 0.5, 0.0)


def test_fault_script_text_and_bad_parameters():
    args = dict(steps=10, dt=5e-3, kn=KN, kt=2 / 7 * KN, gamma_n=9.0, gamma_t=0.0, mu=0.2, pressure=1.0,
                lx=10.0, ly=10.0, k_drive=10.0, v_drive=0.1)
    text = fault_input_script("my fault.data", top_moves_in_y=False, **args)
    assert 'read_data       "my fault.data"' in text
    assert "pair_style      gran/hooke/history 2000.0 571.4285714285714 9.0 0.0 0.2 1" in text
    assert "neigh_modify    delay 0 every 1 check yes exclude type 3 3 exclude type 2 2" in text
    assert "fix             plate top rigid/nve single force * on off on torque * off off off" in text
    assert text.index("addforce") < text.index("rigid/nve")
    assert "variable        fz_each equal -100.0/v_ntop" in text
    with pytest.raises(InvalidParameterError, match="mu"):
        fault_input_script("f.data", **{**args, "mu": -0.1})
    with pytest.raises(InvalidParameterError, match="steps"):
        fault_input_script("f.data", **{**args, "steps": 2.5})
    with pytest.raises(InvalidParameterError, match="different"):
        fault_input_script("f.data", top_body=0, **args)
