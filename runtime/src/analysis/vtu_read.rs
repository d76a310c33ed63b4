//! Reading back the 2D `.vtu` frames that [`crate::io::vtk`] writes — unstructured
//! grids of every leaf block's interior cells in (block, cell) order, quads whose
//! corners the connectivity names (4 points of its own per cell in ASCII, the
//! block's shared corner lattice in binary), the `TIME` field datum, one cell array
//! per field and the `level` and `block` arrays, each array ASCII or appended
//! (raw or base64: a `UInt64` byte count, then little-endian values) — and rebuilding from them the
//! forest whose leaves they are: a block's level and low corner give its key, the
//! smallest and largest points the domain, the level-0 block size the root counts.
//! Only that writer's layout is accepted; anything else is an error naming the file
//! and what is wrong. A `.pvtu` frame (a run split over ranks) is read as its pieces
//! in order.

use std::path::{Path, PathBuf};

use super::fields::CellFields;
use super::AnalysisError;
use crate::mesh::{BlockKey, BlockLayout, Boundary, Domain, Forest, Geometry, IVec};

/// One cell array of a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct VtuArray {
    /// Its name.
    pub name: String,
    /// Values per cell.
    pub components: usize,
    /// `components × cells` values, cell-major.
    pub values: Vec<f64>,
}

/// A frame as written: time, cell corners and cell arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct VtuFrame {
    /// The `TIME` field datum.
    pub time: f64,
    /// Low corner of each cell.
    pub lo: Vec<[f64; 2]>,
    /// High corner of each cell.
    pub hi: Vec<[f64; 2]>,
    /// Every cell array, `level` and `block` included.
    pub arrays: Vec<VtuArray>,
}

fn bad(path: &Path, what: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Mesh(format!("{}: {what}", path.display()))
}

/// The value of `key="…"` in an XML start tag.
fn attribute<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("{key}=\"");
    let start = tag.find(&pat)? + pat.len();
    let end = tag[start..].find('"')? + start;
    Some(&tag[start..end])
}

/// One `<DataArray …>` of the XML part, where it sits and how its values are stored.
struct ArrayTag<'a> {
    tag: &'a str,
    section: Section,
    /// The ASCII content between the start and end tags (`None` when appended).
    ascii: Option<&'a str>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Section {
    FieldData,
    Points,
    Cells,
    CellData,
    Other,
}

/// The values of one array: ASCII text parsed, or the appended bytes at its offset
/// decoded as its `type`.
fn array_values(
    a: &ArrayTag<'_>,
    appended: Option<(&[u8], bool)>,
    path: &Path,
) -> Result<Vec<f64>, AnalysisError> {
    if let Some(text) = a.ascii {
        return text
            .split_whitespace()
            .map(|x| {
                x.parse::<f64>()
                    .map_err(|_| bad(path, format!("`{x}` is not a number")))
            })
            .collect();
    }
    let name = attribute(a.tag, "Name").unwrap_or("(points)");
    if attribute(a.tag, "format") != Some("appended") {
        return Err(bad(
            path,
            format!("array `{name}`: neither ascii nor appended"),
        ));
    }
    let (data, base64) = appended.ok_or_else(|| bad(path, "no <AppendedData>"))?;
    let offset: usize = attribute(a.tag, "offset")
        .and_then(|o| o.parse().ok())
        .ok_or_else(|| bad(path, format!("array `{name}`: bad offset")))?;
    let past = |what: &str| bad(path, format!("array `{name}`: {what} past the data"));
    let decoded;
    let bytes: &[u8] = if base64 {
        // 12 characters hold the 8-byte count; then the whole block.
        let head = base64_decode(
            data.get(offset..offset + 12)
                .ok_or_else(|| past("offset"))?,
        )
        .ok_or_else(|| bad(path, format!("array `{name}`: bad base64")))?;
        let len = u64::from_le_bytes(head[..8].try_into().expect("8 bytes")) as usize;
        let chars = 4 * (8 + len).div_ceil(3);
        let block = data
            .get(offset..offset + chars)
            .ok_or_else(|| past(&format!("{len} bytes")))?;
        decoded =
            base64_decode(block).ok_or_else(|| bad(path, format!("array `{name}`: bad base64")))?;
        &decoded[8..8 + len]
    } else {
        let header = data.get(offset..offset + 8).ok_or_else(|| past("offset"))?;
        let len = u64::from_le_bytes(header.try_into().expect("8 bytes")) as usize;
        data.get(offset + 8..offset + 8 + len)
            .ok_or_else(|| past(&format!("{len} bytes")))?
    };
    let len = bytes.len();
    let ty = attribute(a.tag, "type").unwrap_or("");
    let width = match ty {
        "Float64" | "Int64" => 8,
        "Int32" => 4,
        "UInt8" => 1,
        other => return Err(bad(path, format!("array `{name}`: type `{other}`"))),
    };
    if !len.is_multiple_of(width) {
        return Err(bad(path, format!("array `{name}`: {len} bytes of {ty}")));
    }
    Ok(bytes
        .chunks_exact(width)
        .map(|c| match ty {
            "Float64" => f64::from_le_bytes(c.try_into().expect("8 bytes")),
            "Int64" => i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
            "Int32" => f64::from(i32::from_le_bytes(c.try_into().expect("4 bytes"))),
            _ => f64::from(c[0]),
        })
        .collect())
}

/// The bytes of padded base64 `text` (a length multiple of 4), `None` if malformed.
fn base64_decode(text: &[u8]) -> Option<Vec<u8>> {
    if !text.len().is_multiple_of(4) {
        return None;
    }
    let value = |c: u8| -> Option<u32> {
        match c {
            b'A'..=b'Z' => Some(u32::from(c - b'A')),
            b'a'..=b'z' => Some(u32::from(c - b'a') + 26),
            b'0'..=b'9' => Some(u32::from(c - b'0') + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    };
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    for quad in text.chunks_exact(4) {
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 {
            return None;
        }
        let mut n = 0u32;
        for &c in &quad[..4 - pad] {
            n = n << 6 | value(c)?;
        }
        n <<= 6 * pad as u32;
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    Some(out)
}

/// Parse the text of an ASCII `.vtu` file (`path` for messages).
pub fn parse_vtu(text: &str, path: &Path) -> Result<VtuFrame, AnalysisError> {
    parse_vtu_bytes(text.as_bytes(), path)
}

/// Parse a `.vtu` file, ASCII or with appended raw data (`path` for messages).
pub fn parse_vtu_bytes(bytes: &[u8], path: &Path) -> Result<VtuFrame, AnalysisError> {
    const MARK: &[u8] = b"<AppendedData";
    let (xml_bytes, appended) = match bytes.windows(MARK.len()).position(|w| w == MARK) {
        Some(at) => {
            let rest = &bytes[at..];
            let open = rest
                .iter()
                .position(|&b| b == b'>')
                .ok_or_else(|| bad(path, "bad <AppendedData>"))?;
            let tag = std::str::from_utf8(&rest[..open]).map_err(|e| bad(path, e))?;
            let base64 = match attribute(tag, "encoding") {
                Some("raw") => false,
                Some("base64") => true,
                other => return Err(bad(path, format!("appended data encoding {other:?}"))),
            };
            let underscore = rest[open..]
                .iter()
                .position(|&b| b == b'_')
                .ok_or_else(|| bad(path, "no `_` before the appended data"))?;
            (&bytes[..at], Some((&rest[open + underscore + 1..], base64)))
        }
        None => (bytes, None),
    };
    let text = std::str::from_utf8(xml_bytes).map_err(|e| bad(path, e))?;
    let mut tags = Vec::new();
    let mut section = Section::Other;
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        let after = &rest[start..];
        let end = after
            .find('>')
            .ok_or_else(|| bad(path, "an unclosed tag"))?;
        let tag = &after[..=end];
        rest = &after[end + 1..];
        let name_end = tag[1..]
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .map_or(tag.len(), |i| i + 1);
        match &tag[1..name_end] {
            "FieldData" => section = Section::FieldData,
            "Points" => section = Section::Points,
            "Cells" => section = Section::Cells,
            "CellData" => section = Section::CellData,
            "/FieldData" | "/Points" | "/Cells" | "/CellData" => section = Section::Other,
            "DataArray" => {
                let ascii = if tag.ends_with("/>") {
                    None
                } else {
                    let close = rest
                        .find("</DataArray>")
                        .ok_or_else(|| bad(path, "an unclosed <DataArray>"))?;
                    let content = &rest[..close];
                    rest = &rest[close + "</DataArray>".len()..];
                    (attribute(tag, "format") != Some("appended")).then_some(content)
                };
                tags.push(ArrayTag {
                    tag,
                    section,
                    ascii,
                });
            }
            _ => {}
        }
    }
    let piece = text
        .find("<Piece")
        .map(|i| &text[i..i + text[i..].find('>').unwrap_or(0)])
        .ok_or_else(|| bad(path, "no <Piece>"))?;
    let ncells: usize = attribute(piece, "NumberOfCells")
        .ok_or_else(|| bad(path, "no NumberOfCells"))?
        .parse()
        .map_err(|_| bad(path, "bad NumberOfCells"))?;
    let mut time = None;
    let mut points = None;
    let mut connectivity = None;
    let mut arrays = Vec::new();
    for a in &tags {
        let name = attribute(a.tag, "Name");
        match (a.section, name) {
            (Section::FieldData, Some("TIME")) => {
                time = array_values(a, appended, path)?.first().copied();
            }
            (Section::Points, _) => {
                if attribute(a.tag, "NumberOfComponents") != Some("3") {
                    return Err(bad(path, "points are not 3-component"));
                }
                points = Some(array_values(a, appended, path)?);
            }
            (Section::Cells, Some("connectivity")) => {
                connectivity = Some(array_values(a, appended, path)?);
            }
            (Section::CellData, _) => {
                let name = name.ok_or_else(|| bad(path, "unnamed array"))?;
                let components = attribute(a.tag, "NumberOfComponents")
                    .map(|c| {
                        c.parse::<usize>()
                            .map_err(|_| bad(path, "bad NumberOfComponents"))
                    })
                    .transpose()?
                    .unwrap_or(1);
                arrays.push(VtuArray {
                    name: name.to_string(),
                    components,
                    values: array_values(a, appended, path)?,
                });
            }
            (Section::FieldData | Section::Cells | Section::Other, _) => {}
        }
    }
    let time = time.ok_or_else(|| bad(path, "no TIME field datum"))?;
    let points = points.ok_or_else(|| bad(path, "no <Points>"))?;
    let connectivity = connectivity.ok_or_else(|| bad(path, "no connectivity"))?;
    if connectivity.len() != 4 * ncells {
        return Err(bad(
            path,
            format!(
                "{} corner indices for {ncells} cells: not a 2D frame of quads",
                connectivity.len()
            ),
        ));
    }
    for a in &arrays {
        if a.values.len() != a.components * ncells {
            return Err(bad(
                path,
                format!("array `{}` has {} values", a.name, a.values.len()),
            ));
        }
    }
    let corner = |c: usize, k: usize| -> Result<[f64; 2], AnalysisError> {
        let p = connectivity[4 * c + k] as usize;
        points
            .get(3 * p..3 * p + 2)
            .map(|x| [x[0], x[1]])
            .ok_or_else(|| bad(path, format!("cell {c}: corner {p} is not a point")))
    };
    // Corner order of a VTK_QUAD: (lo, lo), (hi, lo), (hi, hi), (lo, hi).
    let lo = (0..ncells)
        .map(|c| corner(c, 0))
        .collect::<Result<_, _>>()?;
    let hi = (0..ncells)
        .map(|c| corner(c, 2))
        .collect::<Result<_, _>>()?;
    Ok(VtuFrame {
        time,
        lo,
        hi,
        arrays,
    })
}

/// Read and parse a `.vtu` file (ASCII or binary), or a `.pvtu` frame of a run
/// split over ranks: its pieces (file names relative to it) read in order and their
/// cells concatenated, which is the frame of the whole forest.
pub fn read_vtu(path: &Path) -> Result<VtuFrame, AnalysisError> {
    if path.extension().is_some_and(|e| e == "pvtu") {
        return read_pvtu(path);
    }
    let bytes = std::fs::read(path).map_err(|e| bad(path, e))?;
    parse_vtu_bytes(&bytes, path)
}

/// The pieces a `.pvtu` names, in order, as paths beside it.
pub fn pvtu_pieces(path: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    text.split("<Piece ")
        .skip(1)
        .map(|tag| {
            attribute(tag, "Source")
                .map(|s| dir.join(s))
                .ok_or_else(|| bad(path, "a <Piece> without Source"))
        })
        .collect()
}

/// The pieces of a `.pvtu`, concatenated (see [`read_vtu`]).
fn read_pvtu(path: &Path) -> Result<VtuFrame, AnalysisError> {
    let mut pieces = pvtu_pieces(path)?.into_iter().map(|piece| {
        let bytes = std::fs::read(&piece).map_err(|e| bad(&piece, e))?;
        parse_vtu_bytes(&bytes, &piece).map(|f| (piece, f))
    });
    let (_, mut frame) = pieces.next().ok_or_else(|| bad(path, "no pieces"))??;
    for piece in pieces {
        let (piece, f) = piece?;
        let names = |f: &VtuFrame| {
            f.arrays
                .iter()
                .map(|a| (a.name.clone(), a.components))
                .collect::<Vec<_>>()
        };
        if f.time.to_bits() != frame.time.to_bits() || names(&f) != names(&frame) {
            return Err(bad(
                &piece,
                "its time or cell arrays differ from the first piece's",
            ));
        }
        frame.lo.extend(f.lo);
        frame.hi.extend(f.hi);
        for (a, b) in frame.arrays.iter_mut().zip(f.arrays) {
            a.values.extend(b.values);
        }
    }
    Ok(frame)
}

impl VtuFrame {
    fn array(&self, name: &str) -> Option<&VtuArray> {
        self.arrays.iter().find(|a| a.name == name)
    }

    /// The forest of the frame's blocks in `geometry` (axis 0 low side a symmetry
    /// axis when axisymmetric, every other side a wall), and the permutation from
    /// the frame's cells to the forest's (leaf, cell) order.
    pub fn forest(
        &self,
        geometry: Geometry,
        path: &Path,
    ) -> Result<(Forest<2>, Vec<usize>), AnalysisError> {
        let level = self
            .array("level")
            .ok_or_else(|| bad(path, "no `level` array"))?;
        let block = self
            .array("block")
            .ok_or_else(|| bad(path, "no `block` array"))?;
        let ncells = self.lo.len();
        let nblocks = block.values.iter().fold(0.0f64, |m, &b| m.max(b)) as usize + 1;
        let per_block = ncells / nblocks;
        let n = (per_block as f64).sqrt().round() as usize;
        if n * n * nblocks != ncells {
            return Err(bad(path, "cells are not whole square blocks"));
        }
        let mut dlo = [f64::INFINITY; 2];
        let mut dhi = [f64::NEG_INFINITY; 2];
        for c in 0..ncells {
            for a in 0..2 {
                dlo[a] = dlo[a].min(self.lo[c][a]);
                dhi[a] = dhi[a].max(self.hi[c][a]);
            }
        }
        let mut keys = Vec::with_capacity(nblocks);
        let mut roots = [0usize; 2];
        for b in 0..nblocks {
            let first = b * per_block;
            if block.values[first] as usize != b {
                return Err(bad(path, "blocks are not contiguous in order"));
            }
            let l = level.values[first] as u8;
            let dx = [0, 1].map(|a| self.hi[first][a] - self.lo[first][a]);
            let coords =
                [0, 1].map(|a| ((self.lo[first][a] - dlo[a]) / (n as f64 * dx[a])).round() as i64);
            for a in 0..2 {
                let root = ((dhi[a] - dlo[a]) / (n as f64 * dx[a] * f64::from(1u32 << l))).round()
                    as usize;
                roots[a] = roots[a].max(root);
            }
            keys.push(BlockKey {
                level: l,
                coords: IVec(coords),
            });
        }
        let low0 = match geometry {
            Geometry::Cartesian => Boundary::Wall,
            Geometry::Axisymmetric => Boundary::SymmetryAxis,
        };
        let domain = Domain {
            lo: dlo,
            hi: dhi,
            boundaries: [[low0, Boundary::Wall], [Boundary::Wall, Boundary::Wall]],
            geometry,
        };
        let forest = Forest::from_leaves(domain, roots, BlockLayout::new(n), keys.clone())
            .map_err(|e| bad(path, format!("the blocks do not form a forest: {e}")))?;
        let mut order = vec![0; ncells];
        for (b, key) in keys.iter().enumerate() {
            let id = forest
                .find(key)
                .ok_or_else(|| bad(path, "a block is not a leaf of the rebuilt forest"))?;
            for i in 0..per_block {
                order[id.0 * per_block + i] = b * per_block + i;
            }
        }
        Ok((forest, order))
    }

    /// The frame's fields on its rebuilt forest: every scalar array but `level` and
    /// `block`, and the first two components of each vector array as `name_0`,
    /// `name_1`.
    pub fn cell_fields(
        &self,
        geometry: Geometry,
        path: &Path,
    ) -> Result<CellFields, AnalysisError> {
        let (forest, order) = self.forest(geometry, path)?;
        let mut fields = Vec::new();
        for a in &self.arrays {
            if a.name == "level" || a.name == "block" {
                continue;
            }
            let comps = if a.components == 1 { 1 } else { 2 };
            for k in 0..comps {
                let name = if a.components == 1 {
                    a.name.clone()
                } else {
                    format!("{}_{k}", a.name)
                };
                let v = order
                    .iter()
                    .map(|&c| a.values[c * a.components + k])
                    .collect();
                fields.push((name, v));
            }
        }
        CellFields::new(&forest, fields)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::vtk::{vtu_bytes_with, vtu_string_with, CellArray, VtuEncoding};
    use crate::mesh::{BlockData, Mark};
    use crate::model::{DependentInfo, FieldInfo, FieldKind, ModelInfo};

    static FIELDS: [FieldInfo; 2] = [
        FieldInfo {
            name: "phi_L",
            kind: FieldKind::Phase,
            has_gradient_energy: true,
        },
        FieldInfo {
            name: "phi_S",
            kind: FieldKind::Phase,
            has_gradient_energy: true,
        },
    ];
    static DEPENDENT: [DependentInfo; 1] = [DependentInfo {
        name: "phi_V",
        kind: FieldKind::Phase,
        constant: 1.0,
        terms: &[(-1.0, 0), (-1.0, 1)],
    }];
    static INFO: ModelInfo = ModelInfo {
        name: "three-phase",
        description: "",
        fields: &FIELDS,
        dependent: &DEPENDENT,
        params: &[],
        has_flow: false,
        equations: &[],
        stats: &[],
        derive_seconds: 0.0,
    };

    #[test]
    fn a_written_frame_reads_back_to_the_same_forest_and_fields() {
        // An adapted forest (3 levels) on an offset domain; values with every digit.
        let domain = Domain {
            lo: [0.0, 1.0e-9],
            hi: [60e-9, 81e-9],
            boundaries: [
                [Boundary::SymmetryAxis, Boundary::Wall],
                [Boundary::Wall, Boundary::Wall],
            ],
            geometry: Geometry::Axisymmetric,
        };
        let mut f = Forest::uniform(domain, [3, 4], BlockLayout::new(10), 0).unwrap();
        for pass in 0..2 {
            let marks: Vec<Mark> = (0..f.len())
                .map(|k| {
                    if (k + pass) % 3 == 0 {
                        Mark::Refine
                    } else {
                        Mark::Keep
                    }
                })
                .collect();
            f = f.adapt(&marks);
        }
        let layout = f.layout();
        let blocks: Vec<BlockData<2>> = f
            .ids()
            .map(|id| {
                let g = f.geometry(id);
                let mut b = BlockData::zeros(layout, 2);
                for c in layout.interior().iter() {
                    let x = g.cell_centre(c);
                    b.set(0, c, (x[0] * 1e8).sin().abs() / 3.0);
                    b.set(1, c, (x[1] * 7e7).cos().abs() / 3.0);
                }
                b
            })
            .collect();
        let ncells = f.len() * layout.interior_cells();
        let u: Vec<f64> = (0..3 * ncells).map(|k| (k as f64).sqrt() * 1e-3).collect();
        let text = vtu_string_with(
            &f,
            &blocks,
            &INFO,
            1.25e-11,
            &[CellArray {
                name: "u",
                components: 3,
                values: &u,
            }],
        );
        let path = Path::new("frame.vtu");
        let frame = parse_vtu(&text, path).unwrap();
        // The binary file (shared points, appended raw) reads back to the same frame.
        let binary = vtu_bytes_with(
            &f,
            &blocks,
            &INFO,
            1.25e-11,
            &[CellArray {
                name: "u",
                components: 3,
                values: &u,
            }],
            VtuEncoding::Binary,
        );
        assert_eq!(parse_vtu_bytes(&binary, path).unwrap(), frame);
        assert!(
            3 * binary.len() < 2 * text.len(),
            "{} vs {}",
            binary.len(),
            text.len()
        );
        let cut = &binary[..binary.len() - 100];
        let err = parse_vtu_bytes(cut, path).unwrap_err().to_string();
        assert!(
            err.contains("frame.vtu") && err.contains("past the data"),
            "{err}"
        );
        assert_eq!(frame.time, 1.25e-11);
        let (g, order) = frame.forest(Geometry::Axisymmetric, path).unwrap();
        assert_eq!(g.leaves(), f.leaves());
        assert_eq!(g.roots(), f.roots());
        assert!(
            order.iter().enumerate().all(|(i, &o)| i == o),
            "writer order is forest order"
        );
        let read = frame.cell_fields(Geometry::Axisymmetric, path).unwrap();
        let u0: Vec<f64> = (0..ncells).map(|c| u[3 * c]).collect();
        let u1: Vec<f64> = (0..ncells).map(|c| u[3 * c + 1]).collect();
        let direct = CellFields::from_blocks(
            &f,
            &blocks,
            &INFO,
            vec![("u_0".into(), u0), ("u_1".into(), u1)],
        )
        .unwrap();
        assert_eq!(read.names(), direct.names());
        for k in 0..read.names().len() {
            assert_eq!(
                read.cell_values(k),
                direct.cell_values(k),
                "{}",
                read.names()[k]
            );
        }
        // A truncated file is refused with the file's name.
        let cut = &text[..text.len() / 2];
        let err = parse_vtu(cut, path).unwrap_err().to_string();
        assert!(err.contains("frame.vtu"), "{err}");
    }
}
