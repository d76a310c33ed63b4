//! Output files are well formed: the `.vtu` document is balanced XML whose arrays hold
//! one value per cell (values round-tripping exactly), `level` and `block` agree with
//! the forest; the CSV has a header and one row per call with matching column counts;
//! no temporary file is left behind.

#[path = "solver_models/mod.rs"]
mod solver_models;

use onsager_runtime::io::csv::{totals_columns, totals_values, CsvSeries};
use onsager_runtime::io::vtk;
use onsager_runtime::mesh::{BlockData, Forest, Geometry};
use onsager_runtime::solver::Simulation;
use onsager_runtime::ModelDescription;
use solver_models::{base_forest, refine_where, sample, unit_square, CahnHilliard};

/// 4 × 4 blocks of 4 × 4 cells with root block (1, 2) refined once.
fn forest() -> Forest<2> {
    let f = base_forest(unit_square(Geometry::Axisymmetric, false), [16, 16], 4);
    refine_where(&f, |x| {
        (x[0] - 0.375).abs() < 0.1 && (x[1] - 0.625).abs() < 0.1
    })
}

fn cells(f: &Forest<2>) -> usize {
    f.len() * f.layout().interior_cells()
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
    let f = forest();
    let model = CahnHilliard {
        w: 1.0,
        kappa: 1.0,
        l: 1.0,
    };
    let info = model.info();
    let ncells = cells(&f);
    let mut state: Vec<f64> = Vec::new();
    let blocks: Vec<BlockData<2>> = f
        .ids()
        .map(|_| {
            let mut b = BlockData::zeros(f.layout(), 1);
            for c in f.layout().interior().iter() {
                let v = 0.1 + (state.len() as f64).sqrt() / 7.0;
                b.set(0, c, v);
                state.push(v);
            }
            b
        })
        .collect();
    let dir = std::env::temp_dir().join(format!("onsager-vtu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out_0001.vtu");
    // The ASCII twin, parsed as text below (the binary default: tests/io_vtu.rs).
    vtk::write_vtu_encoded(&path, &f, &blocks, info, 0.25, &[], vtk::VtuEncoding::Ascii).unwrap();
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
    assert!(xml.contains(&format!("NumberOfCells=\"{ncells}\"")));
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
    assert_eq!(c.len(), ncells);
    assert!(c
        .iter()
        .zip(&state)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let level: Vec<u8> = get("level").iter().map(|s| s.parse().unwrap()).collect();
    let per_block = f.layout().interior_cells();
    assert_eq!(
        level,
        f.leaves()
            .iter()
            .flat_map(|k| std::iter::repeat_n(k.level, per_block))
            .collect::<Vec<_>>()
    );
    assert_eq!(f.len(), 15 + 4);
    assert_eq!(level.iter().filter(|&&l| l == 1).count(), 4 * per_block);
    let block: Vec<usize> = get("block").iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(
        block,
        (0..f.len())
            .flat_map(|b| std::iter::repeat_n(b, per_block))
            .collect::<Vec<_>>()
    );
    assert_eq!(get("connectivity").len(), 4 * ncells);
    assert_eq!(get("types").len(), ncells);
    let pts: Vec<f64> = arrays
        .iter()
        .find(|a| a.0.is_empty() && a.1.split_whitespace().count() == 12 * ncells)
        .expect("points array")
        .1
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    // Every quad's area equals its cell's h_r h_z, and the quads tile the domain.
    let mut area = 0.0;
    for (cell, p) in pts.chunks(12).enumerate() {
        let h = f.cell_size(f.leaves()[cell / per_block].level);
        assert!(((p[3] - p[0]) * (p[7] - p[4]) - h[0] * h[1]).abs() < 1e-15);
        area += (p[3] - p[0]) * (p[7] - p[4]);
    }
    assert!((area - 1.0).abs() < 1e-12);
    parse(&std::fs::read_to_string(dir.join("out.pvd")).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_rows_match_the_header() {
    let f = forest();
    let model = CahnHilliard {
        w: 1.0,
        kappa: 1e-3,
        l: 1.0,
    };
    let state = sample(&f, |x| 0.5 + 0.2 * (4.0 * x[1]).cos());
    let mut sim = Simulation::new(model, f, state).unwrap();
    let dir = std::env::temp_dir().join(format!("onsager-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("series.csv");
    let info = sim.model.info();
    let columns = totals_columns(info, 2);
    let mut csv = CsvSeries::create(&path, &columns).unwrap();
    let mut totals = Vec::new();
    for _ in 0..3 {
        let t = sim.totals();
        csv.write(&totals_values(&t, 3)).unwrap();
        totals.push(t);
        sim.advance(f64::INFINITY).unwrap();
    }
    drop(csv);
    let mut again = CsvSeries::append(&path, &columns).unwrap();
    assert!(
        again.write(&totals_values(&sim.totals(), 2)).is_err(),
        "a row of the wrong length must be refused"
    );
    again.write(&totals_values(&sim.totals(), 3)).unwrap();
    assert!(
        CsvSeries::append(&path, &totals_columns(info, 3)).is_err(),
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
        assert_eq!(&cols[5..], &["240", "64", "0"]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
