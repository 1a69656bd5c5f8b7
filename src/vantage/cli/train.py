"""``vantage train`` (π0 on D0) and ``vantage finetune`` (from π0 on D0 ∪ Dθ)."""

from __future__ import annotations

import argparse
import sys
from typing import get_args

from vantage.policies import BUILT_IN_FAMILIES
from vantage.policies.base import Precision

PRECISIONS = get_args(Precision)
PRECISION_OPTION_HELP = "training arithmetic: fp32, or bf16 mixed precision (fast on CPUs with AMX or AVX-512 BF16)"


def register(subparsers: argparse._SubParsersAction) -> None:
    train = subparsers.add_parser("train", help="train a base policy π0")
    train.add_argument(
        "--policy",
        help=f"family: {', '.join(BUILT_IN_FAMILIES)}, or a plugin's (an installed package's entry point)",
    )
    train.add_argument("--preset", default="cpu", help="cpu (minutes on a CPU) or paper (published settings)")
    train.add_argument("--dataset", action="append", required=True, help="rendered dataset; repeat for several")
    train.add_argument("--out", required=True, help="checkpoint folder")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--epochs", type=int, help="override the preset's epochs")
    train.add_argument("--steps", type=int, help="gradient steps instead of epochs")
    train.add_argument("--precision", choices=PRECISIONS, help=PRECISION_OPTION_HELP + " (default: the preset's)")
    train.add_argument(
        "--camera",
        choices=("none", "plucker", "pose"),
        help="the camera as input: none (the presets'), plucker (its ray map: act, diffusion) or pose (robomimic's)",
    )
    train.add_argument("--device", default="auto", help="cpu, cuda or auto")
    train.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 is fastest on a shared CPU)")
    train.add_argument(
        "--continue-from",
        metavar="CHECKPOINT",
        help="a finished π0 to train on to --epochs/--steps in all (its family, preset, seed and data)",
    )
    train.set_defaults(func=run_train)

    tune = subparsers.add_parser("finetune", help="fine-tune from π0 (never from a fine-tune)")
    tune.add_argument("--base", required=True, help="π0 checkpoint folder")
    tune.add_argument("--dataset", action="append", required=True, help="D0 and Dθ; repeat --dataset")
    tune.add_argument("--out", required=True, help="checkpoint folder")
    tune.add_argument("--seed", type=int, default=0)
    # each unset option takes the preset's fine-tune setting (README: "Fine-tuning")
    tune.add_argument("--epochs", type=int, help="passes over D0 ∪ Dθ")
    tune.add_argument("--steps", type=int, help="gradient steps instead of epochs")
    tune.add_argument("--lr", type=float, dest="learning_rate", help="peak learning rate")
    tune.add_argument("--warmup-steps", type=int, help="linear learning-rate warm-up")
    tune.add_argument("--schedule", choices=("constant", "cosine"), help="learning rate after the warm-up")
    tune.add_argument("--base-fraction", type=float, help="share of each batch drawn from D0 (the first --dataset)")
    tune.add_argument("--optimizer-state", choices=("fresh", "base"), help="fresh Adam, or π0's saved moments")
    tune.add_argument("--precision", choices=PRECISIONS, help=PRECISION_OPTION_HELP + " (default: π0's)")
    tune.add_argument(
        "--camera",
        choices=("none", "plucker"),
        help="plucker: a camera-aware fine-tune of a camera-blind π0 (its ray map's input weights start at 0)",
    )
    tune.add_argument("--device", default="auto", help="cpu, cuda or auto")
    tune.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    tune.set_defaults(func=run_finetune)


def _report(verb: str, checkpoint) -> None:
    meta = checkpoint.meta
    if checkpoint.reused:
        print(f"found existing {checkpoint.path} ({meta['family']}, key {checkpoint.key})")
    else:
        print(
            f"{verb} {checkpoint.path}: {meta['family']} ({meta['preset']}), {meta['steps']} steps on "
            f"{meta['samples']} samples, loss {meta['first_loss']:.4f} -> {meta['final_loss']:.4f}"
            + (f", camera {meta['spec']['camera']}" if meta.get("spec", {}).get("camera") else "")
        )
    from vantage.training.reliance import warn_if_image_blind

    warn_if_image_blind(checkpoint)


def run_train(args: argparse.Namespace) -> int:
    from vantage.errors import VantageError
    from vantage.training import train
    from vantage.training.continuation import train_longer

    if args.continue_from:
        if args.policy or args.seed or args.precision or args.camera:
            raise VantageError(
                "--continue-from: the family, seed and precision are its checkpoint's: "
                "drop --policy, --seed and --precision"
            )
        longer = train_longer(
            args.continue_from,
            args.dataset,
            args.out,
            epochs=args.epochs,
            steps=args.steps,
            device=args.device,
            threads=args.threads,
        )
        _report("trained on", longer)
        return 0
    if not args.policy:
        raise VantageError("--policy: name the family to train (or --continue-from a finished π0)")
    given = (("epochs", args.epochs), ("steps", args.steps), ("precision", args.precision), ("camera", args.camera))
    overrides = {k: v for k, v in given if v is not None}
    checkpoint = train(
        args.policy,
        args.preset,
        args.dataset,
        args.out,
        seed=args.seed,
        device=args.device,
        overrides=overrides,
        threads=args.threads,
    )
    _report("trained", checkpoint)
    return 0


FINETUNE_OPTIONS = (
    "epochs", "steps", "learning_rate", "warmup_steps", "schedule", "base_fraction", "optimizer_state", "precision",
    "camera",
)  # fmt: skip


def run_finetune(args: argparse.Namespace) -> int:
    from vantage.training.finetune import finetune, forgetting_warning

    overrides = {k: getattr(args, k) for k in FINETUNE_OPTIONS if getattr(args, k) is not None}
    checkpoint = finetune(
        args.base,
        args.dataset,
        args.out,
        seed=args.seed,
        overrides=overrides,
        device=args.device,
        threads=args.threads,
    )
    _report("fine-tuned", checkpoint)
    check = checkpoint.meta.get("d0_loss")
    if check:
        print(
            f"loss on D0 ({check['split']} demos): π0 {check['base']:.4f}, fine-tune {check['finetune']:.4f} "
            f"({check['ratio']:.2f}×)"
        )
    if warning := forgetting_warning(checkpoint):
        print(warning, file=sys.stderr)
    return 0
