//! Nearest visible point: a small static kd-tree, so that snapping a round's
//! GMM samples onto a cloud of ~300-3,000 points costs microseconds, not a
//! linear scan per sample.
//!
//! The tree is implicit: points are permuted so that every range's middle
//! element is its splitting node (median on the axis of largest extent), the
//! left half below it and the right half above; no node structs, no pointers.

use glam::Vec3;

/// Ranges this short are scanned linearly (cheaper than more recursion).
const LEAF: usize = 8;

/// A static nearest-neighbour index over a point cloud.
#[derive(Clone, Debug)]
pub struct PointIndex {
    /// The points, permuted into tree order.
    points: Vec<Vec3>,
    /// `original[i]` is the caller's index of `points[i]`.
    original: Vec<usize>,
    /// The split axis of the node at each position (unused in leaves).
    axis: Vec<u8>,
}

impl PointIndex {
    /// Builds the index (O(n log n)); the points must be finite.
    pub fn new(points: &[Vec3]) -> Self {
        let mut items: Vec<(Vec3, usize)> = points.iter().copied().zip(0..).collect();
        let mut axis = vec![0u8; items.len()];
        build(&mut items, &mut axis);
        let (points, original) = items.into_iter().unzip();
        Self {
            points,
            original,
            axis,
        }
    }

    /// How many points are indexed.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the index holds no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The caller's index of the point nearest to `q` (the lowest index among
    /// exact ties), or `None` when the index is empty or `q` is not finite.
    pub fn nearest(&self, q: Vec3) -> Option<usize> {
        if self.points.is_empty() || !q.is_finite() {
            return None;
        }
        let mut best = (f32::INFINITY, usize::MAX);
        self.search(0, self.points.len(), q, &mut best);
        Some(best.1)
    }

    fn search(&self, lo: usize, hi: usize, q: Vec3, best: &mut (f32, usize)) {
        if hi - lo <= LEAF {
            for i in lo..hi {
                self.consider(i, q, best);
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        self.consider(mid, q, best);
        let ax = self.axis[mid] as usize;
        let diff = q[ax] - self.points[mid][ax];
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(near.0, near.1, q, best);
        // `<=` so that an exact tie on the far side still gets the chance to
        // win by lower index: the answer then does not depend on the layout.
        if diff * diff <= best.0 {
            self.search(far.0, far.1, q, best);
        }
    }

    fn consider(&self, i: usize, q: Vec3, best: &mut (f32, usize)) {
        let d = self.points[i].distance_squared(q);
        let id = self.original[i];
        if d < best.0 || (d == best.0 && id < best.1) {
            *best = (d, id);
        }
    }
}

fn build(items: &mut [(Vec3, usize)], axis: &mut [u8]) {
    if items.len() <= LEAF {
        return;
    }
    let (lo, hi) = items.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
    );
    let extent = hi - lo;
    let ax = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.0[ax].total_cmp(&b.0[ax]));
    axis[mid] = ax as u8;
    let (left, rest) = items.split_at_mut(mid);
    let (left_axis, rest_axis) = axis.split_at_mut(mid);
    build(left, left_axis);
    build(&mut rest[1..], &mut rest_axis[1..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(points: &[Vec3], q: Vec3) -> usize {
        let mut best = (f32::INFINITY, usize::MAX);
        for (i, p) in points.iter().enumerate() {
            let d = p.distance_squared(q);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    #[test]
    fn agrees_with_a_linear_scan() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for n in [1, 2, 7, 9, 100, 3000] {
            let pts: Vec<Vec3> = (0..n)
                .map(|_| Vec3::new(rng.random(), rng.random::<f32>() * 0.3, rng.random()))
                .collect();
            let index = PointIndex::new(&pts);
            assert_eq!(index.len(), n);
            for _ in 0..500 {
                let q = Vec3::new(rng.random(), rng.random(), rng.random()) * 1.4 - 0.2;
                let got = index.nearest(q).unwrap();
                let want = brute(&pts, q);
                assert_eq!(pts[got].distance_squared(q), pts[want].distance_squared(q));
            }
        }
    }

    #[test]
    fn ties_and_duplicates_resolve_to_the_lowest_index() {
        let pts = vec![Vec3::ONE; 40];
        let index = PointIndex::new(&pts);
        assert_eq!(index.nearest(Vec3::ZERO), Some(0));
        assert_eq!(PointIndex::new(&[]).nearest(Vec3::ZERO), None);
        assert_eq!(index.nearest(Vec3::NAN), None);
    }
}
