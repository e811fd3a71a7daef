"""`grasp6d hands`: the shipped hands, one line each (fingers, joints, contact rules, grip force,
the shipped model if any); with `--hand NAME` or `--hand FILE.urdf [--actuation FILE.json]`,
loads and validates one hand (yours the same way as the shipped ones), prints its line, or the
reason it is refused (docs/hands.md), then what its description implies: the free-closing time,
the open span between opposing pads, each joint's lever and the force it presses at its pad, and
a few test grasps of a box that fits the open hand, with a warning if they fail or blow up
(`--no-test-grasp` skips them). `--picture PNG` draws each hand open, half closed and closed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..geometry.hand import Hand
from ..model.files import default_model_path
from ..viz.figures import hands_figure
from .options import add_hand_options, fail, hand_of, parser


def describe(hand: Hand) -> dict:
    """One hand's summary (what `grasp6d hands` prints)."""
    rules = sorted(set(hand.core.finger_rules))
    default, lo, hi = hand.core.grip_force
    posture, value = hand.core.posture
    try:
        model = default_model_path(hand.name).parent.name
    except FileNotFoundError:
        model = "-"
    return {
        "hand": hand.name,
        "fingers": len(hand.finger_names),
        "joints": sum(len(j) for j in hand.finger_joints),
        "rules": "+".join(rules),
        "grip_N": f"{default:g} ({lo:g}-{hi:g})",
        "posture": f"{posture} {value:g}" if posture else "-",
        "model": model,
    }


#: Test grasps of the plausibility report: offsets (m) of the box from its place along the span,
#: across it and along the approach (away from the palm).
TEST_OFFSETS = ((0.0, 0.0, 0.0), (0.005, 0.0, 0.0), (-0.005, 0.0, 0.0), (0.0, 0.005, 0.0), (0.0, 0.0, 0.01))
#: The steps the report tries when the test grasps blow up, coarsest first: each halves the step and
#: doubles the substeps (docs/hands.md, "Simulation step").
FINER_STEPS = tuple({"dt": 1 / f, "solver_iterations": n} for f, n in ((240, 4), (480, 8), (960, 16)))
#: The simulation parameters an actuation file's `simulation` may state.
SOLVER_PARAMS = ("dt", "solver_iterations", "pgs_iterations", "stabilization_iterations")
#: Invalid codes that are not a blow-up.
_NOT_BLOWN = ("valid", "open_hand_intersects")


def step_text(params: dict) -> str:
    """A step and its substeps as a person reads them: 1/480 s x 8."""
    return f"1/{1 / params['dt']:.4g} s x {params['solver_iterations']}"


def _section(params: dict) -> str:
    """The actuation file's `simulation` section that states `params`' solver settings."""
    kept = {k: (float(f"{v:.9g}") if k == "dt" else v) for k, v in params.items() if k in SOLVER_PARAMS}
    return json.dumps({"simulation": kept})[1:-1]


#: A joint pressing its pad with more than this times the grip force at its torque limit pushes
#: the pad mostly across its normal: the pad, or the lever, is likely wrong.
PAD_FORCE_RATIO = 2.0


def test_box(hand: Hand, report: dict) -> tuple[np.ndarray, np.ndarray]:
    """The box of the test grasps, its extents (m) along the span, across it and along the
    approach: half the open span wide, at most 4 cm in its other two sizes; and its pose (4, 4)
    in the hand frame, its first axis along the span, its centre on the approach axis at the grasp
    centre, raised if need be to clear the palm (and whatever else no finger moves) by 5 mm."""
    w = 0.5 * report["open_span_m"]
    extents = np.array([w, min(w, 0.04), min(w, 0.04)])
    x = np.asarray(report["span_direction"], dtype=float)
    z = np.array([0.0, 0.0, 1.0])
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    poses, half, links = hand.boxes()
    still = [k for k, link in enumerate(links) if link not in hand._phalanges]
    top = max((poses[k][2, 3] + np.abs(poses[k][2, :3]) @ half[k] for k in still), default=-np.inf)
    pose[2, 3] = max(float(hand.grasp_center()[2]), top + 0.5 * extents[2] + 0.005)
    return extents, pose


def plausibility(hand: Hand, test_grasps: bool = True) -> dict:
    """What `hand`'s description implies (`_core.Hand.plausibility`: free-closing time, open span,
    levers and pad forces at the default grip force), the test grasps' labels (`TEST_OFFSETS`),
    and the warnings: a written coupling curve that contradicts its joint's URDF `<mimic>`, a
    joint that presses its pad with more than `PAD_FORCE_RATIO` times the grip force, test grasps
    that fail or blow up."""
    import trimesh  # cost: only the report's test grasps need it

    from ..objects.mesh import Object  # cost: the simulation's imports, for the test grasps only
    from ..simulation import INVALID_NAMES, LABEL_NAMES, default_params, simulate  # cost: as above

    report = hand.core.plausibility()
    warnings = list(hand.core.mimic_mismatches)
    grip = report["grip_force_n"]
    for f in report["fingers"]:
        for j in f["joints"]:
            if not j["pad_force_n"] <= PAD_FORCE_RATIO * grip:
                warnings.append(
                    f"finger {f['name']}: joint {j['joint']} presses its pad with {j['pad_force_n']:.3g} N at its limit, "
                    f"{j['pad_force_n'] / grip:.3g} times the grip force: it pushes the pad mostly across its normal "
                    "(is the pad the grasping face?)"
                )
    report["test_grasps"] = []
    report["simulation_notes"] = []
    if test_grasps:
        extents, box_in_hand = test_box(hand, report)
        box = Object.from_trimesh(trimesh.creation.box(extents=extents), name="test box")
        poses = []
        for offset in TEST_OFFSETS:
            moved = box_in_hand.copy()
            moved[:3, 3] += box_in_hand[:3, :3] @ np.asarray(offset)
            poses.append(np.linalg.inv(moved))

        def run(**step):
            """The test grasps' labels, invalid codes and blow-ups (reasons) at `step` (else the hand's)."""
            r = simulate(hand, box, np.stack(poses), shakes=10, seed=0, threads=1, **step)
            codes = [INVALID_NAMES[k] for k in r.invalid_code]
            blown = {why for why, code in zip(r.invalid_reason, codes, strict=True) if code not in _NOT_BLOWN}
            return [LABEL_NAMES[k] for k in r.labels], codes, sorted(blown)

        names, codes, blown = run()
        report["test_box_m"] = extents.tolist()
        report["test_grasps"] = names
        size = " x ".join(f"{1e3 * e:.0f}" for e in extents)
        ours = default_params(hand)
        stated = hand.core.simulation_defaults
        if blown:
            warnings.append(f"test grasps of a {size} mm box blow up at {step_text(ours)}: {'; '.join(blown)}")
            finer = next((s for s in FINER_STEPS if s["dt"] < ours["dt"] and not run(**s)[2]), None)
            if finer is not None:
                warnings.append(
                    f"at {step_text(finer)} they do not blow up: the links may be too light for the grip at this step; "
                    f'write {_section(finer)} in the actuation file (docs/hands.md, "Simulation step")'
                )
            else:
                warnings.append(
                    f"they blow up at {step_text(FINER_STEPS[-1])} too: not a matter of the step "
                    "(check the links' masses and inertias, the joint limits and the pads)"
                )
        elif stated:
            glob = {k: v for k, v in default_params().items() if k in SOLVER_PARAMS}
            if any(glob[k] != ours[k] for k in glob):
                at_global = run(**glob)[2]
                report["simulation_notes"].append(
                    f"the hand's step {step_text(ours)} ({_section(stated)}); at the default {step_text(glob)} the test grasps "
                    + ("blow up: the hand needs its step" if at_global else "do not blow up either")
                )
        if "open_hand_intersects" in codes:
            warnings.append(
                f"the open hand intersects the test box ({size} mm) in {codes.count('open_hand_intersects')} of {len(codes)} test grasps"
            )
        if names.count("robust") < len(names) / 2:
            warnings.append(
                f"test grasps of a {size} mm box at the grasp centre are mostly not robust ({', '.join(names)}): "
                "check the grip force, the friction and the pads"
            )
    report["warnings"] = warnings
    return report


def report_lines(report: dict) -> list[str]:
    """The plausibility report as printed."""
    i, j = report["span_fingers"]
    names = [f["name"] for f in report["fingers"]]
    lines = [
        f"free close: {report['free_closing_time_s']:.3g} s (command_max / closing_speed_g_per_s)",
        f"open span: {1e3 * report['open_span_m']:.1f} mm (pads of {names[i]} and {names[j]})",
        f"grip force: {report['grip_force_n']:g} N per finger; per joint its lever to the open pad, torque limit "
        "and the force it alone presses along the pad's normal at that limit:",
    ]
    for f in report["fingers"]:
        parts = [
            f"{j['joint']} {1e3 * j['lever_m']:.1f} mm, {j['limit']:.3g} N m, {j['pad_force_n']:.3g} N"
            if j["lever_m"] > 0
            else f"{j['joint']} (slider) {j['limit']:.3g} N, {j['pad_force_n']:.3g} N"
            for j in f["joints"]
        ]
        lines.append(f"  {f['name']}: pad {1e3 * f['open_radius_m']:.1f} mm off the axis; " + "; ".join(parts))
    if report["test_grasps"]:
        size = " x ".join(f"{1e3 * e:.0f}" for e in report["test_box_m"])
        lines.append(f"test grasps of a {size} mm box at the grasp centre: {', '.join(report['test_grasps'])}")
    lines += [f"simulation: {n}" for n in report.get("simulation_notes", [])]
    lines += [f"warning: {w}" for w in report["warnings"]]
    return lines


def main(argv=None) -> int:
    ap = parser("hands", __doc__)
    add_hand_options(ap)
    ap.add_argument("--picture", type=Path, help="PNG of each hand closing in free space (open, half, closed)")
    ap.add_argument("--no-test-grasp", action="store_true", help="with --hand: skip the report's test grasps")
    a = ap.parse_args(argv)
    one = a.hand is not None or a.actuation is not None
    try:
        hands = [hand_of(a)] if one else [Hand.shipped(n) for n in Hand.names()]
    except (ValueError, FileNotFoundError) as e:
        return fail("hands", e)
    rows = [describe(h) for h in hands]
    cols = list(rows[0])
    widths = [max(len(c), *(len(str(r[c])) for r in rows)) for c in cols]
    print("  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)))
    for r in rows:
        print("  ".join(str(r[c]).ljust(w) for c, w in zip(cols, widths, strict=True)))
    if one:
        print("\n".join(report_lines(plausibility(hands[0], test_grasps=not a.no_test_grasp))))
    if a.picture:
        print(f"picture: {hands_figure(hands, a.picture)}")
    return 0
