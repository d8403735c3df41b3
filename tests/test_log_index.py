"""A report's read of a log by its summary (hil/log/index.py) against the full streaming read of the same
log: the same events, metadata, attachments and counts; and any damage anywhere in the file (a frame's
chunk, an attachment, the summary, the end cut off) sends it to the full read, which says where."""

from __future__ import annotations

import shutil

import pytest

from hil.log.index import indexed_run
from hil.log.reader import read_run


@pytest.fixture(scope="module")
def log(paper_3s):
    return paper_3s / "run.mcap"


def facts(run):
    return (run.events, run.metadata, run.records, run.attachments, run.media_types, dict(run.topic_counts),
            run.complete)


def test_the_summary_gives_what_the_full_read_gives(log):
    indexed = indexed_run(log, keep_events=True)
    full = read_run(log, keep_frames=False, keep_events=True, frame_facts=True)
    assert indexed is not None and facts(indexed) == facts(full)
    assert indexed.events and indexed.frame_count == full.frame_count > 500 and "scenario.json" in indexed.attachments
    assert indexed_run(log, keep_events=False).events == []


@pytest.mark.parametrize("where", ["a frame's chunk", "an attachment", "the summary", "the end cut off"])
def test_damage_anywhere_sends_the_report_to_the_full_read_which_says_so(log, tmp_path, where):
    damaged = tmp_path / "run.mcap"
    shutil.copy(log, damaged)
    data = bytearray(damaged.read_bytes())
    spot = {"a frame's chunk": len(data) // 3, "an attachment": data.rfind(b"BusType"),
            "the summary": len(data) - 200}.get(where)
    if spot is None:
        data = data[:-40]
    else:
        data[spot] ^= 0x55
    damaged.write_bytes(bytes(data))
    assert indexed_run(damaged, keep_events=True) is None
    report = read_run(damaged, keep_frames=False, keep_events=True, frame_facts=False)
    full = read_run(damaged, keep_frames=False, keep_events=True, frame_facts=True)
    assert not report.complete and report.problem == full.problem != ""
