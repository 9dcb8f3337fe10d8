//! The 3-D lattice planner (docs/method.md#planning): A* over the cells of a lattice whose every
//! point keeps the clearance, then line-of-sight shortcutting. Resolution-complete only.
//!
//! The lattice spans the bounding box of the start, the goal and the obstacles, widened by
//! `2·(inflation + clearance)` and a cell, with cells of side h chosen so that it has at most
//! [`MAX_CELLS`] cells. A cell is free when its centre keeps `clearance + h·√3/2` (the distance
//! is 1-Lipschitz, so every point of the cell keeps `clearance`); neighbours share a face, so the
//! segment between their centres lies in the two cells. The start and the goal join the lattice
//! at their own cells' centres when the segment to it is free. A segment is free when samples
//! at most `s` apart keep `clearance + s/2` (again by the Lipschitz bound, every point between
//! keeps `clearance`). "No route" therefore means no route through this lattice's free cells: a
//! passage narrower than about a cell plus twice the clearance may be missed.

use super::{distance, Cost, Method, NoRoute, Obstacle, Route};

/// The lattice has at most this many cells.
pub const MAX_CELLS: usize = 200_000;

fn clearance_at(obstacles: &[Obstacle], p: &[f64]) -> f64 {
    obstacles.iter().map(|o| o.shape.signed_distance(p) - o.inflation).fold(f64::INFINITY, f64::min)
}

/// Whether every point of [a, b] keeps `clearance` (samples `s ≤ step` apart keeping `clearance +
/// s/2`).
pub(crate) fn segment_free(obstacles: &[Obstacle], a: &[f64], b: &[f64], clearance: f64, step: f64) -> bool {
    let len = distance(a, b);
    let n = (len / step).ceil().max(1.0) as usize;
    let s = len / n as f64;
    (0..=n).all(|k| {
        let w = k as f64 / n as f64;
        let p: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + w * (y - x)).collect();
        clearance_at(obstacles, &p) >= clearance + 0.5 * s
    })
}

pub(super) fn shortest(obstacles: &[Obstacle], start: &[f64], goal: &[f64], clearance: f64) -> Result<Route, NoRoute> {
    let dim = start.len();
    let mut lo: Vec<f64> = start.iter().zip(goal).map(|(a, b)| a.min(*b)).collect();
    let mut hi: Vec<f64> = start.iter().zip(goal).map(|(a, b)| a.max(*b)).collect();
    for o in obstacles {
        let (l, h) = o.shape.bounds();
        let pad = 2.0 * (o.inflation + clearance);
        for i in 0..dim {
            lo[i] = lo[i].min(l[i] - pad);
            hi[i] = hi[i].max(h[i] + pad);
        }
    }
    let volume: f64 = lo.iter().zip(&hi).map(|(l, h)| (h - l).max(1e-6)).product();
    let mut h = (volume / MAX_CELLS as f64).powf(1.0 / dim as f64);
    for i in 0..dim {
        lo[i] -= h;
        hi[i] += h;
    }
    let counts = |h: f64| -> Vec<usize> { lo.iter().zip(&hi).map(|(l, u)| ((u - l) / h).ceil().max(1.0) as usize).collect() };
    let mut n = counts(h);
    while n.iter().product::<usize>() > MAX_CELLS {
        h *= 1.05;
        n = counts(h);
    }
    let index = |c: &[usize]| c.iter().zip(&n).rev().fold(0usize, |acc, (ci, ni)| acc * ni + ci);
    let center = |c: &[usize]| -> Vec<f64> { (0..dim).map(|i| lo[i] + (c[i] as f64 + 0.5) * h).collect() };
    let cell_of = |p: &[f64]| -> Vec<usize> { (0..dim).map(|i| (((p[i] - lo[i]) / h).floor().max(0.0) as usize).min(n[i] - 1)).collect() };
    let margin = clearance + 0.5 * h * (dim as f64).sqrt();
    let total: usize = n.iter().product();
    let mut free = vec![false; total];
    let mut c = vec![0usize; dim];
    for (k, cell) in free.iter_mut().enumerate() {
        let mut r = k;
        for (ci, ni) in c.iter_mut().zip(&n) {
            *ci = r % ni;
            r /= ni;
        }
        *cell = clearance_at(obstacles, &center(&c)) >= margin;
    }
    let step = 0.25 * h;
    let (sc, gc) = (cell_of(start), cell_of(goal));
    let (si, gi) = (index(&sc), index(&gc));
    let joins = |p: &[f64], cell: &[usize], k: usize| free[k] && segment_free(obstacles, p, &center(cell), clearance, step);
    if !joins(start, &sc, si) || !joins(goal, &gc, gi) {
        return Err(NoRoute::Separated);
    }
    let decode = |k: usize| -> Vec<usize> {
        let mut r = k;
        (0..dim)
            .map(|i| {
                let v = r % n[i];
                r /= n[i];
                v
            })
            .collect()
    };
    let goal_center = center(&gc);
    let found = pathfinding::prelude::astar(
        &si,
        |&k| {
            let c = decode(k);
            let mut out = Vec::with_capacity(2 * dim);
            for i in 0..dim {
                for up in [false, true] {
                    let mut d = c.clone();
                    if up && c[i] + 1 < n[i] {
                        d[i] += 1;
                    } else if !up && c[i] > 0 {
                        d[i] -= 1;
                    } else {
                        continue;
                    }
                    let j = index(&d);
                    if free[j] {
                        out.push((j, Cost(h)));
                    }
                }
            }
            out
        },
        |&k| Cost(distance(&center(&decode(k)), &goal_center)),
        |&k| k == gi,
    );
    let Some((cells, _)) = found else {
        return Err(NoRoute::Separated);
    };
    let mut chain: Vec<Vec<f64>> = vec![start.to_vec()];
    chain.extend(cells.iter().map(|&k| center(&decode(k))));
    chain.push(goal.to_vec());
    // Line-of-sight shortcutting: from each kept point, the farthest later point in sight.
    let mut points = vec![chain[0].clone()];
    let mut at = 0;
    while at + 1 < chain.len() {
        let mut next = at + 1;
        for j in (at + 2..chain.len()).rev() {
            if segment_free(obstacles, &chain[at], &chain[j], clearance, step) {
                next = j;
                break;
            }
        }
        points.push(chain[next].clone());
        at = next;
    }
    let length = points.windows(2).map(|w| distance(&w[0], &w[1])).sum();
    let kept = points
        .windows(2)
        .map(|w| {
            let len = distance(&w[0], &w[1]);
            let m = (len / step).ceil().max(1.0) as usize;
            (0..=m)
                .map(|k| {
                    let t = k as f64 / m as f64;
                    let p: Vec<f64> = w[0].iter().zip(&w[1]).map(|(a, b)| a + t * (b - a)).collect();
                    clearance_at(obstacles, &p) - 0.5 * len / m as f64
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min);
    Ok(Route { points, length, clearance, kept, method: Method::Lattice })
}
