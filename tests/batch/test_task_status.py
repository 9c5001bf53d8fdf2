"""TaskStatus: records written with the enum read back (JSON, CSV) as values that compare equal to it."""

import csv
import io
import json

import pytest
from previo.batch.status import FINISHED, TaskStatus


def test_task_status_round_trips_through_json_and_csv():
    rec = {"id": "a", "status": TaskStatus.STOPPED}
    back = json.loads(json.dumps(rec))
    assert back["status"] == "stopped" and back["status"] == TaskStatus.STOPPED and back["status"] in FINISHED
    buf = io.StringIO()
    csv.writer(buf).writerow([rec["status"], TaskStatus.NOT_RUN])
    assert buf.getvalue().strip() == "stopped,not run"
    assert TaskStatus("failed") is TaskStatus.FAILED and TaskStatus.FAILED not in FINISHED
    with pytest.raises(ValueError):
        TaskStatus("done")
