"""Eight processes observe and suggest on one study store at once: nothing is lost, losers get one line."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from vantage.cli.main import main

pytestmark = pytest.mark.slow

PROCESSES = 8

# Holds the writer lock until every worker has been refused once (each leaves a file in a folder).
_HOLDER = textwrap.dedent(
    """
    import os, sys, time
    from vantage.study import Study
    store, refused, workers = sys.argv[1], sys.argv[2], int(sys.argv[3])
    with Study.open(store):
        print("ready", flush=True)
        deadline = time.monotonic() + 300
        while len(os.listdir(refused)) < workers and time.monotonic() < deadline:
            time.sleep(0.05)
    """
)

# Observe one trial (then, with suggest=1, ask for one more view), retrying while another process writes.
_WORKER = textwrap.dedent(
    """
    import contextlib, io, json, sys, time
    from vantage.cli.main import main
    store, trial, successes, suggest, refused = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == "1", sys.argv[5]
    refusals, suggested = [], []

    def until_done(argv):
        while True:
            err, out = io.StringIO(), io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                code = main(argv)
            if code == 0:
                return out.getvalue()
            refusals.append(err.getvalue())
            open(f"{refused}/{trial}", "w").close()
            time.sleep(0.02)

    until_done(["study", "observe", "--store", store, "--id", trial, "--successes", successes, "--trials", "20"])
    if suggest:
        asked = until_done(["study", "suggest", "--store", store, "-q", "1", "--json"])
        suggested = [r["id"] for r in json.loads(asked)]
    print(json.dumps({"refusals": refusals, "suggested": suggested}))
    """
)


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_eight_writers_at_once_lose_nothing_and_are_refused_in_one_line(tmp_path, capsys) -> None:
    store = str(tmp_path / "S.db")
    assert main(["study", "create", "--store", store, "--task", "Lift", "--q", "8", "--init", "8"]) == 0
    assert main(["study", "suggest", "--store", store, "--json"]) == 0
    ids = [r["id"] for r in json.loads(capsys.readouterr().out.splitlines()[-1])]
    assert len(ids) == PROCESSES
    # a writer holds the store until every one of the eight has met the lock
    refused = tmp_path / "refused"
    refused.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, store, str(refused), str(PROCESSES)], stdout=subprocess.PIPE, text=True
    )
    assert holder.stdout.readline().strip() == "ready"
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", _WORKER, store, str(i), str(i + 2), "1" if k % 2 else "0", str(refused)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k, i in enumerate(ids)
    ]
    reports = []
    for proc in workers:
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-2000:]
        reports.append(json.loads(out.splitlines()[-1]))
    assert holder.wait(timeout=60) == 0

    refusals = [r for report in reports for r in report["refusals"]]
    assert all(report["refusals"] for report in reports) and len(list(refused.iterdir())) == PROCESSES
    for text in refusals:
        assert text.count("\n") == 1 and "open for writing by another process" in text, text
    assert main(["study", "status", "--store", store, "--json"]) == 0
    trials = {t["id"]: t for t in json.loads(capsys.readouterr().out)["trials"]}
    for i in ids:  # every observation is there, with its own numbers
        assert trials[i]["state"] == "done" and (trials[i]["successes"], trials[i]["trials"]) == (i + 2, 20)
    suggested = [i for report in reports for i in report["suggested"]]
    assert len(suggested) == PROCESSES // 2 and len(set(suggested)) == len(suggested)
    assert sorted(trials) == sorted(ids + suggested)
