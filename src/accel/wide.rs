//! 4-wide BLAS nodes, collapsed from a model's flat BVH2: a wide node's children are its BVH2
//! node's grandchildren (or a child itself where that child is a leaf), so a descent fetches
//! half as many nodes one after another. The trace kernels wait on exactly those dependent
//! fetches (docs/renderer.md). Leaves and their triangles are the BVH2's; `group_leaves` lays
//! each wide node's leaf slots out as one run of triangles, which its parent's slot points to
//! so that they can be requested a step early.

use super::layout::{RtNode, RtWide, WIDE_EMPTY, WIDE_HINT_SHIFT, WIDE_INNER};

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

/// Renumbers a BVH2's leaves so that each wide node's leaf slots (`widen`'s) hold one run of
/// primitives, in slot order: a packet entering an inner slot can then request all of the
/// child's leaf triangles at once. Leaves keep their primitives and order; only where their
/// runs lie changes.
pub fn group_leaves(bvh: &mut obvhs::bvh2::Bvh2) {
    let nodes = &mut bvh.nodes;
    let old = std::mem::take(&mut bvh.primitive_indices);
    let mut out = Vec::with_capacity(old.len());
    let mut todo = vec![0usize];
    while let Some(n) = todo.pop() {
        let mut inner = Vec::new();
        for k in slots(nodes, n) {
            let (first, count) = (nodes[k].first_index as usize, nodes[k].prim_count as usize);
            if count == 0 {
                inner.push(k);
                continue;
            }
            nodes[k].first_index = out.len() as u32;
            out.extend_from_slice(&old[first..first + count]);
        }
        todo.extend(inner.into_iter().rev());
    }
    bvh.primitive_indices = out;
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
            if nodes[k].prim_count == 0 {
                w.count[s] = inner_hint(nodes, k, leaf_base);
                inner.push((k, s));
            } else {
                assert!(nodes[k].prim_count < WIDE_INNER, "leaf size");
                w.count[s] = nodes[k].prim_count;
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

/// An inner slot's `count`: WIDE_INNER and the run of triangles that the child's own leaf
/// slots hold (from the first of them to the end of the last; one run once `group_leaves` has
/// laid them out), so that a packet entering the slot requests them with the child node, a
/// step before it tests them. A run beyond the hint's reach gets no hint.
fn inner_hint(nodes: &[RtNode], k: usize, leaf_base: u32) -> u32 {
    let leaves = slots(nodes, k)
        .into_iter()
        .filter(|&c| nodes[c].prim_count != 0)
        .map(|c| (nodes[c].first_index + leaf_base, nodes[c].prim_count));
    let (lo, hi) = leaves.fold((u32::MAX, 0), |(lo, hi), (f, n)| (lo.min(f), hi.max(f + n)));
    if lo >= 1 << WIDE_HINT_SHIFT {
        return WIDE_INNER;
    }
    let len = (hi - lo).min((WIDE_INNER >> WIDE_HINT_SHIFT) - 1);
    WIDE_INNER | len << WIDE_HINT_SHIFT | lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::layout::wide_stack;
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
                if n.count[s] & WIDE_INNER != 0 {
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
        // The inner slot's hint: its child's leaves (7, 1) and (8, 3), triangles 7..11.
        assert_eq!(w[1].count, [2, 1, 4, WIDE_INNER | 4 << WIDE_HINT_SHIFT | 7]);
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

    /// Leaves scattered over the primitive list end up, per wide node, as one run in slot
    /// order, each with its own primitives in order; the hint then names exactly that run.
    #[test]
    fn leaves_grouped_per_wide_node() {
        // 0 -> (1, 2); 1 -> (3 leaf, 4 inner -> (7, 8) leaves); 2 -> (5, 6) leaves. Root slots:
        // 3, 4, 5, 6; node 4's slots: 7, 8. Primitive runs out of that order.
        let n = vec![
            node(0.0, Some(1), (0, 0)),
            node(1.0, Some(3), (0, 0)),
            node(2.0, Some(5), (0, 0)),
            node(3.0, None, (9, 2)),
            node(4.0, Some(7), (0, 0)),
            node(5.0, None, (0, 3)),
            node(6.0, None, (6, 1)),
            node(7.0, None, (3, 3)),
            node(8.0, None, (7, 2)),
        ];
        let prims: Vec<u32> = (100..111).collect();
        let runs = |b: &obvhs::bvh2::Bvh2| -> Vec<Vec<u32>> {
            [3, 5, 6, 7, 8]
                .map(|k| {
                    let (f, c) = (
                        b.nodes[k].first_index as usize,
                        b.nodes[k].prim_count as usize,
                    );
                    b.primitive_indices[f..f + c].to_vec()
                })
                .to_vec()
        };
        let mut bvh = obvhs::bvh2::Bvh2 {
            nodes: n,
            primitive_indices: prims,
            ..Default::default()
        };
        let before = runs(&bvh);
        group_leaves(&mut bvh);
        assert_eq!(runs(&bvh), before);
        let firsts = [3, 5, 6, 7, 8].map(|k| bvh.nodes[k].first_index);
        // Root slots 3, 5, 6 (2 + 3 + 1 primitives) first, then node 4's 7, 8 (3 + 2).
        assert_eq!(firsts, [0, 2, 5, 6, 9]);
        let mut w = Vec::new();
        let root = widen(&mut w, &bvh.nodes, 40);
        assert_eq!(
            w[root as usize].count[1],
            WIDE_INNER | 5 << WIDE_HINT_SHIFT | 46
        );
        assert_eq!(
            wide_leaves(&w, root),
            vec![
                (3.0, 40, 2),
                (5.0, 42, 3),
                (6.0, 45, 1),
                (7.0, 46, 3),
                (8.0, 49, 2)
            ]
        );
    }

    /// A child beyond the hint's reach, or one with no leaf slots, gets the flag alone.
    #[test]
    fn hint_only_within_reach() {
        let n = vec![
            node(0.0, Some(1), (0, 0)),
            node(1.0, Some(3), (0, 0)),
            node(2.0, None, (0, 1)),
            node(3.0, Some(5), (0, 0)),
            node(4.0, None, (1, 1)),
            node(5.0, None, (2, 1)),
            node(6.0, None, (3, 1)),
        ];
        let mut w = Vec::new();
        let root = widen(&mut w, &n, 1 << WIDE_HINT_SHIFT);
        // Root slots: 3 (inner, its slots 5 and 6 leaves), 4, 2.
        assert_eq!(w[root as usize].count, [WIDE_INNER, 1, 1, 0]);
        let mut w = Vec::new();
        let root = widen(&mut w, &n, 0);
        assert_eq!(
            w[root as usize].count[0],
            WIDE_INNER | 2 << WIDE_HINT_SHIFT | 2
        );
    }

    #[test]
    fn stack_covers_the_deepest_descent() {
        assert_eq!(wide_stack(65), 99);
        assert_eq!(wide_stack(1), 3);
    }
}
