"""The job keeps the plan of its runs made at submission (app.jobs.plan.plan_record).

A job row of 0001 has no plan (null): it is planned again from its scenario, vary and runs
when it runs, as before.

Revision ID: 0002
Revises: 0001
Create Date: 2027-01-10
"""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


# Plain ALTER TABLE on every database (recreate="never"): SQLite adds and (from 3.35 on) drops a
# column in place, where copying the table would trip the run table's foreign key.
def upgrade() -> None:
    with op.batch_alter_table("job", recreate="never") as batch:
        batch.add_column(sa.Column("plan", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("job", recreate="never") as batch:
        batch.drop_column("plan")
