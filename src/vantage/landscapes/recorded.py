"""The recorded landscape file: a task's measured success at each candidate mount, and how to read it.

A landscape (``format: vantage-landscape``, version 2) holds, for each candidate mount θ of a run
config, the objective's counts of π0 fine-tuned on D0 ∪ Dθ: the sums and the counts per objective
view. Its ``fingerprint`` (:func:`landscape_fingerprint`) is every setting those counts depend on, so
a run whose fingerprint is the file's can take the counts instead of fine-tuning again
(``study.recorded``), and an offline replay (:mod:`vantage.landscapes.replay`) can answer a strategy
with them. ``vantage landscape record`` writes the file (:mod:`vantage.landscapes.record`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vantage import protocols
from vantage.errors import VantageError
from vantage.pipeline.artifacts import content_key
from vantage.pipeline.config import RunConfig
from vantage.viewpoints import Viewpoint

FORMAT = "vantage-landscape"
#: 2: each view's record also holds its counts per objective view (1: the sums only)
VERSION = 2

#: settings added after the first fingerprints were written, with the value that does what the code did
#: before them: at that value they leave a fingerprint as it was, so older landscapes stay usable
LATER_SETTINGS: dict[tuple[str, ...], Any] = {
    ("demos", "action_noise"): 0.0,
    ("evaluation", "final_default_rollouts"): None,
    ("finetune", "precision"): None,
    ("finetune", "camera"): None,
    ("evaluation", "scenes"): "shared",  # every landscape before per-view scenes was recorded on shared ones
    ("seeds",): None,
    ("reference",): None,
    ("pi0_seed",): None,
    ("evaluation", "scenery"): "fixed",
    ("render_scenery",): "fixed",
}
LATER_FINETUNE_SETTINGS: dict[tuple[str, ...], Any] = {("precision",): None, ("camera",): "none"}


def _without_later_defaults(settings: dict[str, Any], later: dict[tuple[str, ...], Any]) -> dict[str, Any]:
    for (*parents, name), default in later.items():
        section = settings
        for part in parents:
            section = section.get(part, {})
        if name in section and section[name] == default:
            del section[name]
    return settings


def landscape_fingerprint(cfg: RunConfig) -> str:
    """What a view's recorded counts depend on, free of paths: the config less how work is spread
    (execution, lockstep environments) and what the study searches, π0's weights when π0 is a given
    checkpoint, the fine-tune settings and every artifact kind's protocol version."""
    from vantage.training import read_checkpoint

    settings = cfg.model_dump(mode="json", exclude={"name": True, "execution": True, "study": True,
                                                    "compare": True, "camera_plans": True,
                                                    "evaluation": {"envs"}})  # fmt: skip
    if cfg.policy.checkpoint:
        settings["policy"]["checkpoint"] = read_checkpoint(cfg.policy.checkpoint).meta["weights_sha256"]
    finetune = _without_later_defaults(cfg.finetune_settings().model_dump(mode="json"), LATER_FINETUNE_SETTINGS)
    # π0's weights stand above; how a run folder keys them (the checkpoint protocol) is no part of its counts
    protocol = [part for kind in protocols.PROTOCOLS if kind not in ("evaluation", "checkpoint")
                for part in protocols.key_parts(kind)]  # fmt: skip
    protocol += protocols.evaluation_key_parts(cfg.evaluation.scenes)
    return content_key(_without_later_defaults(settings, LATER_SETTINGS), finetune, *protocol)


def read_landscape(path: str | Path, min_version: int = 1) -> dict[str, Any]:
    """The landscape file at ``path``; one that cannot be read, is not a landscape or is older than
    ``min_version`` is refused with the way to make one."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise VantageError(f"{path}: cannot read it ({exc}): give a landscape file") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise VantageError(
            f"{path}: not a landscape file (format {found!r}): record one with `vantage landscape record`"
        )
    if data.get("version", 1) < min_version:
        raise VantageError(
            f"{path}: a version {data.get('version', 1)} landscape has no per-view counts (version {min_version} "
            "needed): record it again with `vantage landscape record`"
        )
    if not data.get("views"):
        raise VantageError(f"{path}: the landscape has no views: record it with `vantage landscape record`")
    return data


def view_record(view: Viewpoint, observation: dict[str, Any]) -> dict[str, Any]:
    """A mount's record from its candidate job's observation: the sums and the counts per objective view."""
    per_view = [{key: r[key] for key in ("view", "successes", "trials")} for r in observation["per_view"]]
    return {"view": view.as_list(), "successes": observation["successes"], "trials": observation["trials"],
            "per_view": per_view}  # fmt: skip


def landscape_table(records: list[dict[str, Any]]) -> str:
    """The landscape as a Markdown grid: rows v, columns h, cells successes/trials."""
    hs = sorted({r["view"][0] for r in records})
    vs = sorted({r["view"][1] for r in records})
    cell = {tuple(r["view"]): f"{r['successes']}/{r['trials']}" for r in records}
    lines = ["| v \\ h | " + " | ".join(f"{h:g}" for h in hs) + " |", "|---|" + "---:|" * len(hs)]
    lines += [f"| {v:g} | " + " | ".join(cell.get((h, v), "") for h in hs) + " |" for v in vs]
    return "\n".join(lines)


@dataclass(frozen=True)
class RecordedLandscape:
    """f(h, v) = the recorded success rate of the recorded view nearest to (h, v) (distance in
    normalized ν, where one unit spans all of h or all of v), for replays over all of Θ."""

    views: tuple[Viewpoint, ...]
    rates: np.ndarray
    trials: int

    @classmethod
    def load(cls, path: str | Path) -> RecordedLandscape:
        records = read_landscape(path)["views"]
        rates = np.array([r["successes"] / r["trials"] for r in records])
        return cls(tuple(Viewpoint(*r["view"]) for r in records), rates, int(min(r["trials"] for r in records)))

    @property
    def optimum(self) -> float:
        return float(self.rates.max())

    def nearest(self, h: float, v: float) -> int:
        """The index of the recorded view nearest to (h, v)."""
        nu = np.array(Viewpoint(h, v).to_unit())
        recorded = np.array([view.to_unit() for view in self.views])
        return int(np.argmin(np.linalg.norm(recorded - nu, axis=1)))

    def __call__(self, h: float, v: float) -> float:
        return float(self.rates[self.nearest(h, v)])
