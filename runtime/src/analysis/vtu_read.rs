//! Reading back the 2D `.vtu` frames that [`crate::io::vtk`] writes (ASCII
//! unstructured grids of every leaf block's interior cells in (block, cell) order,
//! 4 points per cell, the `TIME` field datum, one cell array per field and the
//! `level` and `block` arrays), and rebuilding from them the forest whose leaves
//! they are: a block's level and low corner give its key, the smallest and largest
//! points the domain, the level-0 block size the root counts. Only that writer's
//! layout is accepted; anything else is an error naming the file and what is wrong.

use std::path::Path;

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

/// Parse the text of a `.vtu` file (`path` for messages).
pub fn parse_vtu(text: &str, path: &Path) -> Result<VtuFrame, AnalysisError> {
    let mut lines = text.lines();
    let mut time = None;
    let mut ncells = None;
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut arrays = Vec::new();
    let mut in_cell_data = false;
    let number = |s: &str| -> Result<f64, AnalysisError> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(path, format!("`{s}` is not a number")))
    };
    while let Some(line) = lines.next() {
        let l = line.trim();
        if l.starts_with("<DataArray") && attribute(l, "Name") == Some("TIME") {
            let start = l.find('>').ok_or_else(|| bad(path, "bad TIME"))? + 1;
            let end = l
                .rfind("</DataArray>")
                .ok_or_else(|| bad(path, "bad TIME"))?;
            time = Some(number(&l[start..end])?);
        } else if l.starts_with("<Piece") {
            let n = attribute(l, "NumberOfCells").ok_or_else(|| bad(path, "no NumberOfCells"))?;
            ncells = Some(
                n.parse::<usize>()
                    .map_err(|_| bad(path, "bad NumberOfCells"))?,
            );
        } else if l.starts_with("<Points>") {
            let header = lines.next().unwrap_or("");
            if attribute(header, "NumberOfComponents") != Some("3") {
                return Err(bad(path, "points are not 3-component"));
            }
            for p in lines.by_ref() {
                let p = p.trim();
                if p.starts_with("</DataArray") {
                    break;
                }
                let v: Vec<&str> = p.split_whitespace().collect();
                if v.len() != 3 {
                    return Err(bad(path, format!("point `{p}`")));
                }
                points.push([number(v[0])?, number(v[1])?, number(v[2])?]);
            }
        } else if l.starts_with("<CellData") {
            in_cell_data = true;
        } else if l.starts_with("</CellData") {
            in_cell_data = false;
        } else if in_cell_data && l.starts_with("<DataArray") {
            let name = attribute(l, "Name").ok_or_else(|| bad(path, "unnamed array"))?;
            let components = attribute(l, "NumberOfComponents")
                .map(|c| {
                    c.parse::<usize>()
                        .map_err(|_| bad(path, "bad NumberOfComponents"))
                })
                .transpose()?
                .unwrap_or(1);
            let mut values = Vec::new();
            for v in lines.by_ref() {
                let v = v.trim();
                if v.starts_with("</DataArray") {
                    break;
                }
                for x in v.split_whitespace() {
                    values.push(number(x)?);
                }
            }
            arrays.push(VtuArray {
                name: name.to_string(),
                components,
                values,
            });
        }
    }
    let time = time.ok_or_else(|| bad(path, "no TIME field datum"))?;
    let ncells = ncells.ok_or_else(|| bad(path, "no <Piece>"))?;
    if points.len() != 4 * ncells {
        return Err(bad(
            path,
            format!(
                "{} points for {ncells} cells: not a 2D frame of quads",
                points.len()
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
    // Corner order of a VTK_QUAD: (lo, lo), (hi, lo), (hi, hi), (lo, hi).
    let lo = (0..ncells)
        .map(|c| [points[4 * c][0], points[4 * c][1]])
        .collect();
    let hi = (0..ncells)
        .map(|c| [points[4 * c + 2][0], points[4 * c + 2][1]])
        .collect();
    Ok(VtuFrame {
        time,
        lo,
        hi,
        arrays,
    })
}

/// Read and parse a `.vtu` file.
pub fn read_vtu(path: &Path) -> Result<VtuFrame, AnalysisError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    parse_vtu(&text, path)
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
    use crate::io::vtk::{vtu_string_with, CellArray};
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
