//! The binary `.vtu` frames (appended raw data, corner points shared within a leaf
//! block) read back by an independent reader, the `vtkio` crate: on adapted forests
//! in 2D (quads) and 3D (hexahedra) every cell's corners are its `cell_lo`/`cell_hi`,
//! every cell array holds the same bits as the blocks (fields, dependent fields, a
//! 3-component array, `level`, `block`), and the ASCII twin reads back to the same
//! arrays and cell corners through the same reader. The frame of a run split over
//! ranks — a `.pvtu` and one piece per rank — read by the same reader through the
//! `.pvtu` holds the whole frame's cells and values, in both encodings.

use onsager_runtime::io::vtk::{
    pvtu_string, vtu_piece_bytes, write_vtu_encoded, CellArray, VtuEncoding,
};
use onsager_runtime::mesh::{BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, Mark};
use onsager_runtime::model::{DependentInfo, FieldInfo, FieldKind, ModelInfo};
use vtkio::model::{Attribute, CellType, DataSet, Piece, VertexNumbers};

static FIELDS: [FieldInfo; 2] = [
    FieldInfo {
        name: "phi_L",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "x_A",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
];
static DEPENDENT: [DependentInfo; 1] = [DependentInfo {
    name: "x_C",
    kind: FieldKind::Species,
    constant: 1.0,
    terms: &[(-1.0, 1)],
}];
static INFO: ModelInfo = ModelInfo {
    name: "two-field",
    description: "",
    fields: &FIELDS,
    dependent: &DEPENDENT,
    params: &[],
    has_flow: false,
    equations: &[],
    stats: &[],
    derive_seconds: 0.0,
};

/// An adapted forest (two passes of refinement) and values with every digit.
fn forest<const D: usize>() -> (Forest<D>, Vec<BlockData<D>>) {
    let domain = Domain {
        lo: [0.5e-9; D],
        hi: std::array::from_fn(|a| 40e-9 + 10e-9 * a as f64),
        boundaries: [[Boundary::Wall; 2]; D],
        geometry: Geometry::Cartesian,
    };
    let mut f = Forest::uniform(domain, [2; D], BlockLayout::new(4), 0).unwrap();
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
    let blocks = f
        .ids()
        .map(|id| {
            let g = f.geometry(id);
            let mut b = BlockData::zeros(layout, 2);
            for c in layout.interior().iter() {
                let x = g.cell_centre(c);
                b.set(0, c, (x[0] * 1e8).sin() / 3.0);
                b.set(1, c, (x[D - 1] * 7e7).cos().abs() / 7.0);
            }
            b
        })
        .collect();
    (f, blocks)
}

/// What the independent reader sees: cell corners (lo, hi) and the cell arrays.
struct Read {
    lo: Vec<Vec<f64>>,
    hi: Vec<Vec<f64>>,
    types: Vec<CellType>,
    arrays: Vec<(String, usize, Vec<f64>)>,
}

fn read_with_vtkio(path: &std::path::Path, d: usize) -> Read {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio: {e:?}"));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an unstructured grid");
    };
    let [Piece::Inline(piece)] = &pieces[..] else {
        panic!("one inline piece");
    };
    read_piece(piece, d)
}

/// The cells of a `.pvtu` and its pieces, loaded by vtkio, in piece order.
fn read_pieces_with_vtkio(path: &std::path::Path, d: usize) -> Read {
    let mut vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio: {e:?}"));
    vtk.load_all_pieces()
        .unwrap_or_else(|e| panic!("vtkio pieces: {e:?}"));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an unstructured grid");
    };
    let mut whole: Option<Read> = None;
    for p in &pieces {
        let Piece::Inline(piece) = p else {
            panic!("a piece not loaded");
        };
        let r = read_piece(piece, d);
        match whole.as_mut() {
            None => whole = Some(r),
            Some(w) => {
                w.lo.extend(r.lo);
                w.hi.extend(r.hi);
                w.types.extend(r.types);
                for (a, b) in w.arrays.iter_mut().zip(r.arrays) {
                    assert_eq!((&a.0, a.1), (&b.0, b.1), "the pieces' arrays");
                    a.2.extend(b.2);
                }
            }
        }
    }
    whole.expect("pieces")
}

fn read_piece(piece: &vtkio::model::UnstructuredGridPiece, d: usize) -> Read {
    let points: Vec<f64> = piece.points.clone().cast_into().unwrap();
    let VertexNumbers::XML {
        connectivity,
        offsets,
    } = &piece.cells.cell_verts
    else {
        panic!("XML cells");
    };
    let corners = 1usize << d;
    assert_eq!(offsets.len(), piece.cells.types.len());
    assert!(offsets
        .iter()
        .enumerate()
        .all(|(c, &o)| o as usize == (c + 1) * corners));
    // The corners 0 and (in VTK order) the one opposite: (hi, hi[, hi]).
    let far = match d {
        1 => 1,
        2 => 2,
        _ => 6,
    };
    let point = |c: usize, k: usize| {
        let p = connectivity[c * corners + k] as usize;
        points[3 * p..3 * p + d].to_vec()
    };
    let n = offsets.len();
    let arrays = piece
        .data
        .cell
        .iter()
        .map(|a| match a {
            Attribute::DataArray(a) => {
                let components = match a.elem {
                    vtkio::model::ElementType::Scalars { num_comp, .. } => num_comp as usize,
                    vtkio::model::ElementType::Vectors => 3,
                    vtkio::model::ElementType::Generic(n) => n as usize,
                    ref other => panic!("element type {other:?}"),
                };
                (
                    a.name.clone(),
                    components,
                    a.data.clone().cast_into().unwrap(),
                )
            }
            Attribute::Field { name, .. } => panic!("field {name}"),
        })
        .collect();
    Read {
        lo: (0..n).map(|c| point(c, 0)).collect(),
        hi: (0..n).map(|c| point(c, far)).collect(),
        types: piece.cells.types.clone(),
        arrays,
    }
}

fn round_trip<const D: usize>(cell_type: CellType) {
    let (f, blocks) = forest::<D>();
    let layout = f.layout();
    let ncells = f.len() * layout.interior_cells();
    let u: Vec<f64> = (0..3 * ncells).map(|k| (k as f64).sqrt() * 1e-3).collect();
    let extra = [CellArray {
        name: "u",
        components: 3,
        values: &u,
    }];
    let dir = std::env::temp_dir().join(format!("onsager-vtu-{D}d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let read = |encoding: VtuEncoding| {
        let path = dir.join(format!("{encoding:?}.vtu"));
        write_vtu_encoded(&path, &f, &blocks, &INFO, 2.5e-11, &extra, encoding).unwrap();
        (
            read_with_vtkio(&path, D),
            std::fs::metadata(&path).unwrap().len(),
        )
    };
    let (binary, binary_size) = read(VtuEncoding::Binary);
    let (ascii, ascii_size) = read(VtuEncoding::Ascii);
    eprintln!("{D}D, {ncells} cells: binary {binary_size} B, ascii {ascii_size} B");
    assert!(binary_size < ascii_size);
    let cells: Vec<_> = f
        .ids()
        .flat_map(|id| layout.interior().iter().map(move |c| (id, c)))
        .collect();
    assert_eq!(binary.types, vec![cell_type; ncells]);
    for (k, &(id, c)) in cells.iter().enumerate() {
        let g = f.geometry(id);
        assert_eq!(binary.lo[k], g.cell_lo(c).to_vec(), "cell {k}");
        assert_eq!(binary.hi[k], g.cell_hi(c).to_vec(), "cell {k}");
    }
    let column = |k: usize| -> Vec<f64> {
        cells
            .iter()
            .map(|&(id, c)| blocks[id.0].get(k, c))
            .collect()
    };
    let expected: Vec<(String, usize, Vec<f64>)> = vec![
        ("phi_L".into(), 1, column(0)),
        ("x_A".into(), 1, column(1)),
        ("x_C".into(), 1, column(1).iter().map(|x| 1.0 - x).collect()),
        ("u".into(), 3, u.clone()),
        (
            "level".into(),
            1,
            cells
                .iter()
                .map(|&(id, _)| f64::from(f.key(id).level))
                .collect(),
        ),
        (
            "block".into(),
            1,
            cells.iter().map(|&(id, _)| id.0 as f64).collect(),
        ),
    ];
    assert_eq!(binary.arrays, expected);
    // The slow twin: same arrays, same cell corners, through the same reader.
    assert_eq!(ascii.arrays, binary.arrays);
    assert_eq!((ascii.lo, ascii.hi), (binary.lo, binary.hi));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn binary_quads_read_back_by_vtkio() {
    round_trip::<2>(CellType::Quad);
}

#[test]
fn binary_hexahedra_read_back_by_vtkio() {
    round_trip::<3>(CellType::Hexahedron);
}

/// The whole frame against the frame in `parts` pieces of consecutive leaves
/// (uneven: the cut after the first leaf, then halves).
fn pieces_equal_whole<const D: usize>() {
    let (f, blocks) = forest::<D>();
    let per_block = f.layout().interior_cells();
    let ncells = f.len() * per_block;
    let u: Vec<f64> = (0..3 * ncells).map(|k| (k as f64).cbrt() * 1e-3).collect();
    let dir = std::env::temp_dir().join(format!("onsager-pvtu-{D}d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let half = 1 + (f.len() - 1) / 2;
    let ranges = [0..1, 1..half, half..f.len()];
    for encoding in [VtuEncoding::Binary, VtuEncoding::Ascii] {
        let whole = dir.join(format!("whole_{encoding:?}.vtu"));
        let extra = [CellArray {
            name: "u",
            components: 3,
            values: &u,
        }];
        write_vtu_encoded(&whole, &f, &blocks, &INFO, 2.5e-11, &extra, encoding).unwrap();
        let mut names = Vec::new();
        for (r, leaves) in ranges.iter().enumerate() {
            let name = format!("frame_{encoding:?}_{r}.vtu");
            let cells = leaves.start * per_block..leaves.end * per_block;
            let extra = [CellArray {
                name: "u",
                components: 3,
                values: &u[3 * cells.start..3 * cells.end],
            }];
            let bytes = vtu_piece_bytes(
                &f,
                leaves.clone(),
                &blocks[leaves.clone()],
                &INFO,
                2.5e-11,
                &extra,
                encoding,
            );
            std::fs::write(dir.join(&name), bytes).unwrap();
            names.push(name);
        }
        let index = dir.join(format!("frame_{encoding:?}.pvtu"));
        std::fs::write(&index, pvtu_string(&INFO, &[("u", 3)], &names)).unwrap();
        let (a, b) = (
            read_with_vtkio(&whole, D),
            read_pieces_with_vtkio(&index, D),
        );
        assert_eq!((a.lo, a.hi), (b.lo, b.hi), "{D}D {encoding:?}: corners");
        assert_eq!(a.types, b.types, "{D}D {encoding:?}: cell types");
        assert_eq!(a.arrays, b.arrays, "{D}D {encoding:?}: arrays");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quad_pieces_read_back_as_the_whole_frame() {
    pieces_equal_whole::<2>();
}

#[test]
fn hexahedron_pieces_read_back_as_the_whole_frame() {
    pieces_equal_whole::<3>();
}
