"""LAMMPS bridge: data files, the fault input script, running lmp and parsing its log."""

import math
import shutil

import numpy as np
import pytest

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.io import read_lammps_dump
from granfault.interop.lammps import (
    LammpsError,
    LammpsNotFoundError,
    demo_fault,
    fault_input_script,
    find_lammps,
    gamma_n_from_restitution,
    parse_log,
    read_data,
    run_lammps,
    write_data,
)

try:
    LMP = find_lammps()
except LammpsNotFoundError:
    LMP = None
needs_lammps = pytest.mark.skipif(LMP is None, reason="no LAMMPS executable (lmp) on PATH")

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
    gamma = gamma_n_from_restitution(0.8, KN, 0.5)
    beta, omega0 = gamma / 2, math.sqrt(KN / 0.5)
    assert math.exp(-math.pi * beta / math.sqrt(omega0 ** 2 - beta ** 2)) == pytest.approx(0.8, rel=1e-12)
    assert gamma_n_from_restitution(1.0, KN, 0.5) == 0.0
    with pytest.raises(InvalidParameterError, match="restitution"):
        gamma_n_from_restitution(0.0, KN, 0.5)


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


SAMPLE_LOG = """LAMMPS (29 Sep 2021 - Update 2)
Per MPI rank memory allocation (min/avg/max) = 5.9 | 5.9 | 5.9 Mbytes
Step Time v_ztop
       0            0    12.25
      10         0.05    12.24
WARNING: something odd (../fix.cpp:1)
      20          0.1    12.20
Loop time of 0.5 on 2 procs for 20 steps with 700 atoms

Per MPI rank memory allocation (min/avg/max) = 5.9 | 5.9 | 5.9 Mbytes
Step Time v_ztop
      20          0.1    12.20
      30         0.15    12.10
Loop time of 0.25 on 2 procs for 10 steps with 700 atoms
Total wall time: 0:00:01
"""


def test_parse_log():
    run = parse_log(SAMPLE_LOG)
    assert run.thermo["Step"].to_list() == [0, 10, 20, 20, 30]
    assert run.thermo["run"].to_list() == [0, 0, 0, 1, 1]
    assert run.thermo["v_ztop"].to_list() == [12.25, 12.24, 12.20, 12.20, 12.10]
    assert (run.loop_time, run.steps, run.atoms, run.procs) == (0.75, 30, 700, 2)
    assert run.particle_steps_per_second == pytest.approx(700 * 30 / 0.75)
    with pytest.raises(LammpsError, match="no completed run"):
        parse_log("LAMMPS (29 Sep 2021)\nERROR: Unknown command\n")


def test_missing_lammps_is_a_clear_error(tmp_path):
    with pytest.raises(LammpsNotFoundError, match="apt-get install lammps"):
        run_lammps("units lj\n", tmp_path, lmp="/nonexistent/lmp")


@needs_lammps
def test_reads_a_lammps_written_data_file(tmp_path):
    system = _system()
    write_data(tmp_path / "in.data", **system)
    script = "units lj\natom_style sphere\nboundary p p f\nread_data in.data\nrun 0\nwrite_data out.data\n"
    assert run_lammps(script, tmp_path).steps == 0
    out = read_data(tmp_path / "out.data")
    assert (tmp_path / "out.data").read_text().startswith("LAMMPS data file via write_data")
    assert out["images"] is not None
    lx, ly, _, _ = system["box"]
    unwrapped = out["positions"] + out["images"] * np.array([lx, ly, 0.0])
    np.testing.assert_allclose(unwrapped, system["positions"], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(out["positions"][:, 2], system["positions"][:, 2])
    for key in ("radii", "body_ids", "velocities", "omegas"):
        np.testing.assert_array_equal(out[key], system[key], err_msg=key)
    np.testing.assert_allclose(out["masses"], system["masses"], rtol=4e-16)
    assert out["box"] == system["box"]


@needs_lammps
def test_fault_script_runs_and_the_plate_comes_down(tmp_path):
    write_data(tmp_path / "fault.data", **demo_fault())
    k_drive, v_drive, steps = 10.0, 0.1, 200
    script = fault_input_script(
        "fault.data", steps=steps, dt=5e-3, kn=KN, kt=2 / 7 * KN, gamma_n=gamma_n_from_restitution(0.8, KN, 0.5),
        gamma_t=0.0, mu=0.2, pressure=1.0, lx=10.0, ly=10.0, k_drive=k_drive, v_drive=v_drive,
        thermo_every=50, dump_every=100, final_data_file="final.data")
    run = run_lammps(script, tmp_path)
    thermo = run.thermo
    assert run.steps == steps and run.atoms == 712 and run.loop_time > 0
    assert thermo["Step"].to_list() == [0, 50, 100, 150, 200]
    z = thermo["v_ztop"].to_numpy()
    t = thermo["Time"].to_numpy()
    # free fall under P lx ly = 100 on a plate of mass 100 until grains are met (t < 0.5)
    np.testing.assert_allclose(z[:3], z[0] - 0.5 * t[:3] ** 2, rtol=0, atol=1e-9)
    assert z[-1] < z[0] - 0.4
    x = thermo["v_xtop"].to_numpy()
    np.testing.assert_allclose(thermo["v_fspring"].to_numpy(), k_drive * (v_drive * t - (x - x[0])),
                               rtol=1e-9, atol=1e-9)
    assert thermo["v_fspring"][-1] > 0.9
    assert thermo["v_ncontact"][-1] > 0
    frames = read_lammps_dump(tmp_path / "dump.fault")
    assert [f["step"] for f in frames] == [0, 100, 200]
    final = read_data(tmp_path / "final.data")
    bottom = final["body_ids"] == 0
    np.testing.assert_array_equal(frames[-1]["positions"][bottom], final["positions"][bottom])
    np.testing.assert_array_equal(final["velocities"][bottom], 0.0)


@needs_lammps
def test_lammps_error_carries_the_log_tail(tmp_path):
    with pytest.raises(LammpsError, match="Unknown command"):
        run_lammps("units lj\nnot_a_command 1 2\n", tmp_path)


@needs_lammps
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="no mpirun")
def test_two_ranks(tmp_path):
    write_data(tmp_path / "fault.data", **demo_fault())
    script = fault_input_script(
        "fault.data", steps=50, dt=5e-3, kn=KN, kt=2 / 7 * KN, gamma_n=9.0, gamma_t=0.0, mu=0.2,
        pressure=1.0, lx=10.0, ly=10.0, k_drive=10.0, v_drive=0.1, thermo_every=50)
    run = run_lammps(script, tmp_path, ranks=2)
    assert run.procs == 2 and run.steps == 50


@needs_lammps
def test_effective_mass_convention(tmp_path):
    """Head-on impacts: m_eff = m_grain on the frozen plate, m_grain M / (m_grain + M) on the rigid one."""
    top_z, m_top = 6.0, 4.0
    positions = [[2.0, 2.0, 2.05], [7.0, 7.0, top_z - 1.05],  # grain A falls, grain B rises
                 [2.0, 2.0, 1.0],  # bottom plate: one sphere
                 [7.0, 7.0, top_z], [8.0, 7.0, top_z], [7.0, 8.0, top_z], [8.0, 8.0, top_z]]
    velocities = np.zeros((7, 3))
    velocities[0, 2], velocities[1, 2] = -1.0, 1.0
    write_data(tmp_path / "pair.data", positions=positions, radii=np.full(7, 0.5), masses=np.ones(7),
               body_ids=[-1, -1, 0, 1, 1, 1, 1], box=(10.0, 10.0, 0.0, 7.0), velocities=velocities)
    # gamma_n chosen for e = 0.8 with the m_eff each plate should have; m_eff = 0.5 would give 0.85.
    # dt is 10x smaller than granfault's: at dt = 5e-3 the integrator itself moves e to 0.825.
    results = {}
    for name, m_eff in (("bottom", 1.0), ("top", m_top / (1.0 + m_top))):
        script = fault_input_script(
            tmp_path / "pair.data", steps=600, dt=5e-4, kn=KN, kt=2 / 7 * KN,
            gamma_n=gamma_n_from_restitution(0.8, KN, m_eff), gamma_t=0.0, mu=0.2, pressure=0.0, lx=10.0, ly=10.0, k_drive=0.0, v_drive=0.0, thermo_every=600,
            final_data_file="final.data")
        run_lammps(script, tmp_path / name)
        results[name] = read_data(tmp_path / name / "final.data")["velocities"][:, 2]
    assert results["bottom"][0] == pytest.approx(0.8, abs=0.005)
    v_b, v_top = results["top"][1], results["top"][3]
    assert m_top * v_top + v_b == pytest.approx(1.0, rel=1e-9)  # momentum of grain B + top plate
    assert v_top - v_b == pytest.approx(0.8, abs=0.005)
