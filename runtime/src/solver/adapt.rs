//! Regridding of a leaf set: cells flagged by refinement indicators (an interface band
//! of the phase fields and a gradient indicator `h |∇ψ|`, dilated by a buffer of
//! cells) are split, complete sibling groups with no flagged member are merged, the
//! result is made 2:1 balanced across faces, and data are moved conservatively:
//! a new cell inside an old one takes the old cell's limited linear reconstruction at
//! its volume centroid, `ψ_p + Σ_a s_a (x̄_child − x̄_p)_a` with `s_a` the minmod of the
//! one-sided differences (so the children's `Σ V ψ` equals the parent's, since
//! `Σ V_child x̄_child = V_p x̄_p`, and values stay within the neighbours' range); a new
//! cell covering old ones takes the volume-weighted mean of its descendants.

use super::cells::{CellKey, CellMesh, MeshError, Neighbour};
use crate::model::{FieldKind, ModelInfo};
use std::collections::BTreeSet;

/// When and how to refine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegridPolicy {
    /// Deepest level.
    pub max_level: u8,
    /// Refine where any phase field lies strictly inside `(band[0], band[1])`.
    pub band: [f64; 2],
    /// Refine where `h |∇ψ|` of any field exceeds this (none: no gradient indicator).
    pub gradient_threshold: Option<f64>,
    /// Cells of buffer added around flagged cells.
    pub buffer: usize,
}

/// Cells to refine: indicators then `buffer` rounds of dilation over face neighbours.
pub fn flag_cells<const D: usize>(
    mesh: &CellMesh<D>,
    info: &ModelInfo,
    u: &[f64],
    grad: &[[f64; D]],
    policy: &RegridPolicy,
) -> Result<Vec<bool>, MeshError> {
    let n = info.fields.len();
    let mut flag: Vec<bool> = (0..mesh.len())
        .map(|c| {
            let h = mesh.domain.cell_size(mesh.leaves[c].level);
            (0..n).any(|k| {
                let v = u[c * n + k];
                let band = info.fields[k].kind == FieldKind::Phase
                    && v > policy.band[0]
                    && v < policy.band[1];
                let steep = policy.gradient_threshold.is_some_and(|thr| {
                    let g2: f64 = (0..D).map(|a| (grad[c * n + k][a] * h[a]).powi(2)).sum();
                    g2.sqrt() > thr
                });
                band || steep
            })
        })
        .collect();
    for _ in 0..policy.buffer {
        let mut next = flag.clone();
        for face in &mesh.faces {
            let (a, b) = (face.lo as usize, face.hi as usize);
            if flag[a] || flag[b] {
                next[a] = true;
                next[b] = true;
            }
        }
        flag = next;
    }
    Ok(flag)
}

/// Face-neighbour keys of `key` on its own level (inside the domain, periodic wrap).
fn same_level_neighbours<const D: usize>(mesh: &CellMesh<D>, key: &CellKey<D>) -> Vec<CellKey<D>> {
    let mut v = Vec::new();
    for a in 0..D {
        for step in [-1i64, 1] {
            let n = mesh.domain.cells_along(a, key.level);
            let mut j = key.index[a] + step;
            if !(0..n).contains(&j) {
                if mesh.domain.boundary[a][0] == super::cells::BoundaryKind::Periodic {
                    j = j.rem_euclid(n);
                } else {
                    continue;
                }
            }
            let mut k = *key;
            k.index[a] = j;
            v.push(k);
        }
    }
    v
}

fn leaf_ancestor<const D: usize>(
    set: &BTreeSet<CellKey<D>>,
    key: &CellKey<D>,
) -> Option<CellKey<D>> {
    let mut k = *key;
    loop {
        if set.contains(&k) {
            return Some(k);
        }
        if k.level == 0 {
            return None;
        }
        k = k.parent();
    }
}

/// The new leaf set: split flagged cells (below `max_level`), merge unflagged complete
/// sibling groups, then split until 2:1 balanced across faces.
pub fn adapt_leaves<const D: usize>(
    mesh: &CellMesh<D>,
    flags: &[bool],
    max_level: u8,
) -> Result<Vec<CellKey<D>>, MeshError> {
    let mut set: BTreeSet<CellKey<D>> = BTreeSet::new();
    // Merge: a parent whose 2^D children are all unflagged leaves.
    let mut merged: BTreeSet<CellKey<D>> = BTreeSet::new();
    for (c, k) in mesh.leaves.iter().enumerate() {
        if k.level == 0 || flags[c] || k.level > max_level {
            continue;
        }
        let p = k.parent();
        if merged.contains(&p) {
            continue;
        }
        let all = p.children().all(|ch| {
            mesh.cell_of(&ch)
                .is_some_and(|i| !flags[i as usize] || ch.level > max_level)
        });
        if all {
            // Do not merge next to a leaf finer than the children (it would break 2:1).
            let finer_nb = p.children().any(|ch| {
                let i = mesh.cell_of(&ch).unwrap() as usize;
                (0..D).any(|a| {
                    (0..2).any(|s| matches!(mesh.neighbour(i, a, s), Ok(Neighbour::Finer(_))))
                })
            });
            if !finer_nb {
                merged.insert(p);
            }
        }
    }
    for (c, k) in mesh.leaves.iter().enumerate() {
        if k.level > 0 && merged.contains(&k.parent()) {
            continue;
        }
        if flags[c] && k.level < max_level {
            set.extend(k.children());
        } else {
            set.insert(*k);
        }
    }
    set.extend(merged.iter().copied());
    // Balance: split any leaf with a face neighbour region two or more levels finer.
    loop {
        let mut split: Vec<CellKey<D>> = Vec::new();
        for k in &set {
            if k.level < 2 {
                continue;
            }
            // A leaf at level l needs every face neighbour at level ≥ l − 1: the
            // neighbour's ancestor at level l − 2, if a leaf, must split.
            for nb in same_level_neighbours(mesh, k) {
                let mut coarse = nb.parent().parent();
                loop {
                    if set.contains(&coarse) {
                        split.push(coarse);
                        break;
                    }
                    if coarse.level == 0 {
                        break;
                    }
                    coarse = coarse.parent();
                }
            }
        }
        if split.is_empty() {
            break;
        }
        for k in split {
            if set.remove(&k) {
                set.extend(k.children());
            }
        }
    }
    Ok(set.into_iter().collect())
}

/// Move cell-major data with `n` fields from `old` to the leaves of `new`
/// conservatively (see the module documentation).
pub fn transfer<const D: usize>(
    old: &CellMesh<D>,
    u: &[f64],
    n: usize,
    new: &CellMesh<D>,
) -> Vec<f64> {
    let old_set: BTreeSet<CellKey<D>> = old.leaves.iter().copied().collect();
    let mut out = vec![0.0; new.len() * n];
    for (c, k) in new.leaves.iter().enumerate() {
        let v = if let Some(a) = leaf_ancestor(&old_set, k) {
            let i = old.cell_of(&a).unwrap() as usize;
            let mut v = u[i * n..(i + 1) * n].to_vec();
            if a.level < k.level {
                let (xc, xp) = (old.domain.centroid(k), old.domain.centroid(&a));
                for axis in 0..D {
                    let (lo, dl) = old.side_sample(i, axis, 0).expect("old mesh is valid");
                    let (hi, dh) = old.side_sample(i, axis, 1).expect("old mesh is valid");
                    for (f, vf) in v.iter_mut().enumerate() {
                        let p = u[i * n + f];
                        let val = |s: &[(u32, f64)]| {
                            s.iter()
                                .map(|&(m, w)| w * u[m as usize * n + f])
                                .sum::<f64>()
                        };
                        let sl = (p - val(&lo)) / dl;
                        let sh = (val(&hi) - p) / dh;
                        let slope = if sl * sh <= 0.0 {
                            0.0
                        } else if sl.abs() < sh.abs() {
                            sl
                        } else {
                            sh
                        };
                        *vf += slope * (xc[axis] - xp[axis]);
                    }
                }
            }
            v
        } else {
            mean_of_descendants(old, u, n, k)
        };
        out[c * n..(c + 1) * n].copy_from_slice(&v);
    }
    out
}

fn mean_of_descendants<const D: usize>(
    old: &CellMesh<D>,
    u: &[f64],
    n: usize,
    key: &CellKey<D>,
) -> Vec<f64> {
    // Volume-weighted sums Σ V ψ over the old leaves inside `key`, divided by Σ V.
    let mut stack = vec![*key];
    let mut sum = vec![0.0; n];
    let mut vol = 0.0;
    while let Some(k) = stack.pop() {
        if let Some(i) = old.cell_of(&k) {
            let i = i as usize;
            let v = old.volumes[i];
            vol += v;
            for f in 0..n {
                sum[f] += v * u[i * n + f];
            }
        } else {
            let mut kids: Vec<_> = k.children().collect();
            kids.reverse();
            stack.extend(kids);
        }
    }
    sum.iter().map(|s| s / vol).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::cells::{BoundaryKind, Domain, Geometry};

    fn domain(geometry: Geometry) -> Domain<2> {
        Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            base_cells: [8, 8],
            geometry,
            boundary: [[BoundaryKind::Wall; 2]; 2],
        }
    }

    fn refine_all(g: Geometry, n: usize) -> f64 {
        let mut d = domain(g);
        d.base_cells = [n, n];
        let old = CellMesh::new(d, d.base_leaves()).unwrap();
        let lin = |x: [f64; 2]| 1.0 + 2.0 * x[0] - 0.5 * x[1];
        let u: Vec<f64> = old.centres.iter().map(|&x| lin(x)).collect();
        let leaves: Vec<_> = old
            .leaves
            .iter()
            .flat_map(|k| k.children().collect::<Vec<_>>())
            .collect();
        let new = CellMesh::new(d, leaves).unwrap();
        let v = transfer(&old, &u, 1, &new);
        let (m0, m1): (f64, f64) = (
            old.volumes.iter().zip(&u).map(|(a, b)| a * b).sum(),
            new.volumes.iter().zip(&v).map(|(a, b)| a * b).sum(),
        );
        assert!(((m1 - m0) / m0).abs() < 1e-14, "{g:?}: {m0} vs {m1}");
        let (lo, hi) = u
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(v.iter().all(|&x| x >= lo - 1e-14 && x <= hi + 1e-14));
        // Largest deviation from the linear field at the child centres, away from the
        // walls and (where the centroid offset h²/(12 r) is not O(h²)) the axis.
        let mut worst: f64 = 0.0;
        for (c, k) in new.leaves.iter().enumerate() {
            let p = k.parent().index;
            if p.iter().all(|&i| i >= 1 && i < n as i64 - 1) && new.centres[c][0] > 0.25 {
                worst = worst.max((v[c] - lin(new.centres[c])).abs());
            }
        }
        worst
    }

    /// Refining everything: totals are kept, values stay within bounds, and a linear
    /// field is reproduced away from the walls (the limiter keeps its slope): exactly
    /// in Cartesian geometry, and up to the centroid–centre offset `h²/(12 r)` in
    /// axisymmetric geometry (second order at a fixed distance from the axis).
    #[test]
    fn refinement_is_conservative_bounded_and_linear() {
        assert!(refine_all(Geometry::Cartesian, 8) < 1e-14);
        let (e8, e16) = (
            refine_all(Geometry::Axisymmetric, 8),
            refine_all(Geometry::Axisymmetric, 16),
        );
        assert!(
            e8 < 2.0 * (1.0f64 / 8.0).powi(2) / 12.0 / (1.5 / 8.0) * 2.0,
            "{e8}"
        );
        assert!((e8 / e16).log2() > 1.8, "{e8} {e16}");
    }
}
