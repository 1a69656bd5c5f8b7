"""``vantage train`` (π0 on D0) and ``vantage finetune`` (from π0 on D0 ∪ Dθ)."""

from __future__ import annotations

import argparse

from vantage.policies import FAMILY_NAMES


def register(subparsers: argparse._SubParsersAction) -> None:
    train = subparsers.add_parser("train", help="train a base policy π0")
    train.add_argument("--policy", required=True, help=f"family: {', '.join(FAMILY_NAMES)}")
    train.add_argument("--preset", default="cpu", help="cpu (minutes on a CPU) or paper (published settings)")
    train.add_argument("--dataset", action="append", required=True, help="rendered dataset; repeat for several")
    train.add_argument("--out", required=True, help="checkpoint folder")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--epochs", type=int, help="override the preset's epochs")
    train.add_argument("--steps", type=int, help="gradient steps instead of epochs")
    train.add_argument("--device", default="auto", help="cpu, cuda or auto")
    train.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 is fastest on a shared CPU)")
    train.set_defaults(func=run_train)

    tune = subparsers.add_parser("finetune", help="fine-tune from π0 (never from a fine-tune)")
    tune.add_argument("--base", required=True, help="π0 checkpoint folder")
    tune.add_argument("--dataset", action="append", required=True, help="D0 and Dθ; repeat --dataset")
    tune.add_argument("--out", required=True, help="checkpoint folder")
    tune.add_argument("--seed", type=int, default=0)
    tune.add_argument("--epochs", type=int, help="default: the preset's finetune_epochs")
    tune.add_argument("--steps", type=int, help="gradient steps instead of epochs")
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
        )


def run_train(args: argparse.Namespace) -> int:
    from vantage.training import train

    overrides = {k: v for k, v in (("epochs", args.epochs), ("steps", args.steps)) if v is not None}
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


def run_finetune(args: argparse.Namespace) -> int:
    from vantage.training import finetune

    checkpoint = finetune(
        args.base,
        args.dataset,
        args.out,
        seed=args.seed,
        epochs=args.epochs,
        steps=args.steps,
        device=args.device,
        threads=args.threads,
    )
    _report("fine-tuned", checkpoint)
    return 0
