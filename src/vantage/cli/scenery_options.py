"""``--scenery`` and ``--scenery-seed``: how the scenes look, for the commands that draw images."""

from __future__ import annotations

import argparse

from vantage.sim.scenery import SCENERY_KINDS, Scenery


def add_scenery_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenery",
        default="fixed",
        choices=SCENERY_KINDS,
        help="fixed: robosuite's arena as it is; randomized: the table, floor, walls and lights redrawn for every "
        "demo or rollout with robosuite's domain-randomization modders",
    )
    parser.add_argument("--scenery-seed", type=int, default=0, help="--scenery randomized: the seed of the looks")


def scenery_from(args: argparse.Namespace) -> Scenery:
    return Scenery(args.scenery, args.scenery_seed)
