//! Physical-truth tests of the simulation.

use super::*;
use crate::object::ObjectShape;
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

/// Hand pose in the object frame: approach along object +x, hand y along object z, the
/// grasp centre of the hand at `at` (object frame).
pub(crate) fn facing_x(hand: &HandModel, at: Vector) -> Pose {
    // columns: hand x = object y, hand y = object z, hand z = object x
    let rot = Rotation::from_mat3(&rapier3d::glamx::Mat3::from_cols(Vector::Y, Vector::Z, Vector::X));
    let c = hand.grasp_center();
    Pose::from_parts(at - rot * c, rot)
}

#[test]
fn debug_cylinder() {
    let hand = HandModel::robotiq();
    let cyl = cylinder(0.025, 0.14, 32);
    let p = SimParams::for_hand(&hand);
    for zc in [0.06f32, 0.07, 0.08, 0.09, 0.10, 0.11, 0.12] {
        let pose = facing_x(&hand, Vector::ZERO);
        let pose = pose * Pose::from_translation(hand.grasp_center() - Vector::new(0.0, 0.0, zc));
        let t = std::time::Instant::now();
        let (out, _r) = replay(&hand, &cyl, &pose, 1, 0, &p, &DecompositionParams::default()).unwrap();
        println!("z {zc}: {:?} shakes {} blocked {:?} stop {:?} g {:?} angles(deg) {:?} touching {:?} disp {:?} rot {} t {} wall {:?}", out.label, out.shakes_survived, out.blocked_at, out.finger_stop, out.finger_command,
            out.finger_angles.map(|a| a.map(|x| (x.to_degrees() * 10.0).round() / 10.0)), out.touching.iter().enumerate().filter(|x| *x.1).map(|x| x.0).collect::<Vec<_>>(), out.closing_displacement(), out.closing_rotation(), out.closing_time, t.elapsed());
    }
}

/// Closes the hand with the object far away; returns (g, actual angles (deg)) of each finger per step.
pub(crate) fn free_closing(hand: &HandModel, p: &SimParams, seconds: f32) -> Vec<([f64; 3], [[f64; 3]; 3])> {
    let obj = SimObject::new(cuboid([0.01, 0.01, 0.01]), &DecompositionParams::default()).unwrap();
    let rig = world::HandRig::new(hand, p).unwrap();
    let mut w = world::GraspWorld::new(&rig, &obj, Pose::from_translation(Vector::new(2.0, 0.0, 0.0)), p);
    let mut out = Vec::new();
    let mut dists = w.contact_distances();
    for _ in 0..p.steps(seconds) {
        let c = w.phalanx_contacts(&dists, p.contact_distance);
        w.control(p, &c);
        w.step();
        dists = w.contact_distances();
        let a = w.finger_angles().map(|f| f.map(|x| (x as f64).to_degrees()));
        out.push(([0, 1, 2].map(|f| w.controllers[f].g), a));
    }
    out
}

#[test]
fn debug_free() {
    let hand = HandModel::robotiq();
    let p = SimParams::for_hand(&hand);
    let s = free_closing(&hand, &p, 1.2);
    for (i, (g, a)) in s.iter().enumerate() {
        if i % 12 == 0 {
            let t = hand.unobstructed_angles(g[0]).map(f64::to_degrees);
            println!("g {:.1} table {:?} actual {:?}", g[0], t.map(|x| (x*100.0).round()/100.0), a.map(|f| f.map(|x| (x*100.0).round()/100.0)));
        }
    }
}

#[test]
fn debug_tip() {
    let hand = HandModel::robotiq();
    let th = &hand.fingers[2];
    for g in (0..=255).step_by(15) {
        let b = hand.boxes(&hand.joint_angles([g as f64; 3], 0.0));
        let d = b.iter().find(|b| b.link == th.links[2]).unwrap();
        let corners: Vec<Vector> = (0..8).map(|i| { let h = d.cuboid.half_extents; d.pose * Vector::new(if i&1==0 {-h.x} else {h.x}, if i&2==0 {-h.y} else {h.y}, if i&4==0 {-h.z} else {h.z}) }).collect();
        let zmax = corners.iter().map(|c| c.z).fold(f32::MIN, f32::max);
        let xmin = corners.iter().map(|c| c.x).fold(f32::MAX, f32::min);
        let xmax = corners.iter().map(|c| c.x).fold(f32::MIN, f32::max);
        let f1 = b.iter().find(|b| b.link == hand.fingers[0].links[2]).unwrap();
        println!("g {g}: thumb distal zmax {zmax:.4} x [{xmin:.4}, {xmax:.4}] y {:.4}; finger1 distal centre {:?}", d.pose.translation.y, f1.pose.translation);
    }
}

fn run_obj(hand: &HandModel, obj: &Arc<ObjectShape>, obj_in_hand: Pose, p: &SimParams) -> GraspOutcome {
    let (out, _) = replay(hand, obj, &obj_in_hand.inverse(), 3, 0, p, &DecompositionParams::default()).unwrap();
    out
}

fn show(name: &str, out: &GraspOutcome) {
    println!("{name}: {:?} {:?} shakes {} blocked {:?} stop {:?} g {:?} touching {:?} disp {:?} rot {:.3} tclose {} steps {} final {:?}", out.label, out.invalid_reason, out.shakes_survived, out.blocked_at, out.finger_stop, out.finger_command,
        out.touching.iter().enumerate().filter(|x| *x.1).map(|x| x.0).collect::<Vec<_>>(), out.closing_displacement(), out.closing_rotation(), out.closing_time, out.steps, out.object_final.translation);
}

#[test]
fn debug_scenarios() {
    let hand = HandModel::robotiq();
    let p = SimParams::for_hand(&hand);
    let cube6 = cuboid([0.06, 0.06, 0.06]);
    for xc in [0.03f32, 0.05, 0.07] {
        for ze in [0.168f32, 0.171, 0.174] {
            let pose = Pose::from_parts(Vector::new(xc, 0.0, ze + 0.03 * 2f32.sqrt()), Rotation::from_rotation_y(std::f32::consts::FRAC_PI_4));
            show(&format!("edge x {xc} z {ze}"), &run_obj(&hand, &cube6, pose, &p));
        }
    }
    let cube2 = cuboid([0.02, 0.02, 0.02]);
    for (x, z) in [(0.035f32, 0.08f32), (0.04, 0.09), (0.03, 0.07), (0.045, 0.1)] {
        show(&format!("knock x {x} z {z}"), &run_obj(&hand, &cube2, Pose::from_translation(Vector::new(x, 0.0, z)), &p));
    }
}

#[test]
fn debug_sweep() {
    let hand = HandModel::robotiq();
    let cyl = cylinder(0.025, 0.14, 32);
    for (z, mass, fric) in [(0.12f32, 0.5f64, 0.5f32), (0.12, 1.0, 1.0), (0.13, 0.3, 0.5), (0.09, 2.0, 0.3)] {
        let mut line = String::new();
        for a in [0.005f32, 0.01, 0.02, 0.04, 0.08, 0.16] {
            let mut p = SimParams::for_hand(&hand);
            p.object_mass = Some(mass);
            p.friction = fric;
            p.grip_force = 15.0;
            p.shake_amplitude = a;
            let pose = Pose::from_parts(Vector::new(0.0, 0.0, z), Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
            let o = run_obj(&hand, &cyl, pose, &p);
            line += &format!(" a={a}:{:?}/{}", o.label, o.shakes_survived);
        }
        println!("sweep z {z} m {mass} mu {fric}:{line}");
    }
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

pub(crate) fn fixture_objects() -> Vec<(&'static str, Arc<ObjectShape>)> {
    vec![
        ("cube6", cuboid([0.06, 0.06, 0.06])),
        ("bar", cuboid([0.14, 0.04, 0.03])),
        ("cylinder", cylinder(0.03, 0.10, 24)),
        ("disk", cylinder(0.05, 0.02, 24)),
        ("l_shape", l_shape()),
    ]
}

#[test]
#[ignore]
fn bench_batch() {
    use crate::sampling::{sample_qualified, SamplingParams};
    let hand = HandModel::robotiq();
    let mut p = SimParams::for_hand(&hand);
    if let Ok(v) = std::env::var("SIM_ITERS") { p.solver_iterations = v.parse().unwrap(); }
    if let Ok(v) = std::env::var("SIM_DT") { p.dt = 1.0 / v.parse::<f32>().unwrap(); }
    for (name, o) in fixture_objects() {
        let s = sample_qualified(&hand, &o, 100, 5, &SamplingParams::default()).unwrap();
        let t = std::time::Instant::now();
        let out = crate::parallel::with_threads(Some(1), || simulate(&hand, &o, &s.poses, 9, &p, &DecompositionParams::default()).unwrap()).unwrap();
        let wall = t.elapsed().as_secs_f64();
        let mut counts = [0usize; 4];
        for r in &out { counts[r.label as usize] += 1; }
        let steps: u32 = out.iter().map(|r| r.steps).sum();
        let (c, s2, su): (f64, f64, f64) = out.iter().fold((0.0, 0.0, 0.0), |a, r| (a.0 + r.times.closing, a.1 + r.times.shaking, a.2 + r.times.setup));
        println!("{name}: {counts:?} (failed robust loose invalid) {:.1} grasps/s, {:.1} us/step, closing {c:.3}s shaking {s2:.3}s setup {su:.3}s", out.len() as f64 / wall, wall * 1e6 / steps as f64);
        for r in out.iter().filter(|r| r.label == Label::Invalid) { println!("  invalid: {:?}", r.invalid_reason); }
    }
}

#[test]
#[ignore]
fn debug_diff() {
    use crate::sampling::{sample_qualified, SamplingParams};
    let hand = HandModel::robotiq();
    let env = |k: &str| std::env::var(k).ok();
    let mut p = SimParams::for_hand(&hand);
    if let Some(v) = env("SIM_CF") { p.contact_frequency = v.parse().unwrap(); }
    if let Some(v) = env("SIM_CZ") { p.contact_damping_ratio = v.parse().unwrap(); }
    if let Some(v) = env("SIM_PGS") { p.pgs_iterations = v.parse().unwrap(); }
    if let Some(v) = env("SIM_DT") { p.dt = 1.0 / v.parse::<f32>().unwrap(); }
    if let Some(v) = env("SIM_SAT") { p.saturation_error_deg = v.parse().unwrap(); }
    if let Some(v) = env("SIM_GRIP") { p.grip_force = v.parse().unwrap(); }
    if let Some(v) = env("SIM_DENS") { p.object_density = v.parse().unwrap(); }
    let its: Vec<usize> = env("SIM_ITS").unwrap_or("4,8".into()).split(',').map(|x| x.parse().unwrap()).collect();
    let mut all = vec![Vec::new(); its.len()];
    for (name, o) in fixture_objects() {
        let s = sample_qualified(&hand, &o, 60, 5, &SamplingParams::default()).unwrap();
        let mut line = format!("{name}:");
        for (k, &it) in its.iter().enumerate() {
            let mut q = p.clone();
            q.solver_iterations = it;
            let t = std::time::Instant::now();
            let a = simulate(&hand, &o, &s.poses, 9, &q, &DecompositionParams::default()).unwrap();
            let mut counts = [0usize; 4];
            for r in &a { counts[r.label as usize] += 1; }
            let touching_failed: Vec<String> = a.iter().filter(|r| r.label == Label::Failed && r.touching.iter().any(|&x| x)).map(|r| format!("{:.3}/{:.2}", r.speed_after_closing[0], r.speed_after_closing[1])).collect();
            line += &format!(" it{it} {counts:?} {:.0}/s", a.len() as f64 / t.elapsed().as_secs_f64());
            if env("SHOWV").is_some() { println!("  it{it} failed with contact: {}", touching_failed.join(" ")); }
            all[k].extend(a.into_iter().map(|r| r.label));
        }
        println!("{line}");
    }
    for k in 1..its.len() {
        let agree = all[0].iter().zip(&all[k]).filter(|(a, b)| a == b).count();
        println!("agreement it{} vs it{}: {:.2}", its[0], its[k], agree as f64 / all[0].len() as f64);
    }
}

#[test]
#[ignore]
fn debug_one() {
    use crate::sampling::{sample_qualified, SamplingParams};
    let hand = HandModel::robotiq();
    let (_, o) = fixture_objects().remove(0);
    let s = sample_qualified(&hand, &o, 60, 5, &SamplingParams::default()).unwrap();
    let env = |k: &str| std::env::var(k).ok();
    let mut p = SimParams::for_hand(&hand);
    p.record_every = 1;
    if let Some(v) = env("SIM_CF") { p.contact_frequency = v.parse().unwrap(); }
    if let Some(v) = env("SIM_CZ") { p.contact_damping_ratio = v.parse().unwrap(); }
    let mut first = None;
    for i in 0..s.poses.len() {
        let mut a = p.clone(); a.solver_iterations = 4;
        let mut b = p.clone(); b.solver_iterations = 16;
        let (ra, _) = replay(&hand, &o, &s.poses[i], 9, i as u64, &a, &DecompositionParams::default()).unwrap();
        let (rb, _) = replay(&hand, &o, &s.poses[i], 9, i as u64, &b, &DecompositionParams::default()).unwrap();
        if ra.label == Label::Failed && rb.label == Label::Robust { first = Some(i); break; }
    }
    let i = first.unwrap();
    println!("index {i}");
    for it in [4usize, 16] {
        let mut a = p.clone(); a.solver_iterations = it;
        let (out, r) = replay(&hand, &o, &s.poses[i], 9, i as u64, &a, &DecompositionParams::default()).unwrap();
        show(&format!("it{it}"), &out);
        for k in (1..r.times.len()).step_by(10) {
            if r.phase[k] != 0 { break; }
            let v = (r.object[k].translation - r.object[k - 1].translation).length() / (r.times[k] - r.times[k - 1]);
            let w = r.object[k].rotation.angle_between(r.object[k - 1].rotation) / (r.times[k] - r.times[k - 1]);
            println!("t {:.3} v {:.4} w {:.3}", r.times[k], v, w);
        }
    }
}
