//! A small URDF reader: the subset a free-floating hand needs (links with inertials and box,
//! cylinder or sphere collisions; fixed, revolute and prismatic joints), tolerant of what vendor
//! files carry beyond it: XML namespaces they use without declaring (`drake:`), full inertia
//! tensors, and fixed links (tips, pads, frames) below a moving joint, which are merged into
//! their parent so that every moving link is one rigid body. A joint's `<mimic>` is kept: it can
//! seed the joint's coupling curve from its leader's (`hand::actuation`, docs/hands.md).

use crate::error::{Error, Result};
use crate::inertia::Inertia;
use crate::math::rotation_from_rpy;
use crate::mesh::{ConvexPiece, MeshOptions, MeshUse};
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::shape::{Ball, Cuboid, Cylinder, Shape};
use std::borrow::Cow;

/// The density (kg/m^3) of a moving link the URDF gives no mass: a uniform solid filling its
/// collision shapes (docs/hands.md).
pub const DEFAULT_DENSITY: f64 = 1000.0;

/// A collision shape other than a box. Its frame is `UrdfBox::origin`; a cylinder's axis is that
/// frame's y (parry's convention; the reader turns URDF's z-axis cylinders onto it); a convex
/// piece of a mesh has its own frame (`ConvexPiece`: the mesh's axes, the origin inside it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Round {
    Cylinder {
        radius: f32,
        half_length: f32,
    },
    Sphere {
        radius: f32,
    },
    /// A convex piece of a `<mesh>` (the process keeps every piece loaded: `mesh::loader`).
    Convex(&'static ConvexPiece),
}

/// One collision shape of a link, in the link frame: a box, or a round shape and the box that
/// bounds it.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfBox {
    /// Shape centre and orientation in the link frame.
    pub origin: Pose,
    /// Half the (bounding) box size along its own axes (m).
    pub half_extents: Vector,
    /// The shape, when it is not the box itself.
    pub round: Option<Round>,
}

/// A link: its mass properties and collision boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfLink {
    pub name: String,
    pub mass: f64,
    /// Centre of mass and principal frame, in the link frame.
    pub inertial_origin: Pose,
    /// Diagonal inertia (kg m^2) in the inertial frame.
    pub inertia_diag: [f64; 3],
    pub boxes: Vec<UrdfBox>,
    /// Whether the mass and inertia are the default of a link the URDF gives no mass (a uniform
    /// solid of `DEFAULT_DENSITY` filling its collision shapes) rather than the URDF's.
    pub mass_from_volume: bool,
}

impl UrdfLink {
    /// The link's mass properties in its own frame.
    pub fn inertia(&self) -> Inertia {
        Inertia::from_principal(self.mass, &self.inertial_origin, self.inertia_diag)
    }

    fn set_inertia(&mut self, i: &Inertia) {
        let (frame, diag) = i.principal();
        self.mass = i.mass;
        self.inertial_origin = frame;
        self.inertia_diag = diag;
    }
}

/// A fixed link merged into another: its name, the link it became part of, and its frame in
/// that link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct MergedLink {
    pub name: String,
    pub into: String,
    pub pose: Pose,
}

/// Kind of joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Prismatic,
}

impl JointKind {
    /// Whether the joint moves (revolute or prismatic).
    pub fn moves(self) -> bool {
        self != JointKind::Fixed
    }
}

/// A joint between a parent and a child link.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    /// Child frame in the parent frame at joint position 0.
    pub origin: Pose,
    /// Rotation (revolute) or translation (prismatic) axis in the child (= joint) frame.
    pub axis: Vector,
    /// Limits (rad for revolute, m for prismatic joints); both 0 for fixed joints.
    pub lower: f64,
    pub upper: f64,
    /// Effort limit (N m for revolute, N for prismatic joints).
    pub effort: f64,
    /// The joint this one follows (`<mimic>`), for a moving joint that has one.
    pub mimic: Option<Mimic>,
}

/// A `<mimic joint multiplier offset>`: the follower's position is multiplier x the leader's +
/// offset, in the joints' URDF units (rad or m).
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// The leader joint's name.
    pub joint: String,
    /// Default 1.
    pub multiplier: f64,
    /// Default 0.
    pub offset: f64,
}

/// A moving joint's `<mimic>`, if any: a leader name, and finite multiplier (default 1) and offset
/// (default 0).
fn mimic_of(j: roxmltree::Node, what: &str) -> Result<Option<Mimic>> {
    let Some(m) = child(j, "mimic") else { return Ok(None) };
    let joint = attr(m, "joint", &format!("{what} <mimic>"))?.to_string();
    let number = |key: &str, default: f64| -> Result<f64> {
        m.attribute(key).map_or(Ok(default), |v| Ok(floats(v, 1, &format!("{what} <mimic> {key}"))?[0]))
    };
    Ok(Some(Mimic { joint, multiplier: number("multiplier", 1.0)?, offset: number("offset", 0.0)? }))
}

/// Checks every `<mimic>`: its leader is a moving joint of the (kept) tree, and following the
/// leaders from any joint never comes back to it.
fn check_mimics(joints: &[UrdfJoint], in_file: &dyn Fn(&str) -> bool) -> Result<()> {
    for j in joints {
        let Some(m) = &j.mimic else { continue };
        let Some(leader) = joints.iter().find(|k| k.name == m.joint) else {
            let why = if in_file(&m.joint) { "is not below the palm link (not part of the hand)" } else { "is not in the URDF" };
            return Err(Error::Hand(format!(
                "joint {}: <mimic joint=\"{}\">: that joint {why}; name the joint it follows, or remove the <mimic>",
                j.name, m.joint
            )));
        };
        if !leader.kind.moves() {
            return Err(Error::Hand(format!(
                "joint {}: <mimic> names joint {}, which is fixed: a joint can only follow a moving joint",
                j.name, m.joint
            )));
        }
        let mut chain = vec![j.name.as_str()];
        let mut at = j;
        while let Some(next) = at.mimic.as_ref().and_then(|m| joints.iter().find(|k| k.name == m.joint)) {
            chain.push(next.name.as_str());
            if next.name == j.name {
                return Err(Error::Hand(format!(
                    "joint {}: its <mimic> chain loops ({}): one joint of the loop must lead, without a <mimic>",
                    j.name,
                    chain.join(" -> ")
                )));
            }
            if chain.len() > joints.len() {
                break; // a loop further on: reported from a joint on it
            }
            at = next;
        }
    }
    Ok(())
}

/// A parsed robot description.
#[derive(Clone, Debug, PartialEq)]
pub struct Urdf {
    pub name: String,
    pub links: Vec<UrdfLink>,
    pub joints: Vec<UrdfJoint>,
    /// The fixed links merged into their parents (`Urdf::parse`), in the order merged.
    pub merged: Vec<MergedLink>,
    /// Every `<mesh>` of the collision geometry, in the order read.
    pub meshes: Vec<MeshUse>,
}

fn floats(s: &str, n: usize, what: &str) -> Result<Vec<f64>> {
    let v: std::result::Result<Vec<f64>, _> = s.split_whitespace().map(str::parse::<f64>).collect();
    match v {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::Hand(format!("{what}: expected {n} finite numbers, got {s:?}"))),
    }
}

/// Whether `node` is the element `tag` of the URDF: in the root's namespace (usually none), so
/// that a vendor's extension elements (`<drake:...>`, `<gazebo>` contents) are never taken for it.
fn is_tag(node: &roxmltree::Node, tag: &str) -> bool {
    node.is_element()
        && node.tag_name().name() == tag
        && node.tag_name().namespace() == node.document().root_element().tag_name().namespace()
}

fn origin_of(node: roxmltree::Node, what: &str) -> Result<Pose> {
    let Some(o) = child(node, "origin") else {
        return Ok(Pose::IDENTITY);
    };
    let xyz = floats(o.attribute("xyz").unwrap_or("0 0 0"), 3, &format!("{what} origin xyz"))?;
    let rpy = floats(o.attribute("rpy").unwrap_or("0 0 0"), 3, &format!("{what} origin rpy"))?;
    Ok(Pose::from_parts(Vector::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32), rotation_from_rpy(rpy[0], rpy[1], rpy[2])))
}

fn attr<'a>(node: roxmltree::Node<'a, 'a>, name: &str, what: &str) -> Result<&'a str> {
    node.attribute(name).ok_or_else(|| Error::Hand(format!("{what} has no '{name}' attribute")))
}

fn child<'a>(node: roxmltree::Node<'a, 'a>, tag: &str) -> Option<roxmltree::Node<'a, 'a>> {
    node.children().find(|c| is_tag(c, tag))
}

fn positive(node: roxmltree::Node, key: &str, what: &str) -> Result<f32> {
    let v = floats(attr(node, key, what)?, 1, &format!("{what} {key}"))?[0];
    if v <= 0.0 {
        return Err(Error::Hand(format!("{what}: {key} must be positive, got {v}")));
    }
    Ok(v as f32)
}

/// A `<geometry>`'s box, cylinder (turned from URDF's z axis onto the shape frame's y), sphere,
/// or mesh (its convex pieces, `MeshOptions::pieces`).
fn collision_shapes(
    geom: roxmltree::Node,
    origin: Pose,
    link: &str,
    meshes: &MeshOptions,
    uses: &mut Vec<MeshUse>,
) -> Result<Vec<UrdfBox>> {
    let what = &format!("link {link}");
    if let Some(b) = child(geom, "box") {
        let s = floats(attr(b, "size", what)?, 3, &format!("{what} box size"))?;
        if s.iter().any(|&x| x <= 0.0) {
            return Err(Error::Hand(format!("{what}: box size must be positive, got {s:?}")));
        }
        return Ok(vec![UrdfBox { origin, half_extents: Vector::new(s[0] as f32, s[1] as f32, s[2] as f32) * 0.5, round: None }]);
    }
    if let Some(c) = child(geom, "cylinder") {
        let (radius, half_length) = (positive(c, "radius", what)?, positive(c, "length", what)? * 0.5);
        let turn = Pose::from_rotation(rapier3d::math::Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
        let round = Some(Round::Cylinder { radius, half_length });
        return Ok(vec![UrdfBox { origin: origin * turn, half_extents: Vector::new(radius, half_length, radius), round }]);
    }
    if let Some(s) = child(geom, "sphere") {
        let radius = positive(s, "radius", what)?;
        return Ok(vec![UrdfBox { origin, half_extents: Vector::splat(radius), round: Some(Round::Sphere { radius }) }]);
    }
    if let Some(m) = child(geom, "mesh") {
        let filename = attr(m, "filename", &format!("{what} <mesh>"))?;
        let scale = match m.attribute("scale") {
            Some(s) => {
                let v = floats(s, 3, &format!("{what} mesh scale"))?;
                [v[0], v[1], v[2]]
            }
            None => [1.0; 3],
        };
        let (pieces, used) = meshes.pieces(link, filename, scale)?;
        uses.push(used);
        return Ok(pieces
            .iter()
            .map(|p| UrdfBox {
                origin: origin * Pose::from_translation(p.center),
                half_extents: p.half_extents,
                round: Some(Round::Convex(p)),
            })
            .collect());
    }
    Err(Error::Hand(format!("{what}: collision geometry must be a <box>, <cylinder>, <sphere> or <mesh>")))
}

/// `text` with a declaration added on its root element for every namespace prefix it uses
/// without declaring (vendor files carry `<drake:...>` and the like that way; XML refuses them).
fn declare_namespaces(text: &str) -> Result<Cow<'_, str>> {
    let mut t = Cow::Borrowed(text);
    for _ in 0..64 {
        let prefix = match roxmltree::Document::parse(&t) {
            Err(roxmltree::Error::UnknownNamespace(prefix, _)) => prefix,
            _ => return Ok(t),
        };
        let at = root_name_end(&t).ok_or_else(|| Error::Hand("URDF is not XML: no root element".into()))?;
        let mut s = t.into_owned();
        s.insert_str(at, &format!(" xmlns:{prefix}=\"urn:grasp6d:undeclared:{prefix}\""));
        t = Cow::Owned(s);
    }
    Ok(t)
}

/// The byte offset just after the root element's name in its start tag.
fn root_name_end(text: &str) -> Option<usize> {
    let mut i = 0;
    while let Some(k) = text[i..].find('<') {
        let at = i + k;
        let rest = &text[at..];
        let skip = if rest.starts_with("<?") {
            rest.find("?>").map(|e| e + 2)
        } else if rest.starts_with("<!--") {
            rest.find("-->").map(|e| e + 3)
        } else if rest.starts_with("<!") {
            rest.find('>').map(|e| e + 1)
        } else {
            let name = rest[1..].find(|c: char| c.is_whitespace() || c == '/' || c == '>')?;
            return Some(at + 1 + name);
        };
        i = at + skip?;
    }
    None
}

/// The names of link `root` and of every link below it (through `<joint>` parent-child pairs).
fn below<'a>(robot: roxmltree::Node<'a, 'a>, root: &str) -> Result<std::collections::HashSet<&'a str>> {
    let mut names: Option<&'a str> = None;
    for l in robot.children().filter(|c| is_tag(c, "link")) {
        if l.attribute("name") == Some(root) {
            names = l.attribute("name");
        }
    }
    let Some(root) = names else { return Err(Error::Hand(format!("no link named {root:?}"))) };
    let mut edges: Vec<(&str, &str)> = Vec::new();
    for j in robot.children().filter(|c| is_tag(c, "joint")) {
        if let (Some(p), Some(c)) =
            (child(j, "parent").and_then(|p| p.attribute("link")), child(j, "child").and_then(|c| c.attribute("link")))
        {
            edges.push((p, c));
        }
    }
    let mut keep = std::collections::HashSet::from([root]);
    let mut todo = vec![root];
    while let Some(l) = todo.pop() {
        for &(p, c) in &edges {
            if p == l && keep.insert(c) {
                todo.push(c);
            }
        }
    }
    Ok(keep)
}

/// An `<inertial>` as written: its mass, origin, principal moments (ixx, iyy, izz) and products
/// of inertia (ixy, ixz, iyz; 0 when left out).
struct Inertial {
    mass: f64,
    origin: Pose,
    diag: [f64; 3],
    products: [f64; 3],
}

fn inertial(l: roxmltree::Node, what: &str) -> Result<Inertial> {
    let mut out = Inertial { mass: 0.0, origin: Pose::IDENTITY, diag: [0.0; 3], products: [0.0; 3] };
    let Some(i) = child(l, "inertial") else { return Ok(out) };
    out.origin = origin_of(i, what)?;
    if let Some(m) = child(i, "mass") {
        out.mass = floats(attr(m, "value", what)?, 1, &format!("{what} mass"))?[0];
    }
    if let Some(n) = child(i, "inertia") {
        for (k, key) in ["ixx", "iyy", "izz"].iter().enumerate() {
            out.diag[k] = floats(attr(n, key, what)?, 1, &format!("{what} {key}"))?[0];
        }
        for (k, key) in ["ixy", "ixz", "iyz"].iter().enumerate() {
            out.products[k] = n.attribute(*key).map(|v| floats(v, 1, &format!("{what} {key}"))).transpose()?.map_or(0.0, |v| v[0]);
        }
    }
    Ok(out)
}

impl Inertial {
    /// The origin and principal moments: as written when there are no products of inertia,
    /// else those of the full tensor (its eigenvectors turn the origin).
    fn principal(&self) -> (Pose, [f64; 3]) {
        if self.products == [0.0; 3] {
            return (self.origin, self.diag);
        }
        let ([ixx, iyy, izz], [ixy, ixz, iyz]) = (self.diag, self.products);
        let t = rapier3d::glamx::DMat3::from_cols_array(&[ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz]);
        let (frame, diag) = Inertia { mass: self.mass, com: rapier3d::glamx::DVec3::ZERO, tensor: t }.principal();
        (self.origin * frame, diag)
    }
}

/// The mass properties of a uniform solid of `density` filling `shapes` (overlaps counted twice).
fn volume_inertia(shapes: &[UrdfBox], density: f64) -> Inertia {
    let mut sum = Inertia::ZERO;
    for b in shapes {
        let mp = match b.round {
            None => Cuboid::new(b.half_extents).mass_properties(density as f32),
            Some(Round::Cylinder { radius, half_length }) => Cylinder::new(half_length, radius).mass_properties(density as f32),
            Some(Round::Sphere { radius }) => Ball::new(radius).mass_properties(density as f32),
            Some(Round::Convex(p)) => p.poly.mass_properties(density as f32),
        };
        sum = sum.add(&Inertia::from_parry(&mp).transformed(&b.origin));
    }
    sum
}

impl Urdf {
    /// Parses URDF text whose collision geometry is boxes, cylinders and spheres (a `<mesh>`
    /// needs `parse_with`, which says where to find it).
    pub fn parse(text: &str) -> Result<Self> {
        Self::parse_with(text, &MeshOptions::default())
    }

    /// Parses URDF text, its meshes found and decomposed as `meshes` says. Fixed links below a
    /// moving joint are merged into their parent (`merge_fixed`), and a moving link with no mass
    /// gets that of its collision shapes at `DEFAULT_DENSITY`.
    pub fn parse_with(text: &str, meshes: &MeshOptions) -> Result<Self> {
        Self::parse_below(text, None, meshes)
    }

    /// `parse_with` of the links at and below `root` only (when given): a hand mounted on an arm
    /// in its vendor's file is the tree below its palm, the arm and its meshes left out.
    pub fn parse_below(text: &str, root: Option<&str>, meshes: &MeshOptions) -> Result<Self> {
        let text = declare_namespaces(text)?;
        let doc = roxmltree::Document::parse(&text).map_err(|e| Error::Hand(format!("URDF is not XML: {e}")))?;
        let robot = doc.root_element();
        if !robot.has_tag_name("robot") {
            return Err(Error::Hand("URDF root element must be <robot>".into()));
        }
        let keep = match root {
            Some(r) => Some(below(robot, r)?),
            None => None,
        };
        let kept = |name: &str| keep.as_ref().is_none_or(|k| k.contains(name));
        let (mut links, mut uses) = (Vec::new(), Vec::new());
        for l in robot.children().filter(|c| is_tag(c, "link")) {
            let name = attr(l, "name", "<link>")?.to_string();
            if !kept(&name) {
                continue;
            }
            let what = format!("link {name}");
            let i = inertial(l, &what)?;
            let mass = i.mass;
            let (inertial_origin, inertia_diag) = i.principal();
            if mass < 0.0 {
                return Err(Error::Hand(format!("{what}: negative mass {mass}")));
            }
            let mut boxes = Vec::new();
            for c in l.children().filter(|c| is_tag(c, "collision")) {
                let origin = origin_of(c, &what)?;
                let geom = child(c, "geometry").ok_or_else(|| Error::Hand(format!("{what}: collision without geometry")))?;
                boxes.extend(collision_shapes(geom, origin, &name, meshes, &mut uses)?);
            }
            links.push(UrdfLink { name, mass, inertial_origin, inertia_diag, boxes, mass_from_volume: false });
        }
        let mut joints = Vec::new();
        for j in robot.children().filter(|c| is_tag(c, "joint")) {
            let name = attr(j, "name", "<joint>")?.to_string();
            let what = format!("joint {name}");
            let kind = match attr(j, "type", &what)? {
                "fixed" => JointKind::Fixed,
                "revolute" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                other => return Err(Error::Hand(format!("{what}: unsupported joint type {other:?} (fixed, revolute or prismatic)"))),
            };
            let parent = attr(child(j, "parent").ok_or_else(|| Error::Hand(format!("{what}: no parent")))?, "link", &what)?.to_string();
            let childl = attr(child(j, "child").ok_or_else(|| Error::Hand(format!("{what}: no child")))?, "link", &what)?.to_string();
            if !(kept(&parent) && kept(&childl)) {
                continue;
            }
            let origin = origin_of(j, &what)?;
            let (mut axis, mut lower, mut upper, mut effort, mut mimic) = (Vector::X, 0.0, 0.0, 0.0, None);
            if kind.moves() {
                mimic = mimic_of(j, &what)?;
                let a = floats(child(j, "axis").and_then(|a| a.attribute("xyz")).unwrap_or("1 0 0"), 3, &format!("{what} axis"))?;
                axis = Vector::new(a[0] as f32, a[1] as f32, a[2] as f32);
                if axis.length() < 1e-6 {
                    return Err(Error::Hand(format!("{what}: zero axis")));
                }
                axis = axis.normalize();
                let lim = child(j, "limit").ok_or_else(|| Error::Hand(format!("{what}: a moving joint needs a <limit>")))?;
                lower = floats(attr(lim, "lower", &what)?, 1, &what)?[0];
                upper = floats(attr(lim, "upper", &what)?, 1, &what)?[0];
                effort = lim.attribute("effort").map(|e| floats(e, 1, &what)).transpose()?.map_or(0.0, |v| v[0]);
                if lower > upper {
                    return Err(Error::Hand(format!("{what}: lower limit {lower} above upper {upper}")));
                }
            }
            joints.push(UrdfJoint { name, kind, parent, child: childl, origin, axis, lower, upper, effort, mimic });
        }
        check_mimics(&joints, &|name| robot.children().any(|c| is_tag(&c, "joint") && c.attribute("name") == Some(name)))?;
        for j in &joints {
            for l in [&j.parent, &j.child] {
                if !links.iter().any(|k| &k.name == l) {
                    return Err(Error::Hand(format!("joint {} names unknown link {l:?}", j.name)));
                }
            }
        }
        let mut urdf = Urdf { name: robot.attribute("name").unwrap_or("").to_string(), links, joints, merged: vec![], meshes: uses };
        urdf.merge_fixed();
        urdf.default_masses();
        Ok(urdf)
    }

    /// The joint whose child each link is (None for a root), or None where a link has two.
    fn parent_joints(&self) -> Option<Vec<Option<usize>>> {
        let mut parent = vec![None; self.links.len()];
        for (ji, j) in self.joints.iter().enumerate() {
            let c = self.links.iter().position(|l| l.name == j.child)?;
            if parent[c].replace(ji).is_some() {
                return None;
            }
        }
        Some(parent)
    }

    /// Whether link `l` hangs below a moving joint (its own parent joint included).
    fn below_moving(&self, parent: &[Option<usize>], mut l: usize) -> bool {
        for _ in 0..=self.links.len() {
            let Some(ji) = parent[l] else { return false };
            let j = &self.joints[ji];
            if j.kind.moves() {
                return true;
            }
            let Some(p) = self.links.iter().position(|k| k.name == j.parent) else { return false };
            l = p;
        }
        false // a cycle: the hand's tree check reports it
    }

    /// Merges every link attached by a fixed joint below a moving joint (a fingertip, a pad, a
    /// frame) into its parent: its collision shapes at the fixed transform, its mass by the
    /// parallel-axis theorem, its child joints re-hung from the parent. Links fixed to the root
    /// stay (the simulation holds the palm and everything fixed to it as one body). A tree that
    /// is not one (two parents, a cycle) is left for the hand's checks to report.
    pub fn merge_fixed(&mut self) {
        loop {
            let Some(parent) = self.parent_joints() else { return };
            let found = self.joints.iter().position(|j| {
                j.kind == JointKind::Fixed
                    && self.links.iter().position(|l| l.name == j.parent).is_some_and(|p| self.below_moving(&parent, p))
            });
            let Some(ji) = found else { return };
            let j = self.joints.remove(ji);
            let (t, into) = (j.origin, j.parent.clone());
            let c = self.links.iter().position(|l| l.name == j.child).expect("checked names");
            let link = self.links.remove(c);
            let p = self.links.iter().position(|l| l.name == into).expect("checked names");
            let target = &mut self.links[p];
            if link.mass > 0.0 {
                let sum = target.inertia().add(&link.inertia().transformed(&t));
                target.set_inertia(&sum);
            }
            target.boxes.extend(link.boxes.iter().map(|b| UrdfBox { origin: t * b.origin, ..b.clone() }));
            for k in self.joints.iter_mut().filter(|k| k.parent == link.name) {
                k.parent = into.clone();
                k.origin = t * k.origin;
            }
            for m in self.merged.iter_mut().filter(|m| m.into == link.name) {
                m.into = into.clone();
                m.pose = t * m.pose;
            }
            self.merged.push(MergedLink { name: link.name, into, pose: t });
        }
    }

    /// Gives every massless link below a moving joint the mass of its collision shapes at
    /// `DEFAULT_DENSITY` (a link with no shapes stays massless: the hand's checks name it).
    fn default_masses(&mut self) {
        let Some(parent) = self.parent_joints() else { return };
        for l in 0..self.links.len() {
            let link = &self.links[l];
            if link.mass == 0.0 && !link.boxes.is_empty() && self.below_moving(&parent, l) {
                let i = volume_inertia(&link.boxes, DEFAULT_DENSITY);
                let link = &mut self.links[l];
                link.set_inertia(&i);
                link.mass_from_volume = true;
            }
        }
    }

    /// Index of the link called `name` (a merged link's name gives the link it was merged into).
    pub fn link_index(&self, name: &str) -> Result<usize> {
        Ok(self.resolve_link(name)?.0)
    }

    /// The link called `name` and that name's frame in it: the link itself at the identity, or,
    /// for a fixed link merged into another, that link and the merged frame in it.
    pub fn resolve_link(&self, name: &str) -> Result<(usize, Pose)> {
        if let Some(i) = self.links.iter().position(|l| l.name == name) {
            return Ok((i, Pose::IDENTITY));
        }
        if let Some(m) = self.merged.iter().find(|m| m.name == name) {
            if let Some(i) = self.links.iter().position(|l| l.name == m.into) {
                return Ok((i, m.pose));
            }
        }
        Err(Error::Hand(format!("no link named {name:?}")))
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joints.iter().position(|j| j.name == name).ok_or_else(|| Error::Hand(format!("no joint named {name:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_two_link_robot() {
        let u = Urdf::parse(
            r#"<robot name="r"><link name="a"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision></link>
               <link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
               <limit lower="-1" upper="1" effort="3"/></joint></robot>"#,
        )
        .unwrap();
        assert_eq!(u.links.len(), 2);
        assert_eq!(u.links[0].boxes[0].half_extents, Vector::new(0.05, 0.1, 0.15));
        assert_eq!(u.joints[0].axis, Vector::Z);
        assert_eq!(u.joints[0].effort, 3.0);
    }

    #[test]
    fn rejects_bad_descriptions() {
        assert!(Urdf::parse("<robot><link name='a'><collision><geometry><mesh filename='a.stl'/></geometry></collision></link></robot>")
            .is_err());
        assert!(
            Urdf::parse("<robot><link name='a'><collision><geometry><sphere radius='-1'/></geometry></collision></link></robot>").is_err()
        );
        assert!(Urdf::parse("<robot><joint name='j' type='fixed'><parent link='x'/><child link='y'/></joint></robot>").is_err());
        assert!(Urdf::parse("not xml").is_err());
    }

    #[test]
    fn a_mimic_is_kept_and_one_that_names_no_joint_or_loops_is_refused() {
        let robot = |m1: &str, m2: &str| {
            format!(
                r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
                <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1"/>{m1}</joint>
                <joint name="j2" type="prismatic"><parent link="a"/><child link="c"/><limit lower="0" upper="1"/>{m2}</joint>
                <joint name="f" type="fixed"><parent link="a"/><child link="d"/></joint></robot>"#
            )
        };
        let u = Urdf::parse(&robot("", r#"<mimic joint="j1"/>"#)).unwrap();
        assert_eq!(u.joints[0].mimic, None);
        assert_eq!(u.joints[1].mimic, Some(Mimic { joint: "j1".into(), multiplier: 1.0, offset: 0.0 }));
        let u = Urdf::parse(&robot("", r#"<mimic joint="j1" multiplier="-0.5" offset="0.25"/>"#)).unwrap();
        assert_eq!(u.joints[1].mimic, Some(Mimic { joint: "j1".into(), multiplier: -0.5, offset: 0.25 }));
        let cases = [
            (robot("", r#"<mimic joint="nope"/>"#), "joint j2: <mimic joint=\"nope\">: that joint is not in the URDF"),
            (robot("", r#"<mimic joint="f"/>"#), "<mimic> names joint f, which is fixed"),
            (robot("", r#"<mimic joint="j2"/>"#), "joint j2: its <mimic> chain loops (j2 -> j2)"),
            (robot(r#"<mimic joint="j2"/>"#, r#"<mimic joint="j1"/>"#), "joint j1: its <mimic> chain loops (j1 -> j2 -> j1)"),
            (robot("", r#"<mimic joint="j1" multiplier="x"/>"#), "joint j2 <mimic> multiplier: expected 1 finite numbers"),
            (robot("", r#"<mimic multiplier="2"/>"#), "<mimic> has no 'joint' attribute"),
        ];
        for (text, want) in cases {
            let e = Urdf::parse(&text).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        // a leader above the palm link is not part of the hand
        let cut = r#"<robot><link name="arm"/><link name="palm"/><link name="jaw"/>
            <joint name="wrist" type="revolute"><parent link="arm"/><child link="palm"/><limit lower="-1" upper="1"/></joint>
            <joint name="slide" type="prismatic"><parent link="palm"/><child link="jaw"/><limit lower="0" upper="1"/><mimic joint="wrist"/></joint></robot>"#;
        let e = Urdf::parse_below(cut, Some("palm"), &MeshOptions::default()).unwrap_err().to_string();
        assert!(e.contains("that joint is not below the palm link"), "{e}");
    }

    #[test]
    fn undeclared_namespaces_are_tolerated_and_their_elements_ignored() {
        let text = r#"<?xml version="1.0"?>
            <!-- a <comment> before the root -->
            <robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">
              <link name="a" drake:flag="1"><collision><geometry><box size="1 1 1"/></geometry>
                <drake:proximity_properties><drake:mu value="1"/></drake:proximity_properties></collision></link>
              <drake:link name="ghost"/>
              <drake:collision_filter_group name="g"><drake:member link="a"/></drake:collision_filter_group>
              <gz:joint name="j"/>
            </robot>"#;
        assert!(roxmltree::Document::parse(text).is_err(), "the test needs a file plain XML refuses");
        let u = Urdf::parse(text).unwrap();
        assert_eq!(u.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["a"]);
        assert!(u.joints.is_empty());
        assert_eq!(u.links[0].boxes.len(), 1);
        // declaring is all that is done: a malformed file is still refused
        assert!(Urdf::parse("<robot><drake:link></robot>").is_err());
    }

    /// A palm and one finger: a revolute proximal, a revolute distal, and the distal's fixed tip
    /// (with a box and a mass) and the tip's own fixed frame; `tip_on_distal` writes the same
    /// finger with the tip's box and mass on the distal itself.
    fn finger(tip_on_distal: bool) -> String {
        let tip = r#"<collision><origin xyz="0.25 0 0.5"/><geometry><box size="0.5 0.25 1"/></geometry></collision>"#;
        let distal = if tip_on_distal {
            format!(
                r#"<link name="distal"><inertial><origin xyz="0.25 0 0.25"/><mass value="3"/>
                <inertia ixx="3.375" iyy="2.625" izz="0.75" ixz="0.375"/></inertial>
                <collision><geometry><box size="0.25 0.25 0.5"/></geometry></collision>{tip}</link>"#
            )
        } else {
            r#"<link name="distal"><inertial><mass value="1"/><inertia ixx="0.25" iyy="0.25" izz="0.25"/></inertial>
                <collision><geometry><box size="0.25 0.25 0.5"/></geometry></collision></link>
                <link name="tip"><inertial><origin xyz="0 0 0.125"/><mass value="2"/><inertia ixx="0.5" iyy="0.5" izz="0.125"/></inertial>
                  <collision><origin xyz="0 0 0.25"/><geometry><box size="0.5 0.25 1"/></geometry></collision></link>
                <link name="tcp"/>
                <joint name="tip_joint" type="fixed"><parent link="distal"/><child link="tip"/><origin xyz="0.25 0 0.25"/></joint>
                <joint name="tcp_joint" type="fixed"><parent link="tip"/><child link="tcp"/><origin xyz="0 0 1"/></joint>"#
                .to_string()
        };
        format!(
            r#"<robot name="f"><link name="palm"/><link name="frame"/>
            <link name="proximal"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>
              <collision><geometry><box size="1 1 1"/></geometry></collision></link>{distal}
            <joint name="frame_joint" type="fixed"><parent link="palm"/><child link="frame"/><origin xyz="0 0 0.5"/></joint>
            <joint name="j1" type="revolute"><parent link="frame"/><child link="proximal"/><axis xyz="0 0 1"/><limit lower="0" upper="1"/></joint>
            <joint name="j2" type="revolute"><parent link="proximal"/><child link="distal"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
              <limit lower="0" upper="1"/></joint></robot>"#
        )
    }

    #[test]
    fn a_fixed_tip_is_merged_into_its_distal_with_its_boxes_and_mass() {
        let merged = Urdf::parse(&finger(false)).unwrap();
        let written = Urdf::parse(&finger(true)).unwrap();
        let names = |u: &Urdf| u.links.iter().map(|l| l.name.clone()).collect::<Vec<_>>();
        // the frame fixed to the palm stays (the palm holds it); the tip and its frame are gone
        assert_eq!(names(&merged), ["palm", "frame", "proximal", "distal"]);
        assert_eq!(names(&merged), names(&written));
        assert_eq!(merged.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["frame_joint", "j1", "j2"]);
        let (d, w) = (&merged.links[3], &written.links[3]);
        assert_eq!(d.boxes, w.boxes, "the tip's box on the distal, at the fixed transform");
        // mass and centre of mass conserved: 1 kg at the distal origin and 2 kg at (0.25, 0, 0.375)
        assert_eq!(d.mass, 3.0);
        let com = d.inertial_origin.translation;
        assert!((com - Vector::new(1.0 / 6.0, 0.0, 0.25)).length() < 1e-7, "{com:?}");
        // the tensor about the centre of mass (parallel-axis theorem), in the distal frame
        let (a, b) = (d.inertia(), {
            let (o, l) = (Pose::from_translation(Vector::new(0.25, 0.0, 0.375)), Pose::IDENTITY);
            let tip = Inertia::from_principal(2.0, &o, [0.5, 0.5, 0.125]);
            Inertia::from_principal(1.0, &l, [0.25; 3]).add(&tip)
        });
        assert!((a.tensor - b.tensor).to_cols_array().iter().all(|x| x.abs() < 1e-6), "{:?} vs {:?}", a.tensor, b.tensor);
        assert!(!d.mass_from_volume);
        // the merged names resolve to the distal, at their frames in it
        let (i, pose) = merged.resolve_link("tcp").unwrap();
        assert_eq!(i, 3);
        assert!((pose.translation - Vector::new(0.25, 0.0, 1.25)).length() < 1e-6);
        assert_eq!(merged.link_index("tip").unwrap(), 3);
        assert!(merged.link_index("nope").is_err());
    }

    #[test]
    fn full_inertia_tensors_are_diagonalised_and_diagonal_ones_kept_as_written() {
        let text = r#"<robot><link name="a"><inertial><origin xyz="0 0 1" rpy="0 0 0.5"/><mass value="2"/>
            <inertia ixx="2" iyy="2" izz="1" ixy="1" ixz="0" iyz="0"/></inertial></link>
            <link name="b"><inertial><origin rpy="0.1 0.2 0.3"/><mass value="1"/><inertia ixx="1" iyy="2" izz="3" ixy="0"/></inertial></link></robot>"#;
        let u = Urdf::parse(text).unwrap();
        let a = &u.links[0];
        let mut d = a.inertia_diag;
        d.sort_by(f64::total_cmp);
        assert!((d[0] - 1.0).abs() < 1e-12 && (d[1] - 1.0).abs() < 1e-12 && (d[2] - 3.0).abs() < 1e-12, "{d:?}");
        assert_eq!(a.inertial_origin.translation, Vector::new(0.0, 0.0, 1.0));
        let b = &u.links[1];
        assert_eq!(b.inertia_diag, [1.0, 2.0, 3.0]);
        assert_eq!(b.inertial_origin.rotation, rotation_from_rpy(0.1, 0.2, 0.3));
    }

    #[test]
    fn a_massless_moving_link_gets_the_mass_of_its_shapes() {
        let text = finger(false).replace(r#"<inertial><mass value="1"/><inertia ixx="0.25" iyy="0.25" izz="0.25"/></inertial>"#, "");
        let text = text
            .replace(r#"<inertial><origin xyz="0 0 0.125"/><mass value="2"/><inertia ixx="0.5" iyy="0.5" izz="0.125"/></inertial>"#, "");
        let u = Urdf::parse(&text).unwrap();
        let d = &u.links[3];
        assert!(d.mass_from_volume);
        // a 0.25 x 0.25 x 0.5 box and a 0.5 x 0.25 x 1 box at 1000 kg/m^3
        assert!((d.mass - (0.03125 + 0.125) * DEFAULT_DENSITY).abs() < 1e-3, "{}", d.mass);
        assert!(d.inertia_diag.iter().all(|&i| i > 0.0));
        // the palm and what is fixed to it are held, and need no mass
        assert_eq!(u.links[0].mass, 0.0);
        assert!(!u.links[0].mass_from_volume);
    }

    #[test]
    fn a_jaw_whose_pad_is_a_fixed_tip_simulates_as_the_jaw_itself() {
        use crate::hand::HandModel;
        use crate::sim::{simulate, DecompositionParams, SimParams};
        let jaw = include_str!("../../../tests/hands/my_jaw.urdf");
        let act = include_str!("../../../tests/hands/my_jaw.hand.json");
        let pad = r#"<collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.02 0.05"/></geometry></collision></link>
  <link name="right">"#;
        let tipped = jaw.replacen(
            pad,
            r#"</link><link name="left_tip"><collision><geometry><box size="0.01 0.02 0.05"/></geometry></collision></link>
  <joint name="left_tip_joint" type="fixed"><parent link="left"/><child link="left_tip"/><origin xyz="0 0 0.03"/></joint>
  <link name="right">"#,
            1,
        );
        assert_ne!(tipped, jaw);
        let (a, b) = (HandModel::from_text(jaw, act).unwrap(), HandModel::from_text(&tipped, act).unwrap());
        assert_eq!(a.open_boxes(), b.open_boxes());
        let cube = std::sync::Arc::new({
            let (v, f) = crate::object::ObjectShape::box_mesh([0.04, 0.04, 0.04]);
            crate::object::ObjectShape::new(&v, &f).unwrap()
        });
        // hand poses in the object frame: the cube centred between the pads, and off-centre
        let grasps = [Pose::from_translation(Vector::new(0.0, 0.0, -0.03)), Pose::from_translation(Vector::new(-0.01, 0.0, -0.04))];
        let run = |h: &HandModel| simulate(h, &cube, &grasps, 7, &SimParams::for_hand(h), &DecompositionParams::default()).unwrap();
        let (ra, rb) = (run(&a), run(&b));
        assert_eq!(ra[0].label, crate::sim::Label::Robust);
        for (x, y) in ra.iter().zip(rb.iter()) {
            assert_eq!(x.label, y.label);
            assert_eq!(x.finger_angles, y.finger_angles);
        }
    }

    #[test]
    fn a_jaw_whose_pads_are_meshes_loads_and_holds_the_cube() {
        use crate::hand::HandModel;
        use crate::sim::{simulate, DecompositionParams, Label, SimParams};
        let jaw = include_str!("../../../tests/hands/my_jaw.urdf");
        let act = include_str!("../../../tests/hands/my_jaw.hand.json");
        // the pads' 1 x 2 x 5 cm boxes as an OBJ (given as bytes), the right one through package://
        let h = [0.005, 0.01, 0.025];
        let mut obj = String::new();
        for i in 0..8 {
            let s = |k: usize| if i >> k & 1 == 1 { h[k] } else { -h[k] };
            obj.push_str(&format!("v {} {} {}\n", s(0), s(1), s(2)));
        }
        obj.push_str("f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n");
        let pad = r#"<geometry><box size="0.01 0.02 0.05"/></geometry>"#;
        assert_eq!(jaw.matches(pad).count(), 2);
        let meshed = jaw.replacen(pad, r#"<geometry><mesh filename="meshes/pad.obj"/></geometry>"#, 1).replacen(
            pad,
            r#"<geometry><mesh filename="package://jaw/meshes/pad.obj" scale="1 1 1"/></geometry>"#,
            1,
        );
        let bytes =
            [("meshes/pad.obj".to_string(), obj.clone().into_bytes()), ("package://jaw/meshes/pad.obj".to_string(), obj.into_bytes())];
        let o = MeshOptions { bytes: bytes.into(), ..MeshOptions::default() };
        let (a, b) = (HandModel::from_text(jaw, act).unwrap(), HandModel::from_text_with(&meshed, act, &o).unwrap());
        assert_eq!(b.urdf.meshes.len(), 2);
        assert!(b.urdf.meshes.iter().all(|m| m.pieces == 1), "a box is convex: one piece");
        // the same shapes (a piece's frame at its centre, the mesh's axes), as convex pieces
        for (x, y) in a.open_boxes().iter().zip(b.open_boxes()) {
            assert!((x.pose.translation - y.pose.translation).length() < 1e-7);
            assert!((x.cuboid.half_extents - y.cuboid.half_extents).length() < 1e-7);
        }
        assert!(b.open_boxes().iter().filter(|s| matches!(s.round, Some(Round::Convex(_)))).count() == 2);
        let cube = std::sync::Arc::new({
            let (v, f) = crate::object::ObjectShape::box_mesh([0.04, 0.04, 0.04]);
            crate::object::ObjectShape::new(&v, &f).unwrap()
        });
        let grasps = [Pose::from_translation(Vector::new(0.0, 0.0, -0.03))];
        let out = simulate(&b, &cube, &grasps, 7, &SimParams::for_hand(&b), &DecompositionParams::default()).unwrap();
        assert_eq!(out[0].label, Label::Robust, "{:?}", out[0].invalid_reason);
        for f in 0..2 {
            assert!((out[0].finger_angles[f][0] - 0.035).abs() < 0.0015, "jaw {f} at {:.1} mm", out[0].finger_angles[f][0] * 1e3);
        }
    }
}
