//! Where a URDF's meshes come from and what they become: `<mesh filename>` resolved (a path
//! relative to the URDF's folder, `file://`, or `package://` searched for), read (or taken from
//! given bytes), parsed, scaled, and reduced to convex pieces: one hull for a closed convex mesh,
//! else parry's VHACD decomposition (`sim::DecompositionParams`, the objects' too). The pieces
//! are cached by a key of the mesh bytes' SHA-256, the format, the scale and the decomposition
//! settings: in memory for the process (the pieces live as long as it does), and on disk in
//! `cache_dir` when one is given.

use super::convex::ConvexPiece;
use super::formats;
use crate::error::{Error, Result};
use crate::object::ObjectShape;
use crate::sim::{DecompositionParams, SimObject};
use rapier3d::math::Vector;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Where meshes are found and how they are decomposed.
#[derive(Clone, Debug, Default)]
pub struct MeshOptions {
    /// The URDF's folder: relative filenames start there, and `package://` searches it and its
    /// parents. None: only `bytes` and absolute paths are read.
    pub base_dir: Option<PathBuf>,
    /// More folders to find `package://NAME/...` in: each holds a folder NAME, or is one.
    pub package_dirs: Vec<PathBuf>,
    /// Mesh bytes by filename as the URDF writes it, used instead of reading (a record's copy).
    pub bytes: BTreeMap<String, Vec<u8>>,
    /// A folder for the decompositions (created if missing); None: memory only.
    pub cache_dir: Option<PathBuf>,
    pub decomposition: DecompositionParams,
}

/// One `<mesh>` of a URDF, as loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshUse {
    /// The link it belongs to (as the URDF names it, before fixed links are merged).
    pub link: String,
    /// Its filename as written.
    pub filename: String,
    /// The file it was read from (None when given as bytes).
    pub path: Option<PathBuf>,
    /// SHA-256 of its bytes (hex).
    pub sha256: String,
    pub scale: [f64; 3],
    /// The cache key of its pieces (hex).
    pub key: String,
    /// How many convex pieces it became.
    pub pieces: usize,
    /// The farthest the mesh's pieces were moved inward by simplifying their hulls (m; 0 when
    /// none had more than `convex::MAX_VERTICES` vertices).
    pub deviation: f32,
    /// Where the pieces came from: "computed", "memory" or "disk".
    pub source: &'static str,
    /// Seconds spent decomposing (0 unless computed).
    pub seconds: f64,
}

type Pieces = &'static [ConvexPiece];

static MEMORY: Mutex<Option<HashMap<String, Pieces>>> = Mutex::new(None);

fn remembered(key: &str) -> Option<Pieces> {
    MEMORY.lock().unwrap_or_else(|e| e.into_inner()).as_ref()?.get(key).copied()
}

/// Keeps `pieces` for the process under `key` (the first kept wins).
fn remember(key: &str, pieces: Vec<ConvexPiece>) -> Pieces {
    let mut m = MEMORY.lock().unwrap_or_else(|e| e.into_inner());
    let map = m.get_or_insert_with(HashMap::new);
    if let Some(p) = map.get(key) {
        return p;
    }
    let p: Pieces = Box::leak(pieces.into_boxed_slice());
    map.insert(key.to_string(), p);
    p
}

impl MeshOptions {
    /// Options for a URDF in `dir`.
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        MeshOptions { base_dir: Some(dir.into()), ..Self::default() }
    }

    /// The file a filename names.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf> {
        let here = |p: &Path| match (&self.base_dir, p.is_absolute()) {
            (Some(b), false) => Ok(b.join(p)),
            (_, true) => Ok(p.to_path_buf()),
            (None, false) => {
                Err(Error::Hand(format!("mesh {filename:?}: a relative path needs the URDF's folder (load the hand from its file)")))
            }
        };
        if let Some(rest) = filename.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').ok_or_else(|| Error::Hand(format!("mesh {filename:?}: package://NAME/PATH expected")))?;
            let mut tried = Vec::new();
            let mut dirs: Vec<PathBuf> = self.base_dir.iter().flat_map(|b| b.ancestors().map(Path::to_path_buf)).collect();
            dirs.extend(self.package_dirs.iter().cloned());
            for d in dirs {
                let mut candidates = vec![d.join(pkg).join(rel)];
                if d.file_name().is_some_and(|n| n == pkg) {
                    candidates.push(d.join(rel));
                }
                for c in candidates {
                    if c.is_file() {
                        return Ok(c);
                    }
                    tried.push(c);
                }
            }
            return Err(Error::Hand(format!(
                "mesh {filename:?}: package {pkg:?} not found in the URDF's folder, its parents or the package folders (give package_dirs: a folder holding {pkg}/); tried {}",
                tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            )));
        }
        if let Some(rest) = filename.strip_prefix("file://") {
            return here(Path::new(rest));
        }
        if let Some((scheme, _)) = filename.split_once("://") {
            return Err(Error::Hand(format!("mesh {filename:?}: {scheme}:// is not read (a path, file:// or package://)")));
        }
        here(Path::new(filename))
    }

    /// The bytes of a mesh, and the file they were read from.
    fn read(&self, filename: &str) -> Result<(Vec<u8>, Option<PathBuf>)> {
        if let Some(b) = self.bytes.get(filename) {
            return Ok((b.clone(), None));
        }
        let path = self.resolve(filename)?;
        let b = std::fs::read(&path).map_err(|e| Error::Hand(format!("mesh {filename:?}: cannot read {}: {e}", path.display())))?;
        Ok((b, Some(path)))
    }

    /// The convex pieces of mesh `filename` at `scale` (mesh frame, scaled), and what was done.
    pub fn pieces(&self, link: &str, filename: &str, scale: [f64; 3]) -> Result<(Pieces, MeshUse)> {
        let what = |e: Error| e.within(format_args!("link {link}: mesh {filename:?}"));
        let format = formats::format_of(filename)
            .ok_or_else(|| Error::Hand(format!("link {link}: mesh {filename:?}: unknown format (STL, OBJ, DAE, glTF or GLB)")))?;
        if scale.iter().any(|s| !s.is_finite() || *s == 0.0) {
            return Err(Error::Hand(format!("link {link}: mesh {filename:?}: scale {scale:?} must be finite and non-zero")));
        }
        let (bytes, path) = self.read(filename)?;
        let sha256 = sha256_hex(&bytes);
        let p = &self.decomposition;
        let key = sha256_hex(
            format!(
                "grasp6d hand mesh v2|{sha256}|{format}|{scale:?}|{} {} {} {}|{} {}",
                p.resolution,
                p.concavity,
                p.max_hulls,
                p.convex_tolerance,
                super::convex::MAX_VERTICES,
                super::convex::SIMPLIFY_TOLERANCE
            )
            .as_bytes(),
        );
        let mut used = MeshUse {
            link: link.to_string(),
            filename: filename.to_string(),
            path: path.clone(),
            sha256,
            scale,
            key: key.clone(),
            pieces: 0,
            deviation: 0.0,
            source: "memory",
            seconds: 0.0,
        };
        let pieces = if let Some(p) = remembered(&key) {
            p
        } else if let Some(p) = self.cache_dir.as_ref().and_then(|d| read_cache(&d.join(format!("{key}.json")))) {
            used.source = "disk";
            remember(&key, p)
        } else {
            let t0 = std::time::Instant::now();
            let dir = path.as_ref().and_then(|p| p.parent().map(Path::to_path_buf)).or(self.base_dir.clone());
            let sibling = |uri: &str| -> Result<Vec<u8>> {
                let rel = format!("{}{uri}", filename.rsplit_once('/').map_or(String::new(), |(d, _)| format!("{d}/")));
                if let Some(b) = self.bytes.get(&rel) {
                    return Ok(b.clone());
                }
                let d = dir.as_ref().ok_or_else(|| Error::Mesh(format!("the buffer {uri:?} needs the mesh's folder")))?;
                std::fs::read(d.join(uri)).map_err(|e| Error::Mesh(format!("cannot read its buffer {uri:?}: {e}")))
            };
            let raw = formats::parse(&bytes, format, &sibling).map_err(what)?;
            let parts = decompose(&raw, scale, p).map_err(what)?;
            used.seconds = t0.elapsed().as_secs_f64();
            used.source = "computed";
            if let Some(d) = &self.cache_dir {
                write_cache(d, &key, &parts);
            }
            remember(&key, parts)
        };
        used.pieces = pieces.len();
        used.deviation = pieces.iter().map(|p| p.deviation).fold(0.0, f32::max);
        Ok((pieces, used))
    }
}

/// The convex pieces of a mesh scaled by `scale`: the mesh checked and decomposed as an object
/// is (`SimObject::new`), the pieces back in the mesh frame.
pub fn decompose(raw: &formats::RawMesh, scale: [f64; 3], p: &DecompositionParams) -> Result<Vec<ConvexPiece>> {
    let v: Vec<[f64; 3]> = raw.vertices.iter().map(|q| [q[0] * scale[0], q[1] * scale[1], q[2] * scale[2]]).collect();
    let f: Vec<[i64; 3]> = raw.triangles.iter().map(|t| t.map(i64::from)).collect();
    let shape = ObjectShape::new(&v, &f)?;
    let c = shape.input_center;
    let shift = Vector::new(c[0] as f32, c[1] as f32, c[2] as f32);
    let obj = SimObject::new(Arc::new(shape), p)?;
    let pieces: Vec<ConvexPiece> =
        obj.parts.iter().filter_map(|part| ConvexPiece::from_points(&part.iter().map(|&q| q + shift).collect::<Vec<_>>())).collect();
    if pieces.is_empty() {
        return Err(Error::Mesh("no convex piece with a volume (a flat mesh?)".into()));
    }
    Ok(pieces)
}

#[derive(serde::Serialize, serde::Deserialize)]
struct CachedPiece {
    center: [f32; 3],
    deviation: f32,
    points: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct CacheFile {
    format: u32,
    pieces: Vec<CachedPiece>,
}

fn read_cache(path: &Path) -> Option<Vec<ConvexPiece>> {
    let f: CacheFile = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    if f.format != 2 {
        return None;
    }
    let pieces: Option<Vec<ConvexPiece>> = f
        .pieces
        .into_iter()
        .map(|p| {
            let d = p.deviation;
            ConvexPiece::from_parts(Vector::from_array(p.center), p.points.into_iter().map(Vector::from_array).collect(), p.triangles)
                .map(|q| ConvexPiece { deviation: d, ..q })
        })
        .collect();
    pieces.filter(|p| !p.is_empty())
}

/// Writes the pieces (best effort: a cache that cannot be written is only slower next time).
fn write_cache(dir: &Path, key: &str, pieces: &[ConvexPiece]) {
    let f = CacheFile {
        format: 2,
        pieces: pieces
            .iter()
            .map(|p| CachedPiece {
                center: p.center.to_array(),
                deviation: p.deviation,
                points: p.points.iter().map(|q| q.to_array()).collect(),
                triangles: p.triangles.clone(),
            })
            .collect(),
    };
    let Ok(text) = serde_json::to_vec(&f) else { return };
    let tmp = dir.join(format!("{key}.json.{}.tmp", std::process::id()));
    if std::fs::create_dir_all(dir).is_ok() && std::fs::write(&tmp, text).is_ok() {
        let _ = std::fs::rename(&tmp, dir.join(format!("{key}.json")));
    }
}

impl crate::hand::HandModel {
    /// A hand from its URDF file and actuation file, the URDF's meshes found from its folder
    /// (and `options.package_dirs`; `options.base_dir` is set to the URDF's folder).
    pub fn from_files(urdf: &Path, actuation: &Path, options: &MeshOptions) -> Result<Self> {
        let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| Error::Hand(format!("cannot read {}: {e}", p.display())));
        let (u, a) = (read(urdf)?, read(actuation)?);
        let mut o = options.clone();
        o.base_dir = Some(urdf.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf));
        Self::from_text_with(&u, &a, &o)
    }
}

/// The SHA-256 digest of `data` as lowercase hexadecimal (64 characters): the meshes' content
/// digests and the cache's keys.
pub fn sha256_hex(data: &[u8]) -> String {
    format!("{:x}", Sha256::digest(data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::{Round, Urdf};

    #[test]
    fn content_digests_are_sha256() {
        assert_eq!(sha256_hex(b""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    /// An OBJ of an L-shaped block (two bars at a right angle, 1 cm deep), in units of `unit` m.
    fn l_obj(unit: f64) -> String {
        let outline = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [2.0, 2.0], [2.0, 4.0], [0.0, 4.0]];
        let mut s = String::from("# an L\n");
        for z in [0.0, 1.0] {
            for p in outline {
                s.push_str(&format!("v {} {} {}\n", p[0] * 0.01 / unit, p[1] * 0.01 / unit, z * 0.01 / unit));
            }
        }
        s.push_str("f 1 6 5 4 3 2\nf 7 8 9 10 11 12\n");
        for i in 1..=6 {
            let j = i % 6 + 1;
            s.push_str(&format!("f {i} {j} {} {}\n", j + 6, i + 6));
        }
        s
    }

    fn forget(key: &str) {
        if let Some(m) = MEMORY.lock().unwrap().as_mut() {
            m.remove(key);
        }
    }

    fn urdf(filename: &str, scale: &str) -> String {
        format!(
            r#"<robot name="r"><link name="palm"><collision><geometry><mesh filename="{filename}"{scale}/></geometry></collision></link></robot>"#
        )
    }

    #[test]
    fn meshes_are_found_relative_by_file_and_by_package() {
        let root = std::env::temp_dir().join(format!("grasp6d-mesh-paths-{}", std::process::id()));
        let pkg = root.join("share").join("my_hand_description");
        std::fs::create_dir_all(pkg.join("meshes")).unwrap();
        std::fs::create_dir_all(pkg.join("urdf")).unwrap();
        std::fs::write(pkg.join("meshes/l.obj"), l_obj(1.0)).unwrap();
        let here = MeshOptions::in_dir(pkg.join("urdf"));
        let pieces = |text: &str, o: &MeshOptions| Urdf::parse_with(text, o).map(|u| u.links[0].boxes.clone());
        let want = pieces(&urdf("../meshes/l.obj", ""), &here).unwrap();
        assert!(want.len() >= 2 && want.iter().all(|b| matches!(b.round, Some(Round::Convex(_)))));
        let abs = pkg.join("meshes/l.obj");
        for f in [format!("file://{}", abs.display()), abs.display().to_string(), "package://my_hand_description/meshes/l.obj".into()] {
            assert_eq!(pieces(&urdf(&f, ""), &here).unwrap(), want, "{f}");
        }
        // a package found from a package folder, not from the URDF's folder
        let elsewhere = MeshOptions { package_dirs: vec![root.join("share")], ..MeshOptions::in_dir(&root) };
        assert_eq!(pieces(&urdf("package://my_hand_description/meshes/l.obj", ""), &elsewhere).unwrap(), want);
        let e = pieces(&urdf("package://nope/meshes/l.obj", ""), &here).unwrap_err().to_string();
        assert!(e.contains("package \"nope\" not found") && e.contains("package_dirs"), "{e}");
        // no folder: a relative path cannot be read; given bytes can
        let e = Urdf::parse(&urdf("../meshes/l.obj", "")).unwrap_err().to_string();
        assert!(e.contains("needs the URDF's folder"), "{e}");
        let bytes = MeshOptions { bytes: [("../meshes/l.obj".to_string(), l_obj(1.0).into_bytes())].into(), ..MeshOptions::default() };
        assert_eq!(pieces(&urdf("../meshes/l.obj", ""), &bytes).unwrap(), want);
        // the same L in millimetres, scaled, is the same L
        std::fs::write(pkg.join("meshes/l_mm.obj"), l_obj(0.001)).unwrap();
        let mm = pieces(&urdf("../meshes/l_mm.obj", r#" scale="0.001 0.001 0.001""#), &here).unwrap();
        assert_eq!(mm.len(), want.len());
        for (a, b) in mm.iter().zip(&want) {
            assert!((a.origin.translation - b.origin.translation).length() < 1e-6 && (a.half_extents - b.half_extents).length() < 1e-6);
        }
        // ... and unscaled, an absurd size, named
        let e = pieces(&urdf("../meshes/l_mm.obj", ""), &here).unwrap_err().to_string();
        assert!(e.contains("l_mm.obj") && e.contains("absurd size"), "{e}");
        for (f, want) in
            [("../meshes/l.ply", "unknown format"), ("http://x/l.obj", "http:// is not read"), ("../meshes/none.obj", "cannot read")]
        {
            let e = pieces(&urdf(f, ""), &here).unwrap_err().to_string();
            assert!(e.contains(want), "{f}: {e}");
        }
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn pieces_are_cached_by_content_in_memory_and_on_disk() {
        let dir = std::env::temp_dir().join(format!("grasp6d-mesh-cache-{}", std::process::id()));
        // a mesh no other test uses (its bytes are the key), once as bytes and once on disk
        let obj = format!("# cache test {}\n{}", std::process::id(), l_obj(1.0));
        let o = MeshOptions {
            bytes: [("l.obj".to_string(), obj.clone().into_bytes())].into(),
            cache_dir: Some(dir.clone()),
            ..MeshOptions::default()
        };
        let first = Urdf::parse_with(&urdf("l.obj", ""), &o).unwrap();
        let used = &first.meshes[0];
        assert_eq!((used.source, used.link.as_str(), used.filename.as_str()), ("computed", "palm", "l.obj"));
        assert_eq!(used.sha256, sha256_hex(obj.as_bytes()));
        assert!(dir.join(format!("{}.json", used.key)).is_file());
        let again = Urdf::parse_with(&urdf("l.obj", ""), &o).unwrap();
        assert_eq!(again.meshes[0].source, "memory");
        forget(&used.key);
        let from_disk = Urdf::parse_with(&urdf("l.obj", ""), &o).unwrap();
        assert_eq!(from_disk.meshes[0].source, "disk");
        assert_eq!(from_disk.links[0].boxes, first.links[0].boxes, "the disk's pieces are the computed ones, bit for bit");
        // other settings, another key: a hull within twice the L's volume counts as convex, one piece
        let coarse = MeshOptions { decomposition: DecompositionParams { convex_tolerance: 1.0, ..Default::default() }, ..o.clone() };
        let c = Urdf::parse_with(&urdf("l.obj", ""), &coarse).unwrap();
        assert_ne!(c.meshes[0].key, used.key);
        assert_eq!(c.links[0].boxes.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
