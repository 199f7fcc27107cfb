//! Poisson-disk points in a rectangle (Bridson, "Fast Poisson disk sampling in arbitrary
//! dimensions", SIGGRAPH 2007 sketch): no two closer than `r`, filled until no candidate fits.
//! Deterministic for a given generator state.

use crate::random::SplitMix64;

/// Points in [lo, hi) with minimum spacing `r`, at most `max` of them.
pub fn poisson_disk(
    lo: [f64; 2],
    hi: [f64; 2],
    r: f64,
    rng: &mut SplitMix64,
    max: usize,
) -> Vec<[f64; 2]> {
    const TRIES: usize = 30;
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(w > 0.0 && h > 0.0 && r > 0.0) || max == 0 {
        return Vec::new();
    }
    // Background cells of r / sqrt 2 hold at most one point each. They are hashed, not
    // allocated as a dense grid, so memory follows the points placed (a tiny r over a large
    // area with a small `max` must not size a grid of the whole area).
    let cell = r / std::f64::consts::SQRT_2;
    let mut grid: std::collections::HashMap<(i64, i64), usize> = Default::default();
    let cell_of = |p: [f64; 2]| {
        (
            ((p[0] - lo[0]) / cell).floor() as i64,
            ((p[1] - lo[1]) / cell).floor() as i64,
        )
    };
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let mut active: Vec<usize> = Vec::new();
    let first = [lo[0] + rng.uniform() * w, lo[1] + rng.uniform() * h];
    grid.insert(cell_of(first), 0);
    pts.push(first);
    active.push(0);
    while !active.is_empty() && pts.len() < max {
        let k = (rng.uniform() * active.len() as f64) as usize % active.len();
        let base = pts[active[k]];
        let mut placed = false;
        for _ in 0..TRIES {
            let a = rng.uniform() * std::f64::consts::TAU;
            let d = r * (1.0 + rng.uniform());
            let p = [base[0] + d * a.cos(), base[1] + d * a.sin()];
            if p[0] < lo[0] || p[0] >= hi[0] || p[1] < lo[1] || p[1] >= hi[1] {
                continue;
            }
            let (px, py) = cell_of(p);
            // Saturating: a point of a vast area far from `lo` has a cell index near i64's end.
            let near = (px.saturating_sub(2)..=px.saturating_add(2)).any(|x| {
                (py.saturating_sub(2)..=py.saturating_add(2)).any(|y| {
                    grid.get(&(x, y)).is_some_and(|&i| {
                        let q = pts[i];
                        (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) < r * r
                    })
                })
            });
            if !near {
                grid.insert((px, py), pts.len());
                active.push(pts.len());
                pts.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            active.swap_remove(k);
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_keep_their_distance_and_fill_the_area() {
        let mut rng = SplitMix64(5);
        let p = poisson_disk([0.0, 0.0], [40.0, 20.0], 2.0, &mut rng, usize::MAX);
        for (i, a) in p.iter().enumerate() {
            assert!(a[0] >= 0.0 && a[0] < 40.0 && a[1] >= 0.0 && a[1] < 20.0);
            for b in &p[i + 1..] {
                assert!((a[0] - b[0]).hypot(a[1] - b[1]) >= 2.0);
            }
        }
        // Maximal Poisson-disk packings cover about 0.55-0.68 of the area with r/2 disks...
        let density = p.len() as f64 * std::f64::consts::PI / (40.0 * 20.0);
        assert!(
            (0.45..0.75).contains(&density),
            "{} points, coverage {density}",
            p.len()
        );
        let again = poisson_disk(
            [0.0, 0.0],
            [40.0, 20.0],
            2.0,
            &mut SplitMix64(5),
            usize::MAX,
        );
        assert_eq!(p, again);
        assert_eq!(
            poisson_disk([0.0, 0.0], [40.0, 20.0], 2.0, &mut SplitMix64(5), 7).len(),
            7
        );
    }
}
