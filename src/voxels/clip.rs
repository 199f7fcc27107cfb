//! Exact clipping of triangles to lattice cells: how much of a leaf's area each cell holds.
//!
//! A triangle is cut by the cell planes of one axis into slabs, each slab by the next axis, and
//! so on; every piece is a convex polygon whose area goes to the cell holding it. The areas sum
//! to the triangle's area up to rounding, with no sampling error. Work is proportional to the
//! number of cells a triangle touches, with no allocation. All in f64.

use glam::DVec3;

/// Cells of edge `lambda` with their lower corner at `origin`, `dims` cells per axis.
#[derive(Clone, Copy, Debug)]
pub struct CellGrid {
    pub origin: DVec3,
    pub lambda: f64,
    pub dims: [usize; 3],
}

impl CellGrid {
    pub fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }
}

/// Area of a planar polygon.
pub fn polygon_area(p: &[DVec3]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    let mut n = DVec3::ZERO;
    for i in 1..p.len() - 1 {
        n += (p[i] - p[0]).cross(p[i + 1] - p[0]);
    }
    0.5 * n.length()
}

/// A convex polygon of at most 9 vertices: a triangle gains at most one vertex per cutting
/// plane, and a piece is cut by at most two planes per axis. Fixed size: no allocation per
/// piece.
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    v: [DVec3; 12],
}

impl Poly {
    fn new() -> Self {
        Poly {
            n: 0,
            v: [DVec3::ZERO; 12],
        }
    }

    fn push(&mut self, p: DVec3) {
        self.v[self.n] = p;
        self.n += 1;
    }

    fn points(&self) -> &[DVec3] {
        &self.v[..self.n]
    }
}

/// Splits a convex polygon by the plane `v[axis] = c` into the parts below and above it.
fn split(poly: &Poly, axis: usize, c: f64) -> (Poly, Poly) {
    let (mut lo, mut hi) = (Poly::new(), Poly::new());
    let p = poly.points();
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        let (da, db) = (a[axis] - c, b[axis] - c);
        if da < 0.0 {
            lo.push(a);
        } else {
            hi.push(a);
        }
        if (da < 0.0) != (db < 0.0) {
            let t = da / (da - db);
            let mut x = a + (b - a) * t;
            x[axis] = c; // exactly on the plane, for both sides
            lo.push(x);
            hi.push(x);
        }
    }
    (lo, hi)
}

/// Cuts `poly` (in cell units) along `axis` and recurses into the next axis; calls
/// `leaf(cell, area)` for every piece, with `cell` possibly outside the grid.
fn cut(poly: Poly, axis: usize, cell: [i64; 3], leaf: &mut dyn FnMut([i64; 3], f64)) {
    if poly.n < 3 {
        return;
    }
    if axis == 3 {
        leaf(cell, polygon_area(poly.points()));
        return;
    }
    let (lo, hi) = poly
        .points()
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v[axis]), h.max(v[axis]))
        });
    let (first, last) = (
        lo.floor() as i64,
        (hi.floor() as i64).max(lo.floor() as i64),
    );
    let mut rest = poly;
    for k in first..last {
        let (below, above) = split(&rest, axis, (k + 1) as f64);
        let mut c = cell;
        c[axis] = k;
        cut(below, axis + 1, c, leaf);
        rest = above;
    }
    let mut c = cell;
    c[axis] = last;
    cut(rest, axis + 1, c, leaf);
}

/// Adds to `add(cell index, area)` the area of `tri` inside each cell of `grid` (in the
/// triangle's own units squared) and returns the area that fell outside the grid.
pub fn clip_triangle(grid: &CellGrid, tri: [DVec3; 3], mut add: impl FnMut(usize, f64)) -> f64 {
    let to_cells = |p: DVec3| (p - grid.origin) / grid.lambda;
    let mut poly = Poly::new();
    for p in tri {
        poly.push(to_cells(p));
    }
    let scale = grid.lambda * grid.lambda;
    let mut outside = 0.0;
    let d = grid.dims;
    cut(poly, 0, [0; 3], &mut |c, area| {
        let inside = (0..3).all(|a| c[a] >= 0 && (c[a] as usize) < d[a]);
        if inside {
            add(
                grid.index([c[0] as usize, c[1] as usize, c[2] as usize]),
                area * scale,
            );
        } else {
            outside += area * scale;
        }
    });
    outside
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, lambda: f64) -> CellGrid {
        CellGrid {
            origin: DVec3::ZERO,
            lambda,
            dims: [n; 3],
        }
    }

    fn clip_sum(g: &CellGrid, tri: [DVec3; 3]) -> (Vec<f64>, f64) {
        let mut cells = vec![0.0; g.dims.iter().product()];
        let out = clip_triangle(g, tri, |k, a| cells[k] += a);
        (cells, out)
    }

    #[test]
    fn clipped_areas_sum_to_the_triangle_area() {
        let g = grid(16, 0.37);
        let mut s = crate::random::SplitMix64(0x1234_5678);
        let mut rnd = || s.uniform();
        for _ in 0..500 {
            let mut v = || DVec3::new(rnd() * 7.0 - 0.5, rnd() * 7.0 - 0.5, rnd() * 7.0 - 0.5);
            let tri = [v(), v(), v()];
            let want = polygon_area(&tri);
            let (cells, out) = clip_sum(&g, tri);
            let got: f64 = cells.iter().sum::<f64>() + out;
            assert!(
                (got - want).abs() <= 1e-10 * want.max(1e-12),
                "{got} vs {want}"
            );
            assert!(cells.iter().all(|&a| a >= 0.0));
        }
    }

    #[test]
    fn a_unit_square_on_a_half_unit_grid_fills_four_cells_equally() {
        let g = grid(4, 0.5);
        let (p, q, r, t) = (
            DVec3::new(0.0, 0.0, 0.3),
            DVec3::new(1.0, 0.0, 0.3),
            DVec3::new(1.0, 1.0, 0.3),
            DVec3::new(0.0, 1.0, 0.3),
        );
        let mut cells = vec![0.0; 64];
        for tri in [[p, q, r], [p, r, t]] {
            assert_eq!(clip_triangle(&g, tri, |k, a| cells[k] += a), 0.0);
        }
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            assert!((cells[g.index([x, y, 0])] - 0.25).abs() < 1e-14);
        }
        assert!((cells.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn a_triangle_on_a_cell_face_is_counted_once_and_outside_area_is_reported() {
        let g = grid(4, 1.0);
        let tri = [
            DVec3::new(0.2, 0.2, 2.0),
            DVec3::new(1.7, 0.4, 2.0),
            DVec3::new(0.5, 1.9, 2.0),
        ];
        let (cells, out) = clip_sum(&g, tri);
        assert!((cells.iter().sum::<f64>() - polygon_area(&tri)).abs() < 1e-13);
        assert_eq!(out, 0.0);
        let half_out = [
            DVec3::new(-1.0, 0.5, 0.5),
            DVec3::new(1.0, 0.5, 0.5),
            DVec3::new(1.0, 1.5, 0.5),
        ];
        let (cells, out) = clip_sum(&g, half_out);
        // Area 1; the part at x < 0 is the triangle (-1, .5), (0, .5), (0, 1): 0.25.
        assert!((out - 0.25).abs() < 1e-13 && (cells.iter().sum::<f64>() - 0.75).abs() < 1e-13);
    }
}
