"""The service's one settings object (pydantic-settings, environment prefix ``SOCSIM_``).

Every knob of the web service is here, read once from the environment (or a ``.env`` file in
the working folder): ``SOCSIM_DATABASE_URL=postgresql+psycopg://… make run``. Limits are
named after their setting so that a refused request can say which one it hit.
"""

from __future__ import annotations

import os
from functools import lru_cache
from typing import Annotated, Literal, Optional

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SOCSIM_", env_file=".env", extra="ignore")

    database_url: str = Field("sqlite:///./socsim.db", description="SQLAlchemy URL; SQLite runs in WAL mode")
    host: str = Field("127.0.0.1", description="address the API binds to (loopback by default)")
    port: int = Field(8000, ge=1, le=65535)
    viser_host: str = Field("127.0.0.1", description="address the viser 3-D view binds to")
    viser_port: int = Field(8080, ge=0, le=65535, description="port of the viser view; 0 disables it")
    api_token: Optional[str] = Field(None, description="when set, mutating routes need 'Authorization: Bearer <token>'")
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="allowed CORS origins, comma-separated (none by default)")
    dask_scheduler: Optional[str] = Field(None, description="tcp://host:port of a Dask scheduler; local pool if unset")
    workers: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1, le=256,
                         description="worker processes of the local pool, per running job")
    max_concurrent_jobs: int = Field(2, ge=1, le=64, description="jobs running at once; more wait in the queue")
    max_queued_jobs: int = Field(100, ge=1, description="jobs waiting at once; a submission beyond gets 429")
    max_runs_per_job: int = Field(1000, ge=1, description="points × runs of one job")
    max_grid: int = Field(16, ge=1, le=64, description="rows and columns of a scenario's grid")
    max_duration_s: int = Field(6 * 3600, ge=1, description="simulated seconds of one run")
    max_live_sessions: int = Field(4, ge=0, description="live simulation sessions at once (dashboard and viser)")
    live_fps: float = Field(20.0, gt=0, le=60, description="frames per second a live session sends at most")
    live_idle_s: float = Field(5.0, ge=0, description="a live session ends this long after its last client left")
    live_connect_grace_s: float = Field(30.0, ge=0, description="a new live session ends if no client connects in this time")
    poll_s: float = Field(0.25, gt=0, le=10, description="how often the job manager looks for work and cancels")
    # -- hardening: sizes, streams, origins, leases, retries --------------------------------
    max_body_bytes: int = Field(256 * 1024, ge=1024, le=2**31,
                                description="bytes of a request body, at most; refused (413) before it is read")
    max_event_streams: int = Field(100, ge=0, description="Server-Sent Events streams open at once; one more gets 429")
    live_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="browser origins allowed on the live WebSocket besides the service's "
                                          "own (and SOCSIM_CORS_ORIGINS), comma-separated; * for any")
    live_send_timeout_s: float = Field(30.0, gt=0, description="a live client that takes no message for this "
                                                               "long is dropped (close 4408)")
    lease_s: float = Field(30.0, ge=1, le=3600, description="a running job's lease: renewed by its server, taken "
                                                            "over by another server once it has run out")
    run_retries: int = Field(2, ge=0, le=10, description="times a run lost with its worker process is run again")
    # -- kernels: compiled ahead, at start-up (app.kernels) ----------------------------------
    warmup: Literal["all", "default", "off"] = Field(
        "all", description="compile the kernels in a background process at start-up: every controller (the "
                           "dashboard's default first), the default one only, or none (off)")
    warmup_function: Optional[str] = Field(
        None, description="module:function the warm-up process runs instead of app.warmup.warm, with its "
                          "arguments (tests and demos: a fake warm-up that compiles nothing)")

    @field_validator("cors_origins", "live_origins", mode="before")
    @classmethod
    def _split_origins(cls, value):
        if isinstance(value, str):
            return [o.strip() for o in value.split(",") if o.strip()]
        return value

    @field_validator("warmup", mode="before")
    @classmethod
    def _lower(cls, value):
        return value.strip().lower() if isinstance(value, str) else value

    @field_validator("api_token", "dask_scheduler", "warmup_function", mode="before")
    @classmethod
    def _empty_is_unset(cls, value):
        return None if value == "" else value


@lru_cache
def get_settings() -> Settings:
    return Settings()
