//! Mesh IO: Wavefront OBJ, OFF, STL (ASCII and binary) and VTK PolyData (`.vtp`, ASCII XML).
//!
//! Readers return the raw mesh; call [`Mesh::validate`] (or build a `Membrane`) to check it.
//! Writers print every coordinate with Rust's shortest round-trip formatting, so a mesh
//! written and read back as OBJ, OFF, ASCII STL or VTP is bit-identical. Binary STL stores
//! `f32` and is therefore lossy.

use crate::mesh::Mesh;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    Off,
    /// ASCII STL on write; ASCII or binary detected on read.
    Stl,
    StlBinary,
    Vtp,
}

impl Format {
    /// Format from a file extension (`obj`, `off`, `stl`, `vtp`; case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format, IoError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("off") => Ok(Format::Off),
            Some("stl") => Ok(Format::Stl),
            Some("vtp") => Ok(Format::Vtp),
            _ => Err(IoError::UnknownFormat {
                path: path.display().to_string(),
            }),
        }
    }
}

/// Errors from reading or writing meshes.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error("{path}: unknown mesh format; allowed extensions: .obj, .off, .stl, .vtp")]
    UnknownFormat { path: String },
    #[error("{path}: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("{format} line {line}: {message}")]
    Parse {
        format: &'static str,
        line: usize,
        message: String,
    },
    #[error("{format}: {message}")]
    Invalid {
        format: &'static str,
        message: String,
    },
}

fn parse_err(format: &'static str, line: usize, message: impl Into<String>) -> IoError {
    IoError::Parse {
        format,
        line,
        message: message.into(),
    }
}

/// Reads a mesh, choosing the format from the extension.
pub fn read_mesh(path: impl AsRef<Path>) -> Result<Mesh, IoError> {
    let path = path.as_ref();
    let fmt = Format::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|error| IoError::Io {
        path: path.display().to_string(),
        error,
    })?;
    let text = || {
        String::from_utf8(bytes.clone()).map_err(|_| IoError::Invalid {
            format: "text",
            message: format!("{} is not UTF-8 text", path.display()),
        })
    };
    match fmt {
        Format::Obj => read_obj(&text()?),
        Format::Off => read_off(&text()?),
        Format::Stl | Format::StlBinary => read_stl(&bytes),
        Format::Vtp => read_vtp(&text()?),
    }
}

/// Writes a mesh in the given format.
pub fn write_mesh_as(path: impl AsRef<Path>, mesh: &Mesh, format: Format) -> Result<(), IoError> {
    let path = path.as_ref();
    let bytes = match format {
        Format::Obj => write_obj(mesh).into_bytes(),
        Format::Off => write_off(mesh).into_bytes(),
        Format::Stl => write_stl_ascii(mesh).into_bytes(),
        Format::StlBinary => write_stl_binary(mesh),
        Format::Vtp => write_vtp(mesh, &[], &[]).into_bytes(),
    };
    squeeze_limits::fsx::write_atomic(path, &bytes).map_err(|error| IoError::Io {
        path: path.display().to_string(),
        error,
    })
}

/// Writes a mesh, choosing the format from the extension (`.stl` is written as ASCII).
pub fn write_mesh(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), IoError> {
    let fmt = Format::from_path(path.as_ref())?;
    write_mesh_as(path, mesh, fmt)
}

fn parse_f64(
    format: &'static str,
    line: usize,
    tok: Option<&str>,
    what: &str,
) -> Result<f64, IoError> {
    let tok = tok.ok_or_else(|| parse_err(format, line, format!("missing {what}")))?;
    tok.parse::<f64>()
        .map_err(|_| parse_err(format, line, format!("{what} '{tok}' is not a number")))
}

// ---------------------------------------------------------------- OBJ

/// Parses a Wavefront OBJ (only `v` and triangular `f` records are used; `f a/b/c` and negative
/// indices are accepted).
pub fn read_obj(text: &str) -> Result<Mesh, IoError> {
    const F: &str = "OBJ";
    let mut mesh = Mesh::default();
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let line = line.split('#').next().unwrap_or("");
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for (d, name) in ["x", "y", "z"].iter().enumerate() {
                    p[d] = parse_f64(F, ln, tok.next(), name)?;
                }
                mesh.vertices.push(p);
            }
            Some("f") => {
                let idx: Vec<&str> = tok.collect();
                if idx.len() != 3 {
                    return Err(parse_err(
                        F,
                        ln,
                        format!(
                            "face has {} vertices; only triangles are supported",
                            idx.len()
                        ),
                    ));
                }
                let mut f = [0u32; 3];
                for (k, t) in idx.iter().enumerate() {
                    let first = t.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        parse_err(F, ln, format!("face index '{t}' is not an integer"))
                    })?;
                    let nv = mesh.vertices.len() as i64;
                    let z = if i > 0 { i - 1 } else { nv + i };
                    if i == 0 || z < 0 || z >= nv {
                        return Err(parse_err(
                            F,
                            ln,
                            format!("face index {i} out of range (1..={nv} or -{nv}..=-1 at this point)"),
                        ));
                    }
                    f[k] = z as u32;
                }
                mesh.faces.push(f);
            }
            _ => {}
        }
    }
    Ok(mesh)
}

pub fn write_obj(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(40 * (mesh.vertices.len() + mesh.faces.len()));
    s.push_str("# squeeze-membrane mesh\n");
    for p in &mesh.vertices {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for f in &mesh.faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

// ---------------------------------------------------------------- OFF

/// Parses an OFF file (triangles only).
pub fn read_off(text: &str) -> Result<Mesh, IoError> {
    const F: &str = "OFF";
    // Tokens with their line numbers, comments stripped.
    let mut toks = text.lines().enumerate().flat_map(|(ln, l)| {
        l.split('#')
            .next()
            .unwrap_or("")
            .split_whitespace()
            .map(move |t| (ln + 1, t))
    });
    match toks.next() {
        Some((_, "OFF")) => {}
        Some((ln, t)) => {
            return Err(parse_err(
                F,
                ln,
                format!("expected header 'OFF', found '{t}'"),
            ))
        }
        None => return Err(parse_err(F, 1, "empty file")),
    }
    let mut count = |what: &str| -> Result<usize, IoError> {
        let (ln, t) = toks
            .next()
            .ok_or_else(|| parse_err(F, 0, format!("missing {what}")))?;
        t.parse::<usize>()
            .map_err(|_| parse_err(F, ln, format!("{what} '{t}' is not a non-negative integer")))
    };
    let nv = count("vertex count")?;
    let nf = count("face count")?;
    let _ne = count("edge count")?;
    // Each vertex takes at least 6 bytes ("0 0 0\n") and each face 8 ("3 0 1 2\n"): counts far
    // beyond what the file holds are refused before anything is allocated for them (a file
    // cut short a little is reported where it ends).
    let room = text.len() as u64;
    if nv as u64 > room / 2 || nf as u64 > room / 2 || nv > u32::MAX as usize {
        return Err(IoError::Invalid {
            format: F,
            message: format!(
                "the header counts {nv} vertices and {nf} faces, more than the file's {} bytes can hold",
                text.len()
            ),
        });
    }
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(nv),
        faces: Vec::with_capacity(nf),
    };
    let mut last = 1;
    for v in 0..nv {
        let mut p = [0.0; 3];
        for d in 0..3 {
            let (ln, t) = toks
                .next()
                .ok_or_else(|| parse_err(F, last, format!("file ends in vertex {v} of {nv}")))?;
            last = ln;
            p[d] = t
                .parse()
                .map_err(|_| parse_err(F, ln, format!("coordinate '{t}' is not a number")))?;
        }
        mesh.vertices.push(p);
    }
    for fi in 0..nf {
        let (ln, t) = toks
            .next()
            .ok_or_else(|| parse_err(F, last, format!("file ends in face {fi} of {nf}")))?;
        last = ln;
        if t != "3" {
            return Err(parse_err(
                F,
                ln,
                format!("face {fi} has '{t}' vertices; only triangles (3) are supported"),
            ));
        }
        let mut f = [0u32; 3];
        for k in 0..3 {
            let (ln, t) = toks
                .next()
                .ok_or_else(|| parse_err(F, last, format!("file ends in face {fi}")))?;
            let i: usize = t
                .parse()
                .map_err(|_| parse_err(F, ln, format!("face index '{t}' is not an integer")))?;
            if i >= nv {
                return Err(parse_err(
                    F,
                    ln,
                    format!("face index {i} out of range 0..{nv}"),
                ));
            }
            f[k] = i as u32;
        }
        // Skip optional colour values on the same line.
        mesh.faces.push(f);
    }
    Ok(mesh)
}

pub fn write_off(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(40 * (mesh.vertices.len() + mesh.faces.len()));
    let _ = writeln!(s, "OFF\n{} {} 0", mesh.vertices.len(), mesh.faces.len());
    for p in &mesh.vertices {
        let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
    }
    for f in &mesh.faces {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    s
}

// ---------------------------------------------------------------- STL

fn weld(tris: &[[[f64; 3]; 3]]) -> Mesh {
    let mut index: HashMap<[u64; 3], u32> = HashMap::with_capacity(tris.len());
    let mut mesh = Mesh::default();
    for t in tris {
        let mut f = [0u32; 3];
        for (k, p) in t.iter().enumerate() {
            // +0.0 and -0.0 are the same point.
            let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            f[k] = *index.entry(key).or_insert_with(|| {
                mesh.vertices.push(*p);
                (mesh.vertices.len() - 1) as u32
            });
        }
        mesh.faces.push(f);
    }
    mesh
}

/// Reads ASCII or binary STL; vertices with identical coordinates are merged.
pub fn read_stl(bytes: &[u8]) -> Result<Mesh, IoError> {
    let is_binary_size = bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        bytes.len() == 84 + 50 * n
    };
    let starts_solid = bytes.len() >= 5 && bytes[..5].eq_ignore_ascii_case(b"solid");
    if is_binary_size
        && !(starts_solid && std::str::from_utf8(bytes).is_ok_and(|s| s.contains("facet")))
    {
        return read_stl_binary(bytes);
    }
    match std::str::from_utf8(bytes) {
        Ok(s) if starts_solid => read_stl_ascii(s),
        _ => Err(IoError::Invalid {
            format: "STL",
            message: format!(
                "neither ASCII ('solid ...') nor binary (84 + 50 n bytes); file has {} bytes",
                bytes.len()
            ),
        }),
    }
}

fn read_stl_binary(bytes: &[u8]) -> Result<Mesh, IoError> {
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let mut tris = Vec::with_capacity(n);
    for t in 0..n {
        let rec = &bytes[84 + 50 * t..84 + 50 * (t + 1)];
        let mut tri = [[0.0; 3]; 3];
        for (k, v) in tri.iter_mut().enumerate() {
            for d in 0..3 {
                let o = 12 + 12 * k + 4 * d;
                v[d] = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64;
            }
        }
        tris.push(tri);
    }
    Ok(weld(&tris))
}

fn read_stl_ascii(text: &str) -> Result<Mesh, IoError> {
    const F: &str = "STL";
    let mut tris = Vec::new();
    let mut cur: Vec<[f64; 3]> = Vec::with_capacity(3);
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("vertex") => {
                let mut p = [0.0; 3];
                for (d, name) in ["x", "y", "z"].iter().enumerate() {
                    p[d] = parse_f64(F, ln, tok.next(), name)?;
                }
                cur.push(p);
            }
            Some("endloop") => {
                if cur.len() != 3 {
                    return Err(parse_err(
                        F,
                        ln,
                        format!(
                            "facet has {} vertices; only triangles are supported",
                            cur.len()
                        ),
                    ));
                }
                tris.push([cur[0], cur[1], cur[2]]);
                cur.clear();
            }
            _ => {}
        }
    }
    Ok(weld(&tris))
}

fn unit_normal(mesh: &Mesh, f: &[u32; 3]) -> [f64; 3] {
    use crate::vec3::{cross, norm, scale, sub};
    let [a, b, c] = f.map(|i| mesh.vertices[i as usize]);
    let n = cross(sub(b, a), sub(c, a));
    let l = norm(n);
    if l > 0.0 {
        scale(n, 1.0 / l)
    } else {
        [0.0; 3]
    }
}

pub fn write_stl_ascii(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(200 * mesh.faces.len());
    s.push_str("solid squeeze\n");
    for f in &mesh.faces {
        let n = unit_normal(mesh, f);
        let _ = writeln!(
            s,
            "  facet normal {} {} {}\n    outer loop",
            n[0], n[1], n[2]
        );
        for &i in f {
            let p = mesh.vertices[i as usize];
            let _ = writeln!(s, "      vertex {} {} {}", p[0], p[1], p[2]);
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid squeeze\n");
    s
}

/// Binary STL (coordinates rounded to `f32`).
pub fn write_stl_binary(mesh: &Mesh) -> Vec<u8> {
    let mut b = Vec::with_capacity(84 + 50 * mesh.faces.len());
    let mut header = [b' '; 80];
    header[..22].copy_from_slice(b"binary squeeze-membran");
    b.extend_from_slice(&header);
    b.extend_from_slice(&(mesh.faces.len() as u32).to_le_bytes());
    for f in &mesh.faces {
        let n = unit_normal(mesh, f);
        for c in n {
            b.extend_from_slice(&(c as f32).to_le_bytes());
        }
        for &i in f {
            for c in mesh.vertices[i as usize] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

// ---------------------------------------------------------------- VTP

/// Data attached to points or cells in a `.vtp` file.
#[derive(Clone, Copy, Debug)]
pub enum Field<'a> {
    Scalar(&'a [f64]),
    Vector(&'a [[f64; 3]]),
}

impl Field<'_> {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(v) => v.len(),
            Field::Vector(v) => v.len(),
        }
    }
}

fn write_field(s: &mut String, name: &str, field: &Field) {
    let comps = match field {
        Field::Scalar(_) => 1,
        Field::Vector(_) => 3,
    };
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{comps}\" format=\"ascii\">",
        xml_escape(name)
    );
    match field {
        Field::Scalar(v) => {
            for x in v.iter() {
                let _ = writeln!(s, "          {x}");
            }
        }
        Field::Vector(v) => {
            for x in v.iter() {
                let _ = writeln!(s, "          {} {} {}", x[0], x[1], x[2]);
            }
        }
    }
    s.push_str("        </DataArray>\n");
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// VTK XML PolyData (ASCII) with optional point and cell data arrays.
///
/// # Panics
/// If a field's length does not match the number of points (cells).
pub fn write_vtp(mesh: &Mesh, point_data: &[(&str, Field)], cell_data: &[(&str, Field)]) -> String {
    let mut s = String::with_capacity(60 * (mesh.vertices.len() + mesh.faces.len()));
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        mesh.vertices.len(),
        mesh.faces.len()
    );
    if !point_data.is_empty() {
        s.push_str("      <PointData>\n");
        for (name, f) in point_data {
            assert_eq!(f.len(), mesh.vertices.len(), "point field {name} length");
            write_field(&mut s, name, f);
        }
        s.push_str("      </PointData>\n");
    }
    if !cell_data.is_empty() {
        s.push_str("      <CellData>\n");
        for (name, f) in cell_data {
            assert_eq!(f.len(), mesh.faces.len(), "cell field {name} length");
            write_field(&mut s, name, f);
        }
        s.push_str("      </CellData>\n");
    }
    s.push_str("      <Points>\n");
    write_field(&mut s, "Points", &Field::Vector(&mesh.vertices));
    s.push_str("      </Points>\n      <Polys>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for f in &mesh.faces {
        let _ = writeln!(s, "          {} {} {}", f[0], f[1], f[2]);
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..mesh.faces.len() {
        let _ = writeln!(s, "          {}", 3 * (k + 1));
    }
    s.push_str("        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

/// `(attributes, content)` of each `<DataArray ...>...</DataArray>` inside `section`.
fn data_arrays(section: &str) -> Result<Vec<(&str, &str)>, IoError> {
    let mut out = Vec::new();
    let mut rest = section;
    while let Some(start) = rest.find("<DataArray") {
        let after = &rest[start + "<DataArray".len()..];
        let close = after.find('>').ok_or_else(|| IoError::Invalid {
            format: "VTP",
            message: "unterminated <DataArray> tag".into(),
        })?;
        let attrs = &after[..close];
        if attrs.trim_end().ends_with('/') {
            out.push((attrs, ""));
            rest = &after[close + 1..];
            continue;
        }
        let body = &after[close + 1..];
        let end = body.find("</DataArray>").ok_or_else(|| IoError::Invalid {
            format: "VTP",
            message: "missing </DataArray>".into(),
        })?;
        out.push((attrs, &body[..end]));
        rest = &body[end..];
    }
    Ok(out)
}

fn attr<'a>(attrs: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let mut search = attrs;
    while let Some(p) = search.find(&key) {
        let ok = p == 0 || search.as_bytes()[p - 1].is_ascii_whitespace();
        let v = &search[p + key.len()..];
        if ok {
            return v.find('"').map(|e| &v[..e]);
        }
        search = v;
    }
    None
}

fn section<'a>(text: &'a str, tag: &str) -> Result<&'a str, IoError> {
    let open = format!("<{tag}");
    let close = format!("</{tag}>");
    let s = text.find(&open).ok_or_else(|| IoError::Invalid {
        format: "VTP",
        message: format!("no <{tag}> element"),
    })?;
    let e = text[s..].find(&close).ok_or_else(|| IoError::Invalid {
        format: "VTP",
        message: format!("no </{tag}>"),
    })?;
    Ok(&text[s..s + e])
}

fn numbers<T: std::str::FromStr>(attrs: &str, body: &str, what: &str) -> Result<Vec<T>, IoError> {
    if let Some(f) = attr(attrs, "format") {
        if f != "ascii" {
            return Err(IoError::Invalid {
                format: "VTP",
                message: format!("{what}: format=\"{f}\" is not supported; only ascii"),
            });
        }
    }
    body.split_whitespace()
        .map(|t| {
            t.parse::<T>().map_err(|_| IoError::Invalid {
                format: "VTP",
                message: format!("{what}: '{t}' is not a valid number"),
            })
        })
        .collect()
}

/// Reads an ASCII VTK PolyData file with triangular polys.
pub fn read_vtp(text: &str) -> Result<Mesh, IoError> {
    let inv = |m: String| IoError::Invalid {
        format: "VTP",
        message: m,
    };
    if !text.contains("type=\"PolyData\"") {
        return Err(inv("not a VTKFile of type PolyData".into()));
    }
    let pts = section(text, "Points")?;
    let arrays = data_arrays(pts)?;
    let (attrs, body) = arrays
        .first()
        .ok_or_else(|| inv("<Points> has no DataArray".into()))?;
    if attr(attrs, "NumberOfComponents").unwrap_or("1") != "3" {
        return Err(inv(
            "<Points> DataArray must have NumberOfComponents=\"3\"".into()
        ));
    }
    let xs: Vec<f64> = numbers(attrs, body, "Points")?;
    if 3 * (xs.len() / 3) != xs.len() {
        return Err(inv(format!(
            "Points has {} values, not a multiple of 3",
            xs.len()
        )));
    }
    let vertices: Vec<[f64; 3]> = xs.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let polys = section(text, "Polys")?;
    let arrays = data_arrays(polys)?;
    let find = |name: &str| {
        arrays
            .iter()
            .find(|(a, _)| attr(a, "Name") == Some(name))
            .ok_or_else(|| inv(format!("<Polys> has no DataArray Name=\"{name}\"")))
    };
    let (ca, cb) = find("connectivity")?;
    let (oa, ob) = find("offsets")?;
    let conn: Vec<i64> = numbers(ca, cb, "connectivity")?;
    let offs: Vec<i64> = numbers(oa, ob, "offsets")?;
    let nv = vertices.len() as i64;
    let mut faces = Vec::with_capacity(offs.len());
    let mut prev = 0i64;
    for (k, &o) in offs.iter().enumerate() {
        if o - prev != 3 {
            return Err(inv(format!(
                "poly {k} has {} vertices; only triangles are supported",
                o - prev
            )));
        }
        if o as usize > conn.len() {
            return Err(inv(format!(
                "offset {o} beyond connectivity length {}",
                conn.len()
            )));
        }
        let mut f = [0u32; 3];
        for j in 0..3 {
            let i = conn[(prev as usize) + j];
            if i < 0 || i >= nv {
                return Err(inv(format!(
                    "poly {k} refers to point {i}, allowed 0..{nv}"
                )));
            }
            f[j] = i as u32;
        }
        faces.push(f);
        prev = o;
    }
    Ok(Mesh { vertices, faces })
}
