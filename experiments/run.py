"""Run one experiment from its config: ``experiments/run.py NAME [--variant V] [--set key=value ...] [--dry-run]``.

``experiments/NAME/experiment.yaml``: a ``description``; ``script`` (a Python file in the folder) or ``run`` (a
``vantage run`` config: ``vantage run CONFIG --out runs/NAME --resume``); ``settings``, option name → value (true:
``--name``, false or null: left out, a list: the option once per item); optional ``variants`` (name → settings
over ``settings``) and ``env``. ``--set`` changes one setting (true/false/null as in YAML; a key twice: a list).
The script's own parser reads the command line first (only its imports and parser run), so a bad option costs no work.
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import shlex
import subprocess
import sys
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
KEYS = {"description", "script", "run", "settings", "variants", "env"}


class _Parsed(Exception):
    """Raised in place of running a script once its parser has read the command line."""


def fail(message: str) -> None:
    print(f"experiments/run.py: {message}", file=sys.stderr)
    raise SystemExit(2)


def options(settings: dict) -> list[str]:
    argv: list[str] = []
    for key, value in settings.items():
        flag = "--" + str(key).replace("_", "-")
        for item in value if isinstance(value, list) else [value]:
            text = json.dumps(item) if isinstance(item, dict) else str(item)
            if item is True:
                argv.append(flag)
            elif item is not None and item is not False:  # a value like -51.43,0 must not read as an option
                argv += [f"{flag}={text}"] if text.startswith("-") else [flag, text]
    return argv


def check(name: str, target: Path | None, argv: list[str], settings: dict) -> None:
    """Let ``target``'s parser (None: ``vantage``'s) read ``argv``; one line on stderr and exit 2 where it refuses."""
    parse, error = argparse.ArgumentParser.parse_args, argparse.ArgumentParser.error

    def parsed(self, args=None, namespace=None):
        raise _Parsed(parse(self, args, namespace))

    argparse.ArgumentParser.parse_args = parsed
    argparse.ArgumentParser.error = lambda self, message: fail(f"{name}: {message}")
    saved = sys.argv, sys.path[:]
    sys.argv = [str(target or "vantage"), *argv]
    try:
        if target is None:
            runpy.run_module("vantage.cli.main", run_name="__main__")
        else:
            sys.path.insert(0, str(target.parent))
            runpy.run_path(str(target), run_name="__main__")
    except _Parsed as done:  # an abbreviation argparse accepts (--roll for --rollouts) is refused here
        if unknown := [key for key in settings if str(key).replace("-", "_") not in vars(done.args[0])]:
            fail(f"{name}: unknown setting {unknown[0]!r}")
        return
    finally:
        argparse.ArgumentParser.parse_args, argparse.ArgumentParser.error = parse, error
        sys.argv, sys.path[:] = saved
    fail(f"{name}: {target} never read its command line")


def shown(path: str) -> str:
    """A path inside the repository as seen from its root (where the command runs)."""
    return os.path.relpath(path, ROOT) if os.path.isabs(path) and Path(path).is_relative_to(ROOT) else path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", help="an experiment: a folder of experiments/ with an experiment.yaml")
    parser.add_argument("--variant", help="one of the config's variants")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change one setting")
    parser.add_argument("--dry-run", action="store_true", help="print the command only")
    args = parser.parse_args(argv)
    path = HERE / args.name / "experiment.yaml"
    if args.name.startswith(("_", ".")) or Path(args.name).name != args.name or not path.is_file():
        names = sorted(p.parent.name for p in HERE.glob("*/experiment.yaml"))
        fail(f"no experiment {args.name!r}: choose from {', '.join(names)}")
    spec = yaml.safe_load(path.read_text()) or {}
    if set(spec) - KEYS or ("script" in spec) == ("run" in spec):
        fail(f"{path.relative_to(ROOT)}: give one of script and run, and no keys but {', '.join(sorted(KEYS))}")
    variants = spec.get("variants") or {}
    if args.variant is not None and args.variant not in variants:
        fail(f"{args.name}: no variant {args.variant!r}: choose from {', '.join(variants) or '(none)'}")
    settings, changed = {**(spec.get("settings") or {}), **(variants.get(args.variant) or {})}, {}
    for key, sep, value in (pair.partition("=") for pair in args.set):
        if not sep or not key:
            fail(f"--set {key}: give key=value")
        changed.setdefault(key, []).append({"true": True, "false": False, "null": None}.get(value, value))
    settings.update({key: values[0] if len(values) == 1 else values for key, values in changed.items()})
    if "script" in spec:
        target = HERE / args.name / spec["script"]
        command = [sys.executable, str(target), *options(settings)]
    else:
        if not (config := next((p for p in (HERE / args.name, ROOT) if (p / spec["run"]).is_file()), None)):
            fail(f"{args.name}: no run config {spec['run']}")
        target, settings = None, {"out": f"runs/{args.name}", "resume": True, **settings}
        vantage = Path(sys.executable).with_name("vantage")
        command = [str(vantage) if vantage.exists() else "vantage", "run", shown(str(config / spec["run"]))]
        command += options(settings)
    paths = 2 if target else 1  # the interpreter and the script, or the vantage executable
    check(args.name, target, command[paths:], settings)
    env = {str(k): str(v) for k, v in (spec.get("env") or {}).items()}
    print(shlex.join([*(f"{k}={v}" for k, v in env.items()), *map(shown, command[:paths]), *command[paths:]]))
    sys.stdout.flush()
    return 0 if args.dry_run else subprocess.call(command, cwd=ROOT, env={**os.environ, **env})


if __name__ == "__main__":
    sys.exit(main())
