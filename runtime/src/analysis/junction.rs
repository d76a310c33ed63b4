//! The triple junction of three phase fields: the point where
//! `φ_a = φ_b = φ_c = 1/3`, i.e. the minimum of `R(x) = Σ_i (φ_i(x) − 1/3)²` with
//! `R = 0`, found to sub-cell accuracy on the bilinear interpolant of
//! [`CellFields`]; where no such point exists, the least-`R` point, reported with
//! its residual `R` and flagged inexact; and, given the previous frame's junction,
//! the candidate nearest to it, so that the junction does not jump between distant
//! candidates of similar residual.
//!
//! Per square of the finest lattice, `R` is minimised by Gauss–Newton on the three
//! residuals `φ_i − 1/3` (bilinear in the square's offsets), projected onto the
//! square. The squares searched are those where every `φ_i − 1/3` changes sign
//! among the corners (the only ones that can hold an exact point) and the squares
//! around every lattice node that is a local minimum of `R` with `R ≤` the
//! acceptance bound.

use super::fields::CellFields;

/// How the junction is searched and accepted.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JunctionSearch {
    /// A candidate is a junction only if `R ≤ max_residual` (default 0.02: each
    /// phase within about 0.1 of 1/3); beyond it there is no junction (before
    /// contact, or phases that do not meet).
    pub max_residual: f64,
    /// Candidates within this distance of the previous junction are preferred (m).
    pub track_radius: f64,
}

/// `R` at or below this is an exact junction (every `φ_i` within 1e-10 of 1/3).
pub const EXACT_RESIDUAL: f64 = 1e-20;

/// A triple junction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Junction {
    /// Position `(r, z)` or `(x, y)`.
    pub position: [f64; 2],
    /// `Σ_i (φ_i − 1/3)²` there.
    pub residual: f64,
    /// Whether `residual ≤` [`EXACT_RESIDUAL`].
    pub exact: bool,
    /// Whether it was chosen near the previous junction (false: no previous one,
    /// or none of the candidates lay within the tracking radius).
    pub tracked: bool,
}

/// A local minimiser of `R` in one lattice square.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    position: [f64; 2],
    residual: f64,
    /// `|∇φ_a × ∇φ_b|` (how transversally the first two phases cross).
    transversality: f64,
}

/// Gauss–Newton on `r_i(t, u) = bilinear(c_i) − 1/3` in `[0, 1]²` from the centre.
fn minimise_in_square(corners: &[[f64; 4]; 3]) -> ([f64; 2], f64) {
    let eval = |t: f64, u: f64| {
        let mut r = [0.0; 3];
        let mut j = [[0.0; 2]; 3];
        for (i, c) in corners.iter().enumerate() {
            let [v00, v10, v01, v11] = *c;
            r[i] = (1.0 - t) * (1.0 - u) * v00
                + t * (1.0 - u) * v10
                + (1.0 - t) * u * v01
                + t * u * v11
                - 1.0 / 3.0;
            j[i] = [
                (1.0 - u) * (v10 - v00) + u * (v11 - v01),
                (1.0 - t) * (v01 - v00) + t * (v11 - v10),
            ];
        }
        (r, j)
    };
    let res = |r: &[f64; 3]| r.iter().map(|x| x * x).sum::<f64>();
    let (mut t, mut u) = (0.5, 0.5);
    let (mut r, mut j) = eval(t, u);
    for _ in 0..40 {
        // Normal equations (JᵀJ) δ = −Jᵀ r, 2 × 2.
        let (mut a, mut b, mut c, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..3 {
            a += j[i][0] * j[i][0];
            b += j[i][0] * j[i][1];
            c += j[i][1] * j[i][1];
            g0 += j[i][0] * r[i];
            g1 += j[i][1] * r[i];
        }
        let det = a * c - b * b;
        if det.abs() <= 1e-300 {
            break;
        }
        let dt = -(c * g0 - b * g1) / det;
        let du = -(a * g1 - b * g0) / det;
        // Halve the projected step until R does not rise.
        let mut step = 1.0;
        let r0 = res(&r);
        let mut moved = false;
        for _ in 0..30 {
            let (tn, un) = (
                (t + step * dt).clamp(0.0, 1.0),
                (u + step * du).clamp(0.0, 1.0),
            );
            let (rn, jn) = eval(tn, un);
            if res(&rn) <= r0 {
                moved = (tn - t).abs() + (un - u).abs() > 1e-15;
                t = tn;
                u = un;
                r = rn;
                j = jn;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            break;
        }
    }
    ([t, u], res(&r))
}

/// Every candidate junction of the phases `phases` (field indices).
fn candidates(fields: &CellFields, phases: [usize; 3], search: &JunctionSearch) -> Vec<Candidate> {
    let (n, lo, h, _) = fields.lattice(phases[0]);
    let lattices = phases.map(|k| fields.lattice(k).3);
    let node = |k: usize, i: i64, j: i64| lattices[k][(j * n[0] + i) as usize];
    let residual = |i: i64, j: i64| {
        (0..3)
            .map(|k| (node(k, i, j) - 1.0 / 3.0).powi(2))
            .sum::<f64>()
    };
    let mut squares = std::collections::BTreeSet::new();
    for j in 0..n[1] - 1 {
        for i in 0..n[0] - 1 {
            let straddles = (0..3).all(|k| {
                let c = [
                    node(k, i, j),
                    node(k, i + 1, j),
                    node(k, i, j + 1),
                    node(k, i + 1, j + 1),
                ];
                let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                lo <= 1.0 / 3.0 && hi >= 1.0 / 3.0
            });
            if straddles {
                squares.insert((i, j));
            }
        }
    }
    for j in 0..n[1] {
        for i in 0..n[0] {
            let r = residual(i, j);
            if r > search.max_residual {
                continue;
            }
            let mut minimum = true;
            for dj in -1..=1 {
                for di in -1..=1 {
                    let (p, q) = (i + di, j + dj);
                    if (0..n[0]).contains(&p) && (0..n[1]).contains(&q) && residual(p, q) < r {
                        minimum = false;
                    }
                }
            }
            if minimum {
                for (p, q) in [(i - 1, j - 1), (i, j - 1), (i - 1, j), (i, j)] {
                    if p >= 0 && q >= 0 && p < n[0] - 1 && q < n[1] - 1 {
                        squares.insert((p, q));
                    }
                }
            }
        }
    }
    squares
        .into_iter()
        .map(|(i, j)| {
            let corners = [0, 1, 2].map(|k| {
                [
                    node(k, i, j),
                    node(k, i + 1, j),
                    node(k, i, j + 1),
                    node(k, i + 1, j + 1),
                ]
            });
            let ([t, u], residual) = minimise_in_square(&corners);
            let position = [
                lo[0] + (i as f64 + 0.5 + t) * h[0],
                lo[1] + (j as f64 + 0.5 + u) * h[1],
            ];
            let ga = fields.gradient(phases[0], position);
            let gb = fields.gradient(phases[1], position);
            Candidate {
                position,
                residual,
                transversality: (ga[0] * gb[1] - ga[1] * gb[0]).abs(),
            }
        })
        .collect()
}

/// The triple junction of the three phase fields `phases` (indices into `fields`)
/// among the acceptable candidates (`R ≤ max_residual`): an exact point
/// (φ_i = 1/3 for all three) wherever one exists — with `previous`, the exact one
/// nearest it, however far the junction moved between two states; without, the one
/// where the first two phases cross most transversally. Where none is exact, the
/// least-`R` candidate, tracked: with `previous`, the nearest within `track_radius`
/// of it, so that the fallback does not jump between distant near-misses. `tracked`
/// says the choice was made within `track_radius` of `previous`. `None` when no
/// candidate is acceptable.
pub fn find_junction(
    fields: &CellFields,
    phases: [usize; 3],
    previous: Option<[f64; 2]>,
    search: &JunctionSearch,
) -> Option<Junction> {
    let all: Vec<Candidate> = candidates(fields, phases, search)
        .into_iter()
        .filter(|c| c.residual <= search.max_residual)
        .collect();
    let junction = |c: &Candidate, tracked: bool| Junction {
        position: c.position,
        residual: c.residual,
        exact: c.residual <= EXACT_RESIDUAL,
        tracked,
    };
    let distance = |c: &Candidate, p: [f64; 2]| (c.position[0] - p[0]).hypot(c.position[1] - p[1]);
    let exact: Vec<&Candidate> = all
        .iter()
        .filter(|c| c.residual <= EXACT_RESIDUAL)
        .collect();
    match previous {
        Some(p) if !exact.is_empty() => exact
            .into_iter()
            .min_by(|a, b| distance(a, p).total_cmp(&distance(b, p)))
            .map(|c| junction(c, distance(c, p) <= search.track_radius)),
        None if !exact.is_empty() => exact
            .into_iter()
            .max_by(|a, b| a.transversality.total_cmp(&b.transversality))
            .map(|c| junction(c, false)),
        Some(p) => all
            .iter()
            .filter(|c| distance(c, p) <= search.track_radius)
            .min_by(|a, b| distance(a, p).total_cmp(&distance(b, p)))
            .or_else(|| all.iter().min_by(|a, b| a.residual.total_cmp(&b.residual)))
            .map(|c| junction(c, distance(c, p) <= search.track_radius)),
        None => all
            .iter()
            .min_by(|a, b| a.residual.total_cmp(&b.residual))
            .map(|c| junction(c, false)),
    }
}
