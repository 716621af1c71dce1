"""Database engine and sessions; the schema is created and migrated by Alembic at start-up.

SQLite (the default, a file in the working folder) runs in WAL mode with a busy timeout, so
the API's readers never wait for the job manager's writes; PostgreSQL goes through the same
code (``SOCSIM_DATABASE_URL=postgresql+psycopg://user:pw@host/db``, extra ``postgres``).
"""

from __future__ import annotations

from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlmodel import Session, create_engine

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
POOL_SIZE = 48  # > the 40 threads of the request thread pool


def make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        # A connection per request thread stays open in the pool (40 request threads plus the
        # job manager's): connecting anew runs the pragmas and reads the schema, which under
        # load was most of a status request's time.
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30},
                               pool_size=POOL_SIZE, max_overflow=POOL_SIZE)

        @sa.event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):  # noqa: ANN001
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=20, max_overflow=POOL_SIZE)


def alembic_config(engine: Engine):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", engine.url.render_as_string(hide_password=False).replace("%", "%%"))
    return cfg


def migrate(engine: Engine, revision: str = "head") -> None:
    """``alembic upgrade head`` (or to ``revision``) on this engine's database."""
    from alembic import command

    cfg = alembic_config(engine)
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)


SUBMIT_LOCK = 0x50C5_0001   # PostgreSQL advisory lock of the queue's limit


def lock_queue(session: Session) -> None:
    """Take the database's lock of the job queue for the rest of this transaction, so that a
    count of the queue and the write that depends on it are one step for every request of every
    server on the database: SQLite's write lock (``BEGIN IMMEDIATE``, the first statement of the
    transaction), PostgreSQL's transaction-scoped advisory lock. Released by commit or rollback."""
    conn = session.connection()
    name = conn.dialect.name
    if name == "sqlite":
        conn.exec_driver_sql("BEGIN IMMEDIATE")
    elif name == "postgresql":
        conn.execute(sa.text("SELECT pg_advisory_xact_lock(:key)"), {"key": SUBMIT_LOCK})


def session(engine: Engine) -> Session:
    return Session(engine, expire_on_commit=False)
