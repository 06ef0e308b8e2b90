"""The breakage files written during a run reuse the text of rows formatted before
(yade_scripts/breakage/ledger.py): the reused file is the one a fresh write makes, the last rows
are formatted again (a completing replacement may still change them), and the run's last flush
formats everything afresh, so its files never depend on the flushes before it."""
from __future__ import annotations

import math

from yade_scripts.breakage.ledger import REFORMAT_TAIL, BreakageLedger, write_csv_atomic

COLS = ["event", "t10", "cause", "fragment_ids"]


def _rows(n):
    return [{"event": k, "t10": 0.1 * k + 1e-17, "cause": "strength" if k % 3 else 'a "quoted", comma',
             "fragment_ids": [k, k + 1]} for k in range(n)] + [{"event": n, "t10": math.nan}]


def test_a_reusing_write_gives_the_fresh_file_and_refreshes_its_tail(tmp_path):
    rows = _rows(60)
    write_csv_atomic(str(tmp_path / "fresh.csv"), COLS, rows)
    cache = []
    write_csv_atomic(str(tmp_path / "reused.csv"), COLS, rows[:30], cache)
    rows[29]["cause"] = "refinement"          # a row of the tail changed after it was written
    write_csv_atomic(str(tmp_path / "reused.csv"), COLS, rows, cache)
    write_csv_atomic(str(tmp_path / "fresh.csv"), COLS, rows)
    assert (tmp_path / "reused.csv").read_text() == (tmp_path / "fresh.csv").read_text()
    assert len(cache) == len(rows)


def test_only_the_last_flush_is_sure_to_hold_a_late_change_beyond_the_tail(tmp_path):
    led = BreakageLedger(str(tmp_path))
    led.ledger = [{"event": k, "t10": 0.5} for k in range(REFORMAT_TAIL + 5)]
    led.flush(reuse=True)
    led.ledger[0]["t10"] = 0.25               # changed far behind the tail: a reusing flush keeps the old text
    led.ledger.append({"event": 99, "t10": 0.5})
    led.flush(reuse=True)
    assert (tmp_path / "ledger.csv").read_text().splitlines()[1].split(",")[15] == "0.5"
    led.flush()                               # the run's end: everything formatted afresh
    assert (tmp_path / "ledger.csv").read_text().splitlines()[1].split(",")[15] == "0.25"
