"""A LAMMPS data file of spheres read into a granfault System (LAMMPS users bring their packings)."""

import numpy as np
import pytest

import granfault as gf
from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.lammps import export_system, read_data, system_from_data, write_data


def test_exported_fault_comes_back_as_a_system(tmp_path, tiny_fault):
    f = tiny_fault.clone()
    f.run(until=f.time + 1.0)
    path = export_system(f, tmp_path / "fault.data")
    sim = system_from_data(path, dt=f.dt)
    assert (sim.n_particles, sim.n_bodies, sim.n_spheres) == (f.n_particles, f.n_bodies, f.n_spheres)
    np.testing.assert_array_equal(sim.positions(grains_only=False), f.positions(grains_only=False))
    np.testing.assert_array_equal(sim.radii(grains_only=False), f.radii(grains_only=False))
    np.testing.assert_array_equal(sim.sphere_bodies(), f.sphere_bodies())
    # unit grains: the density column gives the mass back exactly
    np.testing.assert_array_equal(sim.masses(), f.masses())
    np.testing.assert_array_equal(sim.velocities(), f.velocities())
    np.testing.assert_array_equal(sim.omegas(), f.omegas())
    for b in range(f.n_bodies):
        assert sim.body(b).mass == pytest.approx(f.body(b).mass, rel=1e-12)
        np.testing.assert_allclose(sim.body(b).pos, f.body(b).pos, rtol=0, atol=1e-12)
    assert sim.config["lx"] == f.config["lx"] and sim.config["ly"] == f.config["ly"]
    # it runs: plates fixed (default), grains moving between them
    before = sim.positions(grains_only=False)
    sim.run(until=0.5)
    after = sim.positions(grains_only=False)
    ng = sim.n_particles
    assert np.abs(after[:ng] - before[:ng]).max() > 0
    np.testing.assert_array_equal(after[ng:], before[ng:])
    assert np.isfinite(sim.kinetic_energy()) and sim.stats().contacts_gb > 0


def test_mixed_radii_and_masses_and_free_bodies(tmp_path):
    rng = np.random.default_rng(5)
    gx, gy = np.meshgrid((np.arange(5) + 0.5) * 1.2, (np.arange(4) + 0.5) * 1.5, indexing="ij")
    grains = np.column_stack([gx.ravel(), gy.ravel(), 1.5 + rng.uniform(0, 2, 20)])
    wall = np.column_stack([(np.arange(36) % 6) + 0.5, (np.arange(36) // 6) + 0.5, np.zeros(36)])
    ball = np.array([[3.0, 3.0, 14.0], [3.9, 3.0, 14.0]])
    pos = np.vstack([grains, wall, ball])
    radii = np.concatenate([rng.uniform(0.3, 0.45, 20), np.full(36, 0.5), np.full(2, 0.45)])
    masses = np.concatenate([rng.uniform(0.5, 2.0, 20), np.full(36, 3.0), np.full(2, 0.7)])
    body_ids = np.concatenate([np.full(20, -1), np.zeros(36, int), np.ones(2, int)])
    vel = rng.normal(size=(58, 3))
    path = tmp_path / "mixed.data"
    write_data(path, positions=pos, radii=radii, masses=masses, body_ids=body_ids, box=(6.0, 6.0, -1.0, 16.0),
               velocities=vel)
    data = read_data(path)
    sim = system_from_data(path, bodies={3: "free"}, gravity=1.0, dt=2e-3)
    np.testing.assert_array_equal(sim.radii(grains_only=False), radii)
    np.testing.assert_array_equal(sim.masses(), data["masses"][:20])
    np.testing.assert_allclose(sim.masses(), masses[:20], rtol=3e-16)  # within 1 ulp
    np.testing.assert_array_equal(sim.velocities(), vel[:20])
    assert sim.body(0).mass == pytest.approx(36 * 3.0) and sim.body(1).mass == pytest.approx(1.4)
    z0 = sim.body(1).pos[2]
    sim.run(until=1.0)
    assert sim.body(0).pos[2] == 0.0  # type 2 fixed by default
    assert sim.body(1).pos[2] == pytest.approx(z0 - 0.5, abs=0.02)  # type 3 falls freely under g = 1


def test_box_offset_and_bad_input(tmp_path):
    path = tmp_path / "offset.data"
    path.write_text(
        "LAMMPS data\n\n2 atoms\n2 atom types\n\n-2.0 2.0 xlo xhi\n-2.0 2.0 ylo yhi\n-1.0 3.0 zlo zhi\n\n"
        "Atoms # sphere\n\n1 1 1.0 1.9098593171027443 -1.0 -1.0 1.0\n2 2 1.0 1.9098593171027443 0.5 0.5 0.0\n")
    sim = system_from_data(path, dt=5e-3)
    assert sim.config["lx"] == 4.0
    np.testing.assert_array_equal(sim.positions(grains_only=False), [[1.0, 1.0, 1.0], [2.5, 2.5, 0.0]])
    with pytest.raises(InvalidParameterError, match="bodies"):
        system_from_data(path, bodies="wobbly", dt=5e-3)
    with pytest.raises(InvalidParameterError, match=r"atom types \[7\]"):
        system_from_data(path, bodies={7: "free"}, dt=5e-3)
    with pytest.raises(InvalidParameterError, match="unknown keys"):
        system_from_data(path, bodies={2: {"spin": 1}}, dt=5e-3)
    with pytest.raises(InvalidTypeError, match="bodies"):
        system_from_data(path, bodies=[2], dt=5e-3)
    with pytest.raises(InvalidParameterError, match=r"positions.*from the"):
        system_from_data(path, positions=np.zeros((1, 3)))
    with pytest.raises(InvalidParameterError, match="lx"):
        system_from_data(path, lx=-1.0)
    with pytest.raises(InvalidParameterError, match="Atoms"):
        (tmp_path / "empty.data").write_text("title\n\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n")
        system_from_data(tmp_path / "empty.data")
    assert isinstance(sim, gf.System)
