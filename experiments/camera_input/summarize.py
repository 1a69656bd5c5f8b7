"""The camera-input experiment over seeds: camera-aware minus camera-blind per family and arm, and the targets.

Reads every results file of the experiment (``experiments/camera_input/results*.json``, one per family, its
training settings and training seed, each written by ``camera_input.py``) and writes a Markdown table and
``summary.json`` beside them. Within a seed the aware and the blind policy of an arm met the same scenes, so
their difference is paired there (``final.vs_base``, the interval of the rollouts' design); the seeds are
independent repeats, so with two or more seeds the interval is Student's t over the seeds' differences, which
holds however each seed's rollouts were drawn. The calibration sweep and randomized scenery are counts per seed,
and their differences are taken the same way over seeds. Each later arm's camera-blind row also carries its
difference from the first arm's camera-blind policy of the same seed (``minus_first_arm``: what the data alone
does for a blind policy; one seed: the pairing ``camera_input.py`` recorded as ``vs_first_arm``).

A seed's arm where either policy ignores its image (its recorded ``reliance`` on the image under
:data:`~vantage.training.reliance.IGNORED_BELOW`: a dead image encoder, a policy acting on the robot's state
alone) compares nothing about the camera: it is listed as void and left out of the table and the targets.

Targets (the camera-input issue): camera-aware at least 10 points above camera-blind over Θ on the same data
with an interval excluding 0, and the best arm at 90% or more over Θ.

    .venv/bin/python experiments/camera_input/summarize.py [--results experiments/camera_input]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.fileio import write_json
from vantage.intervals import over_repeats
from vantage.pipeline.config import load_config
from vantage.training.reliance import IGNORED_BELOW

HERE = Path(__file__).resolve().parent
AWARE_GAIN_TARGET = 0.10
BEST_ARM_TARGET = 0.90


def rate(cell: dict) -> float:
    return cell["successes"] / cell["trials"]


def conditions(cell: dict) -> dict[str, dict]:
    """A policy's counts by condition: over Θ, moving camera, default view, each calibration error, randomized."""
    final = cell["final"]
    out = {"views": final["views"], "dynamic": final["dynamic"], "default": final["default"]}
    out.update({f"noise_{deg}": counts for deg, counts in cell.get("noise", {}).items()})
    if "randomized_scenery" in cell:
        out["randomized"] = cell["randomized_scenery"]
    return out


def blind_to_image(cell: dict) -> bool:
    """Whether the policy's recorded reliance on its image says it ignores it (unrecorded: assumed not)."""
    image = {k: v for k, v in cell.get("reliance", {}).items() if k != "camera_pose"}
    return any(ratio < IGNORED_BELOW for ratio in image.values())


def policy_name(record: dict) -> str:
    """The family, with the training settings its config changes from the preset (``bc (learning_rate 0.0001)``):
    one seed's records of two settings are two policies, summarized apart. Read from the record's
    ``overrides``, or for a record written before it kept them, from its config."""
    overrides = record.get("overrides")
    if overrides is None:
        config = HERE.parents[1] / record.get("config", "")
        overrides = load_config(config).policy.training_overrides() if config.is_file() else {}
    changed = ", ".join(f"{key} {value:g}" if isinstance(value, float) else f"{key} {value}"
                        for key, value in sorted(overrides.items()))  # fmt: skip
    return f"{record['family']} ({changed})" if changed else record["family"]


def without_void(records: list[dict]) -> tuple[list[dict], list[dict]]:
    """The records less their void arms (a policy in them ignores its image), and those arms named; each keeps
    the name of its first arm, the one its later arms' blind cells were paired with."""
    kept, void = [], []
    for record in records:
        arms = {}
        for arm, cells in record["arms"].items():
            dead = [camera for camera, cell in cells.items() if blind_to_image(cell)]
            if dead:
                void.append({"family": policy_name(record), "seed": int(record["seed"]), "arm": arm, "dead": dead})
            else:
                arms[arm] = cells
        kept.append({**record, "arms": arms, "first_arm": next(iter(record["arms"]), None)})
    return kept, void


def summarize(records: list[dict]) -> dict:
    """Family → arm → camera → condition: per-seed counts, mean rate; the aware cells' difference from blind;
    the void arms (a policy's image encoder dead) listed apart and left out."""
    records, void = without_void(records)
    out: dict = {"families": {}, "void": void}
    by_family: dict[str, dict[int, dict]] = {}
    for record in records:
        by_family.setdefault(policy_name(record), {})[int(record["seed"])] = record
    for family, seeds in sorted(by_family.items()):
        arms: dict = {}
        for arm in dict.fromkeys(a for r in seeds.values() for a in r["arms"]):
            cameras: dict = {}
            for camera in dict.fromkeys(c for r in seeds.values() for c in r["arms"].get(arm, {})):
                runs = {s: r["arms"][arm][camera] for s, r in sorted(seeds.items()) if camera in r["arms"].get(arm, {})}
                cameras[camera] = _camera_summary(runs, seeds, arm, camera)
            arms[arm] = cameras
        out["families"][family] = {"seeds": sorted(seeds), "arms": arms}
    out["targets"] = targets(out)
    return out


def _camera_summary(runs: dict[int, dict], seeds: dict[int, dict], arm: str, camera: str) -> dict:
    rows: dict = {}
    for condition in dict.fromkeys(k for cell in runs.values() for k in conditions(cell)):
        cells = {s: conditions(cell)[condition] for s, cell in runs.items() if condition in conditions(cell)}
        entry: dict = {"per_seed": cells, "mean": sum(map(rate, cells.values())) / len(cells)}
        if camera != "none":
            blind = {s: conditions(seeds[s]["arms"][arm]["none"]).get(condition) for s in cells
                     if "none" in seeds[s]["arms"][arm]}  # fmt: skip
            paired = (runs[next(iter(blind))]["final"].get("vs_base") or {}).get(condition) if blind else None
            if (minus := _minus(cells, blind, paired)) is not None:
                entry["minus_blind"] = minus
        else:  # the data's effect on a blind policy: this arm minus the seed's first arm
            first = {s: conditions(seeds[s]["arms"][f]["none"]).get(condition) for s in cells
                     if (f := seeds[s]["first_arm"]) != arm and "none" in seeds[s]["arms"].get(f, {})}  # fmt: skip
            paired = (runs[next(iter(first))].get("vs_first_arm") or {}).get(condition) if first else None
            if (minus := _minus(cells, first, paired)) is not None:
                entry["minus_first_arm"] = minus
        rows[condition] = entry
    return rows


def _minus(cells: dict[int, dict], bases: dict[int, dict | None], paired: dict | None) -> dict | None:
    """``cells`` minus ``bases``, seed by seed: Student's t over two or more seeds; with one, the paired interval
    of its rollouts where the experiment recorded it (``paired``), else the bare difference."""
    diffs = [rate(cells[s]) - rate(b) for s, b in bases.items() if b is not None]
    if len(diffs) > 1:
        return over_repeats(diffs).as_dict()
    if diffs:
        return paired if paired else {"mean": diffs[0]}
    return None


def targets(summary: dict) -> dict:
    """Per family: the largest aware − blind gain over Θ (and whether it meets the target with its interval
    above 0), and the best arm over Θ (and whether it reaches 90%)."""
    out: dict = {}
    for family, fam in summary["families"].items():
        gains = [(arm, cam, row["views"]["minus_blind"]) for arm, cams in fam["arms"].items()
                 for cam, row in cams.items() if "minus_blind" in row.get("views", {})]  # fmt: skip
        best = max(((arm, cam, row["views"]["mean"]) for arm, cams in fam["arms"].items()
                    for cam, row in cams.items()), key=lambda t: t[2], default=None)  # fmt: skip
        entry: dict = {"seeds": fam["seeds"]}
        if gains:
            arm, cam, gain = max(gains, key=lambda t: t[2]["mean"])
            met = gain["mean"] >= AWARE_GAIN_TARGET and (gain.get("low") or 0) > 0  # its interval above 0 too
            entry["largest_gain"] = {"arm": arm, "camera": cam, **gain, "met": met}
        if best is not None:
            arm, cam, mean = best
            entry["best_arm"] = {"arm": arm, "camera": cam, "mean": mean, "met": mean >= BEST_ARM_TARGET}
        out[family] = entry
    return out


def markdown(summary: dict) -> str:
    """One row per family, arm and camera: over Θ, moving, default, calibration errors, randomized; the gain."""
    lines = []
    for v in summary.get("void", []):
        dead = " and ".join(f"camera-{c}" for c in v["dead"])
        lines += [f"void: {v['family']} seed {v['seed']} {v['arm']}: image encoder dead ({dead}: acting on the "
                  "robot's state alone); left out", ""]  # fmt: skip
    for family, fam in summary["families"].items():
        if not fam["arms"]:
            continue
        header = ("| arm | camera | over Θ | moving | default | calibration 1° / 2° / 5° | randomized | aware − blind "
                  "| blind − the first arm's blind |")  # fmt: skip
        lines += [f"**{family}** (seeds {', '.join(map(str, fam['seeds']))})", "", header, "|---" * 9 + "|"]
        for arm, cams in fam["arms"].items():
            for cam, rows in cams.items():
                noise = " / ".join(_pct(rows.get(f"noise_{d}")) for d in ("1", "2", "5"))
                gain = _difference(rows["views"].get("minus_blind"))
                data = _difference(rows["views"].get("minus_first_arm"))
                cells = [_pct(rows.get(k)) for k in ("views", "dynamic", "default")]
                lines.append(
                    f"| {arm} | {cam} | {' | '.join(cells)} | {noise} | {_pct(rows.get('randomized'))} | {gain} "
                    f"| {data} |"
                )
        lines.append("")
    return "\n".join(lines)


def _pct(row: dict | None) -> str:
    return "–" if row is None else f"{100 * row['mean']:.1f}%"


def _difference(interval: dict | None) -> str:
    if interval is None:
        return "–"
    if interval.get("low") is None:
        return f"{100 * interval['mean']:+.1f} (one seed)"
    return f"{100 * interval['mean']:+.1f} [{100 * interval['low']:+.1f}, {100 * interval['high']:+.1f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(HERE), help="folder of the experiment's results*.json files")
    args = parser.parse_args()
    folder = Path(args.results)
    records = [json.loads(p.read_text()) for p in sorted(folder.glob("results*.json"))]
    if not records:
        raise SystemExit(f"summarize.py: no results*.json in {folder}: run experiments/run.py camera_input first")
    summary = summarize(records)
    write_json(folder / "summary.json", summary)
    print(markdown(summary))


if __name__ == "__main__":
    main()
