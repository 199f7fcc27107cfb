//! 4-wide BLAS nodes, collapsed from a model's flat BVH2: a wide node's children are its BVH2
//! node's grandchildren (or a child itself where that child is a leaf), so a descent fetches
//! half as many nodes one after another. The trace kernels wait on exactly those dependent
//! fetches (docs/renderer.md). Leaves and their triangles are the BVH2's, in the same order.

use super::layout::{RtNode, RtWide, WIDE_EMPTY};

impl RtWide {
    /// A node with every slot empty.
    fn empty() -> RtWide {
        RtWide {
            lo: [[0.0; 4]; 3],
            hi: [[0.0; 4]; 3],
            child: [WIDE_EMPTY; 4],
            count: [0; 4],
        }
    }
}

/// The BVH2 nodes that become `n`'s slots: each child's children where the child is inner,
/// else the child; a lone leaf (a root that is a leaf) is its own slot.
fn slots(nodes: &[RtNode], n: usize) -> Vec<usize> {
    if nodes[n].prim_count != 0 {
        return vec![n];
    }
    let c = nodes[n].first_index as usize;
    let mut out = Vec::with_capacity(4);
    for k in [c, c + 1] {
        if nodes[k].prim_count == 0 {
            let g = nodes[k].first_index as usize;
            out.extend([g, g + 1]);
        } else {
            out.push(k);
        }
    }
    out
}

/// Appends the wide tree of a BVH2 (obvhs's nodes, root first) depth first, its leaves'
/// triangle indices rebased by `leaf_base`, and returns the wide root's index.
pub fn widen(out: &mut Vec<RtWide>, nodes: &[RtNode], leaf_base: u32) -> u32 {
    let top = out.len() as u32;
    // (BVH2 node, wide parent, slot): the parent's slot gets this node's wide index.
    let mut todo = vec![(0usize, u32::MAX, 0usize)];
    while let Some((n, parent, slot)) = todo.pop() {
        let at = out.len() as u32;
        if parent != u32::MAX {
            out[parent as usize].child[slot] = at;
        }
        let mut w = RtWide::empty();
        let mut inner = Vec::new();
        for (s, &k) in slots(nodes, n).iter().enumerate() {
            let b = &nodes[k].aabb;
            for a in 0..3 {
                w.lo[a][s] = b.min[a];
                w.hi[a][s] = b.max[a];
            }
            w.count[s] = nodes[k].prim_count;
            if nodes[k].prim_count == 0 {
                inner.push((k, s));
            } else {
                w.child[s] = nodes[k].first_index + leaf_base;
            }
        }
        out.push(w);
        // The first inner slot's subtree right after this node.
        for &(k, s) in inner.iter().rev() {
            todo.push((k, at, s));
        }
    }
    top
}

/// Pushes per wide level: at most 3 deferred slots, over half the BVH2's depth.
pub const fn wide_stack(bvh2_depth: usize) -> usize {
    3 * bvh2_depth.div_ceil(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::aabb::Aabb;
    use obvhs::bvh2::node::Bvh2Node;

    fn node(lo: f32, inner: Option<u32>, prims: (u32, u32)) -> Bvh2Node {
        let mut n = Bvh2Node {
            aabb: Aabb {
                min: glam::Vec3A::splat(lo),
                max: glam::Vec3A::splat(lo + 1.0),
            },
            ..Default::default()
        };
        match inner {
            Some(c) => n.first_index = c,
            None => (n.first_index, n.prim_count) = prims,
        }
        n
    }

    /// Leaves reached from a wide root, slot order, depth first: (box min, first, count).
    fn wide_leaves(w: &[RtWide], root: u32) -> Vec<(f32, u32, u32)> {
        let (mut out, mut todo) = (Vec::new(), vec![root]);
        while let Some(i) = todo.pop() {
            let n = &w[i as usize];
            let mut inner = Vec::new();
            for s in 0..4 {
                if n.child[s] == WIDE_EMPTY {
                    continue;
                }
                if n.count[s] == 0 {
                    inner.push(n.child[s]);
                } else {
                    out.push((n.lo[0][s], n.child[s], n.count[s]));
                }
            }
            todo.extend(inner.into_iter().rev());
        }
        out
    }

    /// A 3-level tree collapses to a root of 3 slots (a leaf and two inner grandchildren) and
    /// one more wide node; every leaf, box and triangle range survives, and an inner slot's
    /// box is its BVH2 node's.
    #[test]
    fn collapses_grandchildren_and_keeps_leaves() {
        // 0 root -> (1, 2); 1 -> (3, 4) leaves; 2 -> (5 leaf, 6 inner -> (7, 8) leaves).
        let n = vec![
            node(0.0, Some(1), (0, 0)),
            node(1.0, Some(3), (0, 0)),
            node(2.0, Some(5), (0, 0)),
            node(3.0, None, (0, 2)),
            node(4.0, None, (2, 1)),
            node(5.0, None, (3, 4)),
            node(6.0, Some(7), (0, 0)),
            node(7.0, None, (7, 1)),
            node(8.0, None, (8, 3)),
        ];
        let mut w = vec![RtWide::empty()]; // an earlier model's node: indices are absolute
        let root = widen(&mut w, &n, 0);
        assert_eq!(root, 1);
        assert_eq!(w.len(), 3);
        assert_eq!(w[1].count, [2, 1, 4, 0]);
        assert_eq!(w[1].child, [0, 2, 3, 2]);
        assert_eq!(w[1].lo[1][3], 6.0);
        assert_eq!(w[1].hi[2][3], 7.0);
        assert_eq!(w[2].child, [7, 8, WIDE_EMPTY, WIDE_EMPTY]);
        assert_eq!(
            wide_leaves(&w, root),
            vec![
                (3.0, 0, 2),
                (4.0, 2, 1),
                (5.0, 3, 4),
                (7.0, 7, 1),
                (8.0, 8, 3)
            ]
        );
        // A root that is a leaf: one slot.
        let mut w = Vec::new();
        let r = widen(&mut w, &[node(0.0, None, (5, 3))], 0);
        assert_eq!(wide_leaves(&w, r), vec![(0.0, 5, 3)]);
        // Leaves are rebased into the scene's triangle buffer; inner slots are not.
        let mut w = Vec::new();
        let r = widen(&mut w, &n, 100);
        assert_eq!(w[r as usize].child, [100, 102, 103, 1]);
    }

    #[test]
    fn stack_covers_the_deepest_descent() {
        assert_eq!(wide_stack(65), 99);
        assert_eq!(wide_stack(1), 3);
    }
}
