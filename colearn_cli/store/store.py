"""The one SQLite file: schema from db/migrations, one transaction per episode (or per set).

`Store` is put together from its rooms: base.py (opening, migrations, transactions, the
audit log), participants.py (enrolment, withdrawal), runs.py (sessions, sets, episodes,
checkpoints, the experimenter's marks); rows.py holds an episode's rows, schema.py the file's
location, version and locks."""

from __future__ import annotations

from colearn_cli.store.participants import ParticipantRecords
from colearn_cli.store.rows import EpisodeRow as EpisodeRow
from colearn_cli.store.rows import q_json as q_json
from colearn_cli.store.runs import ExperimenterMarks, RunRecords
from colearn_cli.store.schema import DEFAULT_DB as DEFAULT_DB
from colearn_cli.store.schema import ENV_DB as ENV_DB
from colearn_cli.store.schema import MIGRATIONS_DIR as MIGRATIONS_DIR
from colearn_cli.store.schema import StoreError as StoreError
from colearn_cli.store.schema import StoreUnavailable as StoreUnavailable
from colearn_cli.store.schema import _split_sql as _split_sql
from colearn_cli.store.schema import default_db_path as default_db_path


class Store(ParticipantRecords, RunRecords, ExperimenterMarks):
    """Nothing else writes the file. Live studies commit every episode; simulated ones may
    batch a set into one transaction (its seed re-creates it)."""
