"""``socsim warm`` and the compile notice: a run on a cold kernel cache says once, on stderr, that
it compiles (and a second run says nothing), stdout stays one JSON document; ``socsim warm``
compiles ahead, skips what is warm and reports as JSON; sweeps and reproductions compile in the
parent, before any worker starts, and only what their pending runs need."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from app import cli_warm, warmup
from app.cli import main
from app.cli_lab import design_pairs
from app.lab.designs import RVD_CONTROLLERS, VSN_CONTROLLERS
from app.warmup import Step
from core.controllers import registry
from tests.app.conftest import REPO

NOTICE = "compiling fixed's kernels for first use on this machine (about "


def socsim(*args, cache):
    env = {**os.environ, "SOCSIM_KERNEL_CACHE": str(cache)}
    env.pop("NUMBA_CACHE_DIR", None)   # it would replace the root (core/kernel_cache.py)
    return subprocess.run([sys.executable, "-m", "app", *args], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.slow
def test_a_cold_run_says_once_that_it_compiles_and_warm_reports_json(tmp_path):
    """One true cold compile (an empty cache root): fixed's, the smallest."""
    run = ["run", "--controller", "fixed", "--grid", "2x2", "--hours", "0.01", "--json"]
    first = socsim(*run, cache=tmp_path)
    assert first.returncode == 0, first.stderr
    lines = first.stderr.replace("\r", "\n").splitlines()
    notices = [line for line in lines if line.startswith("compiling fixed's kernels")]
    assert len(notices) == 1 and notices[0].startswith(NOTICE), first.stderr
    assert notices[0].endswith("s; once per machine, or run 'socsim warm' ahead)")
    result = json.loads(first.stdout)   # stdout is the JSON object alone
    assert result["scenario"]["controller"] == "fixed"

    second = socsim(*run, cache=tmp_path)
    assert second.returncode == 0 and "compiling" not in second.stderr, second.stderr
    assert json.loads(second.stdout) == result

    warm = socsim("warm", "--controller", "fixed", "--json", cache=tmp_path)
    state = json.loads(warm.stdout)
    assert warm.returncode == 0 and "compiling" not in warm.stderr
    assert state["state"] == "ready" and state["compiled"] == [] and state["already_warm"] == ["fixed-rvd-serial"]
    assert state["cache_dir"].startswith(str(tmp_path))
    forced = json.loads(socsim("warm", "--controller", "fixed", "--force", "--json", "--no-progress",
                               cache=tmp_path).stdout)
    assert [c["step"] for c in forced["compiled"]] == ["fixed-rvd-serial"] and forced["already_warm"] == []


# -- without compiling: what runs when, against a recording warm-up ---------------------------------------
@pytest.fixture
def recorder(monkeypatch):
    """app.warmup with nothing warm and a warm-up that records its calls and reports two states."""

    class Calls(list):
        marked: list

    calls, marked = Calls(), []

    def warm(controllers=None, parallel=False, on_progress=None, force=False, steps=None):
        calls.append({"controllers": list(controllers), "parallel": parallel, "force": force,
                      "steps": None if steps is None else [s.tag for s in steps]})
        state = {"state": "compiling", "controller": calls[-1]["controllers"][0], "detection": "rvd",
                 "done": 0.0, "eta_s": 42, "steps_done": 0, "steps": 1}
        if on_progress is not None:
            on_progress(state)
            on_progress({**state, "done": 0.5, "eta_s": 21})
            on_progress({"state": "ready", "compiled": [{"step": "x", "seconds": 1.0}], "seconds": 1.0})
        return {"state": "ready", "compiled": [{"step": f"{c}-rvd-serial", "seconds": 1.0}
                                               for c in calls[-1]["controllers"]], "seconds": 1.0}

    monkeypatch.setattr(warmup, "is_warm", lambda step: False)
    monkeypatch.setattr(warmup, "warm", warm)
    monkeypatch.setattr(warmup, "mark_warm", lambda step, seconds: marked.append(step))
    calls.marked = marked
    return calls


def test_run_compiles_first_with_one_notice_then_marks_its_step(recorder, capsys):
    assert main(["run", "--controller", "soc2m", "--detection", "vsn", "--grid", "1x1", "--hours", "0.001",
                 "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["scenario"]["controller"] == "soc2m"
    assert err.count("compiling soc2m's kernels for first use on this machine (about 42 s; once per machine, "
                     "or run 'socsim warm' ahead)") == 1, err
    assert recorder == [{"controllers": ["soc2m"], "parallel": False, "force": False,
                         "steps": ["soc2m-vsn-serial"]}], "its own detection's step only"
    assert recorder.marked == [Step("soc2m", "vsn", False)], "the run's own step"


def test_a_threaded_run_needs_the_threaded_step(recorder, capsys):
    assert main(["run", "--controller", "fixed", "--grid", "1x1", "--hours", "0.001", "--threads", "2"]) == 0
    assert "compiling fixed's kernels (serial and threaded) for first use" in capsys.readouterr().err
    assert recorder[0]["parallel"] is True and recorder.marked == [Step("fixed", "rvd", True)]


def test_the_steps_a_run_needs():
    assert cli_warm.needed_steps([("soc2m", "vsn")]) == [Step("soc2m", "vsn", False)]
    assert cli_warm.needed_steps([("fixed", "vsn")]) == [Step("fixed", "rvd", False)], "fixed reads no detection"
    assert cli_warm.needed_steps([("socm", "rvd"), ("socm", "rvd")], parallel=True) == [Step("socm", "rvd", True)]


def test_sweep_compiles_its_pending_controllers_in_the_parent_before_any_run(recorder, capsys, tmp_path):
    out = tmp_path / "runs.jsonl"
    rows_at_warm = []
    warm = warmup.warm

    def checking(controllers=None, **kw):
        rows_at_warm.append(out.read_text().count('"key"') if out.exists() else 0)
        return warm(controllers, **kw)

    warmup.warm = checking   # undone by the recorder's monkeypatch
    argv = ["sweep", "--grid", "1x1", "--hours", "0.001", "--vary", "controller=fixed,sotl", "--runs", "1",
            "--workers", "1", "--out", str(out), "--json", "--no-progress"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert len(json.loads(captured.out)["points"]) == 2
    assert captured.err.count("compiling the kernels of fixed and sotl for first use") == 1, captured.err
    assert recorder == [{"controllers": ["fixed", "sotl"], "parallel": False, "force": False,
                         "steps": ["fixed-rvd-serial", "sotl-rvd-serial"]}]
    assert rows_at_warm == [0], "compiled before the first run"

    assert main(argv) == 0   # resumed: nothing pending, nothing to compile
    assert "compiling" not in capsys.readouterr().err and len(recorder) == 1


def test_reproduce_compiles_the_designs_controllers():
    def pairs(*argv):
        from app.cli import build_parser

        return design_pairs(build_parser().parse_args(["reproduce", *argv]), (4, 4))

    assert pairs("--figure", "5") == {(c, "rvd") for c in RVD_CONTROLLERS}
    assert pairs("--figure", "all") == {(c, "rvd") for c in RVD_CONTROLLERS} | {(c, "vsn") for c in VSN_CONTROLLERS}
    assert {c for c, _ in pairs("--figure", "turns")} == set(registry.names())
    assert pairs("--ablation", "--reading", "window") == {(c, "rvd") for c in RVD_CONTROLLERS}


def test_warm_defaults_to_the_dashboards_controller_and_takes_the_flags(recorder, capsys):
    assert main(["warm", "--no-progress"]) == 0
    assert recorder[-1] == {"controllers": ["soc2m"], "parallel": False, "force": False, "steps": None}
    assert capsys.readouterr().out.startswith("warm: 1 step warmed in 1.0 s (soc2m-rvd-serial 1.0 s)")
    assert main(["warm", "--all", "--threads", "--force", "--json"]) == 0
    assert recorder[-1] == {"controllers": warmup.all_controllers(), "parallel": True, "force": True, "steps": None}
    state = json.loads(capsys.readouterr().out)
    assert state["controllers"][0] == "soc2m" and state["threads"] is True
    assert main(["warm", "--controller", "fixed", "--controller", "sotl", "--controller", "fixed"]) == 0
    assert recorder[-1]["controllers"] == ["fixed", "sotl"]


def test_warm_refuses_an_unknown_controller_naming_the_flag(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["warm", "--controller", "soc3"])
    assert exit_.value.code == 2 and "argument --controller: invalid choice: 'soc3'" in capsys.readouterr().err


def test_warm_with_steps_compiles_exactly_those(monkeypatch):
    ran, marked = [], []
    monkeypatch.setattr(warmup, "is_warm", lambda step: step.detection == "vsn" and step.controller == "socm")
    monkeypatch.setattr(warmup, "_run_step", ran.append)
    monkeypatch.setattr(warmup, "mark_warm", lambda step, seconds: marked.append(step))
    final = warmup.warm(steps=[Step("soc2m", "rvd"), Step("socm", "vsn")])
    assert ran == [Step("soc2m", "rvd")] == marked, "the warm one skipped, no VSN step added"
    assert [c["step"] for c in final["compiled"]] == ["soc2m-rvd-serial"]
