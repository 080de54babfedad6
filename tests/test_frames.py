"""Trajectory frames on request, read back by readers that are not granfault's."""

import numpy as np
import pytest

import granfault as gf
from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.frames import FrameWriter, run_with_frames


def _plain_dump_frames(path):
    """An independent LAMMPS dump parser: ITEM blocks, columns by header name, floats via float()."""
    frames, lines, i = [], path.read_text().splitlines(), 0
    while i < len(lines):
        frame = {}
        while not lines[i].startswith("ITEM: ATOMS"):
            item = lines[i][len("ITEM: "):]
            if item == "TIME":
                frame["time"] = float(lines[i + 1])
                i += 2
            elif item == "TIMESTEP":
                frame["step"] = int(lines[i + 1])
                i += 2
            elif item == "NUMBER OF ATOMS":
                frame["n"] = int(lines[i + 1])
                i += 2
            elif item.startswith("BOX BOUNDS"):
                frame["flags"] = item.split()[2:]
                frame["bounds"] = [[float(v) for v in lines[i + k].split()] for k in (1, 2, 3)]
                i += 4
            else:
                raise AssertionError(f"unexpected item {item!r}")
        names = lines[i].split()[2:]
        rows = [line.split() for line in lines[i + 1:i + 1 + frame["n"]]]
        frame["cols"] = {name: np.array([float(r[j]) for r in rows]) for j, name in enumerate(names)}
        frames.append(frame)
        i += 1 + frame["n"]
    return frames


@pytest.fixture
def sheared(tiny_fault):
    """The tiny fault after a short drive (plates moved, grains moving)."""
    f = tiny_fault.clone()
    f.run(until=f.time + 2.0)
    return f


def test_dump_frames_of_a_fault_run_match_the_system(tmp_path, sheared):
    path = tmp_path / "fault.dump"
    fields = ("positions", "radii", "velocities", "omegas", "forces", "masses", "bodies")
    t0 = sheared.time
    with FrameWriter(path, every=0.5, fields=fields) as w:
        assert run_with_frames(sheared, until=t0 + 1.0, writer=w) == 3
    frames = _plain_dump_frames(path)
    assert len(frames) == 3
    last = frames[-1]
    assert last["time"] == sheared.time and last["step"] == sheared.step
    assert frames[1]["step"] == frames[0]["step"] + 100  # 0.5 time units of dt = 5e-3
    assert abs(frames[1]["time"] - (t0 + 0.5)) < 1e-9
    n = sheared.n_spheres
    assert last["n"] == n and last["flags"] == ["pp", "pp", "ff"]
    c = last["cols"]
    lx, ly = sheared.config["lx"], sheared.config["ly"]
    assert last["bounds"][:2] == [[0.0, lx], [0.0, ly]]
    # ids stable and in sphere order; types 1 = grain, 2 + b = body b
    for fr in frames:
        np.testing.assert_array_equal(fr["cols"]["id"], np.arange(1, n + 1))
    bodies = sheared.sphere_bodies()
    np.testing.assert_array_equal(c["type"], np.where(bodies < 0, 1, bodies + 2))
    np.testing.assert_array_equal(c["body"], bodies)
    pos = sheared.positions(grains_only=False)
    expect = pos.copy()
    expect[:, 0] %= lx
    expect[:, 1] %= ly
    np.testing.assert_array_equal(np.column_stack([c["x"], c["y"], c["z"]]), expect)
    ng = sheared.n_particles
    np.testing.assert_array_equal(np.column_stack([c["x"], c["y"], c["z"]])[:ng], pos[:ng])  # grains unchanged
    np.testing.assert_array_equal(c["radius"], sheared.radii(grains_only=False))
    np.testing.assert_array_equal(c["mass"], sheared.masses(grains_only=False))
    for name, arr in (("v", sheared.velocities(grains_only=False)), ("omega", sheared.omegas(grains_only=False)),
                      ("f", sheared.forces(grains_only=False))):
        np.testing.assert_array_equal(np.column_stack([c[name + a] for a in "xyz"]), arr)
    assert np.abs(c["vx"][:ng]).max() > 0  # a moving state, not zeros
    assert last["bounds"][2] == [pos[:, 2].min() - 1.0, pos[:, 2].max() + 1.0]


def test_extxyz_frames_open_in_ase(tmp_path, sheared):
    ase_io = pytest.importorskip("ase.io", reason="ase is the independent extended-XYZ reader")
    path = tmp_path / "fault.xyz"
    t0 = sheared.time
    with FrameWriter(path, format="extxyz", every_steps=100, grains_only=True, z_range=(-5.0, 20.0),
                     fields=("positions", "radii", "velocities", "forces", "torques")) as w:
        written = run_with_frames(sheared, until=t0 + 1.2, writer=w)
    images = ase_io.read(path, index=":", format="extxyz")
    assert len(images) == written
    steps = [a.info["Step"] for a in images]
    assert all(s % 100 == 0 for s in steps[1:-1]) and steps[-1] == sheared.step
    atoms = images[-1]
    ng = sheared.n_particles
    assert len(atoms) == ng and atoms.info["Time"] == sheared.time
    np.testing.assert_array_equal(atoms.get_positions(), sheared.positions())
    np.testing.assert_array_equal(atoms.arrays["velo"], sheared.velocities())
    np.testing.assert_array_equal(atoms.get_forces(), sheared.forces())
    np.testing.assert_array_equal(atoms.arrays["torque"], sheared.torques())
    np.testing.assert_array_equal(atoms.arrays["radius"], sheared.radii())
    np.testing.assert_array_equal(atoms.arrays["type"], np.ones(ng))
    lx, ly = sheared.config["lx"], sheared.config["ly"]
    np.testing.assert_array_equal(atoms.cell.array, np.diag([lx, ly, 25.0]))
    assert list(atoms.pbc) == [True, True, False]


def test_frames_of_granfault_read_back_by_its_own_reader_too(tmp_path, gas):
    from granfault.interop.io import read_lammps_dump

    path = tmp_path / "gas.dump"
    w = FrameWriter(path, every=0.01)
    run_with_frames(gas, until=0.05, writer=w, first=False)
    w.close()
    frames = read_lammps_dump(path)
    assert len(frames) == w.frames_written == 5
    assert frames[-1]["columns"] == ["id", "type", "x", "y", "z", "radius", "vx", "vy", "vz"]
    np.testing.assert_array_equal(frames[-1]["positions"], gas.positions())
    # manual writes append to the same file after close
    w.write(gas)
    w.close()
    assert len(read_lammps_dump(path)) == 6


def test_bad_writer_arguments(tmp_path, gas):
    with pytest.raises(InvalidParameterError, match="format"):
        FrameWriter(tmp_path / "a", format="pdb")
    with pytest.raises(InvalidParameterError, match=r"fields.*unknown"):
        FrameWriter(tmp_path / "a", fields=("positions", "colour"))
    with pytest.raises(InvalidTypeError, match="fields"):
        FrameWriter(tmp_path / "a", fields="positions")
    with pytest.raises(InvalidParameterError, match="exactly one"):
        FrameWriter(tmp_path / "a", every=1.0, every_steps=10)
    with pytest.raises(InvalidParameterError, match="every"):
        FrameWriter(tmp_path / "a", every=-1.0)
    with pytest.raises(InvalidParameterError, match="every_steps"):
        FrameWriter(tmp_path / "a", every_steps=0)
    with pytest.raises(InvalidParameterError, match="z_range"):
        FrameWriter(tmp_path / "a", z_range=(3.0, 1.0))
    with pytest.raises(InvalidParameterError, match="no interval"):
        run_with_frames(gas, until=1.0, writer=FrameWriter(tmp_path / "a"))
    with pytest.raises(InvalidTypeError, match="writer"):
        run_with_frames(gas, until=1.0, writer=str(tmp_path / "a"))
    w = FrameWriter(tmp_path / "b", every=1.0)
    w.write(gas)
    other = gf.System(np.array([[1.0, 1.0, 1.0], [2.5, 1.0, 1.0]]), lx=4, ly=4)
    with pytest.raises(InvalidParameterError, match="one writer per system"):
        w.write(other)
    w.close()
