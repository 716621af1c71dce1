"""The `socsim` command line: JSON contract, summary, decision dump, clear errors."""

import csv
import json
import subprocess
import sys

import pytest

from app.cli import main

REQUIRED = {"avg_delay_s", "avg_stopped_s", "avg_travel_time_s", "vehicles_generated", "vehicles_completed",
            "vehicles_in_network", "vehicles_in_entry_queues", "throughput_veh_h",
            "switches_per_intersection_h", "by_class", "scenario", "seed", "version"}


def test_run_json_has_the_documented_fields(capsys):
    assert main(["run", "--controller", "maxpressure", "--q", "300", "--hours", "0.25", "--seed", "3",
                 "--grid", "2x3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert REQUIRED <= set(out)
    assert out["seed"] == 3 and out["scenario"]["grid"] == [2, 3] and out["scenario"]["duration_s"] == 900
    assert out["vehicles_generated"] == (out["vehicles_completed"] + out["vehicles_in_network"]
                                         + out["vehicles_in_entry_queues"])
    assert set(out["by_class"]) == {"fast", "slow"}


def test_controllers_lists_every_parameter_numbers_and_named_options(capsys):
    from core.controllers import registry

    assert main(["controllers"]) == 0
    out = capsys.readouterr().out
    for spec in registry.describe_all():
        assert f"{spec['name']}: " in out
        for p in spec["params"]:
            assert f"    {p['name']} = " in out, (spec["name"], p["name"])
    assert "empty_stage = hold  {hold, leave}" in out and "upstream = front_run  {front_run, movement}" in out
    # a reading the defaults rule decides shows its default beyond the paper's network too (core/readings.py)
    assert "empty_stage = hold  {hold, leave}  (beyond the paper's network: leave)" in out
    assert "variant = varaiya  {varaiya, capacity}  (beyond the paper's network: capacity)" in out
    assert "upstream = front_run  {front_run, movement}  (beyond" not in out


def test_keep_clear_is_left_to_the_defaults_rule_unless_given(capsys):
    base = ["run", "--hours", "0.01", "--grid", "1x1", "--q", "0", "--json"]
    assert main(base) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["keep_clear"] == "cell"
    assert main(base + ["--turn-left", "0.2"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["keep_clear"] == "room"
    assert main(base + ["--turn-left", "0.2", "--keep-clear", "cell"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["keep_clear"] == "cell"


def test_readings_only_with_the_turns_design():
    proc = subprocess.run([sys.executable, "-m", "app", "reproduce", "--figure", "5", "--readings", "physical",
                           "--runs", "1", "--out", "/nonexistent"], capture_output=True, text=True)
    assert proc.returncode == 2 and "readings: only with --figure turns" in proc.stderr


def test_run_on_two_threads_prints_the_same_measures(capsys):
    args = ["run", "--controller", "soc2m", "--q", "540", "--hours", "0.1", "--grid", "3x3", "--json"]
    assert main(args) == 0
    serial = json.loads(capsys.readouterr().out)
    assert main(args + ["--threads", "2"]) == 0
    assert json.loads(capsys.readouterr().out) == serial


def test_run_summary_and_decisions_csv(tmp_path, capsys):
    path = tmp_path / "decisions.csv"
    assert main(["run", "--hours", "0.05", "--grid", "1x2", "--decisions", str(path),
                 "--param", "cycle_s=40"]) == 0
    text = capsys.readouterr().out
    assert "average delay" in text and "fixed on 1x2" in text
    rows = list(csv.DictReader(path.open()))
    # every second but the last 4 s of each 5 s setup (switches at 20, 40, …, 160 s)
    assert len(rows) == 2 * (180 - 8 * 4)
    assert {r["chosen"] for r in rows} == {"NS", "WE"}


def test_the_decisions_csv_says_until_when_each_minimum_green_holds(tmp_path, capsys):
    """An agent under the default ``in_min_green = skip`` decides nothing while the minimum green
    refuses a switch: each such green is one row at its first second (τ = 5 s after the switch
    decided), with no choice and ``held_until`` = that second + the minimum green (5 s)."""
    path = tmp_path / "decisions.csv"
    assert main(["run", "--controller", "soc2", "--q", "540", "--hours", "0.1", "--grid", "1x2",
                 "--decisions", str(path)]) == 0
    capsys.readouterr()
    rows = list(csv.DictReader(path.open()))
    for i in ("0", "1"):
        mine = [r for r in rows if r["intersection"] == i]
        switches = [int(r["t_s"]) for r in mine if r["chosen"] and r["chosen"] != r["current"]]
        held = [r for r in mine if not r["chosen"]]
        assert len(switches) >= 5
        assert [int(r["t_s"]) for r in held] == [t + 5 for t in switches if t + 5 < 360]
        assert all(int(r["held_until"]) == int(r["t_s"]) + 5 and r["certain"] == "" for r in held)
        assert all(r["held_until"] == "" for r in mine if r["chosen"])   # no decision inside a minimum green


@pytest.mark.parametrize("args, message", [
    (["--q", "-5"], "q: must be between 0 and 3600"),
    (["--slow-fraction", "2"], "slow_fraction: must be between 0 and 1"),
    (["--grid", "0x4"], "grid:"),
    (["--controller", "nope"], "controller: unknown controller"),
    (["--hours", "0"], "hours: must be > 0"),
    (["--param", "cycle_s=5"], "controller_params.cycle_s"),
    (["--param", "colour=5"], "controller_params.colour: unknown parameter"),
    (["--threads", "0"], "threads: must be >= 1 (got 0)"),
    (["--we-links", "10,x"], "we-links: expected cells per link separated by commas"),
    (["--grid", "2x3", "--ns-links", "12,20"], "network.ns_links: must be 3 link lengths"),
])
def test_bad_input_exits_2_with_the_field_named(args, message):
    proc = subprocess.run([sys.executable, "-m", "app", "run", *args], capture_output=True, text=True)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert proc.stdout == ""


def test_a_grid_of_uneven_blocks_from_the_command_line(capsys):
    assert main(["run", "--grid", "2x3", "--we-links", "10,25,8,30", "--ns-links", "12,20,6", "--hours", "0.05",
                 "--controller", "maxpressure", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"]["network"] == {"kind": "grid", "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]}
    assert out["scenario"]["link_cells"] == 30 and out["vehicles_completed"] > 0


@pytest.mark.parametrize("controller", ["fixed", "maxpressure", "sotl", "soc", "soc2", "socm", "soc2m"])
def test_every_controller_and_detection_from_the_command_line(controller, capsys):
    for detection in ("rvd", "vsn"):
        assert main(["run", "--controller", controller, "--detection", detection, "--hours", "0.1", "--grid", "2x2",
                     "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["scenario"]["controller"] == controller and out["scenario"]["detection"] == detection
        assert out["decisions"] > 0
