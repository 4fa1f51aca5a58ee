//! A layered layout of a directed graph, for drawing it left to right
//! without graphviz (after Sugiyama, Tagawa and Toda 1981).
//!
//! 1. Layers ([`layers`]): a node's layer is the shortest number of edges
//!    from the start over the `reach` edges, with the nodes of a `chain`
//!    from the start (the net's most reliable path) fixed at layers 0, 1,
//!    2, ... so that it reads left to right. So every other node is one
//!    layer right of the leftmost node with an edge to it, and every node
//!    but the start has an edge into it from the layer just before (breadth
//!    first from seeds at different layers; arrivals in order, targets by
//!    index). Without a chain this is plain breadth-first search. Nodes
//!    the start does not reach go into one layer of their own, right of the
//!    deepest.
//! 2. Order ([`order`]): an edge that spans more than one layer (either
//!    way) passes through a dummy item in each layer between its ends, so
//!    that it is routed between the nodes it passes. Edges within a layer
//!    and self loops take no part in the order. The first order is by
//!    discovery (breadth-first, then node index; dummies after the nodes in
//!    edge order). Then, [`SWEEPS`] times, a sweep down (each layer sorted
//!    by the barycentre of its items' neighbours' positions in the layer
//!    before) and one up (by the neighbours in the layer after); an item
//!    without neighbours there keeps its own position as its key, ties keep
//!    the current order. The order with the fewest crossings seen is kept
//!    (the first of equals), so the result is deterministic and never worse
//!    than the first order.
//! 3. Place ([`place`]): vertical positions that keep each layer's order
//!    and spacing and bring items near the mean position of their
//!    neighbours (an order-preserving least-squares fit per layer, by pool
//!    adjacent violators), alternately toward the layer before and after.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Barycentre sweeps (each one down and one up).
pub const SWEEPS: usize = 8;
/// Placement passes (each one down and one up).
const PLACE_PASSES: usize = 6;

/// Each node's layer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layers {
    /// The layer of each node.
    pub layer: Vec<usize>,
    /// Whether the start reaches the node.
    pub reachable: Vec<bool>,
    /// Nodes in the order breadth-first search found them, the unreachable
    /// ones last by index.
    pub discovery: Vec<usize>,
    /// Number of layers.
    pub count: usize,
}

/// The layers of `n` nodes from `start` over `reach` (source, target)
/// edges, with `chain` made to read left to right (see the module docs).
/// Edges and chain nodes must be below `n`, as must `start` (when `n > 0`).
pub fn layers(n: usize, start: usize, reach: &[(usize, usize)], chain: &[usize]) -> Layers {
    let mut adj = vec![Vec::new(); n];
    for &(u, v) in reach {
        adj[u].push(v);
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    let mut layer = vec![usize::MAX; n];
    let mut fixed = vec![false; n];
    let mut discovery = Vec::with_capacity(n);
    // Breadth first from seeds at different layers: a queue by (layer,
    // order of arrival).
    let mut queue = BinaryHeap::new();
    let mut arrivals = 0usize;
    let mut seed = |v: usize,
                    l: usize,
                    layer: &mut Vec<usize>,
                    queue: &mut BinaryHeap<Reverse<(usize, usize, usize)>>| {
        layer[v] = l;
        queue.push(Reverse((l, arrivals, v)));
        arrivals += 1;
    };
    if n > 0 {
        seed(start, 0, &mut layer, &mut queue);
        fixed[start] = true;
    }
    for (k, &v) in chain.iter().enumerate() {
        if !fixed[v] {
            seed(v, k, &mut layer, &mut queue);
            fixed[v] = true;
        }
    }
    let mut done = vec![false; n];
    while let Some(Reverse((l, _, u))) = queue.pop() {
        if done[u] || l > layer[u] {
            continue;
        }
        done[u] = true;
        discovery.push(u);
        for &v in &adj[u] {
            if !fixed[v] && l + 1 < layer[v] {
                seed(v, l + 1, &mut layer, &mut queue);
            }
        }
    }
    let reachable: Vec<bool> = layer.iter().map(|&l| l != usize::MAX).collect();
    let deepest = layer.iter().filter(|&&l| l != usize::MAX).max().copied();
    let extra = deepest.map_or(0, |d| d + 1);
    let mut count = extra;
    for (v, l) in layer.iter_mut().enumerate() {
        if *l == usize::MAX {
            *l = extra;
            count = extra + 1;
            discovery.push(v);
        }
    }
    Layers { layer, reachable, discovery, count }
}

/// An item of a layer: a node, or where an edge passes through the layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Item {
    /// A node.
    Node(usize),
    /// Edge `edge` (index into the edges given to [`order`]) passing
    /// through this layer.
    Dummy(usize),
}

/// The layers' orders.
#[derive(Clone, Debug, PartialEq)]
pub struct Order {
    /// Each layer's items, top to bottom.
    pub rows: Vec<Vec<Item>>,
    /// Each edge's items from source to target (both ends included; empty
    /// for self loops and edges within a layer).
    pub routes: Vec<Vec<Item>>,
    /// Crossings between adjacent layers in the first order.
    pub initial_crossings: usize,
    /// Crossings in the order kept.
    pub crossings: usize,
}

/// Items are numbered: nodes `0..n`, then one number per dummy.
struct Work {
    n: usize,
    /// Per item: its layer.
    layer_of: Vec<usize>,
    /// Per item: neighbours in the layer before and after.
    up: Vec<Vec<usize>>,
    down: Vec<Vec<usize>>,
    /// Per adjacent layer pair (l, l + 1): segments (item in l, item in l + 1).
    segments: Vec<Vec<(usize, usize)>>,
}

impl Work {
    fn item(&self, id: usize, dummy_edge: &[usize]) -> Item {
        if id < self.n {
            Item::Node(id)
        } else {
            Item::Dummy(dummy_edge[id - self.n])
        }
    }
}

/// Crossings between adjacent layers of `rows` (item ids), given each
/// item's position in its layer.
fn crossings(work: &Work, pos: &[usize]) -> usize {
    let mut total = 0;
    for segs in &work.segments {
        let p: Vec<(usize, usize)> = segs.iter().map(|&(a, b)| (pos[a], pos[b])).collect();
        for (i, &(a1, b1)) in p.iter().enumerate() {
            for &(a2, b2) in &p[i + 1..] {
                if (a1 < a2 && b1 > b2) || (a1 > a2 && b1 < b2) {
                    total += 1;
                }
            }
        }
    }
    total
}

fn positions(rows: &[Vec<usize>], items: usize) -> Vec<usize> {
    let mut pos = vec![0; items];
    for r in rows {
        for (k, &id) in r.iter().enumerate() {
            pos[id] = k;
        }
    }
    pos
}

/// Sorts `row` by the barycentre of each item's `nbrs` positions.
fn sort_row(row: &mut [usize], nbrs: &[Vec<usize>], pos: &[usize]) {
    let key = |id: usize| {
        let ns = &nbrs[id];
        if ns.is_empty() {
            pos[id] as f64
        } else {
            ns.iter().map(|&m| pos[m] as f64).sum::<f64>() / ns.len() as f64
        }
    };
    let mut keyed: Vec<(f64, usize, usize)> = row.iter().map(|&id| (key(id), pos[id], id)).collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (slot, (_, _, id)) in row.iter_mut().zip(keyed) {
        *slot = id;
    }
}

/// Orders the layers for `edges` (source, target) between nodes laid out
/// by `layers` (see the module docs).
pub fn order(layers: &Layers, edges: &[(usize, usize)]) -> Order {
    let n = layers.layer.len();
    let mut layer_of = layers.layer.clone();
    let mut dummy_edge = Vec::new();
    let mut chains: Vec<Vec<usize>> = Vec::with_capacity(edges.len());
    for (e, &(u, v)) in edges.iter().enumerate() {
        let (lu, lv) = (layers.layer[u], layers.layer[v]);
        if lu == lv {
            chains.push(Vec::new());
            continue;
        }
        let mut chain = vec![u];
        let between: Vec<usize> = if lu < lv { (lu + 1..lv).collect() } else { (lv + 1..lu).rev().collect() };
        for l in between {
            chain.push(n + dummy_edge.len());
            dummy_edge.push(e);
            layer_of.push(l);
        }
        chain.push(v);
        chains.push(chain);
    }
    let items = layer_of.len();
    let mut work = Work {
        n,
        layer_of,
        up: vec![Vec::new(); items],
        down: vec![Vec::new(); items],
        segments: vec![Vec::new(); layers.count.saturating_sub(1)],
    };
    for chain in &chains {
        for w in chain.windows(2) {
            let (a, b) = if work.layer_of[w[0]] < work.layer_of[w[1]] { (w[0], w[1]) } else { (w[1], w[0]) };
            work.down[a].push(b);
            work.up[b].push(a);
            work.segments[work.layer_of[a]].push((a, b));
        }
    }
    let mut rows: Vec<Vec<usize>> = vec![Vec::new(); layers.count];
    for &v in &layers.discovery {
        rows[layers.layer[v]].push(v);
    }
    for id in n..items {
        rows[work.layer_of[id]].push(id);
    }
    let mut pos = positions(&rows, items);
    let initial_crossings = crossings(&work, &pos);
    let (mut best, mut best_c) = (rows.clone(), initial_crossings);
    for _ in 0..SWEEPS {
        if best_c == 0 {
            break;
        }
        for l in 1..rows.len() {
            sort_row(&mut rows[l], &work.up, &pos);
            pos = positions(&rows, items);
        }
        for l in (0..rows.len().saturating_sub(1)).rev() {
            sort_row(&mut rows[l], &work.down, &pos);
            pos = positions(&rows, items);
        }
        let c = crossings(&work, &pos);
        if c < best_c {
            best = rows.clone();
            best_c = c;
        }
    }
    let to_items = |ids: &[usize]| ids.iter().map(|&id| work.item(id, &dummy_edge)).collect::<Vec<_>>();
    Order {
        rows: best.iter().map(|r| to_items(r)).collect(),
        routes: chains.iter().map(|c| to_items(c)).collect(),
        initial_crossings,
        crossings: best_c,
    }
}

/// Least squares fit of `target` by a sequence whose consecutive values
/// are at least `min_gap[i]` apart (`min_gap[i]` between items i and
/// i + 1): pool adjacent violators on the values less their offsets.
fn fit_ordered(target: &[f64], min_gap: &[f64]) -> Vec<f64> {
    let mut offset = vec![0.0; target.len()];
    for i in 1..target.len() {
        offset[i] = offset[i - 1] + min_gap[i - 1];
    }
    // Blocks of (sum, count).
    let mut blocks: Vec<(f64, usize)> = Vec::new();
    for (t, o) in target.iter().zip(&offset) {
        blocks.push((t - o, 1));
        while blocks.len() > 1 {
            let (s1, c1) = blocks[blocks.len() - 1];
            let (s0, c0) = blocks[blocks.len() - 2];
            if s0 / c0 as f64 <= s1 / c1 as f64 {
                break;
            }
            blocks.pop();
            let last = blocks.len() - 1;
            blocks[last] = (s0 + s1, c0 + c1);
        }
    }
    let mut out = Vec::with_capacity(target.len());
    for (s, c) in blocks {
        out.extend(std::iter::repeat_n(s / c as f64, c));
    }
    out.iter().zip(&offset).map(|(z, o)| z + o).collect()
}

/// Vertical centres of the items of `order.rows`, px from the top (the
/// topmost item's top edge at 0): `height` gives each item's height and
/// `gap` the space between neighbours in a layer.
pub fn place(order: &Order, height: &dyn Fn(Item) -> f64, gap: f64) -> Vec<Vec<f64>> {
    let rows = &order.rows;
    // Neighbours of each (layer, slot) in the layers before and after.
    let mut at = std::collections::HashMap::new();
    for (l, r) in rows.iter().enumerate() {
        for (k, &it) in r.iter().enumerate() {
            at.insert(it, (l, k));
        }
    }
    // Per (layer, slot): the (layer, slot)s of its neighbours before and after.
    type Sides = [Vec<(usize, usize)>; 2];
    let mut nbrs: Vec<Vec<Sides>> = rows.iter().map(|r| vec![[Vec::new(), Vec::new()]; r.len()]).collect();
    for route in &order.routes {
        for w in route.windows(2) {
            let (a, b) = (at[&w[0]], at[&w[1]]);
            let (a, b) = if a.0 < b.0 { (a, b) } else { (b, a) };
            nbrs[a.0][a.1][1].push(b);
            nbrs[b.0][b.1][0].push(a);
        }
    }
    let heights: Vec<Vec<f64>> = rows.iter().map(|r| r.iter().map(|&it| height(it)).collect()).collect();
    let gaps: Vec<Vec<f64>> =
        heights.iter().map(|h| h.windows(2).map(|w| (w[0] + w[1]) / 2.0 + gap).collect()).collect();
    // Start stacked from 0.
    let mut y: Vec<Vec<f64>> = heights
        .iter()
        .zip(&gaps)
        .map(|(h, g)| {
            let first = h.first().map_or(0.0, |h| h / 2.0);
            std::iter::once(first)
                .chain(g.iter().scan(first, |y, g| {
                    *y += g;
                    Some(*y)
                }))
                .collect()
        })
        .collect();
    for pass in 0..2 * PLACE_PASSES {
        let side = pass % 2;
        let ls: Vec<usize> = if side == 0 {
            (1..rows.len()).collect()
        } else {
            (0..rows.len().saturating_sub(1)).rev().collect()
        };
        for l in ls {
            let target: Vec<f64> = (0..rows[l].len())
                .map(|k| {
                    let ns = &nbrs[l][k][side];
                    if ns.is_empty() {
                        y[l][k]
                    } else {
                        ns.iter().map(|&(m, j)| y[m][j]).sum::<f64>() / ns.len() as f64
                    }
                })
                .collect();
            y[l] = fit_ordered(&target, &gaps[l]);
        }
    }
    let top = y
        .iter()
        .zip(&heights)
        .flat_map(|(ys, hs)| ys.iter().zip(hs).map(|(y, h)| y - h / 2.0))
        .fold(f64::INFINITY, f64::min);
    if top.is_finite() {
        for v in y.iter_mut().flatten() {
            *v -= top;
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0 is the start; 1, 2 in layer 1; 3, 4, 5 in layer 2; 6 is not
    /// reached (its own layer 3). Edge 5 -> 0 goes back two layers and
    /// passes layer 1 as a dummy; 6 -> 4 goes back one.
    ///
    /// First order (discovery): [0] [1 2 d] [3 4 5] [6]. Between layers 1
    /// and 2 the segments are 1-3 (0,0), 1-4 (0,1), 2-3 (1,0), 2-5 (1,2),
    /// d-5 (2,2): 1-4 crosses 2-3, one crossing. The down sweep keeps
    /// [1 2 d] (all three hang from 0 at position 0, ties keep the order)
    /// and sorts layer 2 by barycentres 3: (0+1)/2, 4: 0, 5: (1+2)/2 to
    /// [4 3 5], no crossing; the up sweep changes nothing.
    #[test]
    fn a_small_graph_is_layered_and_its_crossing_removed() {
        let edges = [(0, 1), (0, 2), (1, 3), (1, 4), (2, 3), (2, 5), (5, 0), (6, 4)];
        let l = layers(7, 0, &edges, &[]);
        assert_eq!(l.layer, vec![0, 1, 1, 2, 2, 2, 3]);
        assert_eq!(l.reachable, vec![true, true, true, true, true, true, false]);
        assert_eq!(l.discovery, vec![0, 1, 2, 3, 4, 5, 6]);
        assert_eq!(l.count, 4);
        let o = order(&l, &edges);
        assert_eq!(o.initial_crossings, 1);
        assert_eq!(o.crossings, 0);
        use Item::{Dummy as D, Node as N};
        assert_eq!(o.rows, vec![vec![N(0)], vec![N(1), N(2), D(6)], vec![N(4), N(3), N(5)], vec![N(6)]]);
        assert_eq!(o.routes[6], vec![N(5), D(6), N(0)]);
        assert_eq!(o.routes[7], vec![N(6), N(4)]);
        // Placement keeps each layer's order and spacing.
        let y = place(&o, &|it| if matches!(it, Item::Node(_)) { 20.0 } else { 4.0 }, 10.0);
        for (row, ys) in o.rows.iter().zip(&y) {
            for k in 1..row.len() {
                let h = |it: Item| if matches!(it, Item::Node(_)) { 20.0 } else { 4.0 };
                assert!(ys[k] - ys[k - 1] >= (h(row[k]) + h(row[k - 1])) / 2.0 + 10.0 - 1e-9, "{ys:?}");
            }
        }
    }

    /// K(2,2) between layers 1 and 2 has one crossing in every order; a
    /// chain 0 -> 1 -> 3 -> 4 over 0 -> 4 pushes 3 and 4 right.
    #[test]
    fn an_unavoidable_crossing_stays_and_a_chain_reads_left_to_right() {
        let edges = [(0, 1), (0, 2), (1, 3), (1, 4), (2, 3), (2, 4)];
        let o = order(&layers(5, 0, &edges, &[]), &edges);
        assert_eq!((o.initial_crossings, o.crossings), (1, 1));
        let edges = [(0, 1), (0, 4), (1, 3), (3, 4), (4, 2)];
        // Breadth first: 1 and 4 at 1, 2 and 3 at 2.
        assert_eq!(layers(5, 0, &edges, &[]).layer, vec![0, 1, 2, 2, 1]);
        // The chain fixes 1 at 1, 3 at 2, 4 at 3; 2, reached from 4 only,
        // goes one right of it.
        let l = layers(5, 0, &edges, &[0, 1, 3, 4]);
        assert_eq!(l.layer, vec![0, 1, 4, 2, 3]);
        assert_eq!(l.discovery, vec![0, 1, 3, 4, 2]);
    }

    #[test]
    fn fitting_keeps_order_and_spacing() {
        let y = fit_ordered(&[5.0, 0.0, 20.0], &[10.0, 10.0]);
        // 5 and 0 pool to (5 + (0 - 10)) / 2 = -2.5 → -2.5, 7.5; 20 stays.
        assert_eq!(y, vec![-2.5, 7.5, 20.0]);
    }
}
