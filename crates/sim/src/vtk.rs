//! VTK XML writers for ParaView: ImageData (.vti) for the fluid, PolyData (.vtp) for membranes,
//! and .pvd collections. Arrays are written inline as base64 binary with a UInt64 size header
//! (`format="binary"`, `header_type="UInt64"`), which ParaView, VTK's Python package and meshio read.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

/// Data of one array.
pub enum Data<'a> {
    F64(&'a [f64]),
    F32(&'a [f32]),
    U8(&'a [u8]),
    I32(&'a [i32]),
    I64(&'a [i64]),
}

impl Data<'_> {
    fn type_name(&self) -> &'static str {
        match self {
            Data::F64(_) => "Float64",
            Data::F32(_) => "Float32",
            Data::U8(_) => "UInt8",
            Data::I32(_) => "Int32",
            Data::I64(_) => "Int64",
        }
    }
    fn bytes(&self) -> Vec<u8> {
        match self {
            Data::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::F32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::U8(v) => v.to_vec(),
            Data::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// A named array with `components` values per point (or cell).
pub struct Array<'a> {
    pub name: &'a str,
    pub components: usize,
    pub data: Data<'a>,
}

impl<'a> Array<'a> {
    /// The array `name` of `data`, `components` values per point (or cell).
    pub fn new(name: &'a str, components: usize, data: Data<'a>) -> Self {
        Array {
            name,
            components,
            data,
        }
    }
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(B64[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn data_array(out: &mut String, a: &Array<'_>) {
    let payload = a.data.bytes();
    let mut block = (payload.len() as u64).to_le_bytes().to_vec();
    block.extend_from_slice(&payload);
    let _ = writeln!(
        out,
        r#"<DataArray type="{}" Name="{}" NumberOfComponents="{}" format="binary">"#,
        a.data.type_name(),
        a.name,
        a.components
    );
    out.push_str(&base64(&block));
    out.push_str("\n</DataArray>\n");
}

/// ImageData with point arrays on an `dims` grid of unit spacing starting at the origin.
pub fn write_vti(path: &Path, dims: [usize; 3], arrays: &[Array<'_>]) -> io::Result<()> {
    let ext = format!("0 {} 0 {} 0 {}", dims[0] - 1, dims[1] - 1, dims[2] - 1);
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#);
    let _ = writeln!(
        s,
        "\n<ImageData WholeExtent=\"{ext}\" Origin=\"0 0 0\" Spacing=\"1 1 1\">"
    );
    let _ = writeln!(s, "<Piece Extent=\"{ext}\">\n<PointData>");
    for a in arrays {
        data_array(&mut s, a);
    }
    s.push_str("</PointData>\n<CellData>\n</CellData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    squeeze_limits::fsx::write_atomic(path, s.as_bytes())
}

/// PolyData of triangles with point and cell arrays.
pub fn write_vtp(
    path: &Path,
    points: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_arrays: &[Array<'_>],
    cell_arrays: &[Array<'_>],
) -> io::Result<()> {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#,
    );
    let _ = writeln!(
        s,
        "\n<PolyData>\n<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        points.len(),
        triangles.len()
    );
    s.push_str("<Points>\n");
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    data_array(&mut s, &Array::new("Points", 3, Data::F64(&flat)));
    s.push_str("</Points>\n<Polys>\n");
    let conn: Vec<i64> = triangles.iter().flatten().map(|&v| v as i64).collect();
    let offs: Vec<i64> = (1..=triangles.len() as i64).map(|k| 3 * k).collect();
    data_array(&mut s, &Array::new("connectivity", 1, Data::I64(&conn)));
    data_array(&mut s, &Array::new("offsets", 1, Data::I64(&offs)));
    s.push_str("</Polys>\n<PointData>\n");
    for a in point_arrays {
        data_array(&mut s, a);
    }
    s.push_str("</PointData>\n<CellData>\n");
    for a in cell_arrays {
        data_array(&mut s, a);
    }
    s.push_str("</CellData>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    squeeze_limits::fsx::write_atomic(path, s.as_bytes())
}

/// A ParaView collection: (time, file name relative to the .pvd, part index).
pub fn write_pvd(path: &Path, entries: &[(f64, String, usize)]) -> io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n",
    );
    for (t, file, part) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t}\" part=\"{part}\" file=\"{file}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    squeeze_limits::fsx::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_known_values() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0x00, 0x10]), "//4AEA==");
    }
}
