//! The lines a sweep carries direction i along: every node whose upstream neighbour `r - c_i`
//! lies outside the lattice starts one, and it runs along c_i until it leaves. Its first node
//! is held (an upstream boundary node), the nodes between are interior, and its last is a held
//! boundary node too, except where it is a ground node and i points down (the ground takes
//! what arrives). Lines with no node to update (those lying in a face) are left out.

use crate::lattice::d3q19::{C, Q};
use crate::lattice::grid::{for_each_boundary_node, Boundary, Dims, LANES};

pub use crate::solve::layout::{LINE_LAST, LINE_LEN};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Line {
    /// First node (compact index).
    pub start: usize,
    /// Moves along c_i before the line leaves the lattice.
    pub moves: usize,
    /// The last node is a ground node receiving a downward direction: it is updated too.
    pub ground_end: bool,
}

impl Line {
    /// Nodes the sweep writes: all it reaches but a held last node.
    pub fn stored(&self) -> usize {
        if self.ground_end {
            self.moves
        } else {
            self.moves - 1
        }
    }
}

/// Lines of moving direction `i` (1..18), in the boundary's storage order (z, y, x).
pub fn lines(d: Dims, i: usize, boundary: &Boundary) -> Vec<Line> {
    assert!((1..Q).contains(&i));
    let c = C[i];
    let ext = d.as_array();
    let mut out = Vec::new();
    for_each_boundary_node(d, |k| {
        let r = d.coords(k);
        let upstream_outside =
            (0..3).any(|a| (c[a] > 0 && r[a] == 0) || (c[a] < 0 && r[a] + 1 == ext[a]));
        if !upstream_outside {
            return;
        }
        // A still coordinate on a face keeps the whole line in that face: all held.
        if (0..3).any(|a| c[a] == 0 && (r[a] == 0 || r[a] + 1 == ext[a])) {
            return;
        }
        let moves = (0..3)
            .filter(|&a| c[a] != 0)
            .map(|a| if c[a] > 0 { ext[a] - 1 - r[a] } else { r[a] })
            .min()
            .unwrap_or(0);
        let end: [usize; 3] =
            std::array::from_fn(|a| (r[a] as i64 + moves as i64 * c[a] as i64) as usize);
        let ground_end = c[2] < 0 && boundary.is_ground_node(d, end[0], end[1], end[2]);
        let line = Line {
            start: k,
            moves,
            ground_end,
        };
        if moves > 0 && line.stored() > 0 {
            out.push(line);
        }
    });
    out
}

/// The first axis direction `i` does not move along: lines next to each other along it have
/// the same length and kind, so the kernels run them as vector lanes.
pub fn still_axis(i: usize) -> usize {
    (0..3)
        .find(|&a| C[i][a] == 0)
        .expect("a D3Q19 direction moves along at most two axes")
}

fn word(l: &Line) -> u32 {
    l.moves as u32 | if l.ground_end { LINE_LAST } else { 0 }
}

/// The kernels' groups of [`LANES`] lines of direction `i`, and the storage distance between
/// lanes. Still axis x (`lb_sweep_rows`): per line of the y-z plane, its start at x = 0 and
/// its word, lanes covering every padded x. Still axis y or z (`lb_sweep_lanes`): per group,
/// its first start, its word and its valid lanes.
pub fn device_groups(d: Dims, i: usize, lines: &[Line]) -> (Vec<u32>, usize) {
    let axis = still_axis(i);
    let pad = d.padded();
    let step = [1, pad[0], pad[0] * pad[1]][axis];
    let ext = d.as_array()[axis];
    let mut w = Vec::new();
    for l in lines {
        let r = d.coords(l.start);
        if axis == 0 {
            if r[0] == 1 {
                w.extend([d.padded_index(0, r[1], r[2]) as u32, word(l)]);
            }
        } else if (r[axis] - 1).is_multiple_of(LANES) {
            let valid = LANES.min(ext - 1 - r[axis]);
            w.extend([
                d.padded_index(r[0], r[1], r[2]) as u32,
                word(l),
                valid as u32,
            ]);
        }
    }
    (w, step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_interior_node_is_reached_once_per_direction() {
        let d = Dims::new(9, 7, 6).unwrap();
        for ground in [false, true] {
            let b = match ground {
                true => Boundary::base_over_ground(0, 0.3),
                false => Boundary::base(0),
            };
            for i in 1..Q {
                let mut hits = vec![0u32; d.nodes()];
                for l in lines(d, i, &b) {
                    let [x, y, z] = d.coords(l.start);
                    for t in 1..=l.stored() {
                        let p = [x, y, z].map(|v| v as i64);
                        let q: [usize; 3] =
                            std::array::from_fn(|a| (p[a] + t as i64 * C[i][a] as i64) as usize);
                        hits[d.index(q[0], q[1], q[2])] += 1;
                    }
                }
                for k in 0..d.nodes() {
                    let [x, y, z] = d.coords(k);
                    let want =
                        !d.is_boundary(x, y, z) || (C[i][2] < 0 && b.is_ground_node(d, x, y, z));
                    assert_eq!(hits[k], want as u32, "direction {i}, node {:?}", [x, y, z]);
                }
            }
        }
    }
}
