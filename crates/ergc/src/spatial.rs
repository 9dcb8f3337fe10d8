//! A bounding-volume hierarchy over a map's shapes (docs/performance.md#obstacles-in-a-spatial-index):
//! the simulator's per-step questions — the nearest obstacle's clearance, the obstacles within
//! reach of one step — answered by visiting `O(log N)` boxes instead of every shape.
//!
//! The index never computes a distance itself: a query gets the exact `sd_j(p) − inflation_j`
//! from its caller (the same expression the linear scan evaluates), and only decides which `j`
//! need not be evaluated. It does so with a lower bound `lb_j(p) ≤ sd_j(p) − inflation_j`, so
//! every answer is the linear scan's answer, bit for bit:
//!
//! - [`ShapeIndex::nearest`] returns the smallest `d_j` and the smallest `j` attaining it, with
//!   `f64::min`'s rule that a NaN distance is passed over: exactly
//!   `for j in 0..N { if d_j < best { best = d_j; nearest = j } }`.
//! - [`ShapeIndex::within`] returns, in increasing order, a superset of `{ j : d_j ≤ reach }`.
//!
//! The bound: every shape lies in its axis-aligned box `B_j` ([`Shape::bounds`]), and the box
//! grown by `inflation_j` on every side contains `B_j ⊕ ball(inflation_j)`, so for `p` outside
//! the grown box `dist(p, grown box) ≤ dist(p, B_j) − inflation_j ≤ sd_j(p) − inflation_j`; for
//! `p` inside it the bound is `−∞` (the shape is always evaluated). Rounding is covered by a
//! pad: each box is grown by a further `PAD·(1 + max |coordinate|)` and the computed box
//! distance is shrunk by `PAD·(1 + ‖p‖∞)` and a relative `PAD`, some 10⁶ times the few ulps the
//! distances can be off. A map whose coordinates or inflations are not finite or exceed
//! [`HUGE`], and a query point beyond it, fall back to the linear scan.

use crate::geometry::{norm2, norm3, Shape};

/// Relative pad on the bounds (see the module doc).
const PAD: f64 = 1e-9;

/// Beyond this magnitude (coordinates, inflations, query points) the index is not used: the
/// shapes' distances switch to their scaled evaluation there, and the linear scan is exact.
pub const HUGE: f64 = 1e100;

/// Shapes per leaf.
const LEAF: usize = 4;

#[derive(Clone, Debug)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// A leaf's range of `order` (`count > 0`); an inner node's children are `left`, `right`.
    start: u32,
    count: u32,
    left: u32,
    right: u32,
}

/// The index over `N` shapes (see the module doc). Building is `O(N log² N)`; a query visits
/// the boxes whose lower bound does not exceed the answer so far.
#[derive(Clone, Debug, Default)]
pub struct ShapeIndex {
    len: usize,
    dim: usize,
    nodes: Vec<Node>,
    order: Vec<u32>,
    /// No tree: every query is the linear scan (an empty map, mixed dimensions, huge values).
    linear: bool,
}

impl ShapeIndex {
    /// The index over `shapes` (each with its inflation), for query points of dimension `dim`.
    pub fn new<'a>(dim: usize, shapes: impl IntoIterator<Item = (&'a Shape, f64)>) -> Self {
        let mut boxes: Vec<([f64; 3], [f64; 3])> = Vec::new();
        let mut linear = !(dim == 2 || dim == 3);
        for (shape, inflation) in shapes {
            let (lo, hi) = shape.bounds();
            let mut b = ([0.0; 3], [0.0; 3]);
            if shape.dim() != dim || lo.len() != dim || !(inflation.is_finite() && inflation.abs() <= HUGE) {
                linear = true;
            }
            let scale = lo.iter().chain(&hi).fold(0.0f64, |m, v| m.max(v.abs()));
            if scale > HUGE || lo.iter().chain(&hi).any(|v| !v.is_finite()) {
                linear = true;
            }
            let grow = inflation.max(0.0) + PAD * (1.0 + scale + inflation.abs());
            for i in 0..dim.min(lo.len()).min(3) {
                b.0[i] = lo[i] - grow;
                b.1[i] = hi[i] + grow;
            }
            boxes.push(b);
        }
        let len = boxes.len();
        if linear || len == 0 {
            return ShapeIndex { len, dim, nodes: Vec::new(), order: (0..len as u32).collect(), linear: true };
        }
        let mut order: Vec<u32> = (0..len as u32).collect();
        let mut nodes = Vec::with_capacity(2 * len / LEAF + 2);
        build(&boxes, &mut order, 0, len, &mut nodes);
        ShapeIndex { len, dim, nodes, order, linear: false }
    }

    /// An index over `len` shapes that answers every query by the linear scan (the reference
    /// the tree is tested and measured against).
    pub fn linear_scan(len: usize) -> Self {
        ShapeIndex { len, dim: 0, nodes: Vec::new(), order: (0..len as u32).collect(), linear: true }
    }

    /// The number of shapes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the index holds no shape.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether `p` can be answered from the tree (else the linear scan answers).
    fn tree_for(&self, p: &[f64]) -> bool {
        !self.linear && p.len() == self.dim && p.iter().all(|v| v.abs() <= HUGE)
    }

    /// The lower bound of node `n` at `p`: `−∞` inside its box.
    #[inline]
    fn bound(&self, n: usize, p: &[f64], pad: f64) -> f64 {
        let node = &self.nodes[n];
        let mut gap = [0.0f64; 3];
        let mut outside = false;
        for i in 0..self.dim {
            let g = (node.lo[i] - p[i]).max(p[i] - node.hi[i]);
            if g > 0.0 {
                gap[i] = g;
                outside = true;
            }
        }
        if !outside {
            return f64::NEG_INFINITY;
        }
        let d = if self.dim == 2 { norm2(gap[0], gap[1]) } else { norm3(gap[0], gap[1], gap[2]) };
        d * (1.0 - PAD) - pad
    }

    /// The smallest `distance(j)` and the smallest `j` attaining it (`None` when every distance
    /// is NaN or `+∞`, or there is no shape): the linear scan
    /// `for j in 0..N { if d_j < best { (best, nearest) = (d_j, j) } }`, where `distance(j)` is
    /// the caller's `sd_j(p) − inflation_j` at the point `p` (the one the bounds are taken at).
    pub fn nearest(&self, p: &[f64], distance: impl FnMut(usize) -> f64) -> Option<(usize, f64)> {
        self.nearest_from(p, None, distance)
    }

    /// [`ShapeIndex::nearest`], evaluating the shape `hint` first (the previous answer at a
    /// nearby point, say): its distance bounds the search from the start, so fewer boxes are
    /// visited; the answer is the same whatever the hint (a shape evaluated twice gives the
    /// same distance, and the first smallest still wins).
    pub fn nearest_from(&self, p: &[f64], hint: Option<usize>, mut distance: impl FnMut(usize) -> f64) -> Option<(usize, f64)> {
        let mut best = f64::INFINITY;
        let mut nearest: Option<usize> = None;
        let mut consider = |j: usize, best: &mut f64, nearest: &mut Option<usize>| {
            let d = distance(j);
            if d < *best || (d == *best && nearest.is_some_and(|n| j < n)) {
                *best = d;
                *nearest = Some(j);
            }
        };
        if let Some(h) = hint.filter(|&h| h < self.len && self.tree_for(p)) {
            consider(h, &mut best, &mut nearest);
        }
        if !self.tree_for(p) {
            for j in 0..self.len {
                consider(j, &mut best, &mut nearest);
            }
            return nearest.map(|j| (j, best));
        }
        let pad = PAD * (1.0 + p.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        // Depth-first, nearer child first; a subtree is skipped only when its bound exceeds the
        // best distance (an equal one may hold a smaller index).
        let mut stack = Stack::new();
        stack.push((0, self.bound(0, p, pad)));
        while let Some((n, lb)) = stack.pop() {
            if lb > best {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.count > 0 {
                for &j in &self.order[node.start as usize..(node.start + node.count) as usize] {
                    consider(j as usize, &mut best, &mut nearest);
                }
                continue;
            }
            let (l, r) = (node.left, node.right);
            let (bl, br) = (self.bound(l as usize, p, pad), self.bound(r as usize, p, pad));
            // Pushed far first, so that the near child is visited first.
            if bl <= br {
                stack.push((r, br));
                stack.push((l, bl));
            } else {
                stack.push((l, bl));
                stack.push((r, br));
            }
        }
        nearest.map(|j| (j, best))
    }

    /// Every `j` whose lower bound at `p` is at most `reach`, in increasing order, into `out`
    /// (cleared first): a superset of `{ j : sd_j(p) − inflation_j ≤ reach }`. Every index when
    /// `reach` is not a finite number below [`HUGE`] or `p` is answered by the linear scan.
    pub fn within(&self, p: &[f64], reach: f64, out: &mut Vec<usize>) {
        out.clear();
        if !self.tree_for(p) || reach.is_nan() || reach.abs() > HUGE {
            out.extend(0..self.len);
            return;
        }
        let pad = PAD * (1.0 + p.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        let mut stack = Stack::new();
        stack.push((0, 0.0));
        while let Some((n, _)) = stack.pop() {
            if self.bound(n as usize, p, pad) > reach {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.count > 0 {
                out.extend(self.order[node.start as usize..(node.start + node.count) as usize].iter().map(|&j| j as usize));
            } else {
                stack.push((node.left, 0.0));
                stack.push((node.right, 0.0));
            }
        }
        out.sort_unstable();
    }
}

/// A depth-first search's pending nodes, on the call's stack (no allocation per query): the
/// tree's depth is at most `log₂(N / LEAF) + 1 ≤ 33` for `N < 2³²` (median splits), and a
/// search holds at most two nodes per level.
struct Stack {
    items: [(u32, f64); 80],
    len: usize,
}

impl Stack {
    fn new() -> Self {
        Stack { items: [(0, 0.0); 80], len: 0 }
    }

    #[inline]
    fn push(&mut self, item: (u32, f64)) {
        self.items[self.len] = item;
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<(u32, f64)> {
        self.len = self.len.checked_sub(1)?;
        Some(self.items[self.len])
    }
}

/// Builds the subtree over `order[start..end]` (median split along the widest axis of the
/// boxes' centres) and returns its node index.
fn build(boxes: &[([f64; 3], [f64; 3])], order: &mut [u32], start: usize, end: usize, nodes: &mut Vec<Node>) -> u32 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let (mut clo, mut chi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &j in &order[start..end] {
        let b = &boxes[j as usize];
        for i in 0..3 {
            lo[i] = lo[i].min(b.0[i]);
            hi[i] = hi[i].max(b.1[i]);
            let c = 0.5 * b.0[i] + 0.5 * b.1[i];
            clo[i] = clo[i].min(c);
            chi[i] = chi[i].max(c);
        }
    }
    let id = nodes.len() as u32;
    nodes.push(Node { lo, hi, start: start as u32, count: (end - start) as u32, left: 0, right: 0 });
    if end - start <= LEAF {
        return id;
    }
    let axis = (0..3).max_by(|&a, &b| (chi[a] - clo[a]).total_cmp(&(chi[b] - clo[b]))).unwrap_or(0);
    let mid = start + (end - start) / 2;
    let centre = |j: &u32| 0.5 * boxes[*j as usize].0[axis] + 0.5 * boxes[*j as usize].1[axis];
    order[start..end].select_nth_unstable_by(mid - start, |a, b| centre(a).total_cmp(&centre(b)));
    let left = build(boxes, order, start, mid, nodes);
    let right = build(boxes, order, mid, end, nodes);
    let node = &mut nodes[id as usize];
    node.count = 0;
    node.left = left;
    node.right = right;
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A random scene of discs, boxes and convex polygons (regular, rotated), each inflated.
    fn scene() -> impl Strategy<Value = Vec<(Shape, f64)>> {
        let shape = (0u8..3, -50.0f64..50.0, -50.0f64..50.0, 0.01f64..3.0, 0.0f64..6.3, 3usize..8, 0.0f64..0.5);
        prop::collection::vec(shape, 0..200).prop_map(|v| {
            v.into_iter()
                .map(|(kind, x, y, r, phase, sides, inflation)| {
                    let s = match kind {
                        0 => Shape::Ball { center: vec![x, y], radius: r },
                        1 => Shape::Box { lo: vec![x - r, y - 0.5 * r], hi: vec![x + r, y + 0.5 * r] },
                        _ => Shape::Polygon {
                            vertices: (0..sides)
                                .map(|i| {
                                    let a = phase + std::f64::consts::TAU * i as f64 / sides as f64;
                                    [x + r * a.cos(), y + r * a.sin()]
                                })
                                .collect(),
                        },
                    };
                    (s, inflation)
                })
                .collect()
        })
    }

    fn linear_nearest(shapes: &[(Shape, f64)], p: &[f64]) -> Option<(usize, f64)> {
        let (mut best, mut nearest) = (f64::INFINITY, None);
        for (j, (s, inf)) in shapes.iter().enumerate() {
            let d = s.signed_distance(p) - inf;
            if d < best {
                (best, nearest) = (d, Some(j));
            }
        }
        nearest.map(|j| (j, best))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// The nearest shape and its distance are the linear scan's, bit for bit, and `within`
        /// holds every shape within reach, in order.
        #[test]
        fn the_index_answers_as_the_linear_scan(shapes in scene(), px in -70.0f64..70.0, py in -70.0f64..70.0, reach in -1.0f64..20.0) {
            let index = ShapeIndex::new(2, shapes.iter().map(|(s, i)| (s, *i)));
            let p = [px, py];
            let got = index.nearest(&p, |j| shapes[j].0.signed_distance(&p) - shapes[j].1);
            let want = linear_nearest(&shapes, &p);
            prop_assert_eq!(got.map(|(j, d)| (j, d.to_bits())), want.map(|(j, d)| (j, d.to_bits())));
            for hint in [0, shapes.len() / 2, shapes.len().saturating_sub(1), shapes.len() + 3] {
                let hinted = index.nearest_from(&p, Some(hint), |j| shapes[j].0.signed_distance(&p) - shapes[j].1);
                prop_assert_eq!(hinted.map(|(j, d)| (j, d.to_bits())), want.map(|(j, d)| (j, d.to_bits())));
            }
            let mut out = Vec::new();
            index.within(&p, reach, &mut out);
            prop_assert!(out.windows(2).all(|w| w[0] < w[1]));
            for (j, (s, inf)) in shapes.iter().enumerate() {
                if s.signed_distance(&p) - inf <= reach {
                    prop_assert!(out.binary_search(&j).is_ok(), "shape {} within reach left out", j);
                }
            }
        }

        /// A point on a shape's boundary or inside it (the bound is −∞ there) and duplicated
        /// shapes (ties: the first index wins) answer as the linear scan.
        #[test]
        fn ties_and_insides_answer_as_the_linear_scan(shapes in scene(), pick in 0usize..1000, copies in 1usize..4) {
            prop_assume!(!shapes.is_empty());
            let mut all = Vec::new();
            for _ in 0..copies {
                all.extend(shapes.iter().cloned());
            }
            let index = ShapeIndex::new(2, all.iter().map(|(s, i)| (s, *i)));
            let (lo, hi) = all[pick % all.len()].0.bounds();
            for p in [[0.5 * lo[0] + 0.5 * hi[0], 0.5 * lo[1] + 0.5 * hi[1]], [lo[0], lo[1]], [hi[0], 0.5 * lo[1] + 0.5 * hi[1]]] {
                let got = index.nearest(&p, |j| all[j].0.signed_distance(&p) - all[j].1);
                let want = linear_nearest(&all, &p);
                prop_assert_eq!(got.map(|(j, d)| (j, d.to_bits())), want.map(|(j, d)| (j, d.to_bits())));
                // A hint on a later copy of the nearest shape: the first copy still wins.
                let hint = want.map(|(j, _)| j + (copies - 1) * shapes.len());
                let hinted = index.nearest_from(&p, hint, |j| all[j].0.signed_distance(&p) - all[j].1);
                prop_assert_eq!(hinted.map(|(j, d)| (j, d.to_bits())), want.map(|(j, d)| (j, d.to_bits())));
            }
        }
    }

    /// 3-D balls and boxes, and a NaN distance (passed over as by `f64::min`).
    #[test]
    fn three_dimensions_and_nan_distances() {
        let shapes: Vec<(Shape, f64)> = (0..300)
            .map(|i| {
                let (x, y, z) = ((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64);
                if i % 2 == 0 {
                    (Shape::Ball { center: vec![x, y, z], radius: 0.2 }, 0.1)
                } else {
                    (Shape::Box { lo: vec![x - 0.1, y - 0.1, z - 0.1], hi: vec![x + 0.1, y + 0.1, z + 0.1] }, 0.0)
                }
            })
            .collect();
        let index = ShapeIndex::new(3, shapes.iter().map(|(s, i)| (s, *i)));
        for p in [[4.3, 5.7, 1.2], [-3.0, 20.0, 0.0], [2.0, 2.0, 2.0]] {
            let got = index.nearest(&p, |j| shapes[j].0.signed_distance(&p) - shapes[j].1);
            assert_eq!(got, linear_nearest(&shapes, &p));
            let nan = index.nearest(&p, |j| if j == got.unwrap().0 { f64::NAN } else { shapes[j].0.signed_distance(&p) - shapes[j].1 });
            assert_ne!(nan.map(|n| n.0), got.map(|n| n.0));
        }
        // Huge coordinates: the linear scan answers.
        let far = ShapeIndex::new(2, [(&Shape::Ball { center: vec![1e200, 0.0], radius: 1.0 }, 0.0)]);
        assert!(far.linear);
        assert_eq!(far.nearest(&[0.0, 0.0], |_| 5.0), Some((0, 5.0)));
        assert_eq!(ShapeIndex::new(2, []).nearest(&[0.0, 0.0], |_| 1.0), None);
    }
}
