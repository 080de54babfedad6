"""Trajectory export: LAMMPS text dumps and extended XYZ, read back by independent readers."""

import io

import numpy as np
import pytest

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.io import read_lammps_dump, write_extxyz, write_lammps_dump


@pytest.fixture
def frame():
    """Random spheres whose floats need all 17 digits."""
    rng = np.random.default_rng(42)
    n = 37
    return {
        "ids": np.arange(1, n + 1),
        "types": rng.integers(1, 4, n),
        "positions": rng.uniform(0, 10, (n, 3)) + np.pi * 1e-9,
        "radii": rng.uniform(0.4, 0.6, n),
        "velocities": rng.normal(size=(n, 3)),
        "omegas": rng.normal(size=(n, 3)) * 1e-7,
        "forces": rng.normal(size=(n, 3)) * 1e5,
    }


def _plain_dump_parse(text):
    """Independent dump reader: split on ITEM lines, floats via float()."""
    frames = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        assert lines[i] == "ITEM: TIMESTEP"
        step = int(lines[i + 1])
        natoms = int(lines[i + 3])
        bounds = [tuple(float(v) for v in lines[i + 5 + k].split()) for k in range(3)]
        names = lines[i + 8].split()[2:]
        rows = [line.split() for line in lines[i + 9:i + 9 + natoms]]
        cols = {name: [float(r[j]) for r in rows] for j, name in enumerate(names)}
        frames.append({"step": step, "bounds": bounds, "header": lines[i + 4], "cols": cols})
        i += 9 + natoms
    return frames


def test_dump_is_exact_for_an_independent_reader(tmp_path, frame):
    path = tmp_path / "traj.dump"
    write_lammps_dump(path, step=100, box=(10.0, 10.5, -1.25, 13.0), **frame)
    write_lammps_dump(path, step=200, box=(10.0, 10.5, -1.25, 13.0), ids=frame["ids"], types=frame["types"],
                      positions=frame["positions"] * 2, radii=frame["radii"], append=True)
    parsed = _plain_dump_parse(path.read_text())
    assert [f["step"] for f in parsed] == [100, 200]
    first = parsed[0]
    assert first["header"] == "ITEM: BOX BOUNDS pp pp ff"
    assert first["bounds"] == [(0.0, 10.0), (0.0, 10.5), (-1.25, 13.0)]
    cols = first["cols"]
    assert list(cols) == ["id", "type", "x", "y", "z", "radius", "vx", "vy", "vz",
                          "omegax", "omegay", "omegaz", "fx", "fy", "fz"]
    np.testing.assert_array_equal(cols["id"], frame["ids"])
    np.testing.assert_array_equal(np.column_stack([cols["x"], cols["y"], cols["z"]]), frame["positions"])
    np.testing.assert_array_equal(cols["radius"], frame["radii"])
    np.testing.assert_array_equal(np.column_stack([cols["omegax"], cols["omegay"], cols["omegaz"]]),
                                  frame["omegas"])
    np.testing.assert_array_equal(np.column_stack([cols["fx"], cols["fy"], cols["fz"]]), frame["forces"])
    assert list(parsed[1]["cols"]) == ["id", "type", "x", "y", "z", "radius"]
    np.testing.assert_array_equal(parsed[1]["cols"]["x"], frame["positions"][:, 0] * 2)


def test_read_lammps_dump_round_trip(tmp_path, frame):
    path = tmp_path / "traj.dump"
    contacts = np.arange(len(frame["ids"])) % 5
    stress = np.ones((len(frame["ids"]), 2)) / 3
    write_lammps_dump(path, step=7, box=(10.0, 10.0, 0.0, 14.0), time=0.035,
                      properties={"contacts": contacts, "s": stress}, **frame)
    write_lammps_dump(path, step=8, box=(10.0, 10.0, 0.0, 14.0), ids=frame["ids"], types=frame["types"],
                      positions=frame["positions"], radii=frame["radii"], append=True)
    frames = read_lammps_dump(path)
    assert len(frames) == 2
    f0 = frames[0]
    assert (f0["step"], f0["time"], f0["natoms"]) == (7, 0.035, len(frame["ids"]))
    assert f0["boundary"] == ("pp", "pp", "ff") and f0["tilt"] is None
    np.testing.assert_array_equal(f0["box"], [[0, 10], [0, 10], [0, 14]])
    for key in ("positions", "velocities", "omegas", "forces"):
        np.testing.assert_array_equal(f0[key], frame[key])
    assert f0["id"].dtype == np.int64 and f0["type"].dtype == np.int64
    np.testing.assert_array_equal(f0["type"], frame["types"])
    np.testing.assert_array_equal(f0["contacts"], contacts)
    np.testing.assert_array_equal(f0["s[2]"], stress[:, 1])
    assert "velocities" not in frames[1] and frames[1]["step"] == 8


def test_dump_to_open_file_and_bad_shapes(frame):
    buf = io.StringIO()
    write_lammps_dump(buf, step=0, box=[[0, 1], [0, 1], [0, 1]], ids=[1], types=[1],
                      positions=[[0.5, 0.5, 0.5]], radii=[0.5])
    assert buf.getvalue().splitlines()[-1] == "1 1 0.5 0.5 0.5 0.5"
    with pytest.raises(InvalidTypeError, match="velocities"):
        write_lammps_dump(buf, step=0, box=(1, 1, 0, 1), ids=[1], types=[1], positions=[[0, 0, 0]],
                          radii=[0.5], velocities=[[1, 2]])
    with pytest.raises(InvalidParameterError, match="box"):
        write_lammps_dump(buf, step=0, box=(1, 1, 2, 1), ids=[1], types=[1], positions=[[0, 0, 0]], radii=[0.5])


def test_extxyz_read_by_ase(tmp_path, frame):
    ase_io = pytest.importorskip("ase.io", reason="ase is the independent extended-XYZ reader")
    path = tmp_path / "traj.xyz"
    n = len(frame["ids"])
    species = np.where(frame["types"] == 1, "Si", "Fe")
    flags = frame["types"] == 2
    for k in range(2):
        write_extxyz(path, box=(10.0, 11.0, -0.5, 13.5), positions=frame["positions"] + k, species=species,
                     types=frame["types"], radii=frame["radii"], velocities=frame["velocities"],
                     omegas=frame["omegas"], forces=frame["forces"], properties={"plate": flags},
                     time=0.005 * k, step=k, info={"pressure": 1.5, "note": "two words"}, append=k > 0)
    images = ase_io.read(path, index=":", format="extxyz")
    assert len(images) == 2
    atoms = images[1]
    assert len(atoms) == n
    np.testing.assert_array_equal(atoms.get_positions(), frame["positions"] + 1)
    np.testing.assert_array_equal(atoms.cell.array, np.diag([10.0, 11.0, 14.0]))
    assert list(atoms.pbc) == [True, True, False]
    assert atoms.get_chemical_symbols() == list(species)
    np.testing.assert_array_equal(atoms.arrays["radius"], frame["radii"])
    np.testing.assert_array_equal(atoms.arrays["type"], frame["types"])
    np.testing.assert_array_equal(atoms.arrays["velo"], frame["velocities"])
    np.testing.assert_array_equal(atoms.arrays["omega"], frame["omegas"])
    np.testing.assert_array_equal(atoms.arrays["plate"], flags)
    np.testing.assert_array_equal(atoms.get_forces(), frame["forces"])
    assert atoms.info["Time"] == 0.005 and atoms.info["Step"] == 1
    assert atoms.info["pressure"] == 1.5 and atoms.info["note"] == "two words"
    np.testing.assert_array_equal(atoms.info["Origin"], [0.0, 0.0, -0.5])


def test_extxyz_comment_line(frame):
    buf = io.StringIO()
    write_extxyz(buf, box=(10.0, 10.0, 0.0, 12.0), positions=frame["positions"][:2], radii=frame["radii"][:2],
                 step=3)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "2"
    assert lines[1] == ('Lattice="10.0 0.0 0.0 0.0 10.0 0.0 0.0 0.0 12.0" Origin="0.0 0.0 0.0" '
                        'Properties=pos:R:3:radius:R:1 Step=3 pbc="T T F"')
    assert [float(v) for v in lines[2].split()] == [*frame["positions"][0], frame["radii"][0]]
    with pytest.raises(InvalidTypeError, match="species"):
        write_extxyz(buf, box=(1, 1, 0, 1), positions=[[0, 0, 0]], species=["a b"])
