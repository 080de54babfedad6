"""The block study (B1–B3): its tasks, its verdict rules on small synthetic tables whose answer
is known, and its verdicts on the tables of docs/results/block.md (the standard level's data)."""

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from granfault.reproduce.plan import Context
from granfault.reproduce.studies import block

DOCS = Path(__file__).resolve().parents[1] / "docs" / "results" / "block"


def test_tasks_and_their_outputs():
    for level in ("quick", "standard", "full"):
        names = [t.name for t in block.tasks(level)]
        assert len(names) == len(set(names)) and all(n.startswith("block/") for n in names)
    assert sum(t.cost for t in block.tasks("quick")) < 90
    std = {t.name: t.params for t in block.tasks("standard")}
    assert std["block/phase-C-friction-kn1e5"]["args"][-2:] == ["--tag", "friction_kn1e5"]
    # every task writes the table the verdicts read: phase_<model>[_<tag>]
    for name, (action, args, file, _cost) in block.SPECS["standard"].items():
        model = args[args.index("--model") + 1]
        tag = args[args.index("--tag") + 1] if "--tag" in args else ""
        kind = {"phase-diagram": "phase", "velocity-scan": "vscan", "stiffness-scan": "stiffness"}[action]
        assert file == f"{kind}_{model}" + (f"_{tag}" if tag else ""), name


def test_column_status():
    amp = np.array([0.1, 0.5, 0.98, 2.0, 4.0])
    ss = np.array([True, True, True, False, False])
    assert block.column_status(amp, 1.0, ss) == "follows"  # 0.98 lies on the line: not judged
    assert block.column_status(amp, 1.0, np.array([True, False, False, False, False])) == "slides below"
    assert block.column_status(amp, 1.0, np.array([True, True, True, False, True])) == "stick-slip above"
    assert block.column_status(amp, 10.0, ss) == "untested"


def _diagram(boundary):
    """A phase diagram whose columns switch to sliding at A >= boundary(f) · A_c."""
    rows = []
    for f in (0.1, 0.2, 0.5, 1.0, 2.0, 5.0):
        a_c = 1 / (2 * np.pi * f) ** 2
        for amp in np.geomspace(1e-4, 10, 6):
            rows.append({"freq": f, "amp": amp, "a_detach": a_c,
                         "phase": "stick-slip" if amp < boundary(f) * a_c else "sliding"})
    return pl.DataFrame(rows)


def test_line_hold_and_b1_rule():
    exact = block.line_hold(block.line_columns(_diagram(lambda f: 1.0)))
    assert exact["all_follow"] and exact["n_follow"] == exact["n_tested"]
    assert block.b1_rule([exact]) == "reproduced"
    dip = block.line_hold(block.line_columns(_diagram(lambda f: 1.0 if f < 2 else 0.01)))
    assert dip["fail"] == "slides below" and dip["f_fail"] == 2.0 and dip["n_follow"] >= 3
    assert block.b1_rule([exact, dip]) == "partly"
    early = block.line_hold(block.line_columns(_diagram(lambda f: 0.01)))
    assert early["n_follow"] == 0 and block.b1_rule([early]) == "not reproduced"


def _vscan(vib_phi):
    v = np.geomspace(0.002, 2, 5)
    base = 0.4 / v
    rows = [{"v_d": x, "freq": 1.0, "amp": 0.0, "accel": 0.0, "phi": p} for x, p in zip(v, base)]
    rows += [{"v_d": x, "freq": 2.0, "amp": 0.05, "accel": 7.9, "phi": p} for x, p in zip(v, vib_phi(base))]
    return pl.DataFrame(rows).with_columns(
        pl.when(pl.col("phi") >= 1).then(pl.lit("stick-slip")).otherwise(pl.lit("sliding")).alias("phase"))


def test_b2_rule():
    same = block.phase_changes(_vscan(lambda b: b * 1.9))
    assert same["crosses"] and block.b2_rule(same) == "reproduced"
    moved = block.phase_changes(_vscan(lambda b: b * 3))  # same phases, φ three times larger
    assert moved["curves"][0]["n_diff"] == 0 and block.b2_rule(moved) == "partly"
    shifted = block.phase_changes(_vscan(lambda b: b * 0.3))  # the crossing moves by one V_d
    assert shifted["curves"][0]["n_diff"] == 1 and block.b2_rule(shifted) == "partly"
    killed = block.phase_changes(_vscan(lambda b: b * 1e-3))  # vibration makes it slide everywhere
    assert block.b2_rule(killed) == "not reproduced"


def _phase(points, stick_above):
    """A 3 × 3 diagram: stick-slip below the line; above it stick-slip (stuck 0.3) at ``stick_above``."""
    rows = []
    for f in (1.0, 10.0, 30.0):
        a_c = 1 / (2 * np.pi * f) ** 2
        for k, amp in enumerate((0.1 * a_c, 3 * a_c, 30 * a_c)):
            ss = k == 0 or (f, k) in stick_above
            rows.append({"freq": f, "amp": amp, "a_detach": a_c, "phi": 5.0 if ss else 0.01,
                         "phase": "stick-slip" if ss else "sliding", "stuck_fraction": 0.3 if ss else 0.0})
    return pl.DataFrame(rows)


def test_c_against_a_and_b3_rule():
    a = _phase(None, {(30.0, 1)})
    same = block.c_against_a(_phase(None, {(30.0, 1)}), a)
    assert same["extra"] == 0 and same["agree"] == 1.0
    assert block.b3_rule([same], []) == "not reproduced"
    own = block.c_against_a(_phase(None, {(30.0, 1), (10.0, 1), (10.0, 2), (30.0, 2)}), a)
    assert own["extra"] == 3 and own["agree"] == 1.0
    assert block.b3_rule([own], []) == "reproduced"
    assert block.b3_rule([same], [own]) == "partly"


@pytest.mark.skipif(not (DOCS / "phase_A.parquet").is_file(), reason="docs/results data not present")
def test_the_pages_data_give_the_pages_verdicts(tmp_path):
    outputs = {t.name: DOCS for t in block.tasks("standard")}
    got = {v.claim: v for v in block.verdicts(Context(tmp_path, "standard", "block", outputs))}
    assert {c: v.verdict for c, v in got.items()} == {"B1": "partly", "B2": "partly", "B3": "not reproduced"}
    assert "f/f0 = 4.2" in got["B1"].summary
    assert all(v.figures and (tmp_path / v.figures[0].png).is_file() for v in got.values())


def test_every_task_is_a_valid_command_line():
    from granfault.cli.main import build_parser

    parser = build_parser()
    for level in ("quick", "standard", "full"):
        for t in block.tasks(level):
            quiet = ["--quiet"] if t.params["quiet"] else []
            assert t.params["quiet"] == (t.params["words"] == ["block", "phase-diagram"])
            parser.parse_args([*t.params["words"], *t.params["args"], "--threads", "1", "--out", "x", *quiet])
