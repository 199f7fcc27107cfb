//! A triangle mesh as the voxeliser sees it: positions in model units, and per triangle
//! whether it is leaf or wood and which fraction of it is opaque (alpha-cut leaf cards count
//! their opaque fraction only).

use glam::DVec3;

#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle: leaf (true) or wood.
    pub leaf: Vec<bool>,
    /// Per triangle: opaque fraction in [0, 1].
    pub opacity: Vec<f64>,
}

impl Mesh {
    pub fn triangle(&self, t: usize) -> [DVec3; 3] {
        self.triangles[t].map(|i| self.positions[i as usize])
    }

    /// Axis-aligned bounds of the vertices used by triangles, `None` if there are none.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut it = self
            .triangles
            .iter()
            .flatten()
            .map(|&i| self.positions[i as usize]);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Total one-sided leaf area, opaque fraction only.
    pub fn leaf_area(&self) -> f64 {
        (0..self.triangles.len())
            .filter(|&t| self.leaf[t])
            .map(|t| super::clip::polygon_area(&self.triangle(t)) * self.opacity[t])
            .sum()
    }

    /// The mesh with every position mapped by `f`.
    pub fn transformed(&self, f: impl Fn(DVec3) -> DVec3) -> Mesh {
        Mesh {
            positions: self.positions.iter().map(|&p| f(p)).collect(),
            ..self.clone()
        }
    }
}
