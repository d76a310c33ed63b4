//! Output files are well formed: the `.vtu` document is balanced XML whose arrays hold
//! one value per cell (values round-tripping exactly), `level` and `block` agree with
//! the mesh; the CSV has a header and one row per call with matching column counts;
//! no temporary file is left behind.

#[path = "solver_models/mod.rs"]
mod solver_models;

use onsager_runtime::io::{csv::CsvSeries, vtk};
use onsager_runtime::solver::{BoundaryKind, CellMesh, Domain, Geometry, Simulation};
use onsager_runtime::Model;
use solver_models::CahnHilliard;

fn mesh() -> CellMesh<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        base_cells: [4, 4],
        geometry: Geometry::Axisymmetric,
        boundary: [
            [BoundaryKind::Symmetry, BoundaryKind::Wall],
            [BoundaryKind::Wall; 2],
        ],
    };
    let leaves = d
        .base_leaves()
        .into_iter()
        .flat_map(|k| {
            if k.index == [1, 2] {
                k.children().collect::<Vec<_>>()
            } else {
                vec![k]
            }
        })
        .collect();
    CellMesh::new(d, leaves).unwrap()
}

/// Check tags nest properly; return the (name, body) of every `DataArray`.
fn parse(xml: &str) -> Vec<(String, String)> {
    let mut stack: Vec<String> = Vec::new();
    let mut arrays = Vec::new();
    let mut rest = xml;
    let mut body_start: Option<(String, usize)> = None;
    let base = xml.as_ptr() as usize;
    while let Some(i) = rest.find('<') {
        let j = rest[i..].find('>').expect("unterminated tag") + i;
        let tag = &rest[i + 1..j];
        let at = rest.as_ptr() as usize - base;
        if tag.starts_with('?') {
        } else if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop().as_deref(), Some(name), "mismatched </{name}>");
            if name == "DataArray" {
                let (n, s) = body_start.take().unwrap();
                arrays.push((n, xml[s..at + i].to_string()));
            }
        } else {
            let name = tag.split_whitespace().next().unwrap().to_string();
            if !tag.ends_with('/') {
                if name == "DataArray" {
                    let n = tag
                        .split("Name=\"")
                        .nth(1)
                        .map(|s| s.split('"').next().unwrap().to_string())
                        .unwrap_or_default();
                    body_start = Some((n, at + j + 1));
                }
                stack.push(name);
            }
        }
        rest = &rest[j + 1..];
    }
    assert!(stack.is_empty(), "unclosed tags {stack:?}");
    arrays
}

#[test]
fn vtu_is_well_formed_and_exact() {
    let mesh = mesh();
    let model = CahnHilliard {
        w: 1.0,
        kappa: 1.0,
        l: 1.0,
    };
    let info = Model::<2>::info(&model);
    let state: Vec<f64> = (0..mesh.len())
        .map(|c| 0.1 + (c as f64).sqrt() / 7.0)
        .collect();
    let dir = std::env::temp_dir().join(format!("onsager-vtu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out_0001.vtu");
    vtk::write_vtu(&path, &mesh, info, &state, 0.25).unwrap();
    vtk::write_pvd(&dir.join("out.pvd"), &[(0.25, "out_0001.vtu".into())]).unwrap();
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names.len(),
        2,
        "only the two outputs, no temporary files: {names:?}"
    );
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.contains(&format!("NumberOfCells=\"{}\"", mesh.len())));
    let arrays = parse(&xml);
    let get = |n: &str| -> Vec<String> {
        arrays
            .iter()
            .find(|a| a.0 == n)
            .unwrap_or_else(|| panic!("no array {n}"))
            .1
            .split_whitespace()
            .map(String::from)
            .collect()
    };
    let c: Vec<f64> = get("c").iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(c.len(), mesh.len());
    assert!(c
        .iter()
        .zip(&state)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let level: Vec<u8> = get("level").iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(
        level,
        mesh.leaves.iter().map(|k| k.level).collect::<Vec<_>>()
    );
    let block: Vec<usize> = get("block").iter().map(|s| s.parse().unwrap()).collect();
    assert!(block.iter().all(|&b| b < 16));
    assert_eq!(block.iter().filter(|&&b| b == 2 * 4 + 1).count(), 4);
    assert_eq!(get("connectivity").len(), 4 * mesh.len());
    assert_eq!(get("types").len(), mesh.len());
    let pts: Vec<f64> = arrays
        .iter()
        .find(|a| a.0.is_empty() && a.1.split_whitespace().count() == 12 * mesh.len())
        .expect("points array")
        .1
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    // Every quad's area equals its cell's h_r h_z.
    for (cell, p) in pts.chunks(12).enumerate() {
        let h = mesh.domain.cell_size(mesh.leaves[cell].level);
        assert!(((p[3] - p[0]) * (p[7] - p[4]) - h[0] * h[1]).abs() < 1e-15);
    }
    parse(&std::fs::read_to_string(dir.join("out.pvd")).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_rows_match_the_header() {
    let mesh = mesh();
    let model = CahnHilliard {
        w: 1.0,
        kappa: 1e-3,
        l: 1.0,
    };
    let state: Vec<f64> = mesh
        .centres
        .iter()
        .map(|x| 0.5 + 0.2 * (4.0 * x[1]).cos())
        .collect();
    let mut sim = Simulation::new(model, mesh, state).unwrap();
    let dir = std::env::temp_dir().join(format!("onsager-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("series.csv");
    let info = Model::<2>::info(&sim.model);
    let mut csv = CsvSeries::create(&path, info, 2).unwrap();
    let mut totals = Vec::new();
    for _ in 0..3 {
        let t = sim.totals();
        csv.write(&t).unwrap();
        totals.push(t);
        sim.advance(f64::INFINITY).unwrap();
    }
    drop(csv);
    let mut again = CsvSeries::append(&path, info, 2).unwrap();
    again.write(&sim.totals()).unwrap();
    assert!(
        CsvSeries::append(&path, info, 3).is_err(),
        "header mismatch must be refused"
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "time,step,dt,free_energy,total_c,cells_level_0,cells_level_1,cells_level_2"
    );
    assert_eq!(lines.len(), 5);
    for (i, l) in lines[1..4].iter().enumerate() {
        let cols: Vec<&str> = l.split(',').collect();
        assert_eq!(cols.len(), 8);
        assert_eq!(cols[0].parse::<f64>().unwrap(), totals[i].time);
        assert_eq!(cols[1].parse::<u64>().unwrap(), i as u64);
        assert_eq!(cols[3].parse::<f64>().unwrap(), totals[i].free_energy);
        assert_eq!(cols[4].parse::<f64>().unwrap(), totals[i].species[0].1);
        assert_eq!(&cols[5..], &["15", "4", "0"]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
