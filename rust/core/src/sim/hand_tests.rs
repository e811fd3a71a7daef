//! Physical tests of hands other than the RobotiQ 3-finger: a user's parallel jaw with prismatic
//! joints (written here, never shipped), and the shipped hands' own behaviours (docs/hands.md).

use super::tests::{cuboid, run_obj, show};
use super::*;
use crate::hand::HandModel;
use rapier3d::math::{Pose, Vector};

/// A parallel jaw on two prismatic joints, each jaw a 1 x 2 x 5 cm pad 6 cm off the axis that
/// slides up to 5 cm inward: a hand this project has never shipped (the Python tests use the same
/// files).
const JAW_URDF: &str = include_str!("../../../../tests/hands/my_jaw.urdf");

const JAW_ACTUATION: &str = include_str!("../../../../tests/hands/my_jaw.hand.json");

#[test]
fn a_prismatic_parallel_jaw_closes_symmetrically_and_holds_a_box() {
    let hand = HandModel::from_text(JAW_URDF, JAW_ACTUATION).unwrap();
    let p = SimParams::for_hand(&hand);
    // a 4 cm cube between the pads (pad faces 5.5 cm off the axis when open)
    let cube = cuboid([0.04, 0.04, 0.04]);
    let out = run_obj(&hand, &cube, Pose::from_translation(Vector::new(0.0, 0.0, 0.03)), &p);
    show("jaw on a cube", &out);
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    let (l, r) = (out.finger_angles[0][0], out.finger_angles[1][0]);
    // each pad face (5 mm from its joint frame) meets a cube face 2 cm off the axis: 3.5 cm in
    for (name, x) in [("left", l), ("right", r)] {
        assert!((x - 0.035).abs() < 0.0015, "{name} jaw at {:.1} mm", x * 1e3);
    }
    assert!((l - r).abs() < 0.001, "symmetric: {:.2} vs {:.2} mm", l * 1e3, r * 1e3);
    assert!(out.touching[1] && out.touching[2], "both pads touch");
    assert!(out.finger_stop.iter().all(|&s| s == FingerStop::DistalBlocked), "{:?}", out.finger_stop);
    assert!(out.closing_displacement().length() < 0.002, "the cube stays centred");
}

/// The test jaw with a small box on each jaw ahead of its pad box in the URDF (below the pad, away
/// from the object): the pad is then each jaw's second shape.
fn jaw_with_a_base_box() -> HandModel {
    let base = r#"<collision><origin xyz="0 0 -0.01"/><geometry><box size="0.01 0.01 0.01"/></geometry></collision>
    <collision><origin xyz="0 0 0.03"/>"#;
    let urdf = JAW_URDF.replace(r#"<collision><origin xyz="0 0 0.03"/>"#, base);
    assert_eq!(urdf.matches("<collision>").count(), 5);
    let actuation =
        JAW_ACTUATION.replace(r#""face": "+x""#, r#""box": 1, "face": "+x""#).replace(r#""face": "-x""#, r#""box": 1, "face": "-x""#);
    HandModel::from_text(&urdf, &actuation).unwrap()
}

#[test]
fn a_phalanx_senses_a_touch_on_any_of_its_shapes() {
    // a finger once sensed only its phalanges' first shapes: a pad listed second was never felt
    // touching, and its finger ran on past the touch
    let plain = HandModel::from_text(JAW_URDF, JAW_ACTUATION).unwrap();
    let cube = cuboid([0.04, 0.04, 0.04]);
    let at = Pose::from_translation(Vector::new(0.0, 0.0, 0.03));
    let want = run_obj(&plain, &cube, at, &SimParams::for_hand(&plain));
    let hand = jaw_with_a_base_box();
    let out = run_obj(&hand, &cube, at, &SimParams::for_hand(&hand));
    show("jaw with a base box", &out);
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    assert!(out.finger_stop.iter().all(|&s| s == FingerStop::DistalBlocked), "{:?}", out.finger_stop);
    assert!(out.touching[1] && out.touching[2], "both pads touch: {:?}", out.touching);
    for f in 0..2 {
        let (got, plain) = (out.finger_angles[f][0], want.finger_angles[f][0]);
        assert!((got - plain).abs() < 1e-4, "jaw {f} at {:.2} mm, {:.2} mm without the base box", got * 1e3, plain * 1e3);
    }
}

#[test]
fn the_jaw_closes_empty_to_its_limit_and_a_reversed_axis_is_refused() {
    let hand = HandModel::from_text(JAW_URDF, JAW_ACTUATION).unwrap();
    let far = cuboid([0.01, 0.01, 0.01]);
    let out = run_obj(&hand, &far, Pose::from_translation(Vector::new(1.0, 0.0, 0.0)), &SimParams::for_hand(&hand));
    assert_eq!(out.label, Label::Failed);
    for f in 0..2 {
        assert!((out.finger_angles[f][0] - 0.05).abs() < 5e-4, "jaw {f} closed to {:.2} mm", out.finger_angles[f][0] * 1e3);
    }
    let reversed = JAW_URDF.replace(r#"<axis xyz="-1 0 0"/>"#, r#"<axis xyz="1 0 0"/>"#);
    let e = HandModel::from_text(&reversed, JAW_ACTUATION).unwrap_err().to_string();
    assert!(e.contains("finger right") && e.contains("moves its pad away from the grasp"), "{e}");
}

#[test]
fn bad_actuation_files_are_refused_with_the_reason() {
    let cases: &[(&str, &str, &str)] = &[
        ("\"left_slide\"]", "\"nope\"]", "no joint named \"nope\""),
        ("\"m\": [0, 0.05]", "\"deg\": [0, 3]", "needs \"m\" values"),
        ("\"m\": [0, 0.05]", "\"m\": [0, 0.08]", "outside its limits"),
        ("\"m\": [0, 0.05]", "\"m\": [0, NaN]", "actuation file"),
        ("\"kind\": \"mimic\"", "\"kind\": \"glue\"", "unknown variant"),
        ("\"block_torque_fraction\"", "\"block_torque_fracton\"", "unknown field"),
        ("\"default\": 20.0", "\"default\": 200.0", "grip force"),
        ("\"type\": \"jaw\", \"joints\": [\"right_slide\"]", "\"type\": \"claw\", \"joints\": [\"right_slide\"]", "unknown type"),
    ];
    for (from, to, want) in cases {
        let text = JAW_ACTUATION.replacen(from, to, 1);
        assert_ne!(text, JAW_ACTUATION, "case {to} does not apply");
        let e = HandModel::from_text(JAW_URDF, &text).unwrap_err().to_string();
        assert!(e.contains(want), "{to}: {e}");
    }
    let no_limit = JAW_URDF.replacen(r#"<limit lower="0" upper="0.05" effort="40"/>"#, "", 1);
    let e = HandModel::from_text(&no_limit, JAW_ACTUATION).unwrap_err().to_string();
    assert!(e.contains("needs a <limit>"), "{e}");
    let inf = JAW_URDF.replacen(r#"upper="0.05""#, r#"upper="inf""#, 1);
    assert!(HandModel::from_text(&inf, JAW_ACTUATION).is_err());
}

/// The object `obj` placed at (x, 0, z) in the hand frame, turned by `rot`.
fn at(x: f32, z: f32, rot: rapier3d::math::Rotation) -> Pose {
    Pose::from_parts(Vector::new(x, 0.0, z), rot)
}

fn across() -> rapier3d::math::Rotation {
    rapier3d::math::Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

#[test]
fn the_2f85_pinches_a_box_between_both_pads_symmetrically() {
    let hand = HandModel::shipped("robotiq_2f85").unwrap();
    let p = SimParams::for_hand(&hand);
    // a 4 x 3 x 3 cm box level with the pads (14 cm above the base): only the pads can reach it
    let out = run_obj(&hand, &cuboid([0.04, 0.03, 0.03]), at(0.0, 0.14, rapier3d::math::Rotation::IDENTITY), &p);
    show("2F-85 on a box", &out);
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    let pads = [hand.fingers[0].links[1], hand.fingers[1].links[1]];
    assert!(pads.iter().all(|&l| out.touching[l]), "both pads touch");
    assert!(out.finger_stop.iter().all(|&s| s == FingerStop::DistalBlocked), "{:?}", out.finger_stop);
    let (l, r) = (out.finger_angles[0][0].to_degrees(), out.finger_angles[1][0].to_degrees());
    assert!((l - r).abs() < 2.0, "the jaws close symmetrically: {l:.1} vs {r:.1} deg");
    assert!(out.closing_displacement().length() < 0.005, "the box stays between the pads");
}

#[test]
fn the_2f85_curls_its_pads_once_a_proximal_phalanx_is_blocked() {
    let hand = HandModel::shipped("robotiq_2f85").unwrap();
    let p = SimParams::for_hand(&hand);
    // a 2 cm radius cylinder low between the fingers: the proximal phalanges meet it first
    let out = run_obj(&hand, &super::tests::cylinder(0.02, 0.1, 32), at(0.0, 0.115, across()), &p);
    show("2F-85 on a low cylinder", &out);
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    for f in 0..2 {
        let (prox, dist) = (out.finger_angles[f][0].to_degrees(), out.finger_angles[f][1].to_degrees());
        assert!(out.blocked_at[f][0].is_finite(), "finger {f}: the proximal is blocked");
        // parallel would be dist = -prox; the pad has turned inward well past that
        assert!(dist > -prox + 15.0, "finger {f}: proximal {prox:.1}, distal {dist:.1} deg");
    }
}

#[test]
fn a_barrett_finger_whose_inner_link_is_blocked_flexes_its_outer_link() {
    let hand = HandModel::shipped("barrett_bh8_282").unwrap();
    // a heavy 1 cm rod (1 kg: a light one is knocked away before it loads the link) lying 4 mm
    // above the thumb's (f3) inner link, short of its outer link
    let p = SimParams { object_mass: Some(1.0), ..SimParams::for_hand(&hand) };
    let out = run_obj(&hand, &super::tests::cylinder(0.005, 0.03, 16), at(0.085, 0.024, across()), &p);
    show("Barrett, thumb's inner link blocked", &out);
    let thumb = 2;
    assert!(out.blocked_at[thumb][0] < 20.0, "the inner link is blocked early: {:?}", out.blocked_at[thumb]);
    let (inner, outer) = (out.finger_angles[thumb][0].to_degrees(), out.finger_angles[thumb][1].to_degrees());
    assert!(inner < 10.0, "the inner link stays where it was blocked: {inner:.1} deg");
    // coupled, the outer link would sit at a third of the inner's angle; broken away, it
    // flexes on to its limit
    assert!(outer > 47.0, "the outer link flexes on: {outer:.1} deg");
    for f in 0..2 {
        let a = [out.finger_angles[f][0].to_degrees(), out.finger_angles[f][1].to_degrees()];
        assert!((a[0] - 140.0).abs() < 1.0 && (a[1] - 140.0 / 3.0).abs() < 1.0, "free finger {f} closes coupled: {a:?}");
    }
}

#[test]
fn round_hand_shapes_measure_their_analytic_distances() {
    use crate::distance::hand_distance;
    use crate::hand::PlacedBox;
    use crate::urdf::Round;
    use rapier3d::parry::shape::Cuboid;
    let cube = cuboid([0.1, 0.1, 0.1]);
    let sphere =
        PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::splat(0.01)), round: Some(Round::Sphere { radius: 0.01 }) };
    // a cylinder of radius 1 cm and length 6 cm along the shape frame's y
    let round = Some(Round::Cylinder { radius: 0.01, half_length: 0.03 });
    let cylinder = PlacedBox { cuboid: Cuboid::new(Vector::new(0.01, 0.03, 0.01)), round, ..sphere };
    let at = |x: f32| Pose::from_translation(Vector::new(x, 0.0, 0.0));
    // inside the cube, minus the distance to its surface: the sphere's 4 cm to any face, the
    // cylinder's 2 cm from an end (y = 3 cm) to the face at y = 5 cm
    for (name, shape, inside) in [("sphere", sphere, -0.04), ("cylinder", cylinder, -0.02)] {
        for (x, want) in [(0.08, 0.02), (0.055, -0.005), (0.0, inside)] {
            let r = hand_distance(&cube, &at(x), &[shape]);
            assert!((r.distance - want).abs() < 2e-4, "{name} at x = {x}: {} vs {want}", r.distance);
            if x > 0.0 {
                assert!((r.gradient[0] - 1.0).abs() < 1e-3, "{name} at x = {x}: moving out along +x: {:?}", r.gradient);
            }
        }
        // the gradient against central differences along a skew direction
        let pose = Pose::from_parts(Vector::new(0.07, 0.03, -0.02), rapier3d::math::Rotation::from_rotation_z(0.4));
        let dir = Vector::new(0.6, -0.3, 0.5).normalize();
        let h = 1e-3;
        let moved = |s: f32| hand_distance(&cube, &(Pose::from_translation(dir * s) * pose), &[shape]).distance;
        let fd = (moved(h) - moved(-h)) / (2.0 * h);
        let g = hand_distance(&cube, &pose, &[shape]).gradient;
        let analytic = g[0] * dir.x + g[1] * dir.y + g[2] * dir.z;
        assert!((fd - analytic).abs() < 0.02, "{name}: finite difference {fd} vs gradient {analytic}");
    }
}

#[test]
fn a_jaw_with_cylinder_pads_holds_a_box() {
    // the jaw's pads as vertical cylinders (URDF z) of radius 8 mm, 5 cm long
    let urdf = JAW_URDF.replace(
        r#"<collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.05"/></geometry></collision>"#,
        r#"<collision><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></collision>"#,
    );
    assert_eq!(urdf.matches("cylinder").count(), 2);
    let hand = HandModel::from_text(&urdf, JAW_ACTUATION).unwrap();
    let out = run_obj(&hand, &cuboid([0.04, 0.04, 0.04]), Pose::from_translation(Vector::new(0.0, 0.0, 0.03)), &SimParams::for_hand(&hand));
    show("cylinder-pad jaw on a cube", &out);
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    let (l, r) = (out.finger_angles[0][0], out.finger_angles[1][0]);
    // each pad (8 mm radius) meets a cube face 2 cm off the axis: its joint 6 - 2.8 = 3.2 cm in
    for x in [l, r] {
        assert!((x - 0.032).abs() < 0.0015, "jaw at {:.1} mm", x * 1e3);
    }
}
