//! Top-down depth images (paper III.B): the object, rotated about its centre of mass, seen by a
//! fixed camera above it. Each pixel is a real ray cast against the object's parry `TriMesh`
//! (its BVH is reused, the mesh is never rebuilt or transformed: each ray is moved into the object
//! frame instead).
//!
//! # Conventions (the one place they are defined)
//!
//! * **World and object.** The object's centre of mass sits at the world origin. An image is taken
//!   with the object at a pose `T = [R t]` in the world (a rotation for the dataset, `t = 0`): an
//!   object-frame point `p` is at `R p + t` in the world.
//! * **Camera frame.** Origin at the camera centre, `(0, 0, distance)` in the world (straight above
//!   the centre of mass); `x` right in the image = world `+x`; `y` down the image = world `-y`;
//!   `z` along the view = world `-z`. Its pose in the world is [`Camera::pose`]:
//!   `[[1,0,0,0], [0,-1,0,0], [0,0,-1,distance], [0,0,0,1]]`.
//! * **Pixels.** Pixel `(u, v)` is column `u`, row `v` (the image array is indexed `[v, u]`, row 0
//!   at the top). Its centre is at the continuous image coordinates `(u, v)`: it covers
//!   `[u - 1/2, u + 1/2) x [v - 1/2, v + 1/2)`, so rounding a projected point gives its pixel (and
//!   matplotlib's `imshow` draws pixels at the same coordinates). The optical axis passes through
//!   `(cx, cy) = ((W - 1) / 2, (H - 1) / 2)`, the centre of the image. One ray per pixel, through
//!   its centre.
//! * **Perspective** (the default): square pixels, focal length `f = (W / 2) / tan(fov / 2)` pixels,
//!   so that the full image width spans the horizontal field of view `fov`. A camera-frame point
//!   `(x, y, z)` projects to `(cx + f x / z, cy + f y / z)`.
//! * **Orthographic**: the image width spans `window` metres, pixels are `s = window / W` metres
//!   square, and `(x, y, z)` projects to `(cx + x / s, cy + y / s)`.
//! * **Depth** is the camera-frame `z` of the first surface hit (z-depth, metres, f32), not the
//!   distance along the ray. Only surfaces with `near <= z <= far` are seen (a surface nearer than
//!   `near` is clipped away, and the ray sees what lies behind it).
//! * **Background**: a pixel whose ray hits nothing in `[near, far]` reads exactly `far`
//!   ([`Camera::background`]): a finite value (a CNN input must be), and the farthest depth a
//!   surface could have, so that "farther" keeps meaning "less object".
//!
//! The defaults ([`Camera::default`]) keep one metric scale for every object (the CNN must know
//! sizes; docs/architecture.md): the camera at 0.5 m with a 45 degree field of view sees a 0.414 m
//! wide window at the centre of mass (3.2 mm per pixel), and any object whose bounding sphere
//! (about its centre of mass) has a radius up to 0.175 m (0.35 m across) fits whole in every
//! orientation ([`Camera::fits`]).

use crate::error::{Error, Result};
use crate::math::ROTATION_TOLERANCE;
use crate::object::ObjectShape;
use rapier3d::glamx::{DMat3, DQuat, DVec3};
use rapier3d::math::Vector;
use rapier3d::parry::partitioning::{BvhNodeIndex, TraversalAction};
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::parry::shape::TriMesh;
use rayon::prelude::*;

/// How the camera maps the scene onto the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Pinhole camera; `fov` is the full horizontal field of view (radians, in (0, pi)).
    Perspective { fov: f64 },
    /// Parallel rays along the view axis; `window` is the width (m) the image spans.
    Orthographic { window: f64 },
}

/// Default image width and height (pixels), the paper's 128 x 128.
pub const DEFAULT_SIZE: usize = 128;
/// Default height of the camera centre above the object's centre of mass (m).
pub const DEFAULT_DISTANCE: f64 = 0.5;
/// Default horizontal field of view of the perspective camera (radians): 45 degrees.
pub const DEFAULT_FOV: f64 = std::f64::consts::FRAC_PI_4;
/// Default window width of the orthographic camera (m): about the perspective camera's window at
/// the centre of mass, so the two defaults have nearly the same scale there.
pub const DEFAULT_WINDOW: f64 = 0.4;
/// Default near clipping depth (m).
pub const DEFAULT_NEAR: f64 = 0.05;
/// Default far clipping depth (m), also the background value.
pub const DEFAULT_FAR: f64 = 1.0;
/// Largest accepted image side (pixels).
pub const MAX_SIZE: usize = 8192;

/// A top-down camera above the object's centre of mass; see the module documentation for the
/// frame, pixel and depth conventions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width W (pixels, columns).
    pub width: usize,
    /// Image height H (pixels, rows).
    pub height: usize,
    /// Height of the camera centre above the centre of mass (m).
    pub distance: f64,
    /// Perspective or orthographic, with its field of view or window.
    pub projection: Projection,
    /// Surfaces nearer than this depth (m) are not seen.
    pub near: f64,
    /// Surfaces farther than this depth (m) are not seen; also the background value.
    pub far: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            width: DEFAULT_SIZE,
            height: DEFAULT_SIZE,
            distance: DEFAULT_DISTANCE,
            projection: Projection::Perspective { fov: DEFAULT_FOV },
            near: DEFAULT_NEAR,
            far: DEFAULT_FAR,
        }
    }
}

impl Camera {
    /// The default orthographic camera (same size, distance and clipping as the default).
    pub fn orthographic() -> Self {
        Camera { projection: Projection::Orthographic { window: DEFAULT_WINDOW }, ..Camera::default() }
    }

    /// Checks every parameter, naming the first one that is out of its domain.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Invalid(format!("camera: {m}")));
        for (name, n) in [("width", self.width), ("height", self.height)] {
            if n == 0 || n > MAX_SIZE {
                return bad(format!("{name} must be in 1..={MAX_SIZE} pixels, got {n}"));
            }
        }
        if !(self.distance.is_finite() && self.distance > 0.0) {
            return bad(format!("distance must be finite and > 0 m, got {}", self.distance));
        }
        match self.projection {
            Projection::Perspective { fov } => {
                if !(fov.is_finite() && fov > 0.0 && fov < std::f64::consts::PI) {
                    return bad(format!("fov must be in (0, pi) radians, got {fov}"));
                }
            }
            Projection::Orthographic { window } => {
                if !(window.is_finite() && window > 0.0) {
                    return bad(format!("window must be finite and > 0 m, got {window}"));
                }
            }
        }
        if !(self.near.is_finite() && self.far.is_finite() && self.near >= 0.0 && self.near < self.far) {
            return bad(format!("need 0 <= near < far (finite, m), got near = {}, far = {}", self.near, self.far));
        }
        if self.far > f32::MAX as f64 {
            return bad(format!("far is the background of float32 images: at most {:e} m, got {}", f32::MAX, self.far));
        }
        if let Projection::Perspective { .. } = self.projection {
            if self.near <= 0.0 {
                return bad(format!("a perspective camera needs near > 0, got {}", self.near));
            }
        }
        Ok(())
    }

    /// The value of pixels whose ray hits nothing: `far`.
    pub fn background(&self) -> f32 {
        self.far as f32
    }

    /// The principal point (cx, cy): the image centre, in pixel coordinates.
    pub fn principal_point(&self) -> (f64, f64) {
        ((self.width as f64 - 1.0) * 0.5, (self.height as f64 - 1.0) * 0.5)
    }

    /// Perspective: focal length (pixels). Orthographic: pixels per metre.
    pub fn scale(&self) -> f64 {
        match self.projection {
            Projection::Perspective { fov } => self.width as f64 * 0.5 / (fov * 0.5).tan(),
            Projection::Orthographic { window } => self.width as f64 / window,
        }
    }

    /// The camera frame's pose in the world, row-major 4x4 (see the module documentation).
    pub fn pose(&self) -> [f64; 16] {
        [1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, self.distance, 0.0, 0.0, 0.0, 1.0]
    }

    /// Projects a world point: its pixel coordinates (u, v) and its depth z (camera frame).
    /// A perspective point at or behind the camera plane (z <= 0) gets non-finite (u, v).
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let (x, y, z) = (p[0], -p[1], self.distance - p[2]);
        let (cx, cy) = self.principal_point();
        let s = self.scale();
        match self.projection {
            Projection::Perspective { .. } => {
                if z > 0.0 {
                    [cx + s * x / z, cy + s * y / z, z]
                } else {
                    [f64::NAN, f64::NAN, z]
                }
            }
            Projection::Orthographic { .. } => [cx + s * x, cy + s * y, z],
        }
    }

    /// Whether a ball of `radius` (m) about the centre of mass lies wholly inside the view: within
    /// [near, far] and, seen from the camera, inside the image. An object whose bounding-sphere
    /// radius passes is seen whole in every orientation.
    pub fn fits(&self, radius: f64) -> bool {
        if radius.is_nan() || radius < 0.0 || self.distance - radius < self.near || self.distance + radius > self.far {
            return false;
        }
        let (w, h) = (self.width as f64, self.height as f64);
        let s = self.scale();
        // Half-extents of the image, measured from the optical axis (pixel edges, not centres).
        let half = 0.5 * w.min(h);
        match self.projection {
            // The ball's silhouette is a cone of half-angle asin(r / d) about the axis.
            Projection::Perspective { .. } => radius < self.distance && (radius / self.distance).asin() <= (half / s).atan(),
            Projection::Orthographic { .. } => radius <= half / s,
        }
    }
}

/// Reads a rigid transform given as row-major 3x3 (`n = 3`, a rotation) or 4x4 (`n = 4`, a pose)
/// in float64, checking it is finite and rigid, and re-orthonormalising its rotation in f64.
pub fn rigid_from_rows(m: &[f64], n: usize) -> Result<(DMat3, DVec3)> {
    if !(n == 3 || n == 4) || m.len() != n * n {
        return Err(Error::Invalid(format!("a rotation is 3x3 or a pose 4x4, got {} values for n = {n}", m.len())));
    }
    if let Some(i) = m.iter().position(|x| !x.is_finite()) {
        return Err(Error::Invalid(format!("entry ({}, {}) is not finite: {}", i / n, i % n, m[i])));
    }
    let r = |i: usize, j: usize| m[n * i + j];
    let t = if n == 4 {
        let bottom = [r(3, 0), r(3, 1), r(3, 2), r(3, 3)];
        if bottom[0].abs() + bottom[1].abs() + bottom[2].abs() + (bottom[3] - 1.0).abs() > 1e-9 {
            return Err(Error::Invalid(format!("pose bottom row must be [0, 0, 0, 1], got {bottom:?}")));
        }
        DVec3::new(r(0, 3), r(1, 3), r(2, 3))
    } else {
        DVec3::ZERO
    };
    let rot = DMat3::from_cols_array(&[r(0, 0), r(1, 0), r(2, 0), r(0, 1), r(1, 1), r(2, 1), r(0, 2), r(1, 2), r(2, 2)]);
    let rtr = rot.transpose() * rot;
    let err = (rtr - DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let det = rot.determinant();
    if err > ROTATION_TOLERANCE || det < 0.0 {
        return Err(Error::Invalid(format!("not a rotation (|R^T R - I| = {err:.2e}, det = {det:.4})")));
    }
    Ok((DMat3::from_quat(DQuat::from_mat3(&rot).normalize()), t))
}

/// One image's rays, set up in the object frame: the camera-to-object transform and the
/// object's bounding sphere, with everything per pixel derived from them.
struct ImageRays {
    /// Camera axes in the object frame (columns: camera x, y, z).
    axes: DMat3,
    /// Camera centre in the object frame.
    centre: DVec3,
}

impl ImageRays {
    fn new(cam: &Camera, rot: DMat3, t: DVec3) -> Self {
        // Camera frame -> world: x -> x, y -> -y, z -> -z, origin (0, 0, distance).
        let flip = DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
        let rt = rot.transpose();
        ImageRays { axes: rt * flip, centre: rt * (DVec3::new(0.0, 0.0, cam.distance) - t) }
    }
}

/// How rays find the mesh. Both are raycasts of the same parry BVH and triangles and give the same
/// depths (up to f32 rounding); they differ in speed only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Traversal {
    /// Coherent tiles (the default). Once per call, the BVH is cut at the highest nodes whose
    /// boxes are about a tile across; per image, each cut node's box is projected and listed under
    /// the tiles of pixels it covers, nearest first. Each tile of `TILE_W x TILE_H` neighbouring
    /// rays then descends only those subtrees (`Bvh::traverse_indexed`), together: a node is
    /// loaded once per tile and its box tested against all the tile's rays at once (vectorised),
    /// and a ray tests only the triangles whose leaf box it enters before its nearest hit so far.
    /// Subtrees that start beyond every ray's nearest hit are skipped, and so are tiles no box
    /// covers (background by construction).
    #[default]
    Tiles,
    /// One `TriMesh::cast_local_ray` per pixel (parry's own single-ray query), for comparison.
    Rays,
}

/// Tile of rays that traverse the BVH together.
const TILE_W: usize = 2;
const TILE_H: usize = 2;
const LANES: usize = TILE_W * TILE_H;
/// Cut nodes are at most this many tiles across (at the centre of mass's depth).
const CUT_TILES: f64 = 2.0;

/// Working values of one render, shared by all rows.
struct Setup<'a> {
    cam: Camera,
    obj: &'a ObjectShape,
    /// Bounding-sphere radius, slightly inflated so that rounding never culls a real hit.
    radius: f64,
    cx: f64,
    cy: f64,
    scale: f64,
    perspective: bool,
    /// Where tile traversal starts: the BVH cut's nodes, with the centre and half-extents of
    /// each node's box and the radius of the ball around it (object frame, slightly inflated).
    cut: Vec<(BvhNodeIndex, DVec3, DVec3, f64)>,
}

/// The ray of one pixel in the object frame, clipped to the bounding sphere and [near, far]:
/// points `o + t d` with `t0 <= t <= t1`, `t` the camera-frame depth. None: it cannot hit.
struct PixelRay {
    o: DVec3,
    d: DVec3,
    t0: f64,
    t1: f64,
}

/// Per image: the cut nodes listed under each tile they may cover, nearest first
/// (`items[start[t]..start[t + 1]]` for tile t, as (nearest depth of the box, cut index)).
struct Bins {
    tiles_x: usize,
    start: Vec<u32>,
    items: Vec<(f32, u32)>,
}

impl Setup<'_> {
    fn pixel_ray(&self, img: &ImageRays, u: usize, v: usize) -> Option<PixelRay> {
        let (xc, yc) = ((u as f64 - self.cx) / self.scale, (v as f64 - self.cy) / self.scale);
        let (ax, ay, az) = (img.axes.x_axis, img.axes.y_axis, img.axes.z_axis);
        // d has camera-frame z = 1, so the ray parameter is the z-depth.
        let (o, d) = if self.perspective { (img.centre, ax * xc + ay * yc + az) } else { (img.centre + ax * xc + ay * yc, az) };
        // Only the part of the ray inside the bounding sphere (and [near, far]) can hit.
        let (a, b, c) = (d.length_squared(), o.dot(d), o.length_squared() - self.radius * self.radius);
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let (t0, t1) = (((-b - sq) / a).max(self.cam.near), ((-b + sq) / a).min(self.cam.far));
        (t0 <= t1).then_some(PixelRay { o, d, t0, t1 })
    }

    /// Renders row `v` of an image into `out` (W values), one parry query per pixel.
    fn row_rays(&self, img: &ImageRays, v: usize, out: &mut [f32]) {
        let bg = self.cam.background();
        for (u, px) in out.iter_mut().enumerate() {
            *px = bg;
            let Some(r) = self.pixel_ray(img, u, v) else { continue };
            // Start at the sphere entry: closer origins keep f32 rounding small.
            let start = r.o + r.d * r.t0;
            let ray = Ray::new(start.as_vec3(), r.d.as_vec3());
            if let Some(toi) = self.obj.mesh.cast_local_ray(&ray, (r.t1 - r.t0) as f32, false) {
                let z = r.t0 + toi as f64;
                if z <= self.cam.far {
                    *px = z as f32;
                }
            }
        }
    }

    /// Lists each cut node under the tiles whose pixel centres its projected box may cover.
    fn bin(&self, img: &ImageRays) -> Bins {
        let (w, h) = (self.cam.width, self.cam.height);
        let (tiles_x, tiles_y) = (w.div_ceil(TILE_W), h.div_ceil(TILE_H));
        // Tile rectangle [tx0, tx1] x [ty0, ty1] and nearest depth of every cut node in view.
        let mut spans: Vec<(usize, usize, usize, usize, f32, u32)> = Vec::with_capacity(self.cut.len());
        let rt = img.axes.transpose();
        let (wmax, hmax) = ((w - 1) as f64, (h - 1) as f64);
        let zaxis = img.axes.z_axis.abs();
        for (k, &(_, c, half, rho)) in self.cut.iter().enumerate() {
            // The node's box lies in its bounding ball and in the box's exact depth range; the
            // ball's extent in x and y and that depth range bound its projection.
            let q = rt * (c - img.centre);
            let dz = zaxis.dot(half).min(rho);
            let (zlo, zhi) = (q.z - dz, q.z + dz);
            if zhi < self.cam.near || zlo > self.cam.far {
                continue;
            }
            let (u0, u1, v0, v1) = if !self.perspective {
                let r = rho * self.scale;
                (
                    self.cx + self.scale * q.x - r,
                    self.cx + self.scale * q.x + r,
                    self.cy + self.scale * q.y - r,
                    self.cy + self.scale * q.y + r,
                )
            } else if zlo <= 1e-9 {
                // Reaches the camera plane: its projection is unbounded, take the whole image.
                (0.0, wmax, 0.0, hmax)
            } else {
                // max of x / z over the ball is at most (x + rho) / (z -+ rho), min likewise.
                let hi = |a: f64| a / if a >= 0.0 { zlo } else { zhi };
                let lo = |a: f64| a / if a <= 0.0 { zlo } else { zhi };
                (
                    self.cx + self.scale * lo(q.x - rho),
                    self.cx + self.scale * hi(q.x + rho),
                    self.cy + self.scale * lo(q.y - rho),
                    self.cy + self.scale * hi(q.y + rho),
                )
            };
            let (u0, u1, v0, v1) = (u0.ceil().max(0.0), u1.floor().min(wmax), v0.ceil().max(0.0), v1.floor().min(hmax));
            if u0 > u1 || v0 > v1 {
                continue;
            }
            let (u0, u1, v0, v1) = (u0 as usize, u1 as usize, v0 as usize, v1 as usize);
            spans.push((u0 / TILE_W, u1 / TILE_W, v0 / TILE_H, v1 / TILE_H, zlo as f32, k as u32));
        }
        // Filled in this order, every tile's list comes out nearest first.
        spans.sort_unstable_by(|a, b| a.4.total_cmp(&b.4));
        let mut start = vec![0u32; tiles_x * tiles_y + 1];
        for s in &spans {
            for ty in s.2..=s.3 {
                for tx in s.0..=s.1 {
                    start[ty * tiles_x + tx + 1] += 1;
                }
            }
        }
        for t in 0..tiles_x * tiles_y {
            start[t + 1] += start[t];
        }
        let mut fill = start.clone();
        let mut items = vec![(0.0f32, 0u32); start[tiles_x * tiles_y] as usize];
        for s in &spans {
            for ty in s.2..=s.3 {
                for tx in s.0..=s.1 {
                    let f = &mut fill[ty * tiles_x + tx];
                    items[*f as usize] = (s.4, s.5);
                    *f += 1;
                }
            }
        }
        Bins { tiles_x, start, items }
    }

    /// Renders rows `v0..v0 + out.len() / W` of an image (at most TILE_H rows) tile by tile.
    fn rows_tiles(&self, img: &ImageRays, bins: &Bins, v0: usize, out: &mut [f32]) {
        let w = self.cam.width;
        let rows = out.len() / w;
        out.fill(self.cam.background());
        let ty = v0 / TILE_H;
        for tx in 0..bins.tiles_x {
            let t = ty * bins.tiles_x + tx;
            let items = &bins.items[bins.start[t] as usize..bins.start[t + 1] as usize];
            if items.is_empty() {
                continue;
            }
            let u0 = tx * TILE_W;
            let cols = TILE_W.min(w - u0);
            let mut p = Packet::empty();
            let mut any = false;
            for dv in 0..rows {
                for du in 0..cols {
                    if let Some(r) = self.pixel_ray(img, u0 + du, v0 + dv) {
                        p.set_lane(dv * TILE_W + du, &r);
                        any = true;
                    }
                }
            }
            if !any {
                continue;
            }
            let near = self.cam.near as f32;
            for &(zmin, k) in items {
                // Items are nearest first: once one starts beyond every ray's best, all do.
                if zmin > p.bound() {
                    break;
                }
                p.traverse(&self.obj.mesh, self.cut[k as usize].0, near);
            }
            for dv in 0..rows {
                for du in 0..cols {
                    let i = dv * TILE_W + du;
                    if p.hit & (1 << i) != 0 {
                        out[dv * w + u0 + du] = p.best[i];
                    }
                }
            }
        }
    }
}

/// A tile of rays in structure-of-arrays form, so the node test vectorises over its lanes.
/// Lane i is the ray `o + t d`, searched over `lo[i] <= t <= best[i]`; an unused lane has
/// `lo = +inf`, `best = -inf` and never enters a node.
struct Packet {
    o: [[f32; LANES]; 3],
    d: [[f32; LANES]; 3],
    inv: [[f32; LANES]; 3],
    lo: [f32; LANES],
    best: [f32; LANES],
    hit: u32,
}

impl Packet {
    fn empty() -> Self {
        Packet {
            o: [[0.0; LANES]; 3],
            d: [[0.0; LANES]; 3],
            inv: [[0.0; LANES]; 3],
            lo: [f32::INFINITY; LANES],
            best: [f32::NEG_INFINITY; LANES],
            hit: 0,
        }
    }

    fn set_lane(&mut self, i: usize, r: &PixelRay) {
        for k in 0..3 {
            let dk = r.d[k] as f32;
            self.o[k][i] = r.o[k] as f32;
            self.d[k][i] = dk;
            // As parry's own ray-box test: a vanishing component gets a huge finite inverse.
            self.inv[k][i] = if dk.abs() < f32::EPSILON { dk.signum() / f32::EPSILON } else { 1.0 / dk };
        }
        self.lo[i] = r.t0 as f32;
        // Inflated by a few ulps so rounding of the depth range never loses a surface at t1.
        self.best[i] = (r.t1 as f32) * (1.0 + 4.0 * f32::EPSILON);
    }

    /// The farthest depth any lane still searches to.
    fn bound(&self) -> f32 {
        self.best.iter().fold(f32::NEG_INFINITY, |a, &x| if x > a { x } else { a })
    }

    /// Bit i set where lane i enters the box before its best hit so far.
    #[inline(always)]
    fn enters(&self, mins: Vector, maxs: Vector) -> u32 {
        let (mn, mx) = (mins.to_array(), maxs.to_array());
        let mut tmin = self.lo;
        let mut tmax = self.best;
        for k in 0..3 {
            let (o, inv) = (&self.o[k], &self.inv[k]);
            for i in 0..LANES {
                let a = (mn[k] - o[i]) * inv[i];
                let b = (mx[k] - o[i]) * inv[i];
                // Written as selects so they compile to plain SIMD min/max (no NaN can arise:
                // the inverse directions are finite).
                let near = if a < b { a } else { b };
                let far = if a > b { a } else { b };
                tmin[i] = if near > tmin[i] { near } else { tmin[i] };
                tmax[i] = if far < tmax[i] { far } else { tmax[i] };
            }
        }
        let mut mask = 0u32;
        for i in 0..LANES {
            mask |= ((tmin[i] <= tmax[i]) as u32) << i;
        }
        mask
    }

    /// Casts the lanes through the subtree of `root`, keeping each lane's nearest hit.
    fn traverse(&mut self, mesh: &TriMesh, root: BvhNodeIndex, near: f32) {
        mesh.bvh().traverse_indexed(Some(root), |node, _| {
            let mut mask = self.enters(node.mins(), node.maxs());
            if mask == 0 {
                return TraversalAction::Prune;
            }
            if let Some(id) = node.leaf_data() {
                let tri = mesh.triangle(id);
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let ray = Ray::new(
                        Vector::new(self.o[0][i], self.o[1][i], self.o[2][i]),
                        Vector::new(self.d[0][i], self.d[1][i], self.d[2][i]),
                    );
                    if let Some(t) = tri.cast_local_ray(&ray, self.best[i], false) {
                        if t >= near && (t < self.best[i] || self.hit & (1 << i) == 0) {
                            self.best[i] = t;
                            self.hit |= 1 << i;
                        }
                    }
                }
            }
            TraversalAction::Continue
        });
    }
}

/// The highest BVH nodes whose boxes are at most `size` across (or leaves), with the centre and
/// half-extents of each box and the radius of the ball around it: every triangle lies under
/// exactly one of them.
fn bvh_cut(mesh: &TriMesh, size: f32) -> Vec<(BvhNodeIndex, DVec3, DVec3, f64)> {
    let mut cut = Vec::new();
    mesh.bvh().traverse_indexed(None, |node, idx| {
        if node.is_leaf() || (node.maxs() - node.mins()).max_element() <= size {
            let (mn, mx) = (node.mins().as_dvec3(), node.maxs().as_dvec3());
            // Slightly inflated, so that rounding never leaves part of the f32 box outside.
            let half = (mx - mn) * 0.5 * (1.0 + 1e-6) + DVec3::splat(1e-7);
            cut.push((idx, (mn + mx) * 0.5, half, half.length()));
            TraversalAction::Prune
        } else {
            TraversalAction::Continue
        }
    });
    cut
}

/// Renders one depth image per transform: `transforms` holds k row-major 3x3 rotations (`n = 3`)
/// or 4x4 object poses in the world (`n = 4`). Returns k*H*W depths, image-major then row-major
/// (`[image][v][u]`), in metres. Runs on the current rayon pool (see [`crate::parallel`]),
/// parallel over images and rows; the result does not depend on the thread count.
pub fn render_depth(obj: &ObjectShape, transforms: &[f64], n: usize, cam: &Camera) -> Result<Vec<f32>> {
    render_depth_with(obj, transforms, n, cam, Traversal::default())
}

/// [`render_depth`] with a chosen [`Traversal`] (for benchmarks and cross-checks).
pub fn render_depth_with(obj: &ObjectShape, transforms: &[f64], n: usize, cam: &Camera, traversal: Traversal) -> Result<Vec<f32>> {
    cam.validate()?;
    if !(n == 3 || n == 4) || !transforms.len().is_multiple_of(n * n) {
        return Err(Error::Invalid(format!("transforms must be (k, 3, 3) or (k, 4, 4), got {} values for n = {n}", transforms.len())));
    }
    let images: Vec<ImageRays> = transforms
        .chunks_exact(n * n)
        .enumerate()
        .map(|(i, m)| {
            let (rot, t) = rigid_from_rows(m, n).map_err(|e| match e {
                Error::Invalid(msg) => Error::Invalid(format!("transform {i}: {msg}")),
                other => other,
            })?;
            Ok(ImageRays::new(cam, rot, t))
        })
        .collect::<Result<_>>()?;
    let (cx, cy) = cam.principal_point();
    let mut setup = Setup {
        cam: *cam,
        obj,
        radius: obj.radius as f64 * (1.0 + 1e-5) + 1e-6,
        cx,
        cy,
        scale: cam.scale(),
        perspective: matches!(cam.projection, Projection::Perspective { .. }),
        cut: Vec::new(),
    };
    let (w, h) = (cam.width, cam.height);
    let mut out = vec![0.0f32; images.len() * h * w];
    if out.is_empty() {
        return Ok(out);
    }
    match traversal {
        Traversal::Rays => out.par_chunks_mut(w).with_min_len(4).enumerate().for_each(|(row, px)| {
            setup.row_rays(&images[row / h], row % h, px);
        }),
        Traversal::Tiles => {
            // Cut nodes about CUT_TILES tiles across where the centre of mass is seen.
            let tile_m = TILE_W.max(TILE_H) as f64 / cam.scale() * if setup.perspective { cam.distance } else { 1.0 };
            setup.cut = bvh_cut(&obj.mesh, (CUT_TILES * tile_m) as f32);
            let setup = &setup;
            out.par_chunks_mut(h * w).zip(images.par_iter()).for_each(|(img_out, img)| {
                let bins = setup.bin(img);
                img_out.par_chunks_mut(TILE_H * w).enumerate().for_each(|(band, px)| setup.rows_tiles(img, &bins, band * TILE_H, px));
            })
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot_rows(axis: [f64; 3], angle: f64) -> [f64; 9] {
        let m = DMat3::from_axis_angle(DVec3::from(axis).normalize(), angle);
        let c = m.to_cols_array();
        [c[0], c[3], c[6], c[1], c[4], c[7], c[2], c[5], c[8]]
    }

    /// The world-frame ray of pixel (u, v): origin and direction with camera-frame z = 1.
    fn pixel_ray(cam: &Camera, u: usize, v: usize) -> (DVec3, DVec3) {
        let (cx, cy) = cam.principal_point();
        let s = cam.scale();
        let (xc, yc) = ((u as f64 - cx) / s, (v as f64 - cy) / s);
        match cam.projection {
            Projection::Perspective { .. } => (DVec3::new(0.0, 0.0, cam.distance), DVec3::new(xc, -yc, -1.0)),
            Projection::Orthographic { .. } => (DVec3::new(xc, -yc, cam.distance), DVec3::new(0.0, 0.0, -1.0)),
        }
    }

    /// Slab test of a world ray against a box of half-sizes h rotated by `rot` about the origin:
    /// the entry parameter and the smallest margin by which the ray clears a slab boundary.
    fn box_entry(rot: DMat3, h: [f64; 3], o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let (o, d) = (rot.transpose() * o, rot.transpose() * d);
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            let (a, b) = ((-h[k] - o[k]) / d[k], (h[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t0 <= t1).then_some((t0, t1 - t0))
    }

    #[test]
    fn box_depth_is_analytic() {
        let (v, f) = ObjectShape::box_mesh([0.11, 0.07, 0.05]);
        let obj = ObjectShape::new(&v, &f).unwrap();
        let rots = [rot_rows([0.0, 0.0, 1.0], 0.0), rot_rows([1.0, 2.0, 0.5], 0.7), rot_rows([-0.3, 0.4, 1.0], 2.1)];
        for cam in [Camera::default(), Camera::orthographic()] {
            let flat: Vec<f64> = rots.iter().flatten().copied().collect();
            let img = render_depth(&obj, &flat, 3, &cam).unwrap();
            let (mut hits, mut worst) = (0, 0.0f64);
            for (i, r) in rots.iter().enumerate() {
                let (rot, _) = rigid_from_rows(r, 3).unwrap();
                for vv in 0..cam.height {
                    for uu in 0..cam.width {
                        let (o, d) = pixel_ray(&cam, uu, vv);
                        let got = img[(i * cam.height + vv) * cam.width + uu] as f64;
                        let want = match box_entry(rot, [0.055, 0.035, 0.025], o, d) {
                            // Grazing rays (within 1e-6 of an edge) may round either way.
                            Some((_, margin)) if margin < 1e-6 => continue,
                            Some((t, _)) => {
                                hits += 1;
                                t
                            }
                            None => cam.far,
                        };
                        worst = worst.max((got - want).abs());
                    }
                }
            }
            assert!(hits > 500, "{hits} hits");
            assert!(worst < 1e-5, "{cam:?}: worst depth error {worst}");
        }
    }

    /// A latitude-longitude sphere of radius r (closed, outward).
    fn uv_sphere(r: f64, n_lat: usize, n_lon: usize) -> (Vec<[f64; 3]>, Vec<[i64; 3]>) {
        let mut v = vec![[0.0, 0.0, r]];
        for i in 1..n_lat {
            let th = std::f64::consts::PI * i as f64 / n_lat as f64;
            for j in 0..n_lon {
                let ph = std::f64::consts::TAU * j as f64 / n_lon as f64;
                v.push([r * th.sin() * ph.cos(), r * th.sin() * ph.sin(), r * th.cos()]);
            }
        }
        v.push([0.0, 0.0, -r]);
        let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + j % n_lon) as i64;
        let south = (v.len() - 1) as i64;
        let mut f = Vec::new();
        for j in 0..n_lon {
            f.push([0, ring(1, j), ring(1, j + 1)]);
            f.push([south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
        }
        for i in 1..n_lat - 1 {
            for j in 0..n_lon {
                f.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
                f.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
            }
        }
        (v, f)
    }

    #[test]
    fn sphere_depth_lies_between_the_inner_and_outer_spheres() {
        let r = 0.08;
        let (v, f) = uv_sphere(r, 96, 192);
        let obj = ObjectShape::new(&v, &f).unwrap();
        assert!(obj.watertight);
        // Every face plane is at least r_in from the centre: the mesh lies between the spheres.
        let r_in = obj
            .indices
            .iter()
            .map(|t| {
                let p = t.map(|k| obj.vertices[k as usize].as_dvec3());
                (p[1] - p[0]).cross(p[2] - p[0]).normalize().dot(p[0]).abs()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(r - r_in < 1e-4);
        let entry = |o: DVec3, d: DVec3, rr: f64| {
            let (a, b, c) = (d.length_squared(), o.dot(d), o.length_squared() - rr * rr);
            let disc = b * b - a * c;
            (disc >= 0.0).then(|| (-b - disc.sqrt()) / a)
        };
        for cam in [Camera::default(), Camera::orthographic()] {
            let img = render_depth(&obj, &rot_rows([0.2, 1.0, 0.3], 0.9), 3, &cam).unwrap();
            let mut hits = 0;
            for vv in 0..cam.height {
                for uu in 0..cam.width {
                    let (o, d) = pixel_ray(&cam, uu, vv);
                    let got = img[vv * cam.width + uu] as f64;
                    match (entry(o, d, r), entry(o, d, r_in)) {
                        (None, _) => assert_eq!(got, cam.far),
                        (Some(outer), Some(inner)) => {
                            hits += 1;
                            assert!(got >= outer - 1e-6 && got <= inner + 1e-6, "({uu}, {vv}): {got} not in [{outer}, {inner}]");
                        }
                        (Some(outer), None) => assert!(got == cam.far || got >= outer - 1e-6),
                    }
                }
            }
            assert!(hits > 1000);
        }
    }

    #[test]
    fn translation_and_thread_count_do_not_change_the_image() {
        let (v, f) = ObjectShape::box_mesh([0.1, 0.06, 0.04]);
        let obj = ObjectShape::new(&v, &f).unwrap();
        let r = rot_rows([1.0, 1.0, 0.0], 0.4);
        let one = crate::parallel::with_threads(Some(1), || render_depth(&obj, &r, 3, &Camera::default())).unwrap().unwrap();
        let two = crate::parallel::with_threads(Some(2), || render_depth(&obj, &r, 3, &Camera::default())).unwrap().unwrap();
        assert_eq!(one, two);
        // An orthographic image of an object moved by whole pixels is the same image, shifted.
        let cam = Camera::orthographic();
        let px = 1.0 / cam.scale();
        let pose = |dx: f64, dy: f64| [r[0], r[1], r[2], dx, r[3], r[4], r[5], dy, r[6], r[7], r[8], 0.0, 0.0, 0.0, 0.0, 1.0];
        let a = render_depth(&obj, &pose(0.0, 0.0), 4, &cam).unwrap();
        let b = render_depth(&obj, &pose(7.0 * px, -5.0 * px), 4, &cam).unwrap();
        let w = cam.width;
        let mut worst = 0.0f32;
        for vv in 0..cam.height - 5 {
            for uu in 0..w - 7 {
                worst = worst.max((a[vv * w + uu] - b[(vv + 5) * w + uu + 7]).abs());
            }
        }
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn projection_matches_rays_and_pose() {
        for cam in [Camera::default(), Camera { width: 64, height: 48, ..Camera::orthographic() }] {
            let (o, d) = pixel_ray(&cam, 10, 30);
            let p = o + d * 0.37;
            let q = cam.project(p.to_array());
            assert!((q[0] - 10.0).abs() < 1e-9 && (q[1] - 30.0).abs() < 1e-9 && (q[2] - 0.37).abs() < 1e-12, "{q:?}");
            let c = cam.pose();
            assert_eq!([c[3], c[7], c[11]], [0.0, 0.0, cam.distance]);
        }
        let cam = Camera::default();
        let (cx, cy) = cam.principal_point();
        assert_eq!(cam.project([0.0, 0.0, 0.0]), [cx, cy, cam.distance]);
        // World +x is image right, world +y is image up.
        let q = cam.project([0.01, 0.02, 0.0]);
        assert!(q[0] > cx && q[1] < cy);
    }

    #[test]
    fn defaults_fit_a_ball_of_0_35_m_and_refuse_bad_cameras() {
        assert!(Camera::default().fits(0.175));
        assert!(Camera::orthographic().fits(0.175));
        assert!(!Camera::default().fits(0.25));
        let bad = [
            Camera { width: 0, ..Camera::default() },
            Camera { distance: f64::NAN, ..Camera::default() },
            Camera { projection: Projection::Perspective { fov: 4.0 }, ..Camera::default() },
            Camera { projection: Projection::Orthographic { window: -1.0 }, ..Camera::default() },
            Camera { near: 1.0, far: 0.5, ..Camera::default() },
            Camera { near: 0.0, ..Camera::default() },
            Camera { far: 1e40, ..Camera::default() },
        ];
        for c in bad {
            assert!(c.validate().unwrap_err().to_string().contains("camera"), "{c:?}");
        }
        let (v, f) = ObjectShape::box_mesh([0.1, 0.1, 0.1]);
        let obj = ObjectShape::new(&v, &f).unwrap();
        let mut r = rot_rows([0.0, 0.0, 1.0], 0.0);
        r[4] = f64::NAN;
        assert!(render_depth(&obj, &r, 3, &Camera::default()).unwrap_err().to_string().contains("transform 0"));
        r[4] = 2.0;
        assert!(render_depth(&obj, &r, 3, &Camera::default()).unwrap_err().to_string().contains("not a rotation"));
        assert!(render_depth(&obj, &r[..8], 3, &Camera::default()).is_err());
    }
}
