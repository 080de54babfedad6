"""granfault reproduce: the plan, the kill-safe runner, the report, and the quick level end to end.

The end-to-end tests run the whole quick level (several minutes on 2 cores: marker ``reproduce``,
deselect with ``-m 'not reproduce'``) and kill a second reproduction midway."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib
import polars as pl
import pytest

from granfault.errors import InvalidParameterError, RunDirectoryError
from granfault.reproduce import CLAIMS, plan, runner
from granfault.reproduce.plan import Context, Study, Task, Verdict
from granfault.reproduce.report import Report, write_report

matplotlib.use("Agg")

CALLS = "calls.txt"


def toy_task(out: Path, inputs: dict, threads: int, *, value: int, log: str, fail: bool = False) -> None:
    """A task for the tests: writes ``value`` (+ the inputs' values) to out/value.txt and logs the call."""
    with open(log, "a") as fh:
        fh.write(f"{out.name}\n")
    print(f"toy task {out.name} runs")
    if fail:
        raise ValueError("toy failure")
    total = value + sum(int((p / "value.txt").read_text()) for p in inputs.values())
    (out / "value.txt").write_text(str(total))


def toy(name, value, log, needs=(), **kw):
    return Task(name, "test_reproduce:toy_task", {"value": value, "log": str(log), **kw}, needs=needs, cost=1.0,
                **({"resumable": True} if name.endswith("resumable") else {}))


def calls(log: Path) -> list[str]:
    return log.read_text().split() if log.exists() else []


def test_runner_reuses_finished_tasks_and_feeds_inputs(tmp_path):
    log = tmp_path / CALLS
    tasks = [toy("a/one", 1, log), toy("b/two", 2, log, needs=("a/one",))]
    recs = runner.run_tasks(tmp_path / "r", tasks, workers=1, progress=False, say=lambda m: None)
    assert set(recs) == {"a/one", "b/two"}
    assert (tmp_path / "r/b/two/value.txt").read_text() == "3"
    assert (tmp_path / "r/b/two/task.log").read_text() == "toy task two.partial runs\n"
    assert json.loads((tmp_path / "r/b/two/done.json").read_text())["spec"] == tasks[1].spec()
    runner.run_tasks(tmp_path / "r", tasks, workers=1, progress=False, say=lambda m: None)
    assert calls(log) == ["one.partial", "two.partial"]  # the second run reused both


def test_runner_reruns_a_stale_task_and_keeps_it_aside(tmp_path):
    log = tmp_path / CALLS
    said = []
    runner.run_tasks(tmp_path / "r", [toy("a/one", 1, log)], workers=1, progress=False, say=said.append)
    runner.run_tasks(tmp_path / "r", [toy("a/one", 5, log)], workers=1, progress=False, say=said.append)
    assert (tmp_path / "r/a/one/value.txt").read_text() == "5"
    assert (tmp_path / "r/a/one.stale/value.txt").read_text() == "1"
    assert any("another spec" in m for m in said)


def test_runner_empties_a_killed_task_unless_it_resumes(tmp_path):
    log = tmp_path / CALLS
    root = tmp_path / "r"
    for name in ("a/plain", "a/resumable"):
        (root / f"{name}.partial").mkdir(parents=True)
        (root / f"{name}.partial" / "debris").write_text("x")
    runner.run_tasks(root, [toy("a/plain", 1, log), toy("a/resumable", 1, log)], workers=1, progress=False,
                     say=lambda m: None)
    assert not (root / "a/plain/debris").exists()
    assert (root / "a/resumable/debris").exists()  # a resumable task gets its unfinished directory back


def test_runner_goes_on_past_a_failed_task_and_names_it(tmp_path):
    log = tmp_path / CALLS
    root = tmp_path / "r"
    tasks = [toy("a/bad", 1, log, fail=True), toy("a/good", 1, log), toy("b/after-bad", 1, log, needs=("a/bad",)),
             toy("c/after-that", 1, log, needs=("b/after-bad",))]
    with pytest.raises(RuntimeError, match=r"1 task\(s\) failed: a/bad \(ValueError: toy failure; its output is in "
                                           r".*a/bad.log\)\. Not run, as they need a failed task: b/after-bad, "
                                           r"c/after-that\. The 1 finished tasks are kept"):
        runner.run_tasks(root, tasks, workers=1, progress=False, say=lambda m: None)
    assert (root / "a/good/done.json").is_file() and not (root / "a/bad").exists()
    assert "ValueError: toy failure" in (root / "a/bad.log").read_text()  # the traceback
    assert calls(log) == ["bad.partial", "good.partial"]


def test_runner_runs_a_real_command_into_an_empty_directory(tmp_path, tiny_preset):
    """A command that refuses a non-empty --out (here a fault run) gets its directory empty: the
    task's log waits beside it and moves in at the end."""
    from granfault.reproduce.tasks import fault_task

    task = fault_task("fault/tiny", seed=0, until=30.0, preset="tiny")
    runner.run_tasks(tmp_path, [task], workers=1, progress=False, say=lambda m: None)
    assert (tmp_path / "fault/tiny/slips.parquet").is_file()
    assert "granfault: t = 30.0" in (tmp_path / "fault/tiny/task.log").read_text()
    assert not (tmp_path / "fault/tiny.log").exists()


def test_runner_refuses_a_directory_in_use(tmp_path):
    import fcntl

    root = tmp_path / "r"
    root.mkdir()
    with open(root / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(RunDirectoryError, match="in use by another"):
            runner.run_tasks(root, [], workers=1, progress=False)


def _toy_studies(log):
    def verdicts(ctx):
        value = int((ctx.path("b/two") / "value.txt").read_text())
        return [Verdict("F1", "partly", f"value {value}")]

    return [Study("a", "A", (), lambda level: [toy("a/one", 1, log)], lambda ctx: []),
            Study("b", "B", ("F1",), lambda level: [toy("b/two", 2, log, needs=("a/one",))], verdicts)]


def test_plan_pulls_in_the_tasks_a_study_needs(tmp_path, monkeypatch):
    monkeypatch.setattr(plan, "load_studies", lambda: _toy_studies(tmp_path / CALLS))
    studies, tasks = plan.build_plan("quick", ["b"])
    assert [s.name for s in studies] == ["b"] and [t.name for t in tasks] == ["a/one", "b/two"]
    with pytest.raises(InvalidParameterError, match=r"`only`.*unknown study nosuch.*choose from a, b"):
        plan.build_plan("quick", ["nosuch"])
    with pytest.raises(InvalidParameterError, match=r"`level`.*use one of quick, standard, full"):
        plan.build_plan("medium")


def test_reproduce_writes_a_report_with_every_claim(tmp_path, monkeypatch):
    from granfault.reproduce import reproduce

    monkeypatch.setattr(plan, "load_studies", lambda: _toy_studies(tmp_path / CALLS))
    rep = reproduce(tmp_path / "r", level="quick", only=["b"], workers=1, progress=False, say=lambda m: None)
    assert rep.verdicts["F1"].summary == "value 3"
    md = (tmp_path / "r/report.md").read_text()
    for c in CLAIMS:
        assert f"| [{c.id}](#{c.id.lower()}) |" in md
    assert rep.verdicts["E6"].verdict == "not attempted"
    data = json.loads((tmp_path / "r/report.json").read_text())
    assert [v["claim"] for v in data["verdicts"]] == [c.id for c in CLAIMS]
    assert "wall" not in json.dumps(data)  # the json compares between runs: no timings in it


def test_report_embeds_figures_and_tables_in_html(tmp_path):
    import matplotlib.pyplot as plt

    ctx = Context(tmp_path, "quick", "fault", {})
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    ref = ctx.figure(fig, "F1_line", pl.DataFrame({"x": [0, 1]}), "a line | with a bar", {"seed": 1})
    assert (tmp_path / ref.png).is_file()
    from granfault.tables import read_parquet

    df, meta = read_parquet(tmp_path / ref.table)
    assert df["x"].to_list() == [0, 1] and meta["seed"] == 1 and meta["kind"] == "reproduce_figure"
    verdicts = {c.id: Verdict(c.id, "not attempted", "n/a") for c in CLAIMS}
    verdicts["F1"] = Verdict("F1", "partly", "a | b", (plan.Number("x", 1.23456, 0.1, "d", 4),), ("Rule: *x*",),
                             (ref,))
    fault_study = Study("fault", "The fault", ("F1", "F2", "F3", "F4", "F5"), lambda lv: [], lambda c: [])
    write_report(tmp_path, Report("quick", verdicts, [fault_study], {}, {"version": "t", "commit": "c",
                                                                         "host": "h"}))
    page = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64,iVBOR" in page and "<td>a | b</td>" in page and "1.235 ± 0.1 d" in page
    assert "<i>x</i>" in page


def test_verdict_refuses_an_unknown_word():
    with pytest.raises(ValueError, match="not one of"):
        Verdict("F1", "agrees", "x")


def test_cli_rejects_a_bad_level(capsys):
    from granfault.cli import main

    with pytest.raises(SystemExit):
        main(["reproduce", "--out", "x", "--level", "medium"])
    assert "invalid choice: 'medium'" in capsys.readouterr().err


# --- the quick level end to end ------------------------------------------------------------------

QUICK_BUDGET_S = 900  # the target is 10 min on 2 cores; the test allows for a slow host


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """`granfault reproduce --level quick` into a fresh directory (one run for the module)."""
    out = tmp_path_factory.mktemp("quick")
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "granfault.cli", "reproduce", "--level", "quick", "--out", str(out),
                           "--quiet"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, time.perf_counter() - start


@pytest.mark.reproduce
def test_quick_level_gives_a_verdict_on_every_claim(quick):
    out, wall = quick
    data = json.loads((out / "report.json").read_text())
    assert {v["claim"] for v in data["verdicts"]} == {c.id for c in CLAIMS}
    for v in data["verdicts"]:
        assert v["verdict"] in plan.VERDICTS and v["verdict"] != "not attempted", v
        assert v["summary"]
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,iVBOR") >= 10
    print(f"quick level: {wall:.0f} s")
    assert wall < QUICK_BUDGET_S


@pytest.mark.reproduce
def test_killed_reproduction_finishes_with_the_same_report(quick, tmp_path):
    """SIGTERM to the whole reproduction while its fault runs are midway, then run it again: the
    fault runs resume from their checkpoints and the report's numbers are those of the run that
    was never stopped."""
    out, _ = quick
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "granfault.cli", "reproduce", "--level", "quick", "--only", "fault", "--out",
           str(killed), "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 300
    while not list(killed.glob("fault/seed*.partial/manifest.json")) and time.time() < deadline:
        time.sleep(1)
    time.sleep(20)  # into the drive, past the first checkpoint
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=120)
    assert proc.returncode != 0
    assert list(killed.glob("fault/seed*.partial")), "the kill came after the fault runs finished"
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr[-3000:]
    first = {v["claim"]: v for v in json.loads((out / "report.json").read_text())["verdicts"]}
    second = {v["claim"]: v for v in json.loads((killed / "report.json").read_text())["verdicts"]}
    for cid in ("F1", "F2", "F3", "F4", "F5"):
        assert second[cid] == first[cid]


def test_publish_writes_an_index_and_a_page_per_study(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from granfault.reproduce import reproduce

    def verdicts(ctx):
        fig = plt.figure()
        ref = ctx.figure(fig, "F1_x", pl.DataFrame({"x": [1]}), "x")
        return [Verdict("F1", "partly", "value", figures=(ref,))]

    study = Study("fault", "The fault", ("F1",), lambda level: [toy("fault/one", 1, tmp_path / CALLS)], verdicts)
    monkeypatch.setattr(plan, "load_studies", lambda: [study])
    docs = tmp_path / "docs"
    reproduce(tmp_path / "r", workers=1, progress=False, publish=docs, say=lambda m: None)
    index = (docs / "index.md").read_text()
    assert "generated by `granfault reproduce --level quick --publish docs`" in index
    assert "| [F1](fault.md#f1) | §2a, Fig. 7 | partly | value |" in index
    page = (docs / "fault.md").read_text()
    assert page.startswith("# The fault\n") and "## F1" in page and "](fault/report/F1_x.png)" in page
    assert (docs / "fault/report/F1_x.png").is_file() and (docs / "fault/report/F1_x.parquet").is_file()


def test_a_fault_run_can_run_outside_the_main_thread():
    """A Dask worker runs tasks in threads: the run's signal guard must not need the main thread."""
    import threading

    from granfault.cli.rundir import SignalGuard

    errors = []

    def body():
        try:
            with SignalGuard() as guard, guard.critical():
                pass
        except Exception as exc:  # the test reports whatever it is
            errors.append(exc)

    th = threading.Thread(target=body)
    th.start()
    th.join()
    assert errors == []
