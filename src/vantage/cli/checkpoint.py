"""``vantage checkpoint convert``: a checkpoint of the pickled layout to plain data, once, when trusted."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    checkpoint = subparsers.add_parser("checkpoint", help="checkpoint folders: convert the old pickled layout")
    commands = checkpoint.add_subparsers(dest="checkpoint_command", metavar="COMMAND", parser_class=type(checkpoint))
    commands.required = True
    convert = commands.add_parser(
        "convert", help="weights.pt (a pickle) → model.safetensors, optimizer and end state as plain data"
    )
    convert.add_argument("path", help="the checkpoint folder, converted in place")
    convert.add_argument("--trust", action="store_true", help="required: you vouch for the old pickled files' origin")
    convert.set_defaults(func=run_convert)


def run_convert(args: argparse.Namespace) -> int:
    from vantage.checkpoint_convert import convert_checkpoint

    path = convert_checkpoint(args.path, trust=args.trust)
    print(f"converted {path}: model.safetensors; nothing in it is unpickled any more")
    return 0
