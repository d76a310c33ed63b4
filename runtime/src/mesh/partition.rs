//! The partition of a forest's leaves over ranks: contiguous ranges of the
//! Morton-ordered leaves (so each part is a compact piece of the space-filling curve),
//! cut where the prefix sums of the leaves' weights cross the multiples `p W / P` of
//! the mean; the imbalance `max_p W_p / (W / P)`; the owners a regridded forest
//! inherits from the old one's partition; and the rule that repartitions when the
//! inherited imbalance passes a threshold.
//!
//! Cutting part `p` at the first leaf `k_p` with `Σ_{i<k_p} w_i ≥ p W / P` bounds
//! every part by `W / P + max_i w_i`: part `p` ends at `k_{p+1}`, whose predecessor
//! prefix is still below `(p + 1) W / P`, and starts at a prefix of at least
//! `p W / P`. The comparisons are made in integers (`P Σ w ≥ p W`, in `u128`), so
//! the cut is exact and the same on every rank.

use super::forest::Forest;
use std::ops::Range;

/// Contiguous ranges of leaf ids, one per rank, covering `0..leaves` in order (some
/// possibly empty when there are fewer leaves than ranks).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Partition {
    ranges: Vec<Range<usize>>,
}

/// Why a list of ranges is not a partition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PartitionError {
    /// No part at all.
    NoParts,
    /// Part `part` does not start where part `part - 1` ends (or at 0).
    Gap {
        /// The part.
        part: usize,
        /// Where it should start.
        expected: usize,
        /// Where it starts.
        found: usize,
    },
    /// The ranges end at `covered`, not at the number of leaves.
    Coverage {
        /// Where the last range ends.
        covered: usize,
        /// Number of leaves.
        leaves: usize,
    },
}

impl std::fmt::Display for PartitionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PartitionError::NoParts => write!(f, "a partition needs at least one part"),
            PartitionError::Gap {
                part,
                expected,
                found,
            } => write!(
                f,
                "part {part} starts at leaf {found}, not at {expected} where the previous ends"
            ),
            PartitionError::Coverage { covered, leaves } => write!(
                f,
                "the parts cover leaves 0..{covered}, not the forest's 0..{leaves}"
            ),
        }
    }
}

impl std::error::Error for PartitionError {}

impl Partition {
    /// The ranges as given, checked to be contiguous, in order and to cover
    /// `0..leaves`.
    pub fn from_ranges(ranges: Vec<Range<usize>>, leaves: usize) -> Result<Self, PartitionError> {
        if ranges.is_empty() {
            return Err(PartitionError::NoParts);
        }
        let mut expected = 0;
        for (part, r) in ranges.iter().enumerate() {
            if r.start != expected || r.end < r.start {
                return Err(PartitionError::Gap {
                    part,
                    expected,
                    found: r.start,
                });
            }
            expected = r.end;
        }
        if expected != leaves {
            return Err(PartitionError::Coverage {
                covered: expected,
                leaves,
            });
        }
        Ok(Partition { ranges })
    }

    /// `parts` contiguous ranges balanced by `weights` (one per leaf, in leaf
    /// order): part `p` starts at the first leaf whose preceding weights sum to at
    /// least `p W / P` (module documentation), so every part weighs at most
    /// `W / P + max w`.
    ///
    /// # Panics
    /// If `parts == 0`.
    pub fn balanced(weights: &[u64], parts: usize) -> Self {
        assert!(parts > 0, "a partition needs at least one part");
        let total: u128 = weights.iter().map(|&w| w as u128).sum();
        let p_count = parts as u128;
        let mut starts = Vec::with_capacity(parts + 1);
        let mut prefix: u128 = 0;
        let mut k = 0;
        for p in 0..parts as u128 {
            // The first k with P · Σ_{i<k} w_i ≥ p W.
            while k < weights.len() && p_count * prefix < p * total {
                prefix += weights[k] as u128;
                k += 1;
            }
            starts.push(k);
        }
        starts.push(weights.len());
        Partition {
            ranges: starts.windows(2).map(|w| w[0]..w[1]).collect(),
        }
    }

    /// [`Partition::balanced`] by the interior cells of each leaf: `n^D` for every
    /// leaf of one forest (its blocks share one layout), so the cut balances the
    /// number of leaves.
    pub fn by_cells<const D: usize>(forest: &Forest<D>, parts: usize) -> Self {
        Self::balanced(&cell_weights(forest), parts)
    }

    /// The owners a regridded forest `new` inherits from `old` partitioned by
    /// `self`: a leaf kept or refined stays with the owner of the old leaf covering
    /// it, a coarsened family goes to the owner of its first child. The old owners
    /// increase along the Morton order and the new leaves follow the old ones in
    /// that order, so the inherited owners are again contiguous ranges.
    ///
    /// # Panics
    /// If `self` does not partition `old`'s leaves.
    pub fn inherited<const D: usize>(&self, old: &Forest<D>, new: &Forest<D>) -> Self {
        assert_eq!(self.leaves(), old.len(), "a partition of the old forest");
        let mut counts = vec![0usize; self.parts()];
        for key in new.leaves() {
            let source = match old.covering(key) {
                Some(id) => id.0,
                None => old.descendants(key).start,
            };
            counts[self.owner(source)] += 1;
        }
        let mut start = 0;
        let ranges = counts
            .into_iter()
            .map(|c| {
                let r = start..start + c;
                start += c;
                r
            })
            .collect();
        Partition { ranges }
    }

    /// Number of parts (ranks).
    pub fn parts(&self) -> usize {
        self.ranges.len()
    }

    /// Number of leaves partitioned.
    pub fn leaves(&self) -> usize {
        self.ranges.last().map_or(0, |r| r.end)
    }

    /// The leaf ids of part `p`.
    pub fn range(&self, p: usize) -> Range<usize> {
        self.ranges[p].clone()
    }

    /// Every part's range, in rank order.
    pub fn ranges(&self) -> &[Range<usize>] {
        &self.ranges
    }

    /// The part owning leaf `leaf` (the last non-empty range starting at or before
    /// it).
    ///
    /// # Panics
    /// If `leaf` is not a partitioned leaf.
    pub fn owner(&self, leaf: usize) -> usize {
        assert!(leaf < self.leaves(), "leaf {leaf} outside the partition");
        // Ranges are contiguous and ordered: the owner is the last part whose start
        // is ≤ leaf and whose range contains it (empty parts are skipped).
        let p = self.ranges.partition_point(|r| r.end <= leaf);
        debug_assert!(self.ranges[p].contains(&leaf));
        p
    }

    /// `W_p = Σ_{i ∈ part p} w_i` for every part.
    pub fn part_weights(&self, weights: &[u64]) -> Vec<u64> {
        assert_eq!(weights.len(), self.leaves(), "one weight per leaf");
        self.ranges
            .iter()
            .map(|r| weights[r.clone()].iter().sum())
            .collect()
    }

    /// The imbalance `max_p W_p / (W / P)` (1 when perfectly balanced; 1 for a
    /// weightless forest).
    pub fn imbalance(&self, weights: &[u64]) -> f64 {
        let parts = self.part_weights(weights);
        let total: u64 = parts.iter().sum();
        if total == 0 {
            return 1.0;
        }
        let max = *parts.iter().max().expect("at least one part");
        max as f64 * self.parts() as f64 / total as f64
    }
}

/// The interior cells of every leaf, in leaf order (`n^D` each).
pub fn cell_weights<const D: usize>(forest: &Forest<D>) -> Vec<u64> {
    vec![forest.layout().interior_cells() as u64; forest.len()]
}

/// When a regrid is followed by a repartition: when the inherited partition's
/// imbalance exceeds `threshold` and the balanced cut lowers it (a forest of fewer
/// leaves than ranks, or of one heavy leaf, may not be improvable).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RepartitionRule {
    /// The largest imbalance `max_p W_p / (W / P)` left alone (≥ 1).
    pub threshold: f64,
}

impl Default for RepartitionRule {
    /// Repartition when the heaviest part carries 10 % more than the mean.
    fn default() -> Self {
        RepartitionRule { threshold: 1.1 }
    }
}

impl RepartitionRule {
    /// The partition to use after a regrid: `inherited` if its imbalance is within
    /// the threshold or the balanced cut is no better, else the balanced cut.
    pub fn decide(&self, inherited: &Partition, weights: &[u64]) -> Partition {
        let now = inherited.imbalance(weights);
        if now <= self.threshold {
            return inherited.clone();
        }
        let balanced = Partition::balanced(weights, inherited.parts());
        if balanced.imbalance(weights) < now {
            balanced
        } else {
            inherited.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{BlockLayout, Boundary, Domain, Geometry, Mark};

    /// A seeded linear congruential sequence (Knuth's MMIX constants).
    fn lcg(seed: u64) -> impl FnMut() -> u64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 33
        }
    }

    fn check_cover(p: &Partition, leaves: usize) {
        assert_eq!(p.leaves(), leaves);
        let mut next = 0;
        for r in p.ranges() {
            assert_eq!(r.start, next, "contiguous: {:?}", p.ranges());
            next = r.end;
        }
        assert_eq!(next, leaves);
        // Every leaf has exactly one owner, and owners increase along the leaves.
        let mut last = 0;
        for leaf in 0..leaves {
            let o = p.owner(leaf);
            assert!(p.range(o).contains(&leaf));
            assert!(o >= last);
            last = o;
        }
    }

    #[test]
    fn balanced_parts_cover_every_leaf_once_within_the_bound() {
        let mut rnd = lcg(42);
        for case in 0..400 {
            let leaves = (rnd() % 60) as usize;
            let parts = 1 + (rnd() % 7) as usize;
            let weights: Vec<u64> = (0..leaves)
                .map(|_| match case % 3 {
                    0 => 64,
                    1 => 1 + rnd() % 1000,
                    _ => rnd() % 4 * (rnd() % 500),
                })
                .collect();
            let p = Partition::balanced(&weights, parts);
            assert_eq!(p.parts(), parts);
            check_cover(&p, leaves);
            // max_p W_p ≤ W / P + max w, in integers: P max_p W_p ≤ W + P max w.
            let total: u64 = weights.iter().sum();
            let wmax = weights.iter().copied().max().unwrap_or(0);
            for (part, wp) in p.part_weights(&weights).into_iter().enumerate() {
                assert!(
                    parts as u64 * wp <= total + parts as u64 * wmax,
                    "case {case}: part {part} weighs {wp}, mean {} + largest {wmax}",
                    total as f64 / parts as f64
                );
            }
            // Deterministic: the same input cuts the same.
            assert_eq!(p, Partition::balanced(&weights, parts));
        }
    }

    #[test]
    fn equal_weights_cut_into_near_equal_counts() {
        // 10 leaves in 3 parts: cuts at the first prefix ≥ 10/3 and ≥ 20/3.
        let p = Partition::balanced(&[5; 10], 3);
        assert_eq!(p.ranges(), &[0..4, 4..7, 7..10]);
        assert!((p.imbalance(&[5; 10]) - 1.2).abs() < 1e-15);
        // Fewer leaves than parts: the trailing parts are empty.
        let q = Partition::balanced(&[1, 1], 4);
        assert_eq!(q.ranges(), &[0..1, 1..1, 1..2, 2..2]);
        assert_eq!(q.owner(0), 0);
        assert_eq!(q.owner(1), 2);
    }

    #[test]
    fn from_ranges_rejects_gaps_and_short_covers() {
        assert!(Partition::from_ranges(vec![0..2, 2..5], 5).is_ok());
        assert_eq!(
            Partition::from_ranges(vec![0..2, 3..5], 5),
            Err(PartitionError::Gap {
                part: 1,
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            Partition::from_ranges(std::iter::once(0..2).collect(), 5),
            Err(PartitionError::Coverage {
                covered: 2,
                leaves: 5
            })
        );
        assert_eq!(
            Partition::from_ranges(vec![], 0),
            Err(PartitionError::NoParts)
        );
    }

    fn domain() -> Domain<2> {
        Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            boundaries: [[Boundary::Wall; 2]; 2],
            geometry: Geometry::Cartesian,
        }
    }

    #[test]
    fn inherited_owners_follow_refinement_and_coarsening() {
        let old = Forest::uniform(domain(), [2, 2], BlockLayout::new(8), 1).unwrap();
        let part = Partition::by_cells(&old, 3);
        // Refine the first leaf of the last part, coarsen the first family.
        let mut marks = vec![Mark::Keep; old.len()];
        marks[..4].fill(Mark::Coarsen);
        let refined = part.range(2).start;
        marks[refined] = Mark::Refine;
        let new = old.adapt(&marks);
        let inh = part.inherited(&old, &new);
        check_cover(&inh, new.len());
        for (i, key) in new.leaves().iter().enumerate() {
            let source = match old.covering(key) {
                Some(id) => id.0,
                None => old.descendants(key).start,
            };
            assert_eq!(inh.owner(i), part.owner(source), "leaf {key:?}");
        }
        // Part 2 keeps its other four leaves and gains the refined leaf's four
        // children (no balance refinement: nothing else is at level 2).
        assert_eq!(part.range(2).len(), 5);
        assert_eq!(inh.range(2).len(), 8);
    }

    #[test]
    fn the_rule_repartitions_only_past_the_threshold() {
        let rule = RepartitionRule { threshold: 1.25 };
        let w = vec![1u64; 12];
        // 6/4/2 leaves: imbalance 6 / 4 = 1.5 > 1.25 → balanced 4/4/4.
        let skewed = Partition::from_ranges(vec![0..6, 6..10, 10..12], 12).unwrap();
        assert!((skewed.imbalance(&w) - 1.5).abs() < 1e-15);
        assert_eq!(rule.decide(&skewed, &w).ranges(), &[0..4, 4..8, 8..12]);
        // 5/4/3: imbalance 1.25, within the threshold → kept.
        let mild = Partition::from_ranges(vec![0..5, 5..9, 9..12], 12).unwrap();
        assert_eq!(rule.decide(&mild, &w), mild);
        // One heavy leaf: no cut does better, so the partition is kept.
        let heavy = vec![100, 1, 1];
        let p = Partition::from_ranges(vec![0..1, 1..2, 2..3], 3).unwrap();
        assert!(p.imbalance(&heavy) > 2.0);
        assert_eq!(rule.decide(&p, &heavy), p);
    }
}
