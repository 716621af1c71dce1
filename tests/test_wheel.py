"""The wheel works outside the checkout: built from the sources, installed (not editable) into a
fresh virtual environment, started from a folder outside the repository, the service serves the
dashboard, its health and a live session's frames. And pyproject.toml's list of packages names
every package folder, so a new one cannot be left out of the wheel."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "core", "app", "static")   # what the build reads


def _package_folders() -> set[str]:
    found = set()
    for package in ("core", "app"):
        for path in [REPO / package, *(REPO / package).rglob("*")]:
            if path.is_dir() and path.name != "__pycache__" and any(path.glob("*.py")):
                found.add(".".join(path.relative_to(REPO).parts))
    for path in [REPO / "static", *(REPO / "static").rglob("*")]:
        if path.is_dir():
            found.add(".".join(("app", *path.relative_to(REPO).parts)))
    return found


def test_pyproject_lists_every_package_folder():
    tomllib = pytest.importorskip("tomllib")   # Python 3.11+
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(config["packages"]) == _package_folders(), "add the folder to [tool.setuptools] packages"
    assert config["package-dir"] == {"app.static": "static"}
    assert all(config["package-data"].get(p) == ["*"] for p in config["packages"] if p.startswith("app.static"))


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _build_and_install(tmp: Path) -> Path:
    """The wheel of a copy of the sources (a clean tree: no build/ left over), installed into a
    virtual environment whose dependencies are this environment's (a .pth file: nothing to
    download); returns the environment's folder."""
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        source = REPO / name
        if source.is_dir():
            shutil.copytree(source, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(source, src / name)
    dist = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = dist.glob("socsim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("app/static/index.html", "app/static/live-defaults.json", "app/static/js/main.js",
                 "app/static/vendor/uPlot.esm.js", "app/migrations/versions/0001_initial.py",
                 "app/migrations/script.py.mako", "core/controllers/agent.py"):
        assert name in names, f"{name} is not in the wheel"
    env = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True, timeout=120)
    purelib = Path(subprocess.run([str(env / "bin" / "python"), "-c", "import sysconfig; "
                                   "print(sysconfig.get_paths()['purelib'])"], check=True, capture_output=True,
                                  text=True).stdout.strip())
    # this environment's packages after the new one's own (a path in a .pth file: its .pth files,
    # an editable socsim's finder among them, are not run)
    (purelib / "socsim-test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(env / "bin" / "python"), "install", "--no-deps",
                    "--no-index", "-q", str(wheel)], check=True, capture_output=True, timeout=300)
    return env


@pytest.mark.slow
def test_the_installed_wheel_serves_the_dashboard_and_live_frames_outside_the_checkout(tmp_path):
    import httpx
    from websockets.sync.client import connect

    env_dir = _build_and_install(tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SOCSIM_DATABASE_URL", "SOCSIM_API_TOKEN")}
    env["SOCSIM_VISER_PORT"] = "0"
    env["SOCSIM_WARMUP"] = "off"  # the live frame's fixed compiles (or loads) in its session; no background warm-up
    where = subprocess.run([str(env_dir / "bin" / "python"), "-c", "import app, core; print(app.__file__); "
                            "print(core.__file__)"], cwd=work, env=env, check=True, capture_output=True,
                           text=True).stdout.split()
    assert all(p.startswith(str(env_dir)) for p in where), f"imported from the checkout: {where}"

    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    log = open(tmp_path / "server.log", "wb")
    proc = subprocess.Popen([str(env_dir / "bin" / "socsim"), "serve", "--port", str(port)], cwd=work, env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while True:
            assert proc.poll() is None, (tmp_path / "server.log").read_text()
            try:
                health = httpx.get(url + "/api/health", timeout=2)
                break
            except httpx.HTTPError:
                assert time.monotonic() < deadline, "the server did not come up"
                time.sleep(0.2)
        assert health.status_code == 200 and health.json()["status"] == "ok"
        page = httpx.get(url + "/", timeout=10)
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert page.text == (REPO / "static" / "index.html").read_text(), "the dashboard, as in static/"
        assert httpx.get(url + "/js/main.js", timeout=10).status_code == 200
        assert httpx.get(url + "/live-defaults.json", timeout=10).json() == json.loads(
            (REPO / "static" / "live-defaults.json").read_text())

        r = httpx.post(url + "/api/live", json={"scenario": {"grid": [2, 2], "controller": "fixed",
                                                             "duration_s": 600}, "speed": 20}, timeout=30)
        assert r.status_code == 201, r.text
        with connect(f"ws://127.0.0.1:{port}{r.json()['ws']}", open_timeout=30) as ws:
            kinds = []
            while "frame" not in kinds:
                message = json.loads(ws.recv(timeout=60))
                kinds.append(message["type"])
            assert kinds[0] == "hello" and message["runs"] and message["t"] >= 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)
        log.close()
    assert (work / "socsim.db").exists(), "its database is in the working folder, the wheel's migrations ran"
