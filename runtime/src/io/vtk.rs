//! VTK XML unstructured grids (`.vtu`) of every leaf block's interior cells —
//! quads in 2D, hexahedra in 3D, lines in 1D — in (block, cell) order, with cell data
//! for every independent and dependent field, the refinement `level` and the `block`
//! (leaf id in forest order), optionally further cell arrays in the same order (the
//! flow's cell-centred velocity `u` as a 3-component vector and pressure `p`), and a
//! `.pvd` collection indexing the files by time for ParaView. Axisymmetric (r, z) is
//! written as (x, y).
//!
//! Two encodings of the same grid and values: [`VtuEncoding::Binary`] (what runs
//! write) — the arrays as little-endian bytes in one `<AppendedData
//! encoding="base64">` section, each array's `UInt64` byte count and bytes one
//! base64 block (base64 rather than raw bytes: raw data may hold `<`, which XML
//! readers such as the `vtkio` crate then mis-parse), and the `(n + 1)^D` corner
//! points of a leaf block shared by its cells — and
//! [`VtuEncoding::Ascii`], the slow twin: text numbers (shortest round-trip form, so
//! the values are the same bits) and `2^D` points of its own per cell.
//!
//! A run split over ranks writes each frame in pieces, one `.vtu` of its leaves per
//! rank ([`vtu_piece_bytes`]), indexed by a `.pvtu` ([`pvtu_string`]); the pieces
//! in order hold the cells and values of the whole forest's `.vtu`.

use super::write_atomic;
use crate::mesh::{BlockData, BlockId, Forest};
use crate::model::ModelInfo;
use std::fmt::Write;
use std::ops::Range;
use std::path::Path;

fn corner_offsets(d: usize) -> Vec<Vec<f64>> {
    // VTK_LINE, VTK_QUAD and VTK_HEXAHEDRON vertex orders.
    let quad = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    match d {
        1 => vec![vec![0.0], vec![1.0]],
        2 => quad.iter().map(|q| q.to_vec()).collect(),
        _ => [0.0, 1.0]
            .iter()
            .flat_map(|&z| quad.iter().map(move |q| vec![q[0], q[1], z]))
            .collect(),
    }
}

/// A further cell array of a `.vtu` file: `components` values per leaf cell, cells in
/// (block, interior cell) order, axis 0 fastest within a block.
#[derive(Clone, Copy, Debug)]
pub struct CellArray<'a> {
    /// Array name.
    pub name: &'a str,
    /// Values per cell (1 for a scalar, 3 for a vector).
    pub components: usize,
    /// `components × cells` values, cell-major.
    pub values: &'a [f64],
}

/// How a `.vtu` file stores its arrays (`output.vtk_format` of a run: `binary`,
/// the default, or `ascii`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VtuEncoding {
    /// Appended binary (base64), corner points shared within a leaf block.
    #[default]
    Binary,
    /// ASCII text, `2^D` points per cell.
    Ascii,
}

/// The `.vtu` file of one block of data per leaf in `encoding`, with the further
/// cell arrays `extra` (see [`vtu_string_with`]).
pub fn vtu_bytes_with<const D: usize>(
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
    encoding: VtuEncoding,
) -> Vec<u8> {
    vtu_piece_bytes(forest, 0..forest.len(), blocks, info, time, extra, encoding)
}

/// The `.vtu` file of the leaves `leaves` of `forest` (a rank's contiguous range;
/// `blocks` one per leaf of it, `extra` over its cells), in `encoding`: the piece
/// of a `.pvtu` frame ([`pvtu_string`]). Its `block` array holds the leaves'
/// indices in the whole forest, so the pieces read in order are the frame of the
/// whole forest.
pub fn vtu_piece_bytes<const D: usize>(
    forest: &Forest<D>,
    leaves: Range<usize>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
    encoding: VtuEncoding,
) -> Vec<u8> {
    assert!(
        leaves.end <= forest.len() && blocks.len() == leaves.len(),
        "one block per leaf of the piece"
    );
    match encoding {
        VtuEncoding::Ascii => vtu_ascii(forest, leaves, blocks, info, time, extra).into_bytes(),
        VtuEncoding::Binary => vtu_binary_with(forest, leaves, blocks, info, time, extra),
    }
}

/// The `.pvtu` index of a frame written in pieces `pieces` (file names relative to
/// it, in leaf order), each a [`vtu_piece_bytes`] of the model `info` with the
/// further cell arrays named `extra` (name, components).
pub fn pvtu_string(info: &ModelInfo, extra: &[(&str, usize)], pieces: &[String]) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    s.push_str("<PUnstructuredGrid GhostLevel=\"0\">\n");
    s.push_str("<PPoints>\n<PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n</PPoints>\n");
    s.push_str("<PCellData>\n");
    for name in info
        .fields
        .iter()
        .map(|f| f.name)
        .chain(info.dependent.iter().map(|d| d.name))
    {
        let _ = writeln!(s, "<PDataArray type=\"Float64\" Name=\"{name}\"/>");
    }
    for (name, components) in extra {
        let _ = writeln!(
            s,
            "<PDataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\"/>"
        );
    }
    s.push_str("<PDataArray type=\"Int32\" Name=\"level\"/>\n");
    s.push_str("<PDataArray type=\"Int32\" Name=\"block\"/>\n");
    s.push_str("</PCellData>\n");
    for p in pieces {
        let _ = writeln!(s, "<Piece Source=\"{p}\"/>");
    }
    s.push_str("</PUnstructuredGrid>\n</VTKFile>\n");
    s
}

/// One array of the appended section: its XML attributes and its bytes.
struct Appended {
    attributes: String,
    bytes: Vec<u8>,
}

/// The binary `.vtu`: per leaf block the `(n + 1)^D` corner points of its cells,
/// axis 0 fastest, and each cell's corners as indices into them (VTK vertex order).
fn vtu_binary_with<const D: usize>(
    forest: &Forest<D>,
    leaves: Range<usize>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
) -> Vec<u8> {
    let n = info.fields.len();
    let layout = forest.layout();
    let side = layout.n;
    let per_block = layout.interior_cells();
    let ncells = leaves.len() * per_block;
    let corners = corner_offsets(D);
    let points_per_block = (side + 1).pow(D as u32);
    let npts = leaves.len() * points_per_block;
    let first = leaves.start;
    let ids = || leaves.clone().map(BlockId);
    let cells = || ids().flat_map(move |id| layout.interior().iter().map(move |c| (id, c)));
    let f64s = |values: &mut dyn Iterator<Item = f64>| -> Vec<u8> {
        values.flat_map(f64::to_le_bytes).collect()
    };
    // Point (block b, corner index j) with j the block-local corner lattice index.
    let mut points = Vec::with_capacity(npts * 24);
    for id in ids() {
        let geom = forest.geometry(id);
        for j in 0..points_per_block {
            let mut idx = [0i64; D];
            let mut rest = j;
            for a in idx.iter_mut() {
                *a = (rest % (side + 1)) as i64;
                rest /= side + 1;
            }
            // The low corner of cell `idx` is this point (cell_lo of the cell past
            // the last is the block's high side, the same formula).
            let p = geom.cell_lo(crate::mesh::IVec(idx));
            let mut q = [0.0; 3];
            q[..D].copy_from_slice(&p);
            points.extend(q.iter().flat_map(|v| v.to_le_bytes()));
        }
    }
    let mut connectivity = Vec::with_capacity(ncells * corners.len() * 8);
    for (b, c) in cells().map(|(id, c)| (id.0 - first, c)) {
        for off in &corners {
            let mut j = 0usize;
            for a in (0..D).rev() {
                let i = c.0[a] as usize + off[a] as usize;
                j = j * (side + 1) + i;
            }
            connectivity.extend(((b * points_per_block + j) as i64).to_le_bytes());
        }
    }
    let offsets: Vec<u8> = (1..=ncells)
        .flat_map(|c| ((c * corners.len()) as i64).to_le_bytes())
        .collect();
    let cell_type: u8 = match D {
        1 => 3,
        2 => 9,
        _ => 12,
    };
    let mut cell_arrays: Vec<Appended> = Vec::new();
    let scalar = |name: &str, ty: &str| format!("type=\"{ty}\" Name=\"{name}\"");
    for (k, f) in info.fields.iter().enumerate() {
        cell_arrays.push(Appended {
            attributes: scalar(f.name, "Float64"),
            bytes: f64s(&mut cells().map(|(id, c)| blocks[id.0 - first].get(k, c))),
        });
    }
    let mut values = vec![0.0; n];
    for dep in info.dependent {
        cell_arrays.push(Appended {
            attributes: scalar(dep.name, "Float64"),
            bytes: f64s(&mut cells().map(|(id, c)| {
                for (k, v) in values.iter_mut().enumerate() {
                    *v = blocks[id.0 - first].get(k, c);
                }
                dep.value(&values)
            })),
        });
    }
    for x in extra {
        assert_eq!(
            x.values.len(),
            x.components * ncells,
            "cell array `{}` has the wrong length",
            x.name
        );
        cell_arrays.push(Appended {
            attributes: format!(
                "type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\"",
                x.name, x.components
            ),
            bytes: f64s(&mut x.values.iter().copied()),
        });
    }
    cell_arrays.push(Appended {
        attributes: scalar("level", "Int32"),
        bytes: cells()
            .flat_map(|(id, _)| i32::from(forest.key(id).level).to_le_bytes())
            .collect(),
    });
    cell_arrays.push(Appended {
        attributes: scalar("block", "Int32"),
        bytes: cells()
            .flat_map(|(id, _): (BlockId, _)| (id.0 as i32).to_le_bytes())
            .collect(),
    });

    let mut xml = String::new();
    let mut data: Vec<u8> = Vec::new();
    let mut append = |xml: &mut String, attributes: &str, bytes: &[u8]| {
        let _ = writeln!(
            xml,
            "<DataArray {attributes} format=\"appended\" offset=\"{}\"/>",
            data.len()
        );
        let mut block = Vec::with_capacity(8 + bytes.len());
        block.extend((bytes.len() as u64).to_le_bytes());
        block.extend_from_slice(bytes);
        base64_encode(&block, &mut data);
    };
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    xml.push_str("<UnstructuredGrid>\n<FieldData>\n");
    let _ = writeln!(
        xml,
        "<DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>"
    );
    xml.push_str("</FieldData>\n");
    let _ = writeln!(
        xml,
        "<Piece NumberOfPoints=\"{npts}\" NumberOfCells=\"{ncells}\">"
    );
    xml.push_str("<Points>\n");
    append(
        &mut xml,
        "type=\"Float64\" NumberOfComponents=\"3\"",
        &points,
    );
    xml.push_str("</Points>\n<Cells>\n");
    append(
        &mut xml,
        "type=\"Int64\" Name=\"connectivity\"",
        &connectivity,
    );
    append(&mut xml, "type=\"Int64\" Name=\"offsets\"", &offsets);
    append(
        &mut xml,
        "type=\"UInt8\" Name=\"types\"",
        &vec![cell_type; ncells],
    );
    xml.push_str("</Cells>\n<CellData>\n");
    for a in &cell_arrays {
        append(&mut xml, &a.attributes, &a.bytes);
    }
    xml.push_str(
        "</CellData>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"base64\">\n_",
    );
    let mut out = xml.into_bytes();
    out.extend_from_slice(&data);
    out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    out
}

/// Append the base64 (RFC 4648, padded) of `bytes` to `out`.
fn base64_encode(bytes: &[u8], out: &mut Vec<u8>) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            out.push(if k <= chunk.len() {
                ALPHABET[(n >> shift & 63) as usize]
            } else {
                b'='
            });
        }
    }
}

/// The `.vtu` document of one block of data per leaf (`n` components, the model's
/// independent fields) at `time`.
pub fn vtu_string<const D: usize>(
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
) -> String {
    vtu_string_with(forest, blocks, info, time, &[])
}

/// [`vtu_string`] with the further cell arrays `extra` (each of the right length:
/// checked, a mismatch panics as a caller bug).
pub fn vtu_string_with<const D: usize>(
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
) -> String {
    vtu_ascii(forest, 0..forest.len(), blocks, info, time, extra)
}

/// The ASCII `.vtu` of the leaves `leaves` (see [`vtu_piece_bytes`]).
fn vtu_ascii<const D: usize>(
    forest: &Forest<D>,
    leaves: Range<usize>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
) -> String {
    let n = info.fields.len();
    let layout = forest.layout();
    let per_block = layout.interior_cells();
    let ncells = leaves.len() * per_block;
    let corners = corner_offsets(D);
    let npts = ncells * corners.len();
    let first = leaves.start;
    let cells = || {
        leaves
            .clone()
            .map(BlockId)
            .flat_map(move |id| layout.interior().iter().map(move |c| (id, c)))
    };
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    s.push_str("<UnstructuredGrid>\n<FieldData>\n");
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>"
    );
    s.push_str("</FieldData>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{npts}\" NumberOfCells=\"{ncells}\">"
    );
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for (id, c) in cells() {
        let geom = forest.geometry(id);
        let (lo, hi) = (geom.cell_lo(c), geom.cell_hi(c));
        for off in &corners {
            let mut p = [0.0; 3];
            for a in 0..D {
                p[a] = if off[a] == 0.0 { lo[a] } else { hi[a] };
            }
            let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
        }
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n");
    s.push_str("<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in 0..ncells {
        let ids: Vec<String> = (0..corners.len())
            .map(|i| (c * corners.len() + i).to_string())
            .collect();
        let _ = writeln!(s, "{}", ids.join(" "));
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for c in 0..ncells {
        let _ = writeln!(s, "{}", (c + 1) * corners.len());
    }
    let cell_type = match D {
        1 => 3,
        2 => 9,
        _ => 12,
    };
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..ncells {
        let _ = writeln!(s, "{cell_type}");
    }
    s.push_str("</DataArray>\n</Cells>\n<CellData>\n");
    let mut array = |name: &str, ty: &str, values: &mut dyn Iterator<Item = String>| {
        let _ = writeln!(
            s,
            "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in values {
            s.push_str(&v);
            s.push('\n');
        }
        s.push_str("</DataArray>\n");
    };
    for (k, f) in info.fields.iter().enumerate() {
        array(
            f.name,
            "Float64",
            &mut cells().map(|(id, c)| blocks[id.0 - first].get(k, c).to_string()),
        );
    }
    let mut values = vec![0.0; n];
    for dep in info.dependent {
        array(
            dep.name,
            "Float64",
            &mut cells().map(|(id, c)| {
                for (k, v) in values.iter_mut().enumerate() {
                    *v = blocks[id.0 - first].get(k, c);
                }
                dep.value(&values).to_string()
            }),
        );
    }
    for x in extra {
        assert_eq!(
            x.values.len(),
            x.components * ncells,
            "cell array `{}` has the wrong length",
            x.name
        );
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">",
            x.name, x.components
        );
        for c in x.values.chunks(x.components) {
            let line: Vec<String> = c.iter().map(|v| v.to_string()).collect();
            s.push_str(&line.join(" "));
            s.push('\n');
        }
        s.push_str("</DataArray>\n");
    }
    let mut array = |name: &str, ty: &str, values: &mut dyn Iterator<Item = String>| {
        let _ = writeln!(
            s,
            "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in values {
            s.push_str(&v);
            s.push('\n');
        }
        s.push_str("</DataArray>\n");
    };
    array(
        "level",
        "Int32",
        &mut cells().map(|(id, _)| forest.key(id).level.to_string()),
    );
    array(
        "block",
        "Int32",
        &mut cells().map(|(id, _): (BlockId, _)| id.0.to_string()),
    );
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// Write the `.vtu` file (binary) atomically.
pub fn write_vtu<const D: usize>(
    path: &Path,
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
) -> std::io::Result<()> {
    write_vtu_with(path, forest, blocks, info, time, &[])
}

/// Write the `.vtu` file (binary) with further cell arrays atomically.
pub fn write_vtu_with<const D: usize>(
    path: &Path,
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
) -> std::io::Result<()> {
    write_vtu_encoded(path, forest, blocks, info, time, extra, VtuEncoding::Binary)
}

/// Write the `.vtu` file in `encoding` with further cell arrays atomically.
pub fn write_vtu_encoded<const D: usize>(
    path: &Path,
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    info: &ModelInfo,
    time: f64,
    extra: &[CellArray<'_>],
    encoding: VtuEncoding,
) -> std::io::Result<()> {
    write_atomic(
        path,
        &vtu_bytes_with(forest, blocks, info, time, extra, encoding),
    )
}

/// Write a ParaView collection (`.pvd`) of `(time, file name relative to the .pvd)`.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n",
    );
    for (t, file) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{file}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// The `(time, file)` entries of a ParaView collection written by [`write_pvd`], in
/// file order (a resumed run rebuilds its collection from the times actually written).
pub fn read_pvd(path: &Path) -> std::io::Result<Vec<(f64, String)>> {
    let text = std::fs::read_to_string(path)?;
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        let len = line[start..].find('"')?;
        Some(line[start..start + len].to_string())
    };
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .map(|l| {
            let time = attr(l, "timestep").and_then(|t| t.parse::<f64>().ok());
            match (time, attr(l, "file")) {
                (Some(t), Some(f)) => Ok((t, f)),
                _ => Err(std::io::Error::other(format!(
                    "{}: unreadable entry `{}`",
                    path.display(),
                    l.trim()
                ))),
            }
        })
        .collect()
}
