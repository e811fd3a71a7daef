//! The rapier world of one grasp: the hand rig (built once per batch and cloned) and the object.
//!
//! Frame and palm. The world is the palm's frame, and the palm is a fixed body. The shakes move
//! the hand by pure translations, so in the palm frame every body feels one uniform fictitious
//! field, minus the palm's acceleration: it is applied as rapier's gravity (there is no real
//! gravity), which is exact, acts on the fingers as on the object, and keeps the palm, the
//! root of every finger chain, perfectly still. (A kinematic palm would do as well with impulse
//! joints, docs/robotiq_3f.md; a fixed one keeps the contacts against the palm "static" for the solver
//! and the hand frame free of drift.)
//!
//! Fingers. Each phalanx is a dynamic body with the URDF mass and inertia, held to its parent
//! by an impulse revolute joint with the URDF limits and a position motor. (Reduced-coordinate
//! multibody chains were tried: exact joints, but about 3 times slower per step here and no
//! better converged.) A jaw that slides on the palm cannot turn: its rotations are locked
//! (`slides_on_palm`). Links that the URDF attaches rigidly to the palm at the simulated posture
//! (the RobotiQ's link_0) are merged into the palm. Hand colliders do not collide with each
//! other (the thumb interleaves fingers 1 and 2 when closing empty), only with the object.
//!
//! Motors. Joint k of a finger has a torque limit `tau_k = grip_force * lever_k`, lever_k the
//! distance from joint k to the fingertip pad centre of the open hand (the RobotiQ grip force is
//! quoted at the fingertip), a stiffness `tau_k / saturation_error` (the motor reaches its limit
//! when held back by `saturation_error`) and a critical damping for the inertia the joint moves.
//! While a finger closes, its targets are the controller's angles (with their rates as velocity
//! feed-forward). Once a finger has stopped, the joints of its blocked phalanges keep the grip, as
//! the RobotiQ drive keeps its force setting: their target becomes the angle at the stop plus
//! the saturation error, so they press at their torque limit there and act as a stiff spring
//! about it (a pure torque would let the object creep away); its other joints hold their angles.

use super::decomposition::SimObject;
use super::fingers::{ControlRules, Coupling, FingerController, FingerSense, FingerStop, MovingMean};
use super::params::SimParams;
use crate::error::{Error, Result};
use crate::hand::HandModel;
use crate::urdf::{JointKind, Round};
use rapier3d::dynamics::{
    CCDSolver, FrictionModel, GenericJointBuilder, ImpulseJointHandle, ImpulseJointSet, IntegrationParameters, IslandManager,
    JointAxesMask, JointAxis, MotorModel, MultibodyJointSet, RigidBodyBuilder, RigidBodyHandle, RigidBodySet, SoftBodySet,
    SpringCoefficients,
};
use rapier3d::geometry::{
    BroadPhaseBvh, ColliderBuilder, ColliderHandle, ColliderSet, Group, InteractionGroups, InteractionTestMode, NarrowPhase,
};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::pipeline::PhysicsPipeline;

const HAND_GROUP: Group = Group::GROUP_1;
const OBJECT_GROUP: Group = Group::GROUP_2;

/// One finger joint of the rig.
#[derive(Clone, Debug)]
pub struct RigJoint {
    pub handle: ImpulseJointHandle,
    /// A slider along its +x (else a hinge about it).
    pub prismatic: bool,
    pub body1: RigidBodyHandle,
    pub body2: RigidBodyHandle,
    /// Joint frames in the two bodies (their x axis is the hinge axis).
    pub frame1: Pose,
    pub frame2: Pose,
    pub lower: f32,
    pub upper: f32,
    /// Torque limit (N m), stiffness (N m / rad), damping (N m s / rad); for a slider, force
    /// limit (N), N/m and N s/m.
    pub torque: f32,
    pub stiffness: f32,
    pub damping: f32,
    /// The error (rad or m) at which the motor reaches its limit.
    pub saturation: f32,
}

impl RigJoint {
    /// The joint axis its motor drives.
    pub fn axis(&self) -> JointAxis {
        if self.prismatic {
            JointAxis::LinX
        } else {
            JointAxis::AngX
        }
    }

    /// A controller value (deg or m) as a motor position (rad or m).
    pub fn to_motor(&self, value: f64) -> f32 {
        if self.prismatic {
            value as f32
        } else {
            (value as f32).to_radians()
        }
    }
}

/// A finger of the rig.
#[derive(Clone, Debug)]
pub struct RigFinger {
    /// From the palm outward.
    pub joints: Vec<RigJoint>,
    /// Every shape of each phalanx (its boxes, cylinders, spheres and mesh pieces), as indices
    /// into `Rig::boxes`: a touch on any of them is the phalanx's.
    pub shapes: Vec<Vec<usize>>,
    pub coupling: Coupling,
}

/// A collision box of the hand, on its body.
#[derive(Clone, Copy, Debug)]
pub struct RigBox {
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    /// URDF link index.
    pub link: usize,
    /// Shape pose in the body frame.
    pub pose: Pose,
    /// Half extents of the box (of the bounding box of a cylinder or sphere).
    pub half_extents: Vector,
}

/// The hand part of every grasp world, built once and cloned per grasp.
#[derive(Clone)]
pub struct HandRig {
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub joints: ImpulseJointSet,
    pub palm: RigidBodyHandle,
    /// For each URDF link: its body and the link frame in that body's frame.
    pub link_body: Vec<(RigidBodyHandle, Pose)>,
    pub fingers: Vec<RigFinger>,
    pub boxes: Vec<RigBox>,
    pub integration: IntegrationParameters,
    /// Radius of a sphere about the palm origin holding the hand, open or closed (m).
    pub radius: f32,
    /// A box (palm frame) holding the hand in every finger configuration, with a 1 cm margin:
    /// nothing outside it can ever be touched.
    pub reach: rapier3d::parry::bounding_volume::Aabb,
    pub num_links: usize,
    pub friction: f32,
    /// The lightest phalanx's mass (kg): the contacts' stiffness is set for it.
    pub lightest_phalanx: f32,
}

/// The 8 corners of a box of half extents `h` about its centre (bit i of the index: the sign
/// along axis i).
pub fn cuboid_corners(h: Vector) -> [Vector; 8] {
    std::array::from_fn(|i| {
        Vector::new(if i & 1 == 0 { -h.x } else { h.x }, if i & 2 == 0 { -h.y } else { h.y }, if i & 4 == 0 { -h.z } else { h.z })
    })
}

fn hinge_alignment(axis: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, axis.normalize())
}

impl HandRig {
    /// Builds the rig for `hand` with the motor and contact settings of `p`.
    pub fn new(hand: &HandModel, p: &SimParams) -> Result<Self> {
        p.validate(hand)?;
        // the open hand at the simulated posture
        let q0 = hand.joint_angles(&vec![0.0; hand.fingers.len()], p.posture);
        let poses = hand.link_poses(&q0);
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = ImpulseJointSet::new();
        let palm = bodies.insert(RigidBodyBuilder::fixed().pose(Pose::IDENTITY));
        let link_body = link_bodies(hand, &poses, palm, &mut bodies)?;
        let boxes = hand_colliders(hand, &link_body, p, &mut bodies, &mut colliders);
        let mut fingers = Vec::new();
        for fi in 0..hand.fingers.len() {
            fingers.push(rig_finger(hand, fi, &poses, &link_body, palm, &boxes, p, &mut joints)?);
        }
        let lightest_phalanx =
            hand.fingers.iter().flat_map(|f| f.links.iter()).map(|&l| hand.urdf.links[l].mass as f32).fold(f32::MAX, f32::min);
        Ok(HandRig {
            bodies,
            colliders,
            joints,
            palm,
            link_body,
            fingers,
            boxes,
            integration: integration_parameters(p),
            radius: hand.radius(),
            reach: reach_box(hand, &q0),
            num_links: hand.urdf.links.len(),
            friction: p.friction,
            lightest_phalanx,
        })
    }
}

/// For each URDF link, its body and its frame in that body: each phalanx a dynamic body with the
/// URDF mass and inertia at its open pose, every other link merged into the fixed palm (which
/// must then hang below no finger joint).
fn link_bodies(hand: &HandModel, poses: &[Pose], palm: RigidBodyHandle, bodies: &mut RigidBodySet) -> Result<Vec<(RigidBodyHandle, Pose)>> {
    let urdf = &hand.urdf;
    let phalanx = |li: usize| hand.fingers.iter().any(|f| f.links.contains(&li));
    let mut link_body = vec![(palm, Pose::IDENTITY); urdf.links.len()];
    for (li, link) in urdf.links.iter().enumerate() {
        if phalanx(li) {
            let ip = link.inertial_origin;
            let d = link.inertia_diag;
            let mp = MassProperties::with_principal_inertia_frame(
                ip.translation,
                link.mass as f32,
                Vector::new(d[0] as f32, d[1] as f32, d[2] as f32),
                ip.rotation,
            );
            if link.mass.is_nan() || link.mass <= 0.0 {
                return Err(Error::Hand(format!("phalanx {} needs a positive mass to be simulated", link.name)));
            }
            let mut body = RigidBodyBuilder::dynamic().pose(poses[li]).additional_mass_properties(mp).can_sleep(false);
            if slides_on_palm(hand, li)? {
                body = body.lock_rotations();
            }
            let b = bodies.insert(body);
            link_body[li] = (b, Pose::IDENTITY);
        } else {
            let mut l = li;
            while l != hand.palm {
                let ji = urdf.joints.iter().position(|j| j.child == urdf.links[l].name).expect("validated tree");
                if hand.fingers.iter().any(|f| f.joints.contains(&ji)) {
                    return Err(Error::Hand(format!("link {} hangs below a finger joint but is not a phalanx", link.name)));
                }
                l = urdf.link_index(&urdf.joints[ji].parent)?;
            }
            // the palm body sits at the hand frame, where `poses` are expressed
            link_body[li] = (palm, poses[li]);
        }
    }
    Ok(link_body)
}

/// Whether phalanx `li` slides on a prismatic joint whose parent is the palm (or a link merged
/// into it): such a jaw cannot turn in the palm's frame, the world's, so its rotations are locked,
/// exactly. Held by the impulse joint alone, a jaw whose URDF puts its mass at its base with a
/// small inertia (the Franka hand's fingers: 15 g at the slider, the rubber tip 45 mm above)
/// rocks by degrees under a grip at its tip, and the solver, however refined, lets the tip's
/// edge dig into the object and squeeze it out.
fn slides_on_palm(hand: &HandModel, li: usize) -> Result<bool> {
    let urdf = &hand.urdf;
    let Some(ji) = urdf.joints.iter().position(|j| j.child == urdf.links[li].name) else {
        return Ok(false);
    };
    let j = &urdf.joints[ji];
    if j.kind != JointKind::Prismatic {
        return Ok(false);
    }
    let parent = urdf.link_index(&j.parent)?;
    Ok(!hand.fingers.iter().any(|f| f.links.contains(&parent)))
}

/// Every collision box of the hand on its body; hand colliders touch only the object.
fn hand_colliders(
    hand: &HandModel,
    link_body: &[(RigidBodyHandle, Pose)],
    p: &SimParams,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> Vec<RigBox> {
    let groups = InteractionGroups::new(HAND_GROUP, OBJECT_GROUP, InteractionTestMode::And);
    let mut boxes = Vec::new();
    for (li, link) in hand.urdf.links.iter().enumerate() {
        let (body, offset) = link_body[li];
        for b in &link.boxes {
            let pose = offset * b.origin;
            let shape = match b.round {
                None => ColliderBuilder::cuboid(b.half_extents.x, b.half_extents.y, b.half_extents.z),
                Some(Round::Cylinder { radius, half_length }) => ColliderBuilder::cylinder(half_length, radius),
                Some(Round::Sphere { radius }) => ColliderBuilder::ball(radius),
                Some(Round::Convex(piece)) => ColliderBuilder::new(rapier3d::parry::shape::SharedShape::new(piece.poly.clone())),
            };
            let c = shape.position(pose).density(0.0).friction(p.friction).restitution(0.0).collision_groups(groups).solver_groups(groups);
            let h = colliders.insert_with_parent(c, body, bodies);
            boxes.push(RigBox { body, collider: h, link: li, pose, half_extents: b.half_extents });
        }
    }
    boxes
}

/// Finger `fi`: its motorised joints (limits from the grip force at the fingertip pad,
/// `motor_gains`) and its phalanx colliders. The pad is the finger's (`hand::pad`: by default the
/// +y face of the last phalanx's first box, docs/hands.md).
#[allow(clippy::too_many_arguments)] // the rig's parts as built so far; a struct would only be unpacked here
fn rig_finger(
    hand: &HandModel,
    fi: usize,
    poses: &[Pose],
    link_body: &[(RigidBodyHandle, Pose)],
    palm: RigidBodyHandle,
    boxes: &[RigBox],
    p: &SimParams,
    joints: &mut ImpulseJointSet,
) -> Result<RigFinger> {
    let urdf = &hand.urdf;
    let f = &hand.fingers[fi];
    let dl = *f.links.last().expect("a finger has joints");
    let (pad_centre, _) = f.pad.placed(&poses[dl]);
    let mut rj = Vec::new();
    for k in 0..f.joints.len() {
        let j = &urdf.joints[f.joints[k]];
        let prismatic = j.kind == JointKind::Prismatic;
        let (mask, axis) = if prismatic {
            (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
        } else {
            (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
        };
        let parent = urdf.link_index(&j.parent)?;
        let (b1, _) = link_body[parent];
        let (b2, _) = link_body[f.links[k]];
        let align = hinge_alignment(j.axis);
        // the child frame at joint angle 0, in body1's frame (the palm body is at the hand origin)
        let body1_pose = if b1 == palm { Pose::IDENTITY } else { poses[parent] };
        let joint_zero = poses[parent] * j.origin;
        let frame1 = body1_pose.inverse() * joint_zero * Pose::from_rotation(align);
        let frame2 = Pose::from_rotation(align);
        let (torque, stiffness, damping, saturation) = motor_gains(hand, fi, k, poses, pad_centre, p);
        let data = GenericJointBuilder::new(mask)
            .local_frame1(frame1)
            .local_frame2(frame2)
            .limits(axis, [j.lower as f32, j.upper as f32])
            .motor_model(axis, MotorModel::ForceBased)
            .set_motor(axis, 0.0, 0.0, stiffness, damping)
            .motor_max_force(axis, torque)
            .contacts_enabled(false)
            .build();
        let handle = joints.insert(b1, b2, data, true);
        let (lower, upper) = (j.lower as f32, j.upper as f32);
        rj.push(RigJoint { handle, prismatic, body1: b1, body2: b2, frame1, frame2, lower, upper, torque, stiffness, damping, saturation });
    }
    let shapes_of = |k: usize| {
        let idx: Vec<usize> = (0..boxes.len()).filter(|&i| boxes[i].link == f.links[k]).collect();
        if idx.is_empty() {
            return Err(Error::Hand(format!("phalanx {} has no collision box", urdf.links[f.links[k]].name)));
        }
        Ok(idx)
    };
    let shapes = (0..f.links.len()).map(shapes_of).collect::<Result<Vec<_>>>()?;
    Ok(RigFinger { joints: rj, shapes, coupling: Coupling::of(hand, fi) })
}

/// Joint k of finger fi, at the open pose: its torque limit (grip force x the lever from the
/// joint to the fingertip pad centre), a stiffness that reaches the limit at the saturation
/// error, a critical damping for the inertia the joint moves, and that error (rad). A slider's
/// force limit is the grip force, its error the hand's `saturation_error_m`, its inertia the
/// mass it moves.
fn motor_gains(hand: &HandModel, fi: usize, k: usize, poses: &[Pose], pad_centre: Vector, p: &SimParams) -> (f32, f32, f32, f32) {
    let urdf = &hand.urdf;
    let f = &hand.fingers[fi];
    let child = f.links[k];
    if f.prismatic[k] {
        let mass: f32 = f.links[k..].iter().map(|&l| urdf.links[l].mass as f32).sum();
        let (force, error) = (p.grip_force as f32, hand.params.saturation_error_m as f32);
        let stiffness = force / error;
        return (force, stiffness, 2.0 * (stiffness * mass).sqrt(), error);
    }
    let jpos = poses[child].translation;
    let axis_w = poses[child].rotation * urdf.joints[f.joints[k]].axis;
    let lever = (pad_centre - jpos).length().max(0.01);
    let mut inertia = 0.0f32;
    for &l in &f.links[k..] {
        let link = &urdf.links[l];
        let com = poses[l] * link.inertial_origin.translation;
        let r = com - jpos;
        let d2 = r.length_squared() - r.dot(axis_w).powi(2);
        let rot = poses[l].rotation * link.inertial_origin.rotation;
        let ia: f32 = (0..3).map(|i| link.inertia_diag[i] as f32 * (rot * [Vector::X, Vector::Y, Vector::Z][i]).dot(axis_w).powi(2)).sum();
        inertia += link.mass as f32 * d2.max(0.0) + ia;
    }
    let torque = (p.grip_force as f32) * lever;
    let saturation = (p.saturation_error_deg as f32).to_radians();
    let stiffness = torque / saturation;
    (torque, stiffness, 2.0 * (stiffness * inertia).sqrt(), saturation)
}

/// A box (palm frame) holding the hand in every finger configuration of a grid over the joint
/// ranges (each finger takes all of them), with a 1 cm margin: nothing outside it can ever be
/// touched.
fn reach_box(hand: &HandModel, q0: &[f64]) -> rapier3d::parry::bounding_volume::Aabb {
    let urdf = &hand.urdf;
    let mut reach = rapier3d::parry::bounding_volume::Aabb::new_invalid();
    let steps: usize = 8;
    let depth = hand.fingers.iter().map(|f| f.joints.len()).max().unwrap_or(0) as u32;
    // every point of the grid (steps + 1)^depth, the first joint's digit the slowest
    for point in 0..(steps + 1).pow(depth) {
        let digit = |k: usize| (point / (steps + 1).pow(depth - 1 - k as u32)) % (steps + 1);
        let mut q = q0.to_vec();
        for f in &hand.fingers {
            for (k, &ji) in f.joints.iter().enumerate() {
                let j = &urdf.joints[ji];
                q[ji] = j.lower + (j.upper - j.lower) * digit(k) as f64 / steps as f64;
            }
        }
        for bx in hand.boxes(&q) {
            reach.merge(&bx.cuboid.aabb(&bx.pose));
        }
    }
    reach.loosened(0.01)
}

/// rapier's integration parameters for the solver settings of `p` (the contact softness depends
/// on the object's mass and is set per grasp: `contact_softness`).
fn integration_parameters(p: &SimParams) -> IntegrationParameters {
    IntegrationParameters {
        dt: p.dt,
        num_solver_iterations: p.solver_iterations,
        num_internal_pgs_iterations: p.pgs_iterations,
        num_internal_stabilization_iterations: p.stabilization_iterations,
        length_unit: 0.1,
        warmstart_joints: true,
        // keep a pair's contacts while the two bodies moved less than 0.2 mm relative to each
        // other since they were computed (rapier's default, 5 mm at this length unit, is too
        // coarse for 1 mm contact tests); it mostly saves the narrow phase of held objects
        contact_recycling: true,
        normalized_contact_recycle_distance: 0.002,
        // no CCD: the fastest finger point moves about 1 mm per step, and CCD against the fixed
        // palm costs a shape cast per pair and step
        max_ccd_substeps: 0,
        friction_model: if p.simplified_friction { FrictionModel::Simplified } else { FrictionModel::Coulomb },
        // friction also in the position-correction pass: otherwise each correction pushes the
        // pressed object sideways without friction, and it creeps out of a static grip
        friction_in_bias_pass: true,
        ..IntegrationParameters::default()
    }
}

/// `ip` with contacts of stiffness `p.contact_stiffness` (N/m) whatever the object's mass:
/// rapier's soft contacts are a spring of natural frequency f on the mass m the contact moves,
/// stiffness m (2 pi f)^2, so f = sqrt(k / m) / 2 pi. A phalanx-object contact moves about their
/// reduced mass (taken with the lightest phalanx, so every phalanx contact is at least this
/// stiff); a contact with the fixed palm moves the object alone.
pub fn contact_softness(mut ip: IntegrationParameters, p: &SimParams, object_mass: f32, phalanx_mass: f32) -> IntegrationParameters {
    let frequency = |m: f32| (p.contact_stiffness as f32 / m).sqrt() / std::f32::consts::TAU;
    let reduced = 1.0 / (1.0 / object_mass + 1.0 / phalanx_mass);
    ip.contact_softness = SpringCoefficients::new(frequency(reduced), p.contact_damping_ratio);
    ip.static_contact_softness = SpringCoefficients::new(frequency(object_mass), p.contact_damping_ratio);
    ip
}

/// One grasp's world.
pub struct GraspWorld<'r> {
    pub rig: &'r HandRig,
    /// The rig's integration parameters with this object's contact softness.
    pub integration: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    pub narrow_phase: NarrowPhase,
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub joints: ImpulseJointSet,
    multibody: MultibodyJointSet,
    /// The uniform field applied to every dynamic body during the next step (m/s^2): the
    /// fictitious force of the palm's acceleration.
    pub field: Vector,
    soft: SoftBodySet,
    ccd: CCDSolver,
    pub object: RigidBodyHandle,
    pub object_collider: ColliderHandle,
    pub controllers: Vec<FingerController>,
    /// Current motor targets (rad or m) of each finger joint.
    pub targets: Vec<Vec<f32>>,
    /// Whether each finger's blocked joints are in force-hold mode.
    holding: Vec<bool>,
}

impl<'r> GraspWorld<'r> {
    /// Clones the rig and adds the object at `object_pose` (in the initial hand frame).
    pub fn new(rig: &'r HandRig, obj: &SimObject, object_pose: Pose, p: &SimParams) -> Self {
        let mut bodies = rig.bodies.clone();
        let mut colliders = rig.colliders.clone();
        let joints = rig.joints.clone();
        let mp = obj.mass_properties(p.object_density, p.object_mass);
        let integration = contact_softness(rig.integration, p, mp.mass(), rig.lightest_phalanx);
        let object = bodies.insert(RigidBodyBuilder::dynamic().pose(object_pose).can_sleep(false));
        let groups = InteractionGroups::new(OBJECT_GROUP, HAND_GROUP, InteractionTestMode::And);
        // the mass properties are given, so rapier does not integrate them over the hulls
        let c = ColliderBuilder::new(obj.collider.clone())
            .mass_properties(mp)
            .friction(p.friction)
            .restitution(0.0)
            .collision_groups(groups)
            .solver_groups(groups);
        let object_collider = colliders.insert_with_parent(c, object, &mut bodies);
        let window = MovingMean::steps(p.block_window as f64, p.dt as f64);
        let controllers: Vec<_> = rig.fingers.iter().map(|f| FingerController::new(f.coupling.clone(), window)).collect();
        let targets = rig.fingers.iter().map(|f| vec![0.0; f.joints.len()]).collect();
        let holding = vec![false; rig.fingers.len()];
        GraspWorld {
            rig,
            integration,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::with_query_dispatcher(super::contacts::CheckedDispatcher),
            bodies,
            colliders,
            joints,
            multibody: MultibodyJointSet::new(),
            field: Vector::ZERO,
            soft: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            object,
            object_collider,
            controllers,
            targets,
            holding,
        }
    }

    /// Advances the physics by one step.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.field,
            &self.integration,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// Whether rapier quarantined anything (non-finite state) in the last step.
    pub fn quarantined(&self) -> bool {
        !self.pipeline.quarantine().is_empty()
    }

    /// The largest separation (m) of a rig joint's anchors in its two bodies, off a slider's
    /// axis: 0 for joints that hold exactly.
    pub fn max_joint_drift(&self) -> f32 {
        let joints = self.rig.fingers.iter().flat_map(|f| f.joints.iter());
        joints.map(|j| self.anchor_gap(j).length()).fold(0.0, f32::max)
    }

    /// The vector (world frame) from a joint's anchor in its first body to its anchor in the second.
    fn anchor_separation(&self, j: &RigJoint) -> Vector {
        let anchor = |b: RigidBodyHandle, frame: &Pose| *self.bodies[b].position() * frame.translation;
        anchor(j.body2, &j.frame2) - anchor(j.body1, &j.frame1)
    }

    /// The separation of a joint's anchors (world frame), less its motion along a slider's axis.
    fn anchor_gap(&self, j: &RigJoint) -> Vector {
        let d = self.anchor_separation(j);
        if j.prismatic {
            let axis = self.hinge(j).1;
            d - axis * d.dot(axis)
        } else {
            d
        }
    }

    /// Position of a rig joint from its bodies' poses: angle (rad) or slide (m).
    pub fn joint_angle(&self, j: &RigJoint) -> f32 {
        if j.prismatic {
            return self.anchor_separation(j).dot(self.hinge(j).1);
        }
        let r1 = *self.bodies[j.body1].rotation() * j.frame1.rotation;
        let r2 = *self.bodies[j.body2].rotation() * j.frame2.rotation;
        let mut d = r1.inverse() * r2;
        if d.w < 0.0 {
            d = -d;
        }
        2.0 * d.x.atan2(d.w)
    }

    /// Per collider of the hand: the smallest contact distance to the object (None: no contact
    /// pair or no contact point). Indexed like `rig.boxes`.
    pub fn contact_distances(&self) -> Vec<Option<f32>> {
        let mut out = vec![None; self.rig.boxes.len()];
        for pair in self.narrow_phase.contact_pairs_with(self.object_collider) {
            let other = if pair.collider1 == self.object_collider { pair.collider2 } else { pair.collider1 };
            let Some(i) = self.rig.boxes.iter().position(|b| b.collider == other) else { continue };
            for m in pair.manifolds() {
                for c in &m.points {
                    out[i] = Some(out[i].map_or(c.dist, |d: f32| d.min(c.dist)));
                }
            }
        }
        out
    }

    /// Which rig finger and phalanx a hand collider is (None: the palm).
    fn phalanx_of(&self, collider: ColliderHandle) -> Option<(usize, usize)> {
        let boxes = &self.rig.boxes;
        self.rig
            .fingers
            .iter()
            .enumerate()
            .find_map(|(f, rf)| rf.shapes.iter().position(|idx| idx.iter().any(|&i| boxes[i].collider == collider)).map(|k| (f, k)))
    }

    /// A rig joint's hinge (or slider) in the world: a point on its axis and the axis (the
    /// joint's +x, about or along which a positive motion closes the finger).
    fn hinge(&self, j: &RigJoint) -> (Vector, Vector) {
        let frame = *self.bodies[j.body1].position() * j.frame1;
        (frame.translation, frame.rotation * Vector::X)
    }

    /// What the last step measured for each finger's controller: which phalanges touch the
    /// object (contact distance within `within`), the torque (force, for a slider) with which
    /// the object's contact forces (the step's normal impulses over the step) oppose each
    /// phalanx's closing about (along) its own joint, as a fraction of the joint's limit, and
    /// which motors acted at their limit (rapier clamps a motor's impulse at its limit times the
    /// substep).
    pub fn finger_senses(&self, dists: &[Option<f32>], within: f32, p: &SimParams) -> Vec<FingerSense> {
        let mut out: Vec<FingerSense> = self.rig.fingers.iter().map(|_| FingerSense::default()).collect();
        for (f, rf) in self.rig.fingers.iter().enumerate() {
            out[f].contact = rf.shapes.iter().map(|idx| idx.iter().any(|&i| dists[i].is_some_and(|d| d <= within))).collect();
        }
        // torque[f][j]: about joint j of finger f, from the contacts on its phalanges j and beyond
        let mut torque: Vec<Vec<f32>> = self.rig.fingers.iter().map(|f| vec![0.0f32; f.joints.len()]).collect();
        for pair in self.narrow_phase.contact_pairs_with(self.object_collider) {
            let first = pair.collider1 != self.object_collider;
            let hand = if first { pair.collider1 } else { pair.collider2 };
            let Some((f, k)) = self.phalanx_of(hand) else { continue };
            let joints = &self.rig.fingers[f].joints;
            let hinges: Vec<(Vector, Vector)> = joints.iter().map(|j| self.hinge(j)).collect();
            let at = *self.colliders[hand].position();
            // the manifolds the solver saw (a composite object's are clustered by normal) hold
            // the impulses it applied; their points are in the colliders' frames
            for m in pair.solver_manifolds() {
                // the contact pushes collider 1 along -normal and collider 2 along +normal
                let push = if first { -m.data.normal } else { m.data.normal };
                for c in &m.points {
                    let x = at * if first { c.local_p1 } else { c.local_p2 };
                    for (j, (o, axis)) in hinges.iter().enumerate().take(k + 1) {
                        let load = if joints[j].prismatic { push * c.data.impulse } else { (x - *o).cross(push * c.data.impulse) };
                        torque[f][j] += load.dot(*axis);
                    }
                }
            }
        }
        let substep = p.dt / p.solver_iterations as f32;
        for (f, rf) in self.rig.fingers.iter().enumerate() {
            // the step's angular impulse as a mean torque, either way: the joint is loaded
            out[f].resistance = rf.joints.iter().enumerate().map(|(k, j)| (torque[f][k].abs() / p.dt / j.torque) as f64).collect();
            out[f].saturated = rf
                .joints
                .iter()
                .map(|j| {
                    let motor = self.joints.get(j.handle).map_or(0.0, |x| x.data.motors[j.axis() as usize].impulse);
                    motor.abs() >= 0.999 * j.torque * substep
                })
                .collect();
        }
        out
    }

    /// Reads each finger's actual joint positions (rad or m).
    pub fn finger_angles(&self) -> Vec<Vec<f32>> {
        self.rig.fingers.iter().map(|rf| rf.joints.iter().map(|j| self.joint_angle(j)).collect()).collect()
    }

    /// One control tick of every finger from what the last step measured, then the motor
    /// targets for the next step.
    pub fn control(&mut self, p: &SimParams, senses: &[FingerSense]) {
        let angles = self.finger_angles();
        let dt = p.dt as f64;
        let rules = ControlRules {
            speed: p.closing_speed,
            block_torque_fraction: p.block_torque_fraction,
            saturation_time: p.saturation_time as f64,
        };
        for f in 0..self.rig.fingers.len() {
            let rf = &self.rig.fingers[f];
            let ctl = &mut self.controllers[f];
            let (cmd, rate) = ctl.tick(dt, &rules, &senses[f]);
            let blocked: Vec<bool> = ctl.blocked_at.iter().map(|b| b.is_some()).collect();
            let hold = ctl.stop != FingerStop::Running;
            if hold && self.holding[f] {
                continue; // a stopped finger's motors do not change
            }
            for k in 0..rf.joints.len() {
                let j = &rf.joints[k];
                let axis = j.axis();
                let target = j.to_motor(cmd[k]).clamp(j.lower, j.upper);
                self.targets[f][k] = target;
                let Some(joint) = self.joints.get_mut(j.handle, false) else { continue };
                if hold && blocked[k] {
                    // keep the grip: a spring preloaded to the torque limit at the current angle
                    let preload = (angles[f][k] + j.saturation).clamp(j.lower, j.upper);
                    self.targets[f][k] = preload;
                    joint.data.set_motor(axis, preload, 0.0, j.stiffness, j.damping);
                } else if hold {
                    joint.data.set_motor(axis, target, 0.0, j.stiffness, j.damping);
                } else {
                    let vel = j.to_motor(rate[k]);
                    let now = (target - vel * p.dt).clamp(j.lower, j.upper);
                    joint.data.set_motor(axis, now, vel, j.stiffness, j.damping);
                }
            }
            self.holding[f] = hold;
        }
    }

    /// Pose of a body.
    pub fn pose(&self, b: RigidBodyHandle) -> Pose {
        *self.bodies[b].position()
    }

    /// Pose of every URDF link (world frame).
    pub fn link_poses(&self) -> Vec<Pose> {
        self.rig.link_body.iter().map(|(b, off)| self.pose(*b) * *off).collect()
    }

    /// Corners of every hand box, in the palm frame.
    pub fn hand_box_corners(&self) -> Vec<Vector> {
        let palm_inv = self.pose(self.rig.palm).inverse();
        let mut pts = Vec::with_capacity(self.rig.boxes.len() * 8);
        for b in &self.rig.boxes {
            let pose = palm_inv * self.pose(b.body) * b.pose;
            pts.extend(cuboid_corners(b.half_extents).map(|c| pose * c));
        }
        pts
    }

    /// The largest linear and angular speed over the dynamic bodies.
    pub fn max_speeds(&self) -> (f32, f32) {
        let mut v = 0.0f32;
        let mut w = 0.0f32;
        for (_, b) in self.bodies.iter() {
            if b.is_dynamic() {
                v = v.max(b.linvel().length());
                w = w.max(b.angvel().length());
            }
        }
        (v, w)
    }
}
