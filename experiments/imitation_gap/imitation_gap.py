"""Open loop against closed loop: does π0 fit its demonstrations, and how far does it drift acting alone?

For a π0 and the default-view dataset it was trained on, over its first ``--demos`` demonstrations:

1. **open loop**: π0's first predicted action at every recorded observation against the recorded
   action (mean absolute error of the translation components, beside the mean size of those
   components), and the step at which it first closes the gripper against the demonstration's;
2. **closed loop**: π0 acting from the demonstration's own start (``reset_to`` with its scene seed, so
   the physics is the recording's), the hand's distance from where the demonstration had it when π0
   first closes the gripper, and whether the episode succeeds within twice the demonstration's length.

A π0 that predicts its own data well open loop and still misses the object closed loop fails by
compounding error (its small mistakes lead it to states its data never shows), which more epochs do
not cure and corrective data (``--action-noise``, DART) or more demonstrations may. Results merge into
``benchmarks/results/imitation_gap.json`` (one row per π0) and its table in docs/benchmarks/policies.md.

    .venv/bin/python experiments/imitation_gap/imitation_gap.py --task NutAssemblySquare \\
        --policy runs/task_pi0/square_act-30_epochs --data data/square200/view_0_0.hdf5 [--demos 8]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.data.hdf5 import demo_names, open_dataset, render_profile_of
from vantage.fileio import write_json
from vantage.viewpoints import DEFAULT_VIEW

RESULT = RESULTS / "imitation_gap.json"
HEADER = (
    "| task | π0 | open loop: translation error | open loop: closes the gripper (steps late) |"
    " closed loop: hand off at the grasp, cm | closed loop: successes |\n|---|---|---|---:|---|---|"
)


@dataclass(frozen=True)
class Demo:
    seed: int | None
    states: np.ndarray
    actions: np.ndarray
    obs: dict[str, np.ndarray]

    @property
    def close_step(self) -> int:
        """The first step whose recorded action closes the gripper (−1: never)."""
        closing = self.actions[:, -1] > 0
        return int(np.argmax(closing)) if closing.any() else -1


@dataclass(frozen=True)
class DemoGap:
    """One demonstration: open-loop errors and the closed-loop episode from its start."""

    translation_error: float
    translation_size: float
    close_step_demo: int
    close_step_open_loop: int
    close_step_closed_loop: int
    hand_offset_at_close_cm: float | None
    success: bool


def read_demos(path: Path, count: int, keys: tuple[str, ...]) -> list[Demo]:
    with open_dataset(path) as f:
        demos = []
        for name in demo_names(f)[:count]:
            group = f[f"data/{name}"]
            seed = group.attrs.get("vantage_seed")
            demos.append(
                Demo(
                    seed=None if seed is None else int(seed),
                    states=group["states"][()],
                    actions=group["actions"][()],
                    obs={k: group["obs"][k][()] for k in {*keys, "robot0_eef_pos"}},
                )
            )
    return demos


def first_close(gripper: np.ndarray) -> int:
    closing = gripper > 0
    return int(np.argmax(closing)) if closing.any() else -1


def open_loop(policy, demo: Demo, keys: tuple[str, ...], batch: int = 64) -> np.ndarray:
    """π0's first predicted action at each recorded observation of ``demo``."""
    steps = len(demo.actions)
    if hasattr(policy, "predict_chunks"):  # ACT: the chunk's first action, no ensembling
        parts = [
            policy.predict_chunks({k: demo.obs[k][i : i + batch] for k in keys})[:, 0] for i in range(0, steps, batch)
        ]
        return np.concatenate(parts)
    policy.reset()
    return np.stack([policy.act({k: demo.obs[k][t] for k in keys}) for t in range(steps)])


def closed_loop(policy, env, demo: Demo) -> tuple[int, float | None, bool]:
    """π0 acting from ``demo``'s start: when it first closes the gripper, the hand's distance then from the
    demonstration's hand at its own closing step (cm), and success within twice the demo's length."""
    import torch

    obs = env.reset_to(demo.states[0], seed=demo.seed)
    torch.manual_seed(0)
    policy.reset()
    close_step, offset = -1, None
    for t in range(2 * len(demo.actions)):
        action = policy.act(obs)
        if close_step < 0 and action[-1] > 0:
            close_step = t
            if demo.close_step >= 0:
                recorded = demo.obs["robot0_eef_pos"][demo.close_step]
                offset = 100 * float(np.linalg.norm(obs["robot0_eef_pos"] - recorded))
        obs, *_ = env.step(action)
        if env.is_success():
            return close_step, offset, True
    return close_step, offset, False


def imitation_gap(task: str, policy_dir: Path, data: Path, count: int) -> list[DemoGap]:
    import torch

    from vantage.sim.env import ViewpointEnv
    from vantage.training import load_policy

    torch.set_num_threads(1)
    policy, _ = load_policy(policy_dir)
    keys = policy.spec.obs_keys
    demos = read_demos(data, count, keys)
    with open_dataset(data) as f:
        profile = render_profile_of(f)
    size = demos[0].obs[policy.spec.image_key].shape[1]
    gaps = []
    with ViewpointEnv(task, seed=0, image_size=size, profile=profile) as env:
        env.set_camera(DEFAULT_VIEW)
        for demo in demos:
            predicted = open_loop(policy, demo, keys)
            close_step, offset, success = closed_loop(policy, env, demo)
            gaps.append(
                DemoGap(
                    translation_error=float(np.abs(predicted[:, :3] - demo.actions[:, :3]).mean()),
                    translation_size=float(np.abs(demo.actions[:, :3]).mean()),
                    close_step_demo=demo.close_step,
                    close_step_open_loop=first_close(predicted[:, -1]),
                    close_step_closed_loop=close_step,
                    hand_offset_at_close_cm=offset,
                    success=success,
                )
            )
    return gaps


def summary(gaps: list[DemoGap]) -> dict:
    offsets = [g.hand_offset_at_close_cm for g in gaps if g.hand_offset_at_close_cm is not None]
    lag = [g.close_step_open_loop - g.close_step_demo for g in gaps if g.close_step_open_loop >= 0]
    return {
        "demos": len(gaps),
        "translation_error": round(float(np.mean([g.translation_error for g in gaps])), 4),
        "translation_size": round(float(np.mean([g.translation_size for g in gaps])), 4),
        "open_loop_close_lag_steps": round(float(np.mean(lag)), 1) if lag else None,
        "hand_offset_at_close_cm": {
            "mean": round(float(np.mean(offsets)), 2),
            "max": round(float(np.max(offsets)), 2),
        }
        if offsets
        else None,
        "closed": sum(g.close_step_closed_loop >= 0 for g in gaps),
        "successes": sum(g.success for g in gaps),
    }


def markdown(rows: dict[str, dict]) -> str:
    lines = []
    for name, r in sorted(rows.items()):
        s = r["summary"]
        hand = s["hand_offset_at_close_cm"]
        hand_text = f"{hand['mean']:.1f} (max {hand['max']:.1f})" if hand else "–"
        lag = "–" if s["open_loop_close_lag_steps"] is None else f"{s['open_loop_close_lag_steps']:+.1f}"
        lines.append(
            f"| {r['task']} | `{name}` | {s['translation_error']:.3f} of {s['translation_size']:.3f} | {lag} |"
            f" {hand_text} | {s['successes']}/{s['demos']} |"
        )
    return f"""## Policies: open loop against closed loop (`experiments/imitation_gap/imitation_gap.py`)

Each π0 on the first demonstrations of the default-view data it was trained on. Open loop: its first
predicted action at every recorded observation, the translation's mean absolute error against the
recorded action's mean size, and how many steps after the demonstration it first closes the gripper.
Closed loop: acting alone from the demonstration's own start (restored with its scene seed, so the
physics is the recording's), the hand's distance in cm from where the demonstration had it when π0
first closes the gripper, and the episodes that succeed within twice the demonstration's length.

{HEADER}
{chr(10).join(lines)}

Reproduce: `.venv/bin/python experiments/imitation_gap/imitation_gap.py --task TASK --policy FOLDER --data D0.hdf5
[--demos N]` (merges into `benchmarks/results/imitation_gap.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", required=True)
    parser.add_argument("--policy", type=Path, required=True, help="a π0 folder")
    parser.add_argument("--data", type=Path, required=True, help="the default-view dataset it was trained on")
    parser.add_argument("--demos", type=int, default=8)
    args = parser.parse_args()
    if args.demos < 1:
        raise SystemExit(f"error: --demos {args.demos}: give at least 1")
    for path in (args.policy, args.data):
        if not (ROOT / path).exists():
            raise SystemExit(f"error: {path}: no such file or folder")
    gaps = imitation_gap(args.task, ROOT / args.policy, ROOT / args.data, args.demos)
    stored = json.loads(RESULT.read_text()) if RESULT.exists() else {"runs": {}}
    stored["runs"][str(args.policy)] = {
        "task": args.task,
        "data": str(args.data),
        "summary": summary(gaps),
        "demos": [asdict(g) for g in gaps],
        "command": reproduce_command("imitation_gap.py", parser, args),
    }
    stored["machine"] = machine()
    write_json(RESULT, stored)
    update_section("imitation_gap", markdown(stored["runs"]))
    print(json.dumps(stored["runs"][str(args.policy)]["summary"]), flush=True)


if __name__ == "__main__":
    main()
