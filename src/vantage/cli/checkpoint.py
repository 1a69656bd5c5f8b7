"""``vantage checkpoint``: ``convert`` a checkpoint of the pickled layout to plain data, once, when trusted;
``check`` how much a checkpoint's actions depend on its image and camera inputs."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    checkpoint = subparsers.add_parser("checkpoint", help="checkpoint folders: check what a policy acts on; convert")
    commands = checkpoint.add_subparsers(dest="checkpoint_command", metavar="COMMAND", parser_class=type(checkpoint))
    commands.required = True
    convert = commands.add_parser(
        "convert", help="weights.pt (a pickle) → model.safetensors, optimizer and end state as plain data"
    )
    convert.add_argument("path", help="the checkpoint folder, converted in place")
    convert.add_argument("--trust", action="store_true", help="required: you vouch for the old pickled files' origin")
    convert.set_defaults(func=run_convert)
    check = commands.add_parser("check", help="how much the actions depend on the image (and the camera): a dead "
                                "image encoder shows as 0")  # fmt: skip
    check.add_argument("path", help="the checkpoint folder")
    check.add_argument("--data", required=True, help="a dataset of the policy's inputs (several views: the camera too)")
    check.add_argument("--frames", type=int, default=64, help="frames drawn from it (default 64)")
    check.add_argument("--seed", type=int, default=0, help="which frames")
    check.set_defaults(func=run_check)


def run_convert(args: argparse.Namespace) -> int:
    from vantage.checkpoint_convert import convert_checkpoint

    path = convert_checkpoint(args.path, trust=args.trust)
    print(f"converted {path}: model.safetensors; nothing in it is unpickled any more")
    return 0


def run_check(args: argparse.Namespace) -> int:
    """Exit 1 when the policy ignores its image (its encoder dead), 0 otherwise."""
    from vantage.training import load_policy
    from vantage.training.reliance import IGNORED_BELOW, reliance_of

    policy, _ = load_policy(args.path)
    measured = reliance_of(policy, args.data, args.frames, args.seed)
    for r in measured:
        verdict = "ignored" if r.ignored else "used"
        print(f"{r.key}: the actions move {r.ratio:.4f} of their spread when it is another frame's ({verdict})")
    if measured[0].ignored:
        print(f"the policy ignores its image (under {IGNORED_BELOW} of the spread): its image encoder is dead; "
              "train again with a lower learning_rate or another seed")  # fmt: skip
        return 1
    return 0
