//! VTK XML unstructured grids (`.vtu`, ASCII) of all leaf cells — quads in 2D, hexahedra
//! in 3D, lines in 1D — with cell data for every independent and dependent field,
//! the refinement `level` and the `block` (level-0 cell) id, and a `.pvd` collection
//! indexing the files by time for ParaView. Axisymmetric (r, z) is written as (x, y).

use super::write_atomic;
use crate::model::ModelInfo;
use crate::solver::CellMesh;
use std::fmt::Write;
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

/// The `.vtu` document of cell-major data `state` (`state[cell * n + k]`) at `time`.
pub fn vtu_string<const D: usize>(
    mesh: &CellMesh<D>,
    info: &ModelInfo,
    state: &[f64],
    time: f64,
) -> String {
    let n = info.fields.len();
    let corners = corner_offsets(D);
    let npts = mesh.len() * corners.len();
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
        "<Piece NumberOfPoints=\"{npts}\" NumberOfCells=\"{}\">",
        mesh.len()
    );
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for (c, key) in mesh.leaves.iter().enumerate() {
        let h = mesh.domain.cell_size(key.level);
        for off in &corners {
            let mut p = [0.0; 3];
            for a in 0..D {
                p[a] = mesh.centres[c][a] + (off[a] - 0.5) * h[a];
            }
            let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
        }
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n");
    s.push_str("<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in 0..mesh.len() {
        let ids: Vec<String> = (0..corners.len())
            .map(|i| (c * corners.len() + i).to_string())
            .collect();
        let _ = writeln!(s, "{}", ids.join(" "));
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for c in 0..mesh.len() {
        let _ = writeln!(s, "{}", (c + 1) * corners.len());
    }
    let cell_type = match D {
        1 => 3,
        2 => 9,
        _ => 12,
    };
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..mesh.len() {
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
            &mut (0..mesh.len()).map(|c| state[c * n + k].to_string()),
        );
    }
    for dep in info.dependent {
        array(
            dep.name,
            "Float64",
            &mut (0..mesh.len()).map(|c| dep.value(&state[c * n..(c + 1) * n]).to_string()),
        );
    }
    array(
        "level",
        "Int32",
        &mut mesh.leaves.iter().map(|k| k.level.to_string()),
    );
    array(
        "block",
        "Int32",
        &mut mesh
            .leaves
            .iter()
            .map(|k| mesh.domain.root_id(k).to_string()),
    );
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// Write the `.vtu` file atomically.
pub fn write_vtu<const D: usize>(
    path: &Path,
    mesh: &CellMesh<D>,
    info: &ModelInfo,
    state: &[f64],
    time: f64,
) -> std::io::Result<()> {
    write_atomic(path, vtu_string(mesh, info, state, time).as_bytes())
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
