import json
import sqlite3

import pytest

from vantage.cli.main import main


def _dump(path) -> list[str]:
    conn = sqlite3.connect(path)
    try:
        return list(conn.iterdump())
    finally:
        conn.close()


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def store(tmp_path, capsys):
    path = tmp_path / "S.db"
    code, out, _ = _run(capsys, "study", "create", "--store", str(path), "--task", "Lift", "--q", "2", "--init", "2")
    assert code == 0 and "created study" in out
    return path


def test_create_suggest_observe_status_best_export(store, tmp_path, capsys):
    code, out, _ = _run(capsys, "study", "suggest", "--store", str(store), "--json")
    assert code == 0
    records = json.loads(out)
    assert [r["id"] for r in records] == [1, 2]
    for rec in records:
        assert set(rec) == {"id", "view", "camera"}
        assert len(rec["view"]) == 2 and -90 <= rec["view"][0] <= 90 and -45 <= rec["view"][1] <= 45
        assert set(rec["camera"]) == {"pos", "quat_wxyz"} and len(rec["camera"]["quat_wxyz"]) == 4
    assert (
        _run(capsys, "study", "observe", "--store", str(store), "--id", "1", "--successes", "22", "--trials", "50")[0]
        == 0
    )
    results = tmp_path / "results.csv"
    results.write_text("id,successes,trials\n2,30,50\n")
    assert _run(capsys, "study", "observe", "--store", str(store), "--from", str(results))[0] == 0
    code, out, _ = _run(capsys, "study", "suggest", "--store", str(store), "-q", "3", "--json")
    assert [r["id"] for r in json.loads(out)] == [3, 4, 5]
    rows = tmp_path / "more.json"
    rows.write_text(json.dumps([{"id": 3, "successes": 5, "trials": 50}, {"id": 4, "successes": 45, "trials": 50}]))
    assert _run(capsys, "study", "observe", "--store", str(store), "--from", str(rows))[0] == 0
    assert _run(capsys, "study", "observe", "--store", str(store), "--id", "5", "--failed")[0] == 0

    code, out, _ = _run(capsys, "study", "status", "--store", str(store), "--json")
    status = json.loads(out)
    trials = {t["id"]: t for t in status["trials"]}
    assert trials[1]["success_rate"] == 0.44 and trials[4]["state"] == "done" and trials[5]["state"] == "failed"
    assert set(trials[1]) >= {"id", "view", "state", "successes", "trials", "success_rate"}
    assert status["best"]["id"] == 4
    assert set(status["stopping"]) >= {"stop", "rule", "message"}
    code, out, _ = _run(capsys, "study", "status", "--store", str(store))
    assert code == 0 and "best: id 4" in out and "stopping:" in out

    code, out, _ = _run(capsys, "study", "best", "--store", str(store), "--json")
    best = json.loads(out)
    assert best["id"] == 4 and best["successes"] == 45 and "camera" in best
    assert "best: id 4" in _run(capsys, "study", "best", "--store", str(store))[1]

    for name in ("out.json", "out.csv"):
        assert _run(capsys, "study", "export", "--store", str(store), "--out", str(tmp_path / name))[0] == 0
    assert json.loads((tmp_path / "out.json").read_text())["best"]["id"] == 4
    assert len((tmp_path / "out.csv").read_text().splitlines()) == 6


def test_custom_rig_and_negative_values(tmp_path, capsys):
    path = tmp_path / "rig.db"
    code, out, _ = _run(
        capsys, "study", "create", "--store", str(path), "--camera-pos", "0.5,0,1.35",
        "--camera-quat", "0.653,0.271,0.271,0.653", "--pivot-v", "0,0,0.85", "--pivot-h", "0,0,1.35",
        "--strategy", "random", "--seed", "3", "--json",
    )  # fmt: skip
    assert code == 0 and json.loads(out)["optimizer"]["strategy"] == "random"
    code, _, _ = _run(capsys, "study", "observe", "--store", str(path), "--view", "-90,-45", "--successes", "1",
                      "--trials", "4")  # fmt: skip
    assert code == 0
    assert json.loads(_run(capsys, "study", "best", "--store", str(path), "--json")[1])["view"] == [-90.0, -45.0]


@pytest.mark.parametrize(
    "argv",
    [
        ["observe", "--id", "9", "--successes", "1", "--trials", "2"],
        ["observe", "--id", "1", "--successes", "23", "--trials", "50"],  # id 1 already has 22/50
        ["observe", "--id", "2", "--successes", "3", "--trials", "2"],
        ["observe", "--id", "2", "--successes", "-1", "--trials", "2"],
        ["observe", "--id", "2", "--successes", "nan", "--trials", "2"],
        ["observe", "--id", "2", "--successes", "1", "--trials", "inf"],
        ["observe", "--view", "100,0", "--successes", "1", "--trials", "2"],
        ["observe", "--id", "2", "--successes", "1"],
        ["observe", "--from", "results.csv", "--id", "2"],
        ["observe", "--from", "bad.csv"],
        ["observe", "--from", "bad.json"],
        ["observe", "--from", "nolist.json"],
        ["suggest", "-q", "0"],
        ["export", "--out", "x.txt"],
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(store, tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    _run(capsys, "study", "suggest", "--store", str(store))
    _run(capsys, "study", "observe", "--store", str(store), "--id", "1", "--successes", "22", "--trials", "50")
    (tmp_path / "results.csv").write_text("id,successes,trials\n2,1,2\n")
    (tmp_path / "bad.csv").write_text("id,successes,trials\n2,1,2\n9,1,2\n")  # row 2 is bad: nothing is written
    (tmp_path / "bad.json").write_text("[{")
    (tmp_path / "nolist.json").write_text('{"id": 2}')
    before = _dump(store)
    code, out, err = _run(capsys, "study", argv[0], "--store", str(store), *argv[1:])
    assert code == 2 and out == ""
    assert err.startswith("vantage: error: ") and err.count("\n") == 1
    assert _dump(store) == before
    assert not (tmp_path / "x.txt").exists()


def test_store_problems_exit_2(tmp_path, capsys):
    junk = tmp_path / "junk.db"
    junk.write_text("not a database")
    for argv in (
        ["study", "status", "--store", str(junk)],
        ["study", "suggest", "--store", str(junk)],
        ["study", "best", "--store", str(tmp_path / "missing.db")],
        ["study", "create", "--store", str(junk), "--task", "Lift"],  # exists
        ["study", "create", "--store", str(tmp_path / "n.db")],  # no rig
        ["study", "create", "--store", str(tmp_path / "n.db"), "--task", "Lift", "--camera-pos", "0,0,1"],
        ["study", "create", "--store", str(tmp_path / "n.db"), "--task", "Nope"],
        ["study", "create", "--store", str(tmp_path / "n.db"), "--task", "Lift", "--strategy", "grid"],  # no budget
        ["study", "create", "--store", str(tmp_path / "n.db"), "--task", "Lift", "--q", "0"],
        ["study", "create", "--store", str(tmp_path / "n.db"), "--camera-pos", "0,0", "--camera-quat", "1,0,0,0"],
    ):
        code, _, err = _run(capsys, *argv)
        assert code == 2, argv
        assert err.startswith("vantage: error: ") and err.count("\n") == 1, err
    assert junk.read_text() == "not a database"
    assert not (tmp_path / "n.db").exists() and not (tmp_path / "missing.db").exists()
    _run(capsys, "study", "create", "--store", str(tmp_path / "e.db"), "--task", "Lift")
    code, _, err = _run(capsys, "study", "best", "--store", str(tmp_path / "e.db"))
    assert code == 2 and "no observations" in err


def test_candidates_restrict_suggestions(tmp_path, capsys):
    path = tmp_path / "c.db"
    assert _run(capsys, "study", "create", "--store", str(path), "--task", "Lift", "--candidates", "grid67")[0] == 0
    from vantage.viewpoints import grid67

    allowed = {tuple(v.as_list()) for v in grid67()}
    views = [tuple(r["view"]) for r in json.loads(_run(capsys, "study", "suggest", "--store", str(path), "--json")[1])]
    assert len(views) == 4 and set(views) <= allowed


def test_presets_and_overrides(tmp_path, capsys):
    code, out, _ = _run(capsys, "study", "create", "--store", str(tmp_path / "p.db"), "--task", "Lift", "--preset",
                        "paper", "--json")  # fmt: skip
    opt = json.loads(out)["optimizer"]
    assert code == 0
    assert (opt["init"], opt["n_init"], opt["q"], opt["acquisition"]["beta"], opt["gp"]["noise"]) == (
        "random", 4, 4, 0.3, "learned",
    )  # fmt: skip
    code, out, _ = _run(capsys, "study", "create", "--store", str(tmp_path / "d.db"), "--task", "Lift", "--beta", "2",
                        "--noise-deg", "3", "--json")  # fmt: skip
    opt = json.loads(out)["optimizer"]
    assert (opt["init"], opt["acquisition"]["beta"], opt["gp"]["noise"], opt["gp"]["noise_deg"]) == (
        "sobol", 2.0, "binomial", 3.0,
    )  # fmt: skip
    code, _, err = _run(capsys, "study", "create", "--store", str(tmp_path / "x.db"), "--task", "Lift", "--preset", "x")
    assert code == 2 and "unknown preset" in err and not (tmp_path / "x.db").exists()


@pytest.fixture
def per_view_store(tmp_path, capsys):
    path = tmp_path / "P.db"
    code, out, err = _run(capsys, "study", "create", "--store", str(path), "--task", "Lift", "--q", "2", "--init", "2",
                          "--objective-views", "0,0;30,15;-45,0")  # fmt: skip
    assert code == 0 and "3 objective views" in out, err
    _run(capsys, "study", "suggest", "--store", str(path))
    return path


def _per_view(tid: int, counts: list[tuple[list[float], int]], trials: int = 4) -> dict:
    return {"id": tid, "per_view": [{"view": v, "successes": s, "trials": trials} for v, s in counts]}


def test_per_view_results_from_a_hand_written_file(per_view_store, tmp_path, capsys):
    rows = [_per_view(1, [([0, 0], 4), ([30, 15], 1), ([-45, 0], 0)]), _per_view(2, [([-45, 0], 3), ([0, 0], 2),
                                                                                      ([30, 15], 4)])]  # fmt: skip
    file = tmp_path / "per_view.json"
    file.write_text(json.dumps(rows))
    assert _run(capsys, "study", "observe", "--store", str(per_view_store), "--from", str(file))[0] == 0
    status = json.loads(_run(capsys, "study", "status", "--store", str(per_view_store), "--json")[1])
    trials = {t["id"]: t for t in status["trials"]}
    assert (trials[1]["successes"], trials[1]["trials"]) == (5, 12)  # the aggregate is the sums
    assert (trials[2]["successes"], trials[2]["trials"]) == (9, 12)
    assert trials[2]["per_view"] == [  # stored in the study's order of objective views
        {"view": [0.0, 0.0], "successes": 2, "trials": 4},
        {"view": [30.0, 15.0], "successes": 4, "trials": 4},
        {"view": [-45.0, 0.0], "successes": 3, "trials": 4},
    ]
    assert status["config"]["objective_views"] == [[0.0, 0.0], [30.0, 15.0], [-45.0, 0.0]]
    best = json.loads(_run(capsys, "study", "best", "--store", str(per_view_store), "--json")[1])
    assert best["id"] == 2 and best["view"] == trials[2]["view"] and set(best["camera"]) == {"pos", "quat_wxyz"}
    assert best["estimate"] == 0.75 and best["rule"] == "best_observed"
    assert _run(capsys, "study", "observe", "--store", str(per_view_store), "--from", str(file))[0] == 0  # a retry
    rows[1] = _per_view(2, [([-45, 0], 2), ([0, 0], 3), ([30, 15], 4)])  # the same sums, split otherwise
    file.write_text(json.dumps(rows))
    before = _dump(per_view_store)
    code, _, err = _run(capsys, "study", "observe", "--store", str(per_view_store), "--from", str(file))
    assert code == 2 and "other per-view counts" in err and _dump(per_view_store) == before


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (_per_view(1, [([0, 0], 4), ([30, 15], 1)]), "per_view lacks 1 objective view(s), the first [-45,0]"),
        (_per_view(1, [([0, 0], 4), ([30, 15], 1), ([45, 0], 0)]), "view [45,0] is not one of the study's objective"),
        (_per_view(1, [([0, 0], 4), ([0, 0], 1), ([-45, 0], 0)]), "view [0,0] is given twice"),
        (_per_view(1, [([0, 0], 5), ([30, 15], 1), ([-45, 0], 0)]), "successes = 5 > trials = 4"),
        ({**_per_view(1, [([0, 0], 1), ([30, 15], 1), ([-45, 0], 0)]), "successes": 3, "trials": 12}, "not the sums"),
        (
            {"view": [10, 10], "per_view": _per_view(0, [([0, 0], 1), ([30, 15], 1), ([-45, 0], 1)])["per_view"]},
            "need the id of a suggestion",
        ),
    ],
)
def test_bad_per_view_results_are_one_line_and_write_nothing(per_view_store, tmp_path, capsys, row, message):
    file = tmp_path / "per_view.json"
    file.write_text(json.dumps([_per_view(2, [([0, 0], 1), ([30, 15], 1), ([-45, 0], 1)]), row]))  # row 2 is bad
    before = _dump(per_view_store)
    code, out, err = _run(capsys, "study", "observe", "--store", str(per_view_store), "--from", str(file))
    assert code == 2 and out == "" and message in err and err.count("\n") == 1
    assert _dump(per_view_store) == before


def test_per_view_results_need_objective_views(store, tmp_path, capsys):
    _run(capsys, "study", "suggest", "--store", str(store))
    file = tmp_path / "per_view.json"
    file.write_text(json.dumps([_per_view(1, [([0, 0], 1)])]))
    code, _, err = _run(capsys, "study", "observe", "--store", str(store), "--from", str(file))
    assert code == 2 and "this study has no objective views" in err and "--objective-views" in err


def test_objective_views_are_checked_at_create(tmp_path, capsys):
    for views, message in (("0,0;0,0", "listed twice"), ("0,0;120,0", "outside Θ"), ("grid:0x3", "")):
        code, _, err = _run(capsys, "study", "create", "--store", str(tmp_path / "x.db"), "--task", "Lift",
                            "--objective-views", views)  # fmt: skip
        assert code == 2 and message in err and err.count("\n") == 1, err
        assert not (tmp_path / "x.db").exists()


def test_selection_by_posterior_mean(tmp_path, capsys):
    path = tmp_path / "M.db"
    assert _run(capsys, "study", "create", "--store", str(path), "--task", "Lift", "--q", "4", "--init", "4",
                "--selection", "posterior_mean")[0] == 0  # fmt: skip
    views = [r["view"] for r in json.loads(_run(capsys, "study", "suggest", "--store", str(path), "--json")[1])]
    counts = [(1, 1), (12, 20), (3, 20), (4, 20)]  # the lucky 1/1 is not the estimate's choice
    rows = [{"id": i + 1, "successes": s, "trials": n} for i, (s, n) in enumerate(counts)]
    (tmp_path / "r.json").write_text(json.dumps(rows))
    assert _run(capsys, "study", "observe", "--store", str(path), "--from", str(tmp_path / "r.json"))[0] == 0
    best = json.loads(_run(capsys, "study", "best", "--store", str(path), "--json")[1])
    assert best["rule"] == "posterior_mean" and best["view"] in views
    assert 0.0 < best["estimate"] < 1.0
    assert "(posterior_mean)" in _run(capsys, "study", "best", "--store", str(path))[1]
    with pytest.raises(SystemExit) as info:  # argparse's own one-line refusal
        main(["study", "create", "--store", str(tmp_path / "x.db"), "--task", "Lift", "--selection", "luckiest"])
    assert info.value.code == 2 and "--selection" in capsys.readouterr().err and not (tmp_path / "x.db").exists()


def test_composite_study_from_the_cli(tmp_path, capsys):
    path = tmp_path / "C.db"
    code, _out, err = _run(capsys, "study", "create", "--store", str(path), "--task", "Lift", "--q", "2", "--init", "2",
                          "--objective-views", "0,0;30,15;-45,0", "--model", "composite",
                          "--selection", "posterior_mean")  # fmt: skip
    assert code == 0, err
    first = json.loads(_run(capsys, "study", "suggest", "--store", str(path), "--json")[1])
    rows = [_per_view(1, [([0, 0], 4), ([30, 15], 3), ([-45, 0], 0)]), _per_view(2, [([-45, 0], 3), ([0, 0], 1),
                                                                                      ([30, 15], 0)])]  # fmt: skip
    (tmp_path / "pv.json").write_text(json.dumps(rows))
    assert _run(capsys, "study", "observe", "--store", str(path), "--from", str(tmp_path / "pv.json"))[0] == 0
    second = json.loads(_run(capsys, "study", "suggest", "--store", str(path), "--json")[1])
    views = [r["view"] for r in first + second]
    assert len(second) == 2 and len({tuple(v) for v in views}) == 4  # the GP round asks two new views
    best = json.loads(_run(capsys, "study", "best", "--store", str(path), "--json")[1])
    assert best["rule"] == "posterior_mean" and best["view"] in views[:2] and 0 < best["estimate"] < 1
    before = _dump(path)  # a plain result cannot feed the composite model: refused, nothing written
    code, _, err = _run(capsys, "study", "observe", "--store", str(path), "--id", "3", "--successes", "2",
                        "--trials", "12")  # fmt: skip
    assert code == 2 and "needs every result per view" in err and err.count("\n") == 1
    assert _dump(path) == before
    code, _, err = _run(capsys, "study", "create", "--store", str(tmp_path / "x.db"), "--task", "Lift",
                        "--model", "composite")  # fmt: skip
    assert code == 2 and "needs the objective views" in err and not (tmp_path / "x.db").exists()
