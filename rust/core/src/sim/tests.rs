//! Physical-truth tests of the simulation (the hand's behaviour of docs/robotiq_3f.md, the protocol's
//! labels, blow-ups, determinism). Figures are printed (`cargo test -- --nocapture`) for the record.

use super::*;
use crate::object::ObjectShape;
use crate::parallel::with_threads;
use crate::sampling::{sample_qualified, SamplingParams};
use rapier3d::math::{Pose, Rotation, Vector};
use std::sync::Arc;

/// A closed cylinder along z (radius r, height h, n sides).
pub(crate) fn cylinder(r: f64, h: f64, n: usize) -> Arc<ObjectShape> {
    let mut v = Vec::new();
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        v.push([r * a.cos(), r * a.sin(), -h / 2.0]);
        v.push([r * a.cos(), r * a.sin(), h / 2.0]);
    }
    v.push([0.0, 0.0, -h / 2.0]);
    v.push([0.0, 0.0, h / 2.0]);
    let (b, t) = (2 * n as i64, 2 * n as i64 + 1);
    let mut f = Vec::new();
    for k in 0..n as i64 {
        let k2 = (k + 1) % n as i64;
        let (a0, a1, b0, b1) = (2 * k, 2 * k + 1, 2 * k2, 2 * k2 + 1);
        f.push([a0, b0, b1]);
        f.push([a0, b1, a1]);
        f.push([b, b0, a0]);
        f.push([t, a1, b1]);
    }
    Arc::new(ObjectShape::new(&v, &f).unwrap())
}

pub(crate) fn cuboid(s: [f64; 3]) -> Arc<ObjectShape> {
    let (v, f) = ObjectShape::box_mesh(s);
    Arc::new(ObjectShape::new(&v, &f).unwrap())
}

/// An L of two bars (concave: decomposed into several hulls).
pub(crate) fn l_shape() -> Arc<ObjectShape> {
    let (mut v, mut f) = ObjectShape::box_mesh([0.10, 0.03, 0.03]);
    let (v2, f2) = ObjectShape::box_mesh([0.03, 0.08, 0.03]);
    let n = v.len() as i64;
    v.extend(v2.iter().map(|p| [p[0] + 0.035, p[1] + 0.055, p[2]]));
    f.extend(f2.iter().map(|t| [t[0] + n, t[1] + n, t[2] + n]));
    Arc::new(ObjectShape::new(&v, &f).unwrap())
}

/// The test objects (procedural stand-ins for fixture meshes): convex and concave, 2 to 14 cm.
pub(crate) fn fixture_objects() -> Vec<(&'static str, Arc<ObjectShape>)> {
    vec![
        ("cube6", cuboid([0.06, 0.06, 0.06])),
        ("bar", cuboid([0.14, 0.04, 0.03])),
        ("cylinder", cylinder(0.03, 0.10, 24)),
        ("disk", cylinder(0.05, 0.02, 24)),
        ("l_shape", l_shape()),
    ]
}

/// A 5 cm diameter cylinder across the fingers' curl planes (axis along hand y), centred on the
/// approach axis 8.5 cm above the palm origin (its surface 9 mm from the palm face), and that
/// pose (object in the hand frame).
fn cylinder_wrap() -> (Arc<ObjectShape>, Pose) {
    (cylinder(0.025, 0.14, 32), Pose::from_parts(Vector::new(0.0, 0.0, 0.085), Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)))
}

/// Simulates the object placed at `obj_in_hand` (its pose in the hand frame).
pub(crate) fn run_obj(hand: &HandModel, obj: &Arc<ObjectShape>, obj_in_hand: Pose, p: &SimParams) -> GraspOutcome {
    let out = simulate(hand, obj, &[obj_in_hand.inverse()], 3, p, &DecompositionParams::default()).unwrap();
    out.into_iter().next().unwrap()
}

pub(crate) fn show(name: &str, out: &GraspOutcome) {
    println!(
        "{name}: {:?} {:?} shakes {} blocked {:?} stop {:?} g {:?} touching {:?} moved {:.1} mm / {:.3} rad in closing, closing {:.3} s, {} steps",
        out.label,
        out.invalid_reason,
        out.shakes_survived,
        out.blocked_at,
        out.finger_stop,
        out.finger_command,
        out.touching.iter().enumerate().filter(|x| *x.1).map(|x| x.0).collect::<Vec<_>>(),
        out.closing_displacement().length() * 1e3,
        out.closing_rotation(),
        out.closing_time,
        out.steps
    );
}

/// Whether the hand at `grasp` (hand in object frame) is qualified: open free, closing touches.
pub(crate) fn qualified(hand: &HandModel, obj: &ObjectShape, grasp: &Pose) -> bool {
    use crate::collision::hand_intersects;
    !hand_intersects(obj, grasp, hand.open_boxes())
        && (1..=255).step_by(2).any(|g| hand_intersects(obj, grasp, &hand.boxes(&hand.joint_angles(&[g as f64; 3], 0.0))))
}

/// Closes the hand with the object far away; returns, per step, the command of each finger and
/// the actual angles (deg) after the step.
fn free_closing(hand: &HandModel, p: &SimParams, seconds: f32) -> Vec<([f64; 3], [[f64; 3]; 3])> {
    let obj = SimObject::new(cuboid([0.01, 0.01, 0.01]), &DecompositionParams::default()).unwrap();
    let rig = world::HandRig::new(hand, p).unwrap();
    let mut w = world::GraspWorld::new(&rig, &obj, Pose::from_translation(Vector::new(2.0, 0.0, 0.0)), p);
    let mut out = Vec::new();
    let mut dists = w.contact_distances();
    for _ in 0..p.steps(seconds) {
        let c = w.finger_senses(&dists, p.contact_distance, p);
        w.control(p, &c);
        w.step();
        dists = w.contact_distances();
        let a = w.finger_angles();
        let a = [0, 1, 2].map(|f| [0, 1, 2].map(|k| (a[f][k] as f64).to_degrees()));
        out.push(([0, 1, 2].map(|f| w.controllers[f].g), a));
    }
    out
}

#[test]
fn unobstructed_closing_reproduces_the_coupling_table() {
    // Tolerance: 1 deg at any time while closing at full speed (the motors trail a moving
    // command by a fraction of a step), 0.2 deg once the command has stopped.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let series = free_closing(&hand, &p, 1.3);
    let mut worst = [0.0f64; 3];
    for (g, a) in &series {
        for f in 0..3 {
            let want: Vec<f64> = hand.unobstructed(f, g[f]).into_iter().map(f64::to_degrees).collect();
            for k in 0..3 {
                worst[k] = worst[k].max((a[f][k] - want[k]).abs());
            }
        }
    }
    println!(
        "largest deviation from the table while closing (deg): proximal {:.2}, medial {:.2}, distal {:.2}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst.iter().all(|&w| w < 1.0), "deviation {worst:?}");
    // the coupling table's rows (docs/robotiq_3f.md), read where the command passed them
    for (gq, want) in [
        (50.0, [25.0, 0.0, -25.0]),
        (110.0, [55.0, 0.0, -55.0]),
        (140.0, [70.0, 0.0, -55.0]),
        (190.0, [70.0, 45.0, -55.0]),
        (240.0, [70.0, 90.0, -55.0]),
    ] {
        let (_, a) = series.iter().find(|(g, _)| g[0] >= gq).unwrap();
        for (f, af) in a.iter().enumerate() {
            for k in 0..3 {
                assert!((af[k] - want[k]).abs() < 1.0, "g {gq} finger {f} joint {k}: {} vs {}", af[k], want[k]);
            }
        }
        println!("g = {gq}: table {want:?}, simulated (finger 1) {:?}", a[0].map(|x| (x * 100.0).round() / 100.0));
    }
    let (g, a) = series.last().unwrap();
    assert_eq!(g[0], 255.0);
    for (f, af) in a.iter().enumerate() {
        for (k, want) in [70.0, 90.0, -55.0].into_iter().enumerate() {
            assert!((af[k] - want).abs() < 0.2, "final finger {f} joint {k}: {}", af[k]);
        }
    }
}

#[test]
fn fingers_wrap_a_cylinder() {
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let (cyl, pose) = cylinder_wrap();
    assert!(qualified(&hand, &cyl, &pose.inverse()));
    let out = run_obj(&hand, &cyl, pose, &p);
    show("cylinder wrap", &out);
    for (f, fing) in hand.fingers.iter().enumerate() {
        let a = [0, 1, 2].map(|k| out.finger_angles[f][k].to_degrees());
        println!(
            "  {}: touching {:?}, blocked at g {:?}, stop {:?}, angles {:.1} {:.1} {:.1} deg, distal orientation {:.1} deg",
            fing.name,
            fing.links.iter().map(|&l| out.touching[l]).collect::<Vec<_>>(),
            out.blocked_at[f],
            out.finger_stop[f],
            a[0],
            a[1],
            a[2],
            a[0] + a[1] + a[2]
        );
    }
    assert_eq!(out.label, Label::Robust, "{:?}", out.invalid_reason);
    assert_eq!(out.shakes_survived, 10);
    for (f, fing) in hand.fingers.iter().enumerate() {
        assert!(fing.links.iter().any(|&l| out.touching[l]), "finger {f} ends in contact");
    }
    // a proximal blocked while the distal still pointed along the approach (g1 < 110: theta3 =
    // -theta1), after which the medial flexed and the distal curled toward the object
    let wrapped = (0..3).any(|f| {
        let a = [0, 1, 2].map(|k| out.finger_angles[f][k].to_degrees());
        out.blocked_at[f][0] < 110.0 && a[1] > 10.0 && a[0] + a[1] + a[2] > 10.0
    });
    assert!(wrapped, "no finger wrapped: {:?} {:?}", out.blocked_at, out.finger_angles);
    assert!(out.closing_displacement().length() < 0.01, "the object stays put while wrapped");
}

#[test]
fn fingertip_brushing_a_box_edge_is_never_robust() {
    // A 6 cm cube turned 45 deg about y, its lowest edge just below the height the thumb's tip
    // reaches while closing (0.176 m at g = 60): only the thumb's tip brushes the edge.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let cube = cuboid([0.06, 0.06, 0.06]);
    let mut labels = Vec::new();
    for xc in [0.03f32, 0.05, 0.07] {
        for edge_z in [0.168f32, 0.171, 0.174] {
            let pose =
                Pose::from_parts(Vector::new(xc, 0.0, edge_z + 0.03 * 2f32.sqrt()), Rotation::from_rotation_y(std::f32::consts::FRAC_PI_4));
            assert!(qualified(&hand, &cube, &pose.inverse()), "x {xc} z {edge_z} is qualified");
            let out = run_obj(&hand, &cube, pose, &p);
            show(&format!("edge at x {xc} z {edge_z}"), &out);
            assert!(matches!(out.label, Label::Failed | Label::Loose), "a brushed edge is not a grasp: {:?}", out.label);
            labels.push(out.label);
        }
    }
}

#[test]
fn hard_off_centre_hit_knocks_the_object_away() {
    // A light 2 cm cube in front of the thumb's proximal, off the approach axis: the closing
    // thumb hits it and throws it out between fingers 1 and 2.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let cube = cuboid([0.02, 0.02, 0.02]);
    let pose = Pose::from_translation(Vector::new(0.04, 0.0, 0.09));
    assert!(qualified(&hand, &cube, &pose.inverse()));
    let out = run_obj(&hand, &cube, pose, &p);
    show("off-centre hit", &out);
    assert_eq!(out.label, Label::Failed);
    let moved = (out.object_final.translation - out.object_start.translation).length();
    println!("  thrown {:.0} mm in {:.2} s", moved * 1e3, out.sim_time);
    assert!(moved > 0.05, "knocked away, not nudged: {moved}");
    assert!(out.sim_time <= p.closing_time + 1e-4);
}

#[test]
fn larger_shakes_turn_a_marginal_grasp_loose() {
    // A heavy (2 kg), slippery (friction 0.3) cylinder in a low-force (15 N) wrap: robust under
    // gentle shakes, loose under strong ones. For each of 3 seeds (3 sets of shake directions,
    // scaled by the amplitude) the label never goes back from loose to robust as the amplitude
    // grows, and the shakes survived, averaged over the seeds, never grow.
    let hand = HandModel::default();
    let cyl = cylinder(0.025, 0.14, 32);
    let grasp = Pose::from_parts(Vector::new(0.0, 0.0, 0.09), Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)).inverse();
    let amplitudes = [0.0025f32, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16];
    let mut mean = vec![0.0f64; amplitudes.len()];
    for seed in 0..3u64 {
        let mut seen = Vec::new();
        for (i, &a) in amplitudes.iter().enumerate() {
            let mut p = SimParams::for_hand(&hand);
            p.object_mass = Some(2.0);
            p.friction = 0.3;
            p.grip_force = 15.0;
            p.shake_amplitude = a;
            let o = simulate(&hand, &cyl, &[grasp], seed, &p, &DecompositionParams::default()).unwrap().remove(0);
            assert!(matches!(o.label, Label::Robust | Label::Loose), "{:?} {:?}", o.label, o.invalid_reason);
            mean[i] += o.shakes_survived as f64 / 3.0;
            seen.push((a, o.label, o.shakes_survived));
        }
        println!("seed {seed}: {}", seen.iter().map(|(a, l, s)| format!("{a} m {l:?}/{s}")).collect::<Vec<_>>().join(", "));
        assert_eq!(seen[0].1, Label::Robust, "{seen:?}");
        assert_eq!(seen.last().unwrap().1, Label::Loose, "{seen:?}");
        for w in seen.windows(2) {
            assert!(!(w[0].1 == Label::Loose && w[1].1 == Label::Robust), "not monotone: {seen:?}");
        }
    }
    println!("mean shakes survived: {mean:?}");
    for w in mean.windows(2) {
        assert!(w[1] <= w[0] + 1e-9, "mean shakes survived grow with the amplitude: {mean:?}");
    }
}

#[test]
fn random_qualified_grasps_do_not_blow_up() {
    // 500 qualified grasps (100 per object); no NaN, no runaway, no deep penetration among the
    // valid ones, and every invalid one says why.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let mut counts = [0usize; 4];
    let (mut pen, mut speed) = (0.0f32, 0.0f32);
    for (k, (name, o)) in fixture_objects().into_iter().enumerate() {
        let s = sample_qualified(&hand, &o, 100, 11 + k as u64, &SamplingParams::default()).unwrap();
        assert_eq!(s.poses.len(), 100);
        let out = simulate(&hand, &o, &s.poses, 5, &p, &DecompositionParams::default()).unwrap();
        let mut c = [0usize; 4];
        for r in &out {
            c[r.label as usize] += 1;
            if r.label == Label::Invalid {
                let why = r.invalid_reason.as_deref().unwrap_or("");
                assert!(!why.is_empty(), "an invalid grasp carries a reason");
                println!("  {name}: invalid: {why}");
            } else {
                assert!(r.invalid_reason.is_none());
                assert!(r.max_penetration <= p.max_penetration && r.max_speed <= p.max_speed);
                assert!(r.object_final.translation.is_finite() && r.object_final.rotation.is_finite());
                pen = pen.max(r.max_penetration);
                speed = speed.max(r.max_speed);
            }
        }
        println!("{name}: failed {} robust {} loose {} invalid {}", c[0], c[1], c[2], c[3]);
        for i in 0..4 {
            counts[i] += c[i];
        }
    }
    println!(
        "500 grasps: failed {} robust {} loose {} invalid {}; deepest penetration {:.1} mm, top speed {:.2} m/s (valid ones)",
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        pen * 1e3,
        speed
    );
    assert!(counts[3] <= 10, "at most 2 % invalid: {counts:?}");
}

#[test]
fn same_seed_same_results_on_one_and_two_threads() {
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let o = cylinder(0.03, 0.10, 24);
    let s = sample_qualified(&hand, &o, 24, 2, &SamplingParams::default()).unwrap();
    let d = DecompositionParams::default();
    let one = with_threads(Some(1), || simulate(&hand, &o, &s.poses, 7, &p, &d).unwrap()).unwrap();
    let two = with_threads(Some(2), || simulate(&hand, &o, &s.poses, 7, &p, &d).unwrap()).unwrap();
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.label, b.label);
        assert_eq!(a.shakes_survived, b.shakes_survived);
        assert_eq!(a.steps, b.steps);
        // bit-identical poses
        assert_eq!(a.object_final.translation.to_array().map(f32::to_bits), b.object_final.translation.to_array().map(f32::to_bits));
        assert_eq!(a.object_final.rotation.to_array().map(f32::to_bits), b.object_final.rotation.to_array().map(f32::to_bits));
        assert_eq!(a.finger_angles, b.finger_angles);
    }
    // another seed changes the shakes (so the final poses of grasps that were shaken)
    let other = simulate(&hand, &o, &s.poses, 8, &p, &d).unwrap();
    let shaken: Vec<usize> = (0..one.len()).filter(|&i| one[i].shakes_survived > 0).collect();
    assert!(!shaken.is_empty());
    assert!(shaken.iter().any(|&i| one[i].object_final != other[i].object_final));
    // and the replay of grasp i reproduces it
    let i = shaken[0];
    let (r, rep) = replay(&hand, &o, &s.poses[i], 7, i as u64, &p, &d).unwrap();
    assert_eq!(r.object_final, one[i].object_final);
    assert_eq!(rep.links.len(), rep.times.len());
    assert_eq!(rep.object.len(), rep.times.len());
    assert_eq!(rep.links[0].len(), hand.urdf.links.len());
    // the first frame is the grasp itself: hand at the grasp pose, object at the origin
    assert!((rep.links[0][hand.palm].translation - s.poses[i].translation).length() < 1e-5);
    assert!(rep.object[0].translation.length() < 1e-5);
}

#[test]
fn bad_parameters_and_open_intersection_are_refused() {
    let hand = HandModel::default();
    let o = cuboid([0.05, 0.05, 0.05]);
    let d = DecompositionParams::default();
    let mut p = SimParams::for_hand(&hand);
    p.grip_force = 100.0;
    let e = simulate(&hand, &o, &[Pose::IDENTITY], 0, &p, &d).unwrap_err();
    assert!(e.to_string().contains("grip_force"), "{e}");
    let mut p = SimParams::for_hand(&hand);
    p.dt = 0.0;
    assert!(simulate(&hand, &o, &[Pose::IDENTITY], 0, &p, &d).is_err());
    // the open hand around the object's centre intersects it: invalid, with the reason
    let p = SimParams::for_hand(&hand);
    let r = simulate(&hand, &o, &[Pose::IDENTITY], 0, &p, &d).unwrap();
    assert_eq!(r[0].label, Label::Invalid);
    assert!(r[0].invalid_reason.as_deref().unwrap().contains("intersects"));
}

#[test]
fn hull_distance_matches_the_built_hull() {
    // the hand region's distance through the corners' support function equals parry's distance
    // to their convex hull, inside (0) and out, on the open hand's boxes, within 0.1 mm (both
    // are GJK, each to its own tolerance)
    use rapier3d::parry::query::PointQuery;
    use rapier3d::parry::shape::ConvexPolyhedron;
    let hand = HandModel::default();
    let corners: Vec<Vector> =
        hand.open_boxes().iter().flat_map(|b| world::cuboid_corners(b.cuboid.half_extents).map(|c| b.pose * c)).collect();
    let hull = ConvexPolyhedron::from_convex_hull(&corners).unwrap();
    let mut rng = crate::rng::Rng::for_item(4, 0, 0);
    let (mut inside, mut worst) = (0, 0.0f32);
    for _ in 0..2000 {
        let x = Vector::new(rng.range(-0.2, 0.2) as f32, rng.range(-0.2, 0.2) as f32, rng.range(-0.1, 0.35) as f32);
        let (a, b) = (protocol::hull_distance(&corners, x), hull.distance_to_local_point(x, true));
        inside += (b == 0.0) as usize;
        assert_eq!(a == 0.0, b == 0.0, "inside agree at {x:?}: {a} vs {b}");
        worst = worst.max((a - b).abs());
    }
    println!("2000 points, {inside} inside; largest difference {worst:e} m");
    assert!(inside > 100 && worst < 1e-4, "{inside} inside, difference {worst}");
}

/// `p` at step `dt` with the converged solver (16 substeps x 4 PGS, Coulomb per point).
fn converged(p: &SimParams, dt: f32) -> SimParams {
    SimParams { dt, solver_iterations: 16, pgs_iterations: 4, simplified_friction: false, ..p.clone() }
}

#[test]
fn blocking_does_not_depend_on_the_step() {
    // The cylinder wrap: the command at which each proximal blocks, and the label, at 1/120 s
    // (the defaults) and at three finer steps: the rule reads forces over a window in seconds,
    // so the block happens at the same command (within 2 % of the closing) at every step.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let (cyl, pose) = cylinder_wrap();
    let mut g1 = Vec::new();
    for (name, q) in [
        ("defaults", p.clone()),
        ("1/240", converged(&p, 1.0 / 240.0)),
        ("1/480", converged(&p, 1.0 / 480.0)),
        ("1/960", converged(&p, 1.0 / 960.0)),
    ] {
        let out = run_obj(&hand, &cyl, pose, &SimParams { shakes: 2, ..q });
        show(name, &out);
        assert_eq!(out.label, Label::Robust, "{name}");
        g1.push(out.blocked_at.iter().map(|b| b[0]).collect::<Vec<f32>>());
    }
    for f in 0..hand.fingers.len() {
        let gs: Vec<f32> = g1.iter().map(|b| b[f]).collect();
        let (lo, hi) = gs.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(gs.iter().all(|x| x.is_finite()) && hi - lo <= 5.0, "finger {f}: proximal blocked at g {gs:?}");
    }
}

#[test]
fn a_finger_registers_a_free_light_object_within_millimetres() {
    // The light 2 cm cube in front of the thumb's proximal (the off-centre hit): whatever the
    // step, the thumb senses the contact before the cube has moved 3 mm, and the cube never
    // sinks into it.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let obj = SimObject::new(cuboid([0.02, 0.02, 0.02]), &DecompositionParams::default()).unwrap();
    let start = Pose::from_translation(Vector::new(0.04, 0.0, 0.09));
    for dt in [1.0 / 120.0, 1.0 / 240.0, 1.0 / 480.0, 1.0 / 960.0] {
        let q = SimParams { dt, object_mass: Some(0.01), ..p.clone() };
        let rig = world::HandRig::new(&hand, &q).unwrap();
        let mut w = world::GraspWorld::new(&rig, &obj, start, &q);
        let mut dists = w.contact_distances();
        let mut sensed = None;
        for _ in 0..q.steps(0.6) {
            let s = w.finger_senses(&dists, q.contact_distance, &q);
            if s[2].contact.iter().any(|&c| c) {
                sensed = Some((w.pose(w.object).translation - start.translation).length());
                break;
            }
            w.control(&q, &s);
            w.step();
            dists = w.contact_distances();
        }
        let moved = sensed.expect("the thumb reaches the cube");
        println!("dt 1/{:.0}: the thumb senses the cube after it moved {:.2} mm", 1.0 / dt, moved * 1e3);
        assert!(moved < 0.003, "dt {dt}: moved {moved} before the contact registered");
    }
}

#[test]
fn light_and_heavy_objects_do_not_sink_into_the_fingers() {
    // The cylinder wrap with the object 10 g and 2 kg, grip 15 and 60 N, at the defaults: the
    // contacts' stiffness is in N/m whatever the mass, so no phalanx ends closing more than
    // 1 mm inside the object.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let (cyl, pose) = cylinder_wrap();
    for mass in [0.01, 2.0] {
        for grip in [15.0, 60.0] {
            let out = run_obj(&hand, &cyl, pose, &SimParams { object_mass: Some(mass), grip_force: grip, shakes: 1, ..p.clone() });
            println!("{mass} kg, {grip} N: {:?}, inside by {:.2} mm after closing", out.label, out.penetration_after_closing * 1e3);
            assert!(out.label != Label::Invalid && out.penetration_after_closing <= 0.001, "{mass} kg at {grip} N: {:?}", out);
        }
    }
}

#[test]
fn clear_cut_grasps_keep_their_labels_as_the_step_is_refined() {
    // A centred cylinder (robust), an edge brushed by a fingertip (never robust) and a hand
    // whose closing misses the object (failed): the same label at 1/240 s and 1/960 s.
    let hand = HandModel::default();
    let p = SimParams { shakes: 3, ..SimParams::for_hand(&hand) };
    let (cyl, wrap) = cylinder_wrap();
    let cube = cuboid([0.06, 0.06, 0.06]);
    let brush =
        Pose::from_parts(Vector::new(0.05, 0.0, 0.171 + 0.03 * 2f32.sqrt()), Rotation::from_rotation_y(std::f32::consts::FRAC_PI_4));
    let beside = Pose::from_translation(Vector::new(0.0, 0.11, 0.12));
    for (name, obj, pose, want) in [
        ("wrap", &cyl, wrap, &[Label::Robust][..]),
        ("brush", &cube, brush, &[Label::Failed, Label::Loose]),
        ("beside", &cyl, beside, &[Label::Failed]),
    ] {
        let labels: Vec<Label> = [1.0 / 240.0, 1.0 / 960.0].map(|dt| run_obj(&hand, obj, pose, &converged(&p, dt)).label).to_vec();
        println!("{name}: {labels:?}");
        assert!(labels[0] == labels[1] && want.contains(&labels[0]), "{name}: {labels:?}");
    }
}

#[test]
fn grasps_the_solver_leaves_unresolved_are_refined_until_no_phalanx_sinks() {
    // A light 2 cm rod (19 g), jammed between the three fingers, is where the default substeps
    // leave a phalanx millimetres inside at the end of closing. Every grasp that is not invalid
    // ends closing within the tolerance; those that needed it were refined, and a refined
    // outcome is exactly what the doubled substeps give directly.
    let hand = HandModel::default();
    let p = SimParams::for_hand(&hand);
    let rod = cylinder(0.01, 0.12, 24);
    let s = sample_qualified(&hand, &rod, 40, 3, &SamplingParams::default()).unwrap();
    let out = simulate(&hand, &rod, &s.poses, 0, &p, &DecompositionParams::default()).unwrap();
    let once = simulate(&hand, &rod, &s.poses, 0, &SimParams { max_refinements: 0, ..p.clone() }, &DecompositionParams::default()).unwrap();
    let refined: Vec<usize> = (0..out.len()).filter(|&i| out[i].refinements > 0).collect();
    let deepest_once = once.iter().map(|r| r.penetration_after_closing).fold(0.0, f32::max);
    println!("{} of {} rod grasps refined; deepest after closing {:.2} mm unrefined", refined.len(), out.len(), deepest_once * 1e3);
    assert!(!refined.is_empty() && deepest_once > p.penetration_tolerance, "the rod no longer exercises refinement");
    for (i, r) in out.iter().enumerate() {
        assert!(r.label == Label::Invalid || r.penetration_after_closing <= p.penetration_tolerance, "grasp {i}: {r:?}");
        if r.refinements == 0 {
            assert_eq!((r.label, r.penetration_after_closing), (once[i].label, once[i].penetration_after_closing), "grasp {i}");
        }
    }
    let i = refined[0];
    let level = out[i].refinements;
    let finer = SimParams { solver_iterations: p.solver_iterations << level, max_refinements: 0, ..p.clone() };
    let direct = simulate(&hand, &rod, &s.poses, 0, &finer, &DecompositionParams::default()).unwrap();
    assert_eq!((direct[i].label, direct[i].object_final), (out[i].label, out[i].object_final));
}
