"""A running job's lease: which server runs it, and until when it says so.

``lease_owner`` (``host:pid:nonce`` of the server's job manager) and ``lease_expires`` (Unix
time) are set when a server claims a job and renewed while it runs it; another server on the
same database takes the job over only once the lease has run out (or, on the same host, once
the owner's process is gone). Null in rows from before 0003: such a running job is taken over
at once, as before.

Revision ID: 0003
Revises: 0002
Create Date: 2027-01-20
"""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("job", recreate="never") as batch:
        batch.add_column(sa.Column("lease_owner", sa.String(128), nullable=True))
        batch.add_column(sa.Column("lease_expires", sa.Float(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("job", recreate="never") as batch:
        batch.drop_column("lease_expires")
        batch.drop_column("lease_owner")
