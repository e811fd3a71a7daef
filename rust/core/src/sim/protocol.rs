//! The labelling protocol of one grasp (paper III.A), and the batch over grasps.
//!
//! 1. Set-up: the hand rig (cloned) at the origin, the object at the inverse of the grasp pose.
//!    A grasp whose open hand already intersects the object is invalid (it is not qualified).
//! 2. Closing: every finger's command advances at the closing speed under the underactuated
//!    controller, for `closing_time`, or less once every finger has stopped and the object has
//!    been at rest for `settle_time`. Then: an object still moving (its mean speed relative to
//!    the hand over the last `settle_time` above `rest_speed`, or its mean spin above
//!    `rest_angular_speed`: a mean, so that the solver's contact jitter is not motion), or
//!    touching no phalanx, was knocked away or not caught: *failed*.
//!    A failed outcome is decided before the end as soon as it is certain: the object, touching
//!    nothing, moves on a straight path (no gravity) away from the box that holds the hand in
//!    every finger configuration, its bounding sphere already outside it.
//! 3. Shaking: `shakes` times, the palm moves by a random displacement (x, y, z uniform in
//!    [-a, a], hand frame, drawn from the grasp's own generator) and back, along a smooth
//!    profile of `shake_duration`. The world is the palm's frame: the palm stays fixed and every
//!    body feels the uniform fictitious field -a_palm(t), exactly the palm's translation (see
//!    `world`). If the object's centre of mass (in the hand frame) moves
//!    farther than `slip_distance` from where it was after closing, or leaves the hand region
//!    (the convex hull of the hand's boxes after closing, grown by `region_margin`) having been
//!    inside it: *loose*, with the number of shakes completed before. Otherwise *robust*.
//!
//! Every step checks for blow-ups: rapier's quarantine of non-finite state, runaway speeds,
//! deep penetrations. Any of them makes the grasp *invalid*, with its reason.

use super::cputime::thread_seconds;
use super::decomposition::SimObject;
use super::fingers::FingerStop;
use super::params::SimParams;
use super::world::{GraspWorld, HandRig};
use crate::collision::hand_intersects;
use crate::hand::HandModel;
use crate::rng::Rng;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::query::details::local_point_projection_on_support_map;
use rapier3d::parry::query::gjk::VoronoiSimplex;
use rapier3d::parry::shape::SupportMap;
use rayon::prelude::*;

/// Generator stream of the shakes.
pub const SHAKE_STREAM: u64 = 0x5348_414B;

/// The label of a grasp. The integer values are those of the Python API and the datasets
/// (0 failed and 1 robust match the paper's classifier labels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Label {
    Failed = 0,
    Robust = 1,
    Loose = 2,
    Invalid = 3,
}

impl Label {
    pub const NAMES: [&'static str; 4] = ["failed", "robust", "loose", "invalid"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// Why a grasp is invalid (the integer values are those of the Python API).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InvalidKind {
    Valid = 0,
    /// The open hand intersects the object at the start (not a qualified grasp).
    OpenIntersects = 1,
    /// Non-finite state (rapier quarantined a body).
    NonFinite = 2,
    /// A body faster than `max_speed`.
    RunawaySpeed = 3,
    /// A body spinning faster than `max_angular_speed`.
    RunawaySpin = 4,
    /// A hand-object penetration deeper than `max_penetration`.
    Penetration = 5,
    /// A joint whose anchors separated by more than `max_joint_drift`.
    JointDrift = 6,
    /// Closing ended deeper than `penetration_tolerance` inside a phalanx even at the finest
    /// refinement of the solver.
    Unresolved = 7,
}

impl InvalidKind {
    pub const NAMES: [&'static str; 8] =
        ["valid", "open_hand_intersects", "non_finite", "runaway_speed", "runaway_spin", "penetration", "joint_drift", "unresolved"];

    /// A failure of the solver (a blow-up), which finer substeps may avoid; the open hand
    /// intersecting the object is a fact of the grasp.
    pub fn is_solver_failure(self) -> bool {
        !matches!(self, InvalidKind::Valid | InvalidKind::OpenIntersects)
    }
}

/// CPU time (s, of the thread that ran it) spent in each phase; not deterministic, for
/// benchmarks only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    pub setup: f64,
    pub closing: f64,
    pub shaking: f64,
}

/// The outcome of one simulated grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspOutcome {
    pub label: Label,
    /// Shakes completed with the object held (all of them when robust, 0 when failed).
    pub shakes_survived: u32,
    /// Why the grasp is invalid (None otherwise), in words and as a code.
    pub invalid_reason: Option<String>,
    pub invalid_kind: InvalidKind,
    /// Object pose in the hand frame at the start.
    pub object_start: Pose,
    /// Object pose in the hand frame at the end of closing (or when the simulation stopped, if earlier).
    pub object_after_closing: Pose,
    /// Object pose in the hand frame when the simulation ended.
    pub object_final: Pose,
    /// Object mean speed (m/s) and spin (rad/s) relative to the hand over the last `settle_time`
    /// of closing (what "still moving" is judged on).
    pub speed_after_closing: [f32; 2],
    /// Per URDF link: whether it touches the object at the end of closing.
    pub touching: Vec<bool>,
    /// Actual finger joint positions (rad or m) at the end of closing, [finger][joint, from the
    /// palm outward].
    pub finger_angles: Vec<Vec<f32>>,
    /// Commanded positions (rad or m) at the end of closing.
    pub finger_targets: Vec<Vec<f32>>,
    /// Final command g of each finger.
    pub finger_command: Vec<f32>,
    /// Command at which each phalanx was blocked (NaN: never).
    pub blocked_at: Vec<Vec<f32>>,
    /// Why each finger stopped, at the end of closing.
    pub finger_stop: Vec<FingerStop>,
    /// Simulated time (s) in total and at the end of closing.
    pub sim_time: f32,
    pub closing_time: f32,
    /// Physics steps taken.
    pub steps: u32,
    /// Largest distance (m) the object's centre of mass moved relative to the hand during the
    /// shakes, from its position after closing.
    pub shake_slip: f32,
    /// Whether the object ended loose by leaving the hand region (else by slipping).
    pub left_region: bool,
    /// Deepest hand-object penetration seen (m, >= 0).
    pub max_penetration: f32,
    /// Deepest hand-object penetration at the end of closing (m, >= 0): how far the gripping
    /// phalanges sit inside the object.
    pub penetration_after_closing: f32,
    /// Largest speed (m/s) of any body seen.
    pub max_speed: f32,
    /// How many times the substeps were doubled before the solver resolved the grasp (see
    /// `SimParams::penetration_tolerance`).
    pub refinements: u32,
    /// CPU time of every attempt together.
    pub times: PhaseTimes,
}

impl GraspOutcome {
    /// The outcome before anything happened: the object at `object_start` (hand frame).
    fn at_start(object_start: Pose, num_links: usize, finger_joints: &[usize]) -> Self {
        let per_joint = |x: f32| finger_joints.iter().map(|&n| vec![x; n]).collect::<Vec<_>>();
        GraspOutcome {
            label: Label::Failed,
            shakes_survived: 0,
            invalid_reason: None,
            invalid_kind: InvalidKind::Valid,
            object_start,
            object_after_closing: object_start,
            object_final: object_start,
            speed_after_closing: [0.0; 2],
            touching: vec![false; num_links],
            finger_angles: per_joint(0.0),
            finger_targets: per_joint(0.0),
            finger_command: vec![0.0; finger_joints.len()],
            blocked_at: per_joint(f32::NAN),
            finger_stop: vec![FingerStop::Running; finger_joints.len()],
            sim_time: 0.0,
            closing_time: 0.0,
            steps: 0,
            shake_slip: 0.0,
            left_region: false,
            max_penetration: 0.0,
            penetration_after_closing: 0.0,
            max_speed: 0.0,
            refinements: 0,
            times: PhaseTimes::default(),
        }
    }

    /// Displacement of the object relative to the hand during closing (hand frame, m).
    pub fn closing_displacement(&self) -> Vector {
        self.object_after_closing.translation - self.object_start.translation
    }

    /// Rotation angle of the object relative to the hand during closing (rad).
    pub fn closing_rotation(&self) -> f32 {
        self.object_start.rotation.angle_between(self.object_after_closing.rotation)
    }
}

/// A replay: the pose of every URDF link and of the object, at regular times, in the object's
/// initial frame (the frame the grasp pose is expressed in).
#[derive(Clone, Debug, Default)]
pub struct Replay {
    pub times: Vec<f32>,
    /// Phase of each frame: 0 closing, 1 + i shake i.
    pub phase: Vec<u32>,
    /// [frame][link] poses.
    pub links: Vec<Vec<Pose>>,
    pub object: Vec<Pose>,
}

impl Replay {
    fn clear(&mut self) {
        *self = Replay::default();
    }
}

/// The convex hull of a set of points, as its support function.
struct PointCloud<'a>(&'a [Vector]);

impl SupportMap for PointCloud<'_> {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let mut best = self.0[0];
        let mut top = best.dot(dir);
        for &q in &self.0[1..] {
            let d = q.dot(dir);
            if d > top {
                (best, top) = (q, d);
            }
        }
        best
    }
}

/// Distance (m) from `x` to the convex hull of `points` (0 inside), by GJK.
pub(super) fn hull_distance(points: &[Vector], x: Vector) -> f32 {
    let proj = local_point_projection_on_support_map(&PointCloud(points), &mut VoronoiSimplex::new(), x, true);
    if proj.is_inside {
        0.0
    } else {
        (x - proj.point).length()
    }
}

/// Everything a batch shares: the rig, the object's dynamics shapes, the parameters, and the
/// simulators that refine unresolved grasps.
pub struct Simulator<'a> {
    pub hand: &'a HandModel,
    pub rig: HandRig,
    pub object: &'a SimObject,
    pub params: SimParams,
    /// Refinement levels 1..=max_refinements: 2, 4, ... times the substeps.
    refined: Vec<Simulator<'a>>,
}

enum Stop {
    Invalid(InvalidKind, String),
    Failed,
    Loose,
}

/// One grasp in progress: its world, the steps taken, the contact distances of the last step
/// and the replay being recorded.
struct Grasp<'w, 'r> {
    w: GraspWorld<'w>,
    steps: u32,
    dists: Vec<Option<f32>>,
    recorder: Recorder<'r>,
}

/// Records replay frames (when a replay is asked for) in the object's initial frame.
struct Recorder<'r> {
    grasp: Pose,
    replay: Option<&'r mut Replay>,
    every: u32,
}

impl Recorder<'_> {
    /// A frame at time `t` of `phase`; the world is the palm frame, `palm` the palm's
    /// displacement in the inertial frame.
    fn frame(&mut self, w: &GraspWorld, t: f32, phase: u32, palm: Vector) {
        if let Some(r) = self.replay.as_deref_mut() {
            let to_obj = self.grasp * Pose::from_translation(palm);
            r.times.push(t);
            r.phase.push(phase);
            r.links.push(w.link_poses().into_iter().map(|x| to_obj * x).collect());
            r.object.push(to_obj * w.pose(w.object));
        }
    }

    /// A frame every `every` steps.
    fn every_few(&mut self, w: &GraspWorld, steps: u32, dt: f32, phase: u32, palm: Vector) {
        if self.replay.is_some() && steps.is_multiple_of(self.every) {
            self.frame(w, steps as f32 * dt, phase, palm);
        }
    }
}

/// The object's poses over the last `len` steps (and one more): "moving" is judged on the
/// displacement over that window (its mean speed), which the solver's contact jitter does not
/// trip.
struct RestWindow {
    poses: std::collections::VecDeque<Pose>,
    len: usize,
}

impl RestWindow {
    fn new(len: usize, first: Pose) -> Self {
        let mut poses = std::collections::VecDeque::with_capacity(len + 1);
        poses.push_back(first);
        RestWindow { poses, len }
    }

    fn push(&mut self, pose: Pose) {
        self.poses.push_back(pose);
        if self.poses.len() > self.len + 1 {
            self.poses.pop_front();
        }
    }

    fn full(&self) -> bool {
        self.poses.len() > self.len
    }

    /// Mean speed (m/s) and spin (rad/s) over the window.
    fn mean_speeds(&self, dt: f32) -> [f32; 2] {
        let (a, b) = (self.poses.front().expect("non-empty"), self.poses.back().expect("non-empty"));
        let span = (self.poses.len() - 1).max(1) as f32 * dt;
        [(b.translation - a.translation).length() / span, a.rotation.angle_between(b.rotation) / span]
    }

    fn moving(&self, p: &SimParams) -> bool {
        let [v, w] = self.mean_speeds(p.dt);
        v >= p.rest_speed || w >= p.rest_angular_speed
    }
}

impl<'a> Simulator<'a> {
    pub fn new(hand: &'a HandModel, object: &'a SimObject, params: SimParams) -> crate::Result<Self> {
        params.validate(hand)?;
        let rig = HandRig::new(hand, &params)?;
        let refined = (1..=params.max_refinements)
            .map(|level| {
                let finer = SimParams { solver_iterations: params.solver_iterations << level, max_refinements: 0, ..params.clone() };
                Simulator::new(hand, object, finer)
            })
            .collect::<crate::Result<_>>()?;
        Ok(Simulator { hand, rig, object, params, refined })
    }

    /// Simulates the grasp `grasp` (hand pose in the object frame), number `index` of its batch
    /// (which, with `seed`, picks its shakes). With `replay`, records the time series.
    ///
    /// A grasp the solver leaves unresolved (see `SimParams::penetration_tolerance`) is
    /// simulated again with twice the substeps, up to `max_refinements` times; the outcome is
    /// the last attempt's, with the CPU time of all of them, and invalid (`unresolved`) if even
    /// that one left a phalanx too deep inside.
    pub fn run(&self, grasp: &Pose, seed: u64, index: u64, mut replay: Option<&mut Replay>) -> GraspOutcome {
        let mut out = self.run_once(grasp, seed, index, replay.as_deref_mut());
        let mut spent = out.times;
        for level in 1..=self.params.max_refinements {
            if !self.unresolved(&out) {
                break;
            }
            let sim = &self.refined[level as usize - 1];
            if let Some(r) = replay.as_deref_mut() {
                r.clear();
            }
            out = sim.run_once(grasp, seed, index, replay.as_deref_mut());
            out.refinements = level;
            spent.setup += out.times.setup;
            spent.closing += out.times.closing;
            spent.shaking += out.times.shaking;
        }
        out.times = spent;
        if out.label != Label::Invalid && self.unresolved(&out) {
            out.label = Label::Invalid;
            out.invalid_kind = InvalidKind::Unresolved;
            out.invalid_reason = Some(format!(
                "closing ended {:.1} mm inside a phalanx (tolerance {:.1}) after {} refinements of the solver",
                out.penetration_after_closing * 1e3,
                self.params.penetration_tolerance * 1e3,
                out.refinements
            ));
        }
        out
    }

    /// Whether the solver left the outcome unresolved: a blow-up, or closing that ended with a
    /// phalanx deeper than the tolerance inside the object.
    fn unresolved(&self, out: &GraspOutcome) -> bool {
        out.invalid_kind.is_solver_failure()
            || (out.label != Label::Invalid && out.penetration_after_closing > self.params.penetration_tolerance)
    }

    /// One attempt at the grasp with this simulator's settings.
    fn run_once(&self, grasp: &Pose, seed: u64, index: u64, replay: Option<&mut Replay>) -> GraspOutcome {
        let t0 = thread_seconds();
        let p = &self.params;
        let joints: Vec<usize> = self.hand.fingers.iter().map(|f| f.joints.len()).collect();
        let mut out = GraspOutcome::at_start(grasp.inverse(), self.rig.num_links, &joints);
        let open = self.hand.boxes(&self.hand.joint_angles(&vec![0.0; joints.len()], p.posture));
        if hand_intersects(&self.object.shape, grasp, &open) {
            out.label = Label::Invalid;
            out.invalid_kind = InvalidKind::OpenIntersects;
            out.invalid_reason = Some("the open hand intersects the object at the start (not a qualified grasp)".into());
            out.times.setup = thread_seconds() - t0;
            return out;
        }
        let mut g = Grasp {
            w: GraspWorld::new(&self.rig, self.object, out.object_start, p),
            steps: 0,
            dists: Vec::new(),
            recorder: Recorder { grasp: *grasp, replay, every: p.record_every },
        };
        g.dists = g.w.contact_distances();
        out.times.setup = thread_seconds() - t0;
        g.recorder.frame(&g.w, 0.0, 0, Vector::ZERO);

        let t1 = thread_seconds();
        let (mut stop, window) = self.close(&mut g, &mut out);
        self.record_closing(&g, &window, &mut out);
        if stop.is_none() {
            let held = self.hand.fingers.iter().any(|f| f.links.iter().any(|&l| out.touching[l]));
            if window.moving(p) || !held {
                stop = Some(Stop::Failed);
            }
        }
        out.times.closing = thread_seconds() - t1;

        let t2 = thread_seconds();
        let (mut survived, mut palm) = (0, Vector::ZERO);
        if stop.is_none() {
            (stop, survived, palm) = self.shake(&mut g, &self.draw_shakes(seed, index), &mut out);
        }
        out.times.shaking = thread_seconds() - t2;
        self.finish(&mut g, stop, survived, palm, &mut out);
        out
    }

    /// The shakes of grasp `index`: displacements whose x, y, z are uniform in [-a, a].
    fn draw_shakes(&self, seed: u64, index: u64) -> Vec<Vector> {
        let mut rng = Rng::for_item(seed, SHAKE_STREAM, index);
        let a = self.params.shake_amplitude as f64;
        (0..self.params.shakes).map(|_| Vector::new(rng.range(-a, a) as f32, rng.range(-a, a) as f32, rng.range(-a, a) as f32)).collect()
    }

    /// Closing: steps until `closing_time`, or until every finger has stopped with the object at
    /// rest for `settle_time`, or until a failure is certain or the state blew up. Returns the
    /// stop, if any, and the window of the object's last poses.
    fn close(&self, g: &mut Grasp, out: &mut GraspOutcome) -> (Option<Stop>, RestWindow) {
        let p = &self.params;
        let close_steps = p.steps(p.closing_time);
        let mut window = RestWindow::new(p.steps(p.settle_time.max(p.dt)) as usize, g.w.pose(g.w.object));
        while g.steps < close_steps {
            if let Some(invalid) = self.advance(&mut g.w, &mut g.dists, &mut g.steps, out) {
                return (Some(invalid), window);
            }
            g.recorder.every_few(&g.w, g.steps, p.dt, 0, Vector::ZERO);
            let touching = g.dists.iter().any(|d| d.is_some_and(|d| d <= p.contact_distance));
            if !touching && self.out_of_reach(&g.w) {
                return (Some(Stop::Failed), window);
            }
            window.push(g.w.pose(g.w.object));
            if window.full() && !window.moving(p) && g.w.controllers.iter().all(|c| !c.running()) {
                break;
            }
        }
        (None, window)
    }

    /// Certain failure: the object's bounding sphere, on a free straight path (it touches
    /// nothing; no gravity), is outside the box the hand can ever reach and getting farther (the
    /// distance to a convex set along a line is convex: once it grows, it grows for ever).
    fn out_of_reach(&self, w: &GraspWorld) -> bool {
        let (ob, reach) = (&w.bodies[w.object], self.rig.reach);
        let (x, v) = (ob.center_of_mass(), ob.linvel());
        let off = x - x.clamp(reach.mins, reach.maxs);
        off.length() > self.object.shape.radius && off.dot(v) > 0.0 && v.length() > self.params.rest_speed
    }

    /// The end-of-closing statistics.
    fn record_closing(&self, g: &Grasp, window: &RestWindow, out: &mut GraspOutcome) {
        let p = &self.params;
        out.closing_time = g.steps as f32 * p.dt;
        out.penetration_after_closing = -g.dists.iter().flatten().copied().fold(0.0f32, f32::min);
        out.object_after_closing = g.w.pose(g.w.object);
        out.speed_after_closing = window.mean_speeds(p.dt);
        out.finger_angles = g.w.finger_angles();
        out.finger_targets = g.w.targets.clone();
        for (f, c) in g.w.controllers.iter().enumerate() {
            out.finger_command[f] = c.g as f32;
            out.blocked_at[f] = c.blocked_at.iter().map(|b| b.map_or(f32::NAN, |g| g as f32)).collect();
            out.finger_stop[f] = c.stop;
        }
        for (i, b) in self.rig.boxes.iter().enumerate() {
            if g.dists[i].is_some_and(|d| d <= p.contact_distance) {
                out.touching[b.link] = true;
            }
        }
    }

    /// The shakes: the palm moves by each displacement and back along a smooth profile, the
    /// world feeling minus its acceleration; the object slipping or leaving the hand region
    /// makes the grasp loose. Returns the stop (None: robust), the shakes survived and the
    /// palm's last displacement.
    fn shake(&self, g: &mut Grasp, shakes: &[Vector], out: &mut GraspOutcome) -> (Option<Stop>, u32, Vector) {
        let p = &self.params;
        let com0 = g.w.bodies[g.w.object].center_of_mass();
        // The hand region is the convex hull of the box corners, queried through their support
        // function (no hull is built). The distance to a set grows at most as fast as the point
        // moves, so the query is needed only once the centre of mass has moved farther than
        // region_margin - d0 (most held objects never do).
        let corners = g.w.hand_box_corners();
        let d0 = hull_distance(&corners, com0);
        let inside0 = d0 <= p.region_margin;
        let n = p.steps(p.shake_duration);
        let omega = std::f32::consts::TAU / (n as f32 * p.dt);
        let mut palm = Vector::ZERO;
        let mut stop = None;
        let mut survived = 0;
        'shakes: for (i, d) in shakes.iter().enumerate() {
            for s in 1..=n {
                // palm displacement d (1 - cos wt) / 2: the step's mean acceleration, as a
                // uniform field -a on every body of the (palm-fixed, non-inertial) world
                let (t0, t1) = ((s - 1) as f32 * p.dt, s as f32 * p.dt);
                let vel = |t: f32| *d * (0.5 * omega * (omega * t).sin());
                g.w.field = -(vel(t1) - vel(t0)) / p.dt;
                if let Some(invalid) = self.advance(&mut g.w, &mut g.dists, &mut g.steps, out) {
                    stop = Some(invalid);
                    break 'shakes;
                }
                palm = *d * (0.5 * (1.0 - (omega * t1).cos()));
                g.recorder.every_few(&g.w, g.steps, p.dt, 1 + i as u32, palm);
                let com = g.w.bodies[g.w.object].center_of_mass();
                let slip = (com - com0).length();
                out.shake_slip = out.shake_slip.max(slip);
                let slipped = slip > p.slip_distance;
                let left = inside0 && slip > p.region_margin - d0 && hull_distance(&corners, com) > p.region_margin;
                if slipped || left {
                    out.left_region = left;
                    stop = Some(Stop::Loose);
                    break 'shakes;
                }
            }
            survived += 1;
        }
        g.w.field = Vector::ZERO;
        (stop, survived, palm)
    }

    /// The label from the stop, the final state, and the replay's last frame.
    fn finish(&self, g: &mut Grasp, stop: Option<Stop>, survived: u32, palm: Vector, out: &mut GraspOutcome) {
        let p = &self.params;
        out.shakes_survived = survived;
        out.label = match stop {
            None => Label::Robust,
            Some(Stop::Loose) => Label::Loose,
            Some(Stop::Failed) => Label::Failed,
            Some(Stop::Invalid(k, r)) => {
                out.invalid_kind = k;
                out.invalid_reason = Some(r);
                Label::Invalid
            }
        };
        if out.label != Label::Loose && out.label != Label::Robust {
            out.shakes_survived = 0;
        }
        out.object_final = g.w.pose(g.w.object);
        out.steps = g.steps;
        out.sim_time = g.steps as f32 * p.dt;
        if g.recorder.replay.as_ref().is_some_and(|r| r.times.last() != Some(&out.sim_time)) {
            let phase = if out.closing_time >= out.sim_time { 0 } else { p.shakes.min(survived + 1) };
            g.recorder.frame(&g.w, out.sim_time, phase, palm);
        }
    }

    /// One control tick from the current contacts, one physics step, the new contact distances
    /// and the blow-up checks: Some(invalid stop) when the state is not to be trusted.
    fn advance(&self, w: &mut GraspWorld, dists: &mut Vec<Option<f32>>, steps: &mut u32, out: &mut GraspOutcome) -> Option<Stop> {
        let p = &self.params;
        let senses = w.finger_senses(dists, p.contact_distance, p);
        w.control(p, &senses);
        w.step();
        *steps += 1;
        *dists = w.contact_distances();
        self.check(w, dists, *steps, out).map(|(k, r)| Stop::Invalid(k, r))
    }

    /// The blow-up checks after a step; Some(reason) when the state is not to be trusted.
    fn check(&self, w: &GraspWorld, dists: &[Option<f32>], steps: u32, out: &mut GraspOutcome) -> Option<(InvalidKind, String)> {
        let p = &self.params;
        let t = steps as f32 * p.dt;
        let deepest = dists.iter().flatten().copied().fold(0.0f32, f32::min);
        out.max_penetration = out.max_penetration.max(-deepest);
        if w.quarantined() {
            return Some((InvalidKind::NonFinite, format!("non-finite state (NaN or infinity) at t = {t:.3} s")));
        }
        let (v, om) = w.max_speeds();
        out.max_speed = out.max_speed.max(v);
        // a NaN speed is a runaway too (the limits are validated finite)
        if v.is_nan() || v > p.max_speed {
            return Some((InvalidKind::RunawaySpeed, format!("runaway speed {v:.1} m/s (limit {}) at t = {t:.3} s", p.max_speed)));
        }
        if om.is_nan() || om > p.max_angular_speed {
            return Some((InvalidKind::RunawaySpin, format!("runaway spin {om:.1} rad/s (limit {}) at t = {t:.3} s", p.max_angular_speed)));
        }
        let drift = w.max_joint_drift();
        if drift.is_nan() || drift > p.max_joint_drift {
            return Some((
                InvalidKind::JointDrift,
                format!("a finger joint came apart by {:.1} mm (limit {:.1}) at t = {t:.3} s", drift * 1e3, p.max_joint_drift * 1e3),
            ));
        }
        if let Some(d) = dists.iter().flatten().copied().reduce(f32::min) {
            if d < -p.max_penetration {
                return Some((
                    InvalidKind::Penetration,
                    format!("hand-object penetration {:.1} mm (limit {:.1}) at t = {t:.3} s", -d * 1e3, p.max_penetration * 1e3),
                ));
            }
        }
        None
    }

    /// Simulates every grasp on the current rayon pool; results in input order, identical for
    /// any thread count (each grasp has its own world and generator).
    pub fn run_batch(&self, grasps: &[Pose], seed: u64) -> Vec<GraspOutcome> {
        grasps.par_iter().enumerate().with_min_len(1).map(|(i, g)| self.run(g, seed, i as u64, None)).collect()
    }
}
