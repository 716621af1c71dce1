"""There is no Docker engine here: the compose file and the Dockerfile are parsed and checked
for the services, ports, volume and profile the deployment needs."""

from __future__ import annotations

from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]


def _compose() -> dict:
    return yaml.safe_load((REPO / "docker-compose.yml").read_text())


def _ports(service: dict) -> set[str]:
    return {str(p) for p in service.get("ports", [])}


def test_service_publishes_api_and_viser_on_loopback_with_the_database_on_a_volume():
    compose = _compose()
    svc = compose["services"]["socsim"]
    assert svc["build"] == "." and "profiles" not in svc
    assert _ports(svc) == {"127.0.0.1:8000:8000", "127.0.0.1:8080:8080"}
    env = svc["environment"]
    assert env["SOCSIM_DATABASE_URL"].startswith("sqlite:////data/")
    assert env["SOCSIM_HOST"] == "0.0.0.0" and env["SOCSIM_PORT"] == "8000" and env["SOCSIM_VISER_PORT"] == "8080"
    assert "SOCSIM_API_TOKEN" in env
    assert "socsim-data:/data" in svc["volumes"]
    assert "socsim-data" in compose["volumes"]
    assert svc["command"] == ["socsim", "serve"]


def test_dask_profile_has_a_scheduler_and_two_workers():
    services = _compose()["services"]
    scheduler = services["dask-scheduler"]
    assert scheduler["profiles"] == ["dask"] and "8786" in " ".join(scheduler["command"])
    workers = [s for name, s in services.items() if name.startswith("dask-worker")]
    assert len(workers) == 2
    for worker in workers:
        assert worker["profiles"] == ["dask"]
        assert "tcp://dask-scheduler:8786" in worker["command"] and worker["depends_on"] == ["dask-scheduler"]
    # nothing of the cluster is published beyond loopback
    for service in services.values():
        assert all(p.startswith("127.0.0.1:") for p in _ports(service))


def test_dockerfile_installs_the_extras_and_serves_on_the_published_ports():
    text = (REPO / "Dockerfile").read_text()
    assert "pip install" in text and "dask" in text and "plots" in text
    assert "EXPOSE 8000 8080" in text and 'CMD ["socsim", "serve"]' in text
    assert "SOCSIM_DATABASE_URL=sqlite:////data/socsim.db" in text
    assert "USER socsim" in text  # not root
