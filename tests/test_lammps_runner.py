"""The LAMMPS benchmark runner (benches/lammps_runner.py): parsing logs, running lmp on the
interop files (data files, the fault input script) of granfault.interop.lammps."""

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benches"))

from lammps_runner import LammpsError, LammpsNotFoundError, find_lammps, parse_log, run_lammps
from test_lammps_io import KN, _system

from granfault.interop.io import read_lammps_dump
from granfault.interop.lammps import demo_fault, fault_input_script, gamma_n_from_restitution, read_data, write_data

try:
    LMP = find_lammps()
except LammpsNotFoundError:
    LMP = None
needs_lammps = pytest.mark.skipif(LMP is None, reason="no LAMMPS executable (lmp) on PATH")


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
        "fault.data", steps=steps, dt=5e-3, kn=KN, kt=2 / 7 * KN, gamma_n=gamma_n_from_restitution(KN, 0.5, 0.8),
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
            gamma_n=gamma_n_from_restitution(KN, m_eff, 0.8), gamma_t=0.0, mu=0.2, pressure=0.0, lx=10.0, ly=10.0,
            k_drive=0.0, v_drive=0.0, thermo_every=600,
            final_data_file="final.data")
        run_lammps(script, tmp_path / name)
        results[name] = read_data(tmp_path / name / "final.data")["velocities"][:, 2]
    assert results["bottom"][0] == pytest.approx(0.8, abs=0.005)
    v_b, v_top = results["top"][1], results["top"][3]
    assert m_top * v_top + v_b == pytest.approx(1.0, rel=1e-9)  # momentum of grain B + top plate
    assert v_top - v_b == pytest.approx(0.8, abs=0.005)
