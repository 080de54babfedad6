"""The force pass's instruction set: measured per system on its first steps, forced by
``use_instruction_set`` or ``GRANFAULT_ISA``, reported in the run metadata; never a change of
bits (the Rust test ``tests/isa.rs`` checks every version on every variant of the pass)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import lattice

import granfault as gf
from granfault import _core
from granfault.cli.main import version_text

NAMES = ("base", "avx2")
#: Steps of the measurement: 4 rounds of 50-step blocks over the candidates.
TRIAL = _core.instruction_set_trial_steps()


def _gas() -> gf.System:
    pos = lattice(5, spacing=1.05, jitter=0.02, seed=4)
    rng = np.random.default_rng(4)
    return gf.System(pos, lx=6.3, ly=6.3, velocities=rng.normal(0.0, 0.3, pos.shape), dt=2e-3,
                     grain_grain=gf.Contact(mu=0.3))


def test_the_cpu_runs_the_baseline_and_names_its_sets():
    have = gf.instruction_sets()
    assert have[0] == "base" and set(have) <= set(NAMES)
    assert list(have) == [n for n in NAMES if n in have]  # narrowest first
    assert ", ".join(have) in version_text()


def test_the_choice_is_measured_on_the_first_steps_and_changes_no_bit():
    auto = _gas()
    first = auto.instruction_set
    assert first["isa"] in gf.instruction_sets()
    if len(gf.instruction_sets()) == 1:
        assert first["how"] == "only"
    else:
        assert first["how"] == "measuring"
        auto.steps(TRIAL - 1)
        assert auto.instruction_set["how"] == "measuring"
    auto.steps(TRIAL + 100 - auto.step)
    got = auto.instruction_set
    if len(gf.instruction_sets()) > 1:
        assert got["how"] == "measured"
        timings = got["trial_ns_per_particle_step"]
        assert set(timings) == set(gf.instruction_sets())
        assert all(0 < t < 1e6 for t in timings.values())
        assert timings[got["isa"]] == min(timings.values())
    for name in gf.instruction_sets():
        forced = _gas()
        forced.use_instruction_set(name)
        forced.steps(TRIAL + 100)
        assert forced.instruction_set == {"isa": name, "how": "forced", "trial_ns_per_particle_step": {}}
        assert np.array_equal(forced.positions(), auto.positions())
        assert np.array_equal(forced.velocities(), auto.velocities())
    # a clone keeps the choice; "auto" measures again
    twin = auto.clone()
    assert twin.instruction_set == got
    twin.use_instruction_set("auto")
    assert twin.instruction_set["how"] in ("measuring", "only")


def test_a_set_the_cpu_lacks_or_an_unknown_name_is_refused():
    s = _gas()
    with pytest.raises(gf.InvalidParameterError, match=r"isa.*no instruction set"):
        s.use_instruction_set("avx1024")
    with pytest.raises(gf.InvalidParameterError, match="AVX-512 version was dropped"):
        s.use_instruction_set("avx512")
    for name in NAMES:
        if name not in gf.instruction_sets():
            with pytest.raises(gf.InvalidParameterError, match=f"{name}: this CPU lacks it"):
                s.use_instruction_set(name)


def _child(isa: str, code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "GRANFAULT_ISA": isa}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)


def test_the_environment_forces_a_set_and_a_bad_value_is_named():
    code = ("import json, numpy as np, granfault as gf\n"
            "s = gf.System(np.array([[3., 3., 3.]]), lx=6, ly=6, dt=1e-3)\n"
            "print(json.dumps(s.instruction_set))")
    out = _child("base", code)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == {"isa": "base", "how": "forced", "trial_ns_per_particle_step": {}}
    bad = _child("sse9", code)
    assert bad.returncode != 0
    assert "GRANFAULT_ISA" in bad.stderr and "give auto, base or avx2" in bad.stderr
    assert "Traceback" in bad.stderr and "InvalidParameterError" in bad.stderr  # an exception, not a panic
    if "avx2" not in gf.instruction_sets():
        lacks = _child("avx2", code)
        assert lacks.returncode != 0 and "avx2: this CPU lacks it" in lacks.stderr


def test_a_fault_run_records_its_instruction_set(tmp_path, tiny_preset):
    from granfault.cli import main

    out = tmp_path / "run"
    assert main(["run", "fault", "--preset", "tiny", "--until", "10", "--out", str(out), "--quiet"]) == 0
    rec = json.loads((out / "run.json").read_text())["instruction_set"]
    assert rec["isa"] in gf.instruction_sets() and rec["how"] in ("measured", "only")


def test_the_version_names_the_instruction_sets(capsys):
    from granfault.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"granfault {gf.__version__}"
    assert out[1].startswith(f"instruction sets on this CPU: {', '.join(gf.instruction_sets())} (")
