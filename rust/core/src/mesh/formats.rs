//! Triangle meshes from the files vendor URDFs point at: STL (binary and ASCII), Wavefront OBJ,
//! COLLADA (DAE) and glTF 2.0 (`.gltf` with its buffers, or `.glb`). Only the geometry is read
//! (positions and triangles; polygons are split into fans), in the file's own frame and units,
//! COLLADA's `<unit>` and the node transforms of COLLADA and glTF scenes applied. COLLADA's
//! `<up_axis>` is not: ROS reads a URDF's meshes in their own axes whatever it says (RViz, and
//! MoveIt's geometric_shapes, undo the turn their importer makes), and vendor files rely on it.

use crate::error::{Error, Result};

/// A triangle soup: vertices and triangles indexing them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// A 4x4 affine transform, row-major (the last row 0 0 0 1).
type Affine = [[f64; 4]; 3];

const IDENTITY: Affine = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];

fn apply(m: &Affine, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3])
}

fn compose(a: &Affine, b: &Affine) -> Affine {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let t = if j == 3 { a[i][3] } else { 0.0 };
            a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] + t
        })
    })
}

impl RawMesh {
    /// Appends `vertices` (transformed by `m`) and `faces` (polygons as index lists into them,
    /// split into fans; those of fewer than 3 corners are dropped).
    fn push(&mut self, m: &Affine, vertices: &[[f64; 3]], faces: impl IntoIterator<Item = Vec<usize>>) -> Result<()> {
        let base = self.vertices.len();
        self.vertices.extend(vertices.iter().map(|&p| apply(m, p)));
        let n = vertices.len();
        for f in faces {
            if let Some(&bad) = f.iter().find(|&&i| i >= n) {
                return Err(Error::Mesh(format!("a face indexes vertex {bad} of {n}")));
            }
            for k in 2..f.len() {
                self.triangles.push([f[0], f[k - 1], f[k]].map(|i| (base + i) as u32));
            }
        }
        Ok(())
    }
}

/// The mesh format of a file, by its extension (case-insensitive).
pub fn format_of(path: &str) -> Option<&'static str> {
    let ext = path.rsplit('.').next()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "stl" => "stl",
        "obj" => "obj",
        "dae" => "dae",
        "gltf" => "gltf",
        "glb" => "glb",
        _ => return None,
    })
}

/// Parses mesh `bytes` of `format` (`format_of`). `sibling` reads a file a glTF names beside it
/// (its buffers) by its relative URI.
pub fn parse(bytes: &[u8], format: &str, sibling: &dyn Fn(&str) -> Result<Vec<u8>>) -> Result<RawMesh> {
    let m = match format {
        "stl" => stl(bytes)?,
        "obj" => obj(&text(bytes)?)?,
        "dae" => dae(&text(bytes)?)?,
        "gltf" => gltf(&serde_json::from_slice(bytes).map_err(|e| Error::Mesh(format!("glTF is not JSON: {e}")))?, None, sibling)?,
        "glb" => glb(bytes, sibling)?,
        other => return Err(Error::Mesh(format!("unknown mesh format {other:?} (STL, OBJ, DAE, glTF or GLB)"))),
    };
    if m.triangles.is_empty() {
        return Err(Error::Mesh(format!("the {format} file holds no triangles")));
    }
    if m.vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::Mesh(format!("the {format} file has non-finite vertices")));
    }
    Ok(m)
}

fn text(bytes: &[u8]) -> Result<String> {
    Ok(String::from_utf8_lossy(bytes).into_owned())
}

fn num(s: &str, what: &str) -> Result<f64> {
    s.parse::<f64>().map_err(|_| Error::Mesh(format!("{what}: {s:?} is not a number")))
}

/// STL: binary (an 80-byte header, a triangle count, 50 bytes a triangle) or ASCII
/// (`facet ... vertex x y z ...`).
fn stl(b: &[u8]) -> Result<RawMesh> {
    let binary = b.len() >= 84 && {
        let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
        b.len() == 84 + 50 * n
    };
    let mut m = RawMesh::default();
    if binary {
        let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
        for t in 0..(b.len() - 84) / 50 {
            let base = m.vertices.len() as u32;
            let o = 84 + 50 * t;
            for k in 0..3 {
                let v = o + 12 + 12 * k;
                m.vertices.push([f(v), f(v + 4), f(v + 8)]);
            }
            m.triangles.push([base, base + 1, base + 2]);
        }
        return Ok(m);
    }
    let s = text(b)?;
    if !s.trim_start().starts_with("solid") {
        return Err(Error::Mesh("not an STL file (neither binary nor ASCII 'solid')".into()));
    }
    let mut corners = Vec::new();
    let mut words = s.split_whitespace();
    while let Some(w) = words.next() {
        if w == "vertex" {
            let mut p = [0.0; 3];
            for x in &mut p {
                *x = num(words.next().unwrap_or(""), "STL vertex")?;
            }
            corners.push(p);
        } else if w == "endfacet" {
            if corners.len() != 3 {
                return Err(Error::Mesh(format!("an STL facet has {} vertices", corners.len())));
            }
            let base = m.vertices.len() as u32;
            m.vertices.append(&mut corners);
            m.triangles.push([base, base + 1, base + 2]);
        }
    }
    Ok(m)
}

/// Wavefront OBJ: `v x y z` and `f a b c ..` (`a/t/n` corners, negative indices from the end);
/// every object and group.
fn obj(s: &str) -> Result<RawMesh> {
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    for (ln, line) in s.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let p: Vec<f64> = w.take(3).map(|x| num(x, &format!("OBJ line {}", ln + 1))).collect::<Result<_>>()?;
                if p.len() != 3 {
                    return Err(Error::Mesh(format!("OBJ line {}: a vertex needs 3 coordinates", ln + 1)));
                }
                vertices.push([p[0], p[1], p[2]]);
            }
            Some("f") => {
                let mut f = Vec::new();
                for c in w {
                    let i: i64 = c
                        .split('/')
                        .next()
                        .unwrap_or("")
                        .parse()
                        .map_err(|_| Error::Mesh(format!("OBJ line {}: bad face {c:?}", ln + 1)))?;
                    let k = if i < 0 { vertices.len() as i64 + i } else { i - 1 };
                    if k < 0 {
                        return Err(Error::Mesh(format!("OBJ line {}: face index {i} before the first vertex", ln + 1)));
                    }
                    f.push(k as usize);
                }
                faces.push(f);
            }
            _ => {}
        }
    }
    let mut m = RawMesh::default();
    m.push(&IDENTITY, &vertices, faces)?;
    Ok(m)
}

fn floats(s: &str, what: &str) -> Result<Vec<f64>> {
    s.split_whitespace().map(|x| num(x, what)).collect()
}

fn ints(s: &str, what: &str) -> Result<Vec<usize>> {
    s.split_whitespace().map(|x| x.parse::<usize>().map_err(|_| Error::Mesh(format!("{what}: {x:?} is not an index")))).collect()
}

/// A COLLADA transform element (`matrix`, `translate`, `rotate` in degrees, `scale`).
fn dae_transform(n: roxmltree::Node) -> Result<Option<Affine>> {
    let v = floats(n.text().unwrap_or(""), "COLLADA transform")?;
    let bad = || Error::Mesh(format!("COLLADA <{}> has {} numbers", n.tag_name().name(), v.len()));
    Ok(Some(match n.tag_name().name() {
        "matrix" => {
            if v.len() != 16 {
                return Err(bad());
            }
            std::array::from_fn(|i| std::array::from_fn(|j| v[4 * i + j]))
        }
        "translate" => {
            if v.len() != 3 {
                return Err(bad());
            }
            [[1.0, 0.0, 0.0, v[0]], [0.0, 1.0, 0.0, v[1]], [0.0, 0.0, 1.0, v[2]]]
        }
        "scale" => {
            if v.len() != 3 {
                return Err(bad());
            }
            [[v[0], 0.0, 0.0, 0.0], [0.0, v[1], 0.0, 0.0], [0.0, 0.0, v[2], 0.0]]
        }
        "rotate" => {
            if v.len() != 4 {
                return Err(bad());
            }
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n == 0.0 {
                return Ok(None);
            }
            let (x, y, z) = (v[0] / n, v[1] / n, v[2] / n);
            let (s, c) = v[3].to_radians().sin_cos();
            let t = 1.0 - c;
            [
                [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
                [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
                [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
            ]
        }
        _ => return Ok(None),
    }))
}

fn by_id<'a>(doc: &'a roxmltree::Document, url: &str) -> Option<roxmltree::Node<'a, 'a>> {
    let id = url.strip_prefix('#')?;
    doc.descendants().find(|n| n.attribute("id") == Some(id))
}

/// The triangles of one COLLADA `<geometry>`, in its own frame.
/// Vertices and polygons (index lists into them).
type Polygons = (Vec<[f64; 3]>, Vec<Vec<usize>>);

fn dae_geometry(doc: &roxmltree::Document, g: roxmltree::Node) -> Result<Polygons> {
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    let Some(mesh) = g.children().find(|c| c.has_tag_name("mesh")) else { return Ok((vertices, faces)) };
    for prim in mesh.children().filter(|c| c.is_element()) {
        let kind = prim.tag_name().name();
        if !matches!(kind, "triangles" | "polylist" | "polygons") {
            continue;
        }
        let inputs: Vec<roxmltree::Node> = prim.children().filter(|c| c.has_tag_name("input")).collect();
        let stride = inputs.iter().filter_map(|i| i.attribute("offset")?.parse::<usize>().ok()).max().unwrap_or(0) + 1;
        let Some(vin) = inputs.iter().find(|i| i.attribute("semantic") == Some("VERTEX")) else { continue };
        let offset: usize = vin.attribute("offset").and_then(|o| o.parse().ok()).unwrap_or(0);
        // VERTEX -> <vertices> -> its POSITION <source> -> <float_array>
        let verts = vin
            .attribute("source")
            .and_then(|u| by_id(doc, u))
            .ok_or_else(|| Error::Mesh("COLLADA: a VERTEX input names no <vertices>".into()))?;
        let pos = verts
            .children()
            .find(|c| c.has_tag_name("input") && c.attribute("semantic") == Some("POSITION"))
            .and_then(|i| by_id(doc, i.attribute("source")?))
            .ok_or_else(|| Error::Mesh("COLLADA: <vertices> has no POSITION source".into()))?;
        let arr = pos
            .descendants()
            .find(|c| c.has_tag_name("float_array"))
            .ok_or_else(|| Error::Mesh("COLLADA: a source has no <float_array>".into()))?;
        let data = floats(arr.text().unwrap_or(""), "COLLADA float_array")?;
        let acc_stride: usize =
            pos.descendants().find(|c| c.has_tag_name("accessor")).and_then(|a| a.attribute("stride")?.parse().ok()).unwrap_or(3);
        if acc_stride < 3 {
            return Err(Error::Mesh("COLLADA: positions with fewer than 3 coordinates".into()));
        }
        let base = vertices.len();
        vertices.extend(data.chunks_exact(acc_stride).map(|c| [c[0], c[1], c[2]]));
        let n = vertices.len() - base;
        let corners = |p: &[usize]| -> Result<Vec<usize>> {
            p.chunks_exact(stride)
                .map(|c| {
                    let i = c[offset];
                    if i >= n {
                        return Err(Error::Mesh(format!("COLLADA: a face indexes position {i} of {n}")));
                    }
                    Ok(base + i)
                })
                .collect()
        };
        let ps: Vec<Vec<usize>> =
            prim.children().filter(|c| c.has_tag_name("p")).map(|p| ints(p.text().unwrap_or(""), "COLLADA <p>")).collect::<Result<_>>()?;
        match kind {
            "triangles" => {
                for p in &ps {
                    faces.extend(corners(p)?.chunks_exact(3).map(|c| c.to_vec()));
                }
            }
            "polylist" => {
                let vcount = prim
                    .children()
                    .find(|c| c.has_tag_name("vcount"))
                    .map(|v| ints(v.text().unwrap_or(""), "COLLADA <vcount>"))
                    .transpose()?
                    .unwrap_or_default();
                let all = corners(ps.first().map_or(&[][..], |p| p))?;
                let mut at = 0;
                for k in vcount {
                    let f = all.get(at..at + k).ok_or_else(|| Error::Mesh("COLLADA: <vcount> runs past <p>".into()))?;
                    faces.push(f.to_vec());
                    at += k;
                }
            }
            _ => {
                for p in &ps {
                    faces.push(corners(p)?);
                }
            }
        }
    }
    Ok((vertices, faces))
}

/// Adds the geometry a COLLADA `<node>` and its children instantiate, under `parent`.
fn dae_node(doc: &roxmltree::Document, node: roxmltree::Node, parent: &Affine, out: &mut RawMesh, depth: usize) -> Result<()> {
    if depth > 64 {
        return Err(Error::Mesh("COLLADA: nodes nested too deep (a cycle?)".into()));
    }
    let mut m = *parent;
    for c in node.children().filter(|c| c.is_element()) {
        if let Some(t) = dae_transform(c)? {
            m = compose(&m, &t);
        }
    }
    for c in node.children().filter(|c| c.is_element()) {
        match c.tag_name().name() {
            "instance_geometry" => {
                if let Some(g) = c.attribute("url").and_then(|u| by_id(doc, u)) {
                    let (v, f) = dae_geometry(doc, g)?;
                    out.push(&m, &v, f)?;
                }
            }
            "instance_node" => {
                if let Some(n) = c.attribute("url").and_then(|u| by_id(doc, u)) {
                    dae_node(doc, n, &m, out, depth + 1)?;
                }
            }
            "node" => dae_node(doc, c, &m, out, depth + 1)?,
            _ => {}
        }
    }
    Ok(())
}

/// COLLADA: the geometry the visual scene instantiates (every geometry when there is no
/// scene), scaled by `<unit meter>`, in the file's axes (`<up_axis>` ignored, as ROS does).
fn dae(s: &str) -> Result<RawMesh> {
    let doc = roxmltree::Document::parse(s).map_err(|e| Error::Mesh(format!("COLLADA is not XML: {e}")))?;
    let asset = doc.root_element().children().find(|c| c.has_tag_name("asset"));
    let u = asset
        .and_then(|a| a.children().find(|c| c.has_tag_name("unit")))
        .and_then(|u| u.attribute("meter"))
        .map(|m| num(m, "COLLADA unit"))
        .transpose()?
        .unwrap_or(1.0);
    let root: Affine = [[u, 0.0, 0.0, 0.0], [0.0, u, 0.0, 0.0], [0.0, 0.0, u, 0.0]];
    let mut out = RawMesh::default();
    let scene = doc
        .descendants()
        .find(|n| n.has_tag_name("instance_visual_scene"))
        .and_then(|i| by_id(&doc, i.attribute("url")?))
        .or_else(|| doc.descendants().find(|n| n.has_tag_name("visual_scene")));
    match scene {
        Some(sc) => {
            for n in sc.children().filter(|c| c.has_tag_name("node")) {
                dae_node(&doc, n, &root, &mut out, 0)?;
            }
        }
        None => {
            for g in doc.descendants().filter(|n| n.has_tag_name("geometry")) {
                let (v, f) = dae_geometry(&doc, g)?;
                out.push(&root, &v, f)?;
            }
        }
    }
    Ok(out)
}

/// Decodes standard base64 (padding and whitespace allowed).
fn base64(s: &str) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' | b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return Err(Error::Mesh("glTF: bad base64 in a data URI".into())),
        } as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Ok(out)
}

/// A GLB container: its JSON chunk and binary chunk.
fn glb(b: &[u8], sibling: &dyn Fn(&str) -> Result<Vec<u8>>) -> Result<RawMesh> {
    let u32_at = |o: usize| b.get(o..o + 4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as usize);
    if b.get(0..4) != Some(b"glTF") || u32_at(4) != Some(2) {
        return Err(Error::Mesh("not a glTF 2.0 binary (GLB) file".into()));
    }
    let (mut json, mut bin) = (None, None);
    let mut at = 12;
    while let (Some(len), Some(kind)) = (u32_at(at), u32_at(at + 4)) {
        let chunk = b.get(at + 8..at + 8 + len).ok_or_else(|| Error::Mesh("GLB: a chunk runs past the file".into()))?;
        match kind {
            0x4E4F_534A => json = Some(chunk),
            0x004E_4942 => bin = Some(chunk.to_vec()),
            _ => {}
        }
        at += 8 + len;
    }
    let json = json.ok_or_else(|| Error::Mesh("GLB: no JSON chunk".into()))?;
    let doc: serde_json::Value = serde_json::from_slice(json).map_err(|e| Error::Mesh(format!("GLB: bad JSON: {e}")))?;
    gltf(&doc, bin, sibling)
}

/// glTF 2.0: the triangles of every mesh the default scene's nodes instantiate (every mesh when
/// there is no scene), node transforms applied.
fn gltf(doc: &serde_json::Value, glb_bin: Option<Vec<u8>>, sibling: &dyn Fn(&str) -> Result<Vec<u8>>) -> Result<RawMesh> {
    use serde_json::Value;
    let bad = |m: &str| Error::Mesh(format!("glTF: {m}"));
    let arr = |v: &Value, k: &str| v.get(k).and_then(Value::as_array).cloned().unwrap_or_default();
    let idx = |v: &Value, k: &str| v.get(k).and_then(Value::as_u64).map(|x| x as usize);
    if doc.get("extensionsRequired").and_then(Value::as_array).is_some_and(|a| !a.is_empty()) {
        return Err(bad(&format!("required extensions {} are not supported", doc["extensionsRequired"])));
    }
    let mut buffers = Vec::new();
    for (i, b) in arr(doc, "buffers").iter().enumerate() {
        let data = match b.get("uri").and_then(Value::as_str) {
            None if i == 0 => glb_bin.clone().ok_or_else(|| bad("buffer 0 has no uri and there is no GLB binary chunk"))?,
            None => return Err(bad(&format!("buffer {i} has no uri"))),
            Some(u) if u.starts_with("data:") => base64(u.split_once(',').map_or("", |x| x.1))?,
            Some(u) => sibling(u)?,
        };
        buffers.push(data);
    }
    let views = arr(doc, "bufferViews");
    let accessors = arr(doc, "accessors");
    // the values of accessor `a`: `n` components per element, as f64
    let read = |a: usize, n_expected: Option<usize>| -> Result<Vec<Vec<f64>>> {
        let acc = accessors.get(a).ok_or_else(|| bad(&format!("no accessor {a}")))?;
        let count = idx(acc, "count").ok_or_else(|| bad("an accessor has no count"))?;
        let n = match acc.get("type").and_then(Value::as_str) {
            Some("SCALAR") => 1,
            Some("VEC3") => 3,
            Some(t) => return Err(bad(&format!("accessor type {t} is not read"))),
            None => return Err(bad("an accessor has no type")),
        };
        if n_expected.is_some_and(|e| e != n) {
            return Err(bad("an accessor has the wrong type"));
        }
        let ct = idx(acc, "componentType").ok_or_else(|| bad("an accessor has no componentType"))?;
        let size = match ct {
            5121 => 1,
            5123 => 2,
            5125 | 5126 => 4,
            _ => return Err(bad(&format!("componentType {ct} is not read"))),
        };
        let view = views
            .get(idx(acc, "bufferView").ok_or_else(|| bad("sparse or empty accessors are not read"))?)
            .ok_or_else(|| bad("no such bufferView"))?;
        let buf = buffers.get(idx(view, "buffer").unwrap_or(0)).ok_or_else(|| bad("no such buffer"))?;
        let start = idx(view, "byteOffset").unwrap_or(0) + idx(acc, "byteOffset").unwrap_or(0);
        let stride = idx(view, "byteStride").unwrap_or(n * size);
        let mut out = Vec::with_capacity(count);
        for e in 0..count {
            let mut v = Vec::with_capacity(n);
            for k in 0..n {
                let o = start + e * stride + k * size;
                let c = buf.get(o..o + size).ok_or_else(|| bad("an accessor runs past its buffer"))?;
                v.push(match ct {
                    5121 => c[0] as f64,
                    5123 => u16::from_le_bytes([c[0], c[1]]) as f64,
                    5125 => u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
                    _ => f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
                });
            }
            out.push(v);
        }
        Ok(out)
    };
    let meshes = arr(doc, "meshes");
    let mut out = RawMesh::default();
    let add_mesh = |mi: usize, m: &Affine, out: &mut RawMesh| -> Result<()> {
        let mesh = meshes.get(mi).ok_or_else(|| bad(&format!("no mesh {mi}")))?;
        for p in arr(mesh, "primitives") {
            if idx(&p, "mode").unwrap_or(4) != 4 {
                continue; // points, lines, strips and fans: not read
            }
            let pos = p.get("attributes").and_then(|a| idx(a, "POSITION")).ok_or_else(|| bad("a primitive has no POSITION"))?;
            let v: Vec<[f64; 3]> = read(pos, Some(3))?.into_iter().map(|c| [c[0], c[1], c[2]]).collect();
            let corners: Vec<usize> = match idx(&p, "indices") {
                Some(i) => read(i, Some(1))?.into_iter().map(|c| c[0] as usize).collect(),
                None => (0..v.len()).collect(),
            };
            out.push(m, &v, corners.chunks_exact(3).map(|c| c.to_vec()))?;
        }
        Ok(())
    };
    let nodes = arr(doc, "nodes");
    let local = |n: &Value| -> Affine {
        if let Some(m) = n.get("matrix").and_then(Value::as_array) {
            let m: Vec<f64> = m.iter().filter_map(Value::as_f64).collect();
            if m.len() == 16 {
                // column-major
                return std::array::from_fn(|i| std::array::from_fn(|j| m[4 * j + i]));
            }
        }
        let get = |k: &str, d: &[f64]| -> Vec<f64> {
            n.get(k)
                .and_then(Value::as_array)
                .map(|a| a.iter().filter_map(Value::as_f64).collect())
                .filter(|v: &Vec<f64>| v.len() == d.len())
                .unwrap_or(d.to_vec())
        };
        let (t, r, s) = (get("translation", &[0.0; 3]), get("rotation", &[0.0, 0.0, 0.0, 1.0]), get("scale", &[1.0; 3]));
        let (x, y, z, w) = (r[0], r[1], r[2], r[3]);
        let rot = [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
        ];
        std::array::from_fn(|i| [rot[i][0] * s[0], rot[i][1] * s[1], rot[i][2] * s[2], t[i]])
    };
    let roots: Vec<usize> = match doc.get("scenes").and_then(Value::as_array).and_then(|s| s.get(idx(doc, "scene").unwrap_or(0))) {
        Some(scene) => arr(scene, "nodes").iter().filter_map(Value::as_u64).map(|x| x as usize).collect(),
        None => vec![],
    };
    if roots.is_empty() {
        for mi in 0..meshes.len() {
            add_mesh(mi, &IDENTITY, &mut out)?;
        }
        return Ok(out);
    }
    let mut stack: Vec<(usize, Affine, usize)> = roots.into_iter().map(|r| (r, IDENTITY, 0)).collect();
    while let Some((ni, parent, depth)) = stack.pop() {
        if depth > 64 {
            return Err(bad("nodes nested too deep (a cycle?)"));
        }
        let n = nodes.get(ni).ok_or_else(|| bad(&format!("no node {ni}")))?;
        let m = compose(&parent, &local(n));
        if let Some(mi) = idx(n, "mesh") {
            add_mesh(mi, &m, &mut out)?;
        }
        for c in arr(n, "children").iter().filter_map(Value::as_u64) {
            stack.push((c as usize, m, depth + 1));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn none(_: &str) -> Result<Vec<u8>> {
        Err(Error::Mesh("no siblings".into()))
    }

    /// A unit tetrahedron's 4 corners and 4 faces.
    const TET: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    const TET_FACES: [[u32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    /// The set of triangles as corner coordinates, whatever the vertex sharing.
    fn soup(m: &RawMesh) -> Vec<[[i64; 3]; 3]> {
        let q = |p: [f64; 3]| p.map(|x| (x * 1e6).round() as i64);
        let mut t: Vec<[[i64; 3]; 3]> = m.triangles.iter().map(|t| t.map(|i| q(m.vertices[i as usize]))).collect();
        t.sort();
        t
    }

    fn tet() -> RawMesh {
        RawMesh { vertices: TET.to_vec(), triangles: TET_FACES.to_vec() }
    }

    #[test]
    fn binary_and_ascii_stl() {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&4u32.to_le_bytes());
        let mut ascii = String::from("solid t\n");
        for f in TET_FACES {
            b.extend_from_slice(&[0u8; 12]);
            ascii.push_str("facet normal 0 0 0\nouter loop\n");
            for i in f {
                for x in TET[i as usize] {
                    b.extend_from_slice(&(x as f32).to_le_bytes());
                }
                let p = TET[i as usize];
                ascii.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
            }
            b.extend_from_slice(&[0u8; 2]);
            ascii.push_str("endloop\nendfacet\n");
        }
        ascii.push_str("endsolid t\n");
        assert_eq!(soup(&parse(&b, "stl", &none).unwrap()), soup(&tet()));
        assert_eq!(soup(&parse(ascii.as_bytes(), "stl", &none).unwrap()), soup(&tet()));
    }

    #[test]
    fn obj_with_polygons_corner_attributes_and_negative_indices() {
        let text = "# a tetrahedron\no t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nf 1//1 3//1 2//1\nf 1/1 2/1 4/1\ng x\nf -4 -1 -2\nf 2 3 4\n";
        assert_eq!(soup(&parse(text.as_bytes(), "obj", &none).unwrap()), soup(&tet()));
        // a quad is two triangles
        let quad = parse(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "obj", &none).unwrap();
        assert_eq!(quad.triangles, [[0, 1, 2], [0, 2, 3]]);
        assert!(parse(b"v 0 0 0\nf 1 2 3\n", "obj", &none).is_err());
    }

    #[test]
    fn collada_units_and_node_transforms() {
        let pos: Vec<String> = TET.iter().flatten().map(|x| x.to_string()).collect();
        let p: Vec<String> = TET_FACES.iter().flatten().flat_map(|i| [i.to_string(), "0".into()]).collect();
        let dae = format!(
            r##"<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
            <asset><unit meter="0.001"/><up_axis>Y_UP</up_axis></asset>
            <library_geometries><geometry id="g"><mesh>
              <source id="p"><float_array id="pa" count="12">{}</float_array><technique_common><accessor source="#pa" count="4" stride="3"/></technique_common></source>
              <source id="n"><float_array id="na" count="3">0 0 1</float_array></source>
              <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
              <triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/><input semantic="NORMAL" source="#n" offset="1"/><p>{}</p></triangles>
            </mesh></geometry></library_geometries>
            <library_visual_scenes><visual_scene id="s"><node><translate>0 0 1000</translate><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
            <scene><instance_visual_scene url="#s"/></scene></COLLADA>"##,
            pos.join(" "),
            p.join(" ")
        );
        let m = parse(dae.as_bytes(), "dae", &none).unwrap();
        // mm to m and the node 1 m along z; Y_UP ignored, as ROS does
        let want = RawMesh {
            vertices: TET.iter().map(|p| [p[0] * 1e-3, p[1] * 1e-3, p[2] * 1e-3 + 1.0]).collect(),
            triangles: TET_FACES.to_vec(),
        };
        assert_eq!(soup(&m), soup(&want));
    }

    #[test]
    fn gltf_with_an_embedded_buffer_and_glb() {
        let mut bin = Vec::new();
        for p in TET {
            for x in p {
                bin.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        for i in TET_FACES.iter().flatten() {
            bin.extend_from_slice(&(*i as u16).to_le_bytes());
        }
        let json = |uri: &str| {
            format!(
                r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
                "nodes": [{{"translation": [0, 0, 2], "children": [1]}}, {{"mesh": 0, "scale": [2, 2, 2]}}],
                "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
                "buffers": [{{"byteLength": {}{uri}}}],
                "bufferViews": [{{"buffer": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 24}}],
                "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}},
                              {{"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}}]}}"#,
                bin.len()
            )
        };
        let want =
            RawMesh { vertices: TET.iter().map(|p| [2.0 * p[0], 2.0 * p[1], 2.0 * p[2] + 2.0]).collect(), triangles: TET_FACES.to_vec() };
        const B64: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut enc = String::new();
        for c in bin.chunks(3) {
            let n = c.iter().enumerate().fold(0u32, |a, (k, &b)| a | (b as u32) << (16 - 8 * k));
            for k in 0..=c.len() {
                enc.push(B64[(n >> (18 - 6 * k) & 63) as usize] as char);
            }
        }
        let embedded = json(&format!(r#", "uri": "data:application/octet-stream;base64,{enc}""#));
        assert_eq!(soup(&parse(embedded.as_bytes(), "gltf", &none).unwrap()), soup(&want));
        // the same with the buffer in a file beside it
        let beside = json(r#", "uri": "t.bin""#);
        let sib = |u: &str| if u == "t.bin" { Ok(bin.clone()) } else { none(u) };
        assert_eq!(soup(&parse(beside.as_bytes(), "gltf", &sib).unwrap()), soup(&want));
        // GLB: the JSON chunk (padded with spaces) and the binary chunk
        let mut j = json("").into_bytes();
        while j.len() % 4 != 0 {
            j.push(b' ');
        }
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&((12 + 8 + j.len() + 8 + bin.len()) as u32).to_le_bytes());
        glb.extend_from_slice(&(j.len() as u32).to_le_bytes());
        glb.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        glb.extend_from_slice(&j);
        glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        glb.extend_from_slice(&0x004E_4942u32.to_le_bytes());
        glb.extend_from_slice(&bin);
        assert_eq!(soup(&parse(&glb, "glb", &none).unwrap()), soup(&want));
    }
}
