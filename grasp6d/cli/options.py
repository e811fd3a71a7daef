"""Options and messages shared by several commands."""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

from ..geometry.hand import Hand
from ..simulation import Repeats


def parse_overrides(items, what: str = "simulation parameter") -> dict:
    """Overrides from command-line `NAME=VALUE` strings (numbers, true/false, none): `--sim`,
    `--sampling` and `--camera` of `grasp6d generate`, `--param` of `grasp6d bench sim`. `what`
    names them in errors; names and values are checked where they are used."""
    words = {"none": None, "true": True, "false": False}
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"a {what} wants NAME=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k] = words[v.lower()] if v.lower() in words else (int(v) if v.lstrip("-").isdigit() else float(v))
        except ValueError:
            raise ValueError(f"{what} {k}: {v!r} is not a number, true, false or none") from None
    return out


def int_list(text: str) -> list[int]:
    """An argparse type: comma-separated positive integers."""
    try:
        v = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not v or min(v) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    return v


def default_of(function, name: str):
    """The default of a library function's parameter: a command's option takes it from there."""
    return inspect.signature(function).parameters[name].default


def add_hand_options(ap: argparse.ArgumentParser) -> None:
    """--hand, --actuation and --package-dir: a shipped hand by name, or a user's URDF with its
    actuation file and the folders its package:// meshes are found in."""
    ap.add_argument(
        "--hand",
        default=None,
        help="a shipped hand (`grasp6d hands`; default: robotiq_3f, the paper's) or a URDF file of your own",
    )
    ap.add_argument(
        "--actuation", type=Path, help="with --hand FILE.urdf: its actuation file (default: FILE.hand.json beside it)"
    )
    ap.add_argument(
        "--package-dir",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="with --hand FILE.urdf: a folder holding ROS packages its package:// meshes name (repeatable; "
        "the URDF's folder and its parents are searched first)",
    )


def hand_of(a: argparse.Namespace):
    """The grasp6d.Hand of --hand, --actuation and --package-dir."""
    return Hand.resolve(a.hand, a.actuation, package_dirs=a.package_dir)


def fail(command: str, error: Exception) -> int:
    """Reports an error of `grasp6d <command>` on stderr; the exit status 2."""
    print(f"grasp6d {command}: {error}", file=sys.stderr)
    return 2


def parser(command: str, description: str | None) -> argparse.ArgumentParser:
    """The parser of `grasp6d <command>`, its description printed as written."""
    return argparse.ArgumentParser(
        prog=f"grasp6d {command}", description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )


def add_repeat_options(ap: argparse.ArgumentParser, defaults: Repeats) -> None:
    """--repeats, --translation, --rotation and --shakes of a study that simulates grasps again."""
    ap.add_argument(
        "--repeats", type=int, default=defaults.count, help="simulations of each grasp (default %(default)s)"
    )
    ap.add_argument(
        "--translation", type=float, default=defaults.translation, help="largest move (m; default %(default)s)"
    )
    ap.add_argument(
        "--rotation", type=float, default=defaults.rotation_deg, help="largest turn (deg; default %(default)s)"
    )
    ap.add_argument("--shakes", type=int, default=defaults.shakes, help="shakes of each (default %(default)s)")


def repeats_of(a: argparse.Namespace) -> Repeats:
    """The Repeats of those options, checked."""
    return Repeats(a.repeats, a.translation, a.rotation, a.shakes).validate()
