//! Qualified grasps (paper III.A, Fig. 3): a pose where the open hand does not touch the object
//! but the closing hand would.
//!
//! Each *line* is one work item with its own generator (seed, line index): a uniform random hand
//! orientation R and a uniform random direction d. The line passes through a point o chosen
//! uniformly in a disk of radius `offset_fraction * object radius` perpendicular to d through the
//! object's centre of mass; the hand slides along it with R fixed, its grasp centre at o + t d,
//! t stepping by `step` across every position where the hand's bounding sphere meets the
//! object's. A position is qualified when the open hand (g = 0) is free and the unobstructed
//! hand at one of the `closing` commands intersects the object. Neighbouring positions of a line
//! are nearly the same grasp; `spacing` keeps only positions at least that far apart along it,
//! so that a given number of grasps comes from more lines (more orientations and offsets).

use crate::collision::hand_intersects;
use crate::error::{Error, Result};
use crate::hand::{HandModel, PlacedBox};
use crate::object::ObjectShape;
use crate::rng::Rng;
use rapier3d::math::{Pose, Vector};
use rayon::prelude::*;

/// Generator stream used by sampling lines.
const STREAM: u64 = 0x5A4D_504C;

/// Parameters of qualified-grasp sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplingParams {
    /// Distance between tested positions along a line (m).
    pub step: f32,
    /// Commands g (same on every finger) at which the closing hand is tested; the grasp is
    /// qualified if any of them intersects. The paper tests the closed hand (g = 255); the
    /// default (the RobotiQ's, or the hand file's `sampler.closing` with `for_hand`) also tests
    /// the way there, so an object enclosed by the closed fingers counts.
    pub closing: Vec<f64>,
    /// Radius of the disk of line offsets, as a fraction of the object's radius.
    pub offset_fraction: f32,
    /// Least distance (m) along a line between two kept qualified positions: from the first
    /// qualified one, a position is kept when it is at least this far from the last kept one.
    /// 0 (the default, the paper's) keeps every qualified position.
    pub spacing: f32,
    /// Most lines evaluated per parallel batch (results are in line order whatever the threads).
    pub batch_lines: usize,
    /// Give up after this many lines.
    pub max_lines: usize,
}

impl Default for SamplingParams {
    fn default() -> Self {
        SamplingParams {
            step: 0.005,
            closing: vec![64.0, 96.0, 128.0, 160.0, 192.0, 224.0, 255.0],
            offset_fraction: 0.5,
            spacing: 0.0,
            batch_lines: 64,
            max_lines: 200_000,
        }
    }
}

impl SamplingParams {
    /// The defaults with the closing commands of `hand`'s actuation file.
    pub fn for_hand(hand: &HandModel) -> Self {
        SamplingParams { closing: hand.params.sampler_closing.clone(), ..Self::default() }
    }

    /// Checks the parameters.
    pub fn validate(&self, hand: &HandModel) -> Result<()> {
        if !(self.step.is_finite() && self.step > 1e-5) {
            return Err(Error::Invalid(format!("step must be > 1e-5 m, got {}", self.step)));
        }
        if self.closing.is_empty() || self.closing.iter().any(|g| !(0.0..=hand.params.command_max).contains(g)) {
            return Err(Error::Invalid(format!("closing commands must be in [0, {}]", hand.params.command_max)));
        }
        if !(self.offset_fraction.is_finite() && self.offset_fraction >= 0.0) {
            return Err(Error::Invalid("offset_fraction must be >= 0".into()));
        }
        if !(self.spacing.is_finite() && self.spacing >= 0.0) {
            return Err(Error::Invalid(format!("spacing must be >= 0 m, got {}", self.spacing)));
        }
        if self.batch_lines == 0 || self.max_lines == 0 {
            return Err(Error::Invalid("batch_lines and max_lines must be positive".into()));
        }
        Ok(())
    }
}

/// What one line produced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LineStats {
    /// Positions tested (inside the bounding-sphere range; with a `spacing`, those closer than
    /// that to the last kept one are not tested).
    pub positions: u32,
    /// Of those, qualified (and kept).
    pub qualified: u32,
}

/// Qualified poses with their diagnostics.
#[derive(Clone, Debug, Default)]
pub struct Sampled {
    /// Hand poses in the object frame.
    pub poses: Vec<Pose>,
    /// Line index of each pose.
    pub line: Vec<u32>,
    /// One entry per line evaluated (in line order).
    pub lines: Vec<LineStats>,
}

/// The finger boxes of the hand at each closing command (the palm does not move when closing,
/// and is already known free at a position whose open hand is free).
fn closing_boxes(hand: &HandModel, closing: &[f64]) -> Vec<Vec<PlacedBox>> {
    let n = hand.fingers.len();
    let at = |g: f64| hand.boxes(&hand.joint_angles(&vec![g; n], hand.posture_default));
    closing.iter().map(|&g| at(g).into_iter().filter(|b| b.link != hand.palm).collect()).collect()
}

/// Evaluates one line: returns its qualified poses and stats.
fn sample_line(
    hand: &HandModel,
    obj: &ObjectShape,
    closing: &[Vec<PlacedBox>],
    center: Vector,
    p: &SamplingParams,
    seed: u64,
    line: u64,
) -> (Vec<Pose>, LineStats) {
    let mut rng = Rng::for_item(seed, STREAM, line);
    let rot = rng.rotation();
    let dir = rng.direction();
    // offset uniform in the disk perpendicular to dir
    let a = if dir.x.abs() < 0.9 { Vector::X } else { Vector::Y };
    let u = dir.cross(a).normalize();
    let w = dir.cross(u);
    let r = (rng.uniform() as f32).sqrt() * p.offset_fraction * obj.radius;
    let phi = rng.range(0.0, std::f64::consts::TAU) as f32;
    let origin = u * (r * phi.cos()) + w * (r * phi.sin());
    // grasp centre at origin + t dir; hand origin = that - R * center
    let reach = obj.radius + hand.radius() + center.length();
    // |origin + t dir| <= reach  <=>  t in [-h, h] about -(origin . dir) (= 0 here: origin is perpendicular)
    let h = (reach * reach - origin.length_squared()).max(0.0).sqrt();
    let n = (2.0 * h / p.step).floor() as i64;
    let mut poses = Vec::new();
    let mut stats = LineStats::default();
    let mut last_kept = f32::NEG_INFINITY;
    for k in 0..=n {
        let t = -h + k as f32 * p.step;
        // (a thousandth of the step absorbs the rounding of t)
        if t - last_kept < p.spacing - 1e-3 * p.step {
            continue;
        }
        let pose = Pose::from_parts(origin + dir * t - rot * center, rot);
        stats.positions += 1;
        if hand_intersects(obj, &pose, hand.open_boxes()) {
            continue;
        }
        if closing.iter().any(|boxes| hand_intersects(obj, &pose, boxes)) {
            stats.qualified += 1;
            last_kept = t;
            poses.push(pose);
        }
    }
    (poses, stats)
}

/// Samples `n` qualified grasps (fewer only if `max_lines` lines do not yield them), in line
/// order, parallel over lines on the current rayon pool, identical for any thread count.
pub fn sample_qualified(hand: &HandModel, obj: &ObjectShape, n: usize, seed: u64, p: &SamplingParams) -> Result<Sampled> {
    p.validate(hand)?;
    let closing = closing_boxes(hand, &p.closing);
    let center = hand.grasp_center();
    let mut out = Sampled::default();
    let mut next_line = 0usize;
    // batches grow from 8 lines up to `batch_lines`, so that a small request stays cheap
    let mut batch = p.batch_lines.min(8);
    while out.poses.len() < n && next_line < p.max_lines {
        let end = (next_line + batch).min(p.max_lines);
        batch = (batch * 2).min(p.batch_lines);
        let batch: Vec<(Vec<Pose>, LineStats)> =
            (next_line..end).into_par_iter().map(|l| sample_line(hand, obj, &closing, center, p, seed, l as u64)).collect();
        for (k, (poses, stats)) in batch.into_iter().enumerate() {
            if out.poses.len() >= n {
                break;
            }
            let line = (next_line + k) as u32;
            let take = poses.len().min(n - out.poses.len());
            out.line.extend(std::iter::repeat_n(line, take));
            out.poses.extend(poses.into_iter().take(take));
            out.lines.push(stats);
        }
        next_line = end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::with_threads;

    fn cube(s: f64) -> ObjectShape {
        let (v, f) = ObjectShape::box_mesh([s, s, s]);
        ObjectShape::new(&v, &f).unwrap()
    }

    #[test]
    fn every_pose_is_qualified_and_runs_reproduce() {
        let h = HandModel::default();
        let o = cube(0.05);
        let p = SamplingParams::default();
        let a = sample_qualified(&h, &o, 200, 3, &p).unwrap();
        assert_eq!(a.poses.len(), 200);
        let closing = closing_boxes(&h, &p.closing);
        for pose in &a.poses {
            assert!(!hand_intersects(&o, pose, h.open_boxes()));
            assert!(closing.iter().any(|b| hand_intersects(&o, pose, b)));
        }
        let b = with_threads(Some(1), || sample_qualified(&h, &o, 200, 3, &p).unwrap()).unwrap();
        let c = with_threads(Some(2), || sample_qualified(&h, &o, 200, 3, &p).unwrap()).unwrap();
        assert_eq!(a.poses, b.poses);
        assert_eq!(b.poses, c.poses);
        let d = sample_qualified(&h, &o, 200, 4, &p).unwrap();
        assert_ne!(a.poses, d.poses);
        assert_eq!(a.lines.iter().map(|l| l.qualified as usize).sum::<usize>().min(200), 200);
    }

    #[test]
    fn spacing_keeps_positions_that_far_apart_on_each_line() {
        let h = HandModel::default();
        let o = cube(0.05);
        let every = sample_qualified(&h, &o, 300, 5, &SamplingParams::default()).unwrap();
        let spaced = SamplingParams { spacing: 0.02, ..Default::default() };
        let s = sample_qualified(&h, &o, 300, 5, &spaced).unwrap();
        assert_eq!(s.poses.len(), 300);
        // on each line the kept grasp centres are at least 2 cm apart (same orientation, along
        // the line's direction), and the first line's kept poses are among its qualified ones
        for l in 0..s.lines.len() as u32 {
            let centres: Vec<Vector> = s.line.iter().zip(&s.poses).filter(|(&k, _)| k == l).map(|(_, p)| p.translation).collect();
            for w in centres.windows(2) {
                assert!((w[1] - w[0]).length() >= 0.02 - 1e-5, "line {l}: {:?}", w);
            }
        }
        let first: Vec<&Pose> = every.line.iter().zip(&every.poses).filter(|(&k, _)| k == 0).map(|(_, p)| p).collect();
        assert!(s.line.iter().zip(&s.poses).filter(|(&k, _)| k == 0).all(|(_, p)| first.contains(&p)));
        // the same number of grasps from about 4 times as many lines (5 mm steps, 2 cm apart)
        let (ne, ns) = (every.lines.len() as f64, s.lines.len() as f64);
        println!("300 grasps from {ne} lines at every position, {ns} at 2 cm spacing");
        assert!(ns > 3.0 * ne, "{ns} lines vs {ne}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let h = HandModel::default();
        let o = cube(0.05);
        let p = SamplingParams { step: 0.0, ..Default::default() };
        assert!(sample_qualified(&h, &o, 1, 0, &p).is_err());
        let p = SamplingParams { closing: vec![300.0], ..Default::default() };
        assert!(sample_qualified(&h, &o, 1, 0, &p).is_err());
        let p = SamplingParams { spacing: -0.01, ..Default::default() };
        assert!(sample_qualified(&h, &o, 1, 0, &p).is_err());
    }
}
