use super::*;
use proptest::prelude::*;

fn ob(shape: &Shape) -> Obstacle<'_> {
    Obstacle { shape, inflation: 0.0 }
}

/// The smallest `sd − inflation` at points at most `step` apart along the polyline, with the
/// exact signed distances of geometry.rs (independent of the planner's segment distances).
fn sampled_clearance(obstacles: &[Obstacle], points: &[Vec<f64>], step: f64) -> f64 {
    let mut kept = f64::INFINITY;
    for w in points.windows(2) {
        let n = (distance(&w[0], &w[1]) / step).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let p: Vec<f64> = w[0].iter().zip(&w[1]).map(|(a, b)| a + t * (b - a)).collect();
            for o in obstacles {
                kept = kept.min(o.shape.signed_distance(&p) - o.inflation);
            }
        }
    }
    kept
}

/// A brute-force 4-connected grid search over [lo, hi] with cells of side `h`: a cell is free when
/// its centre keeps `clearance + h/√2`, so every point of it keeps `clearance` and a grid path
/// (start → its cell's centre → … → the goal's cell's centre → goal) is a path of the grown scene.
/// Returns that path's length, or None.
fn grid_search(obstacles: &[Obstacle], start: [f64; 2], goal: [f64; 2], clearance: f64, lo: [f64; 2], hi: [f64; 2], h: f64) -> Option<f64> {
    let (nx, ny) = (((hi[0] - lo[0]) / h).ceil() as usize, ((hi[1] - lo[1]) / h).ceil() as usize);
    let center = |i: usize, j: usize| [lo[0] + (i as f64 + 0.5) * h, lo[1] + (j as f64 + 0.5) * h];
    let free = |i: usize, j: usize| {
        let c = center(i, j);
        obstacles.iter().all(|o| o.shape.signed_distance(&c) - o.inflation >= clearance + h * std::f64::consts::FRAC_1_SQRT_2)
    };
    let cell = |p: [f64; 2]| (((p[0] - lo[0]) / h).floor() as usize, ((p[1] - lo[1]) / h).floor() as usize);
    let (s, g) = (cell(start), cell(goal));
    if !free(s.0, s.1) || !free(g.0, g.1) {
        return None;
    }
    let free_grid: Vec<bool> = (0..nx * ny).map(|k| free(k % nx, k / nx)).collect();
    let mut dist = vec![usize::MAX; nx * ny];
    let mut queue = std::collections::VecDeque::new();
    dist[s.0 + s.1 * nx] = 0;
    queue.push_back(s);
    while let Some((i, j)) = queue.pop_front() {
        let d = dist[i + j * nx];
        if (i, j) == g {
            let (cs, cg) = (center(s.0, s.1), center(g.0, g.1));
            return Some(d as f64 * h + distance(&start, &cs) + distance(&goal, &cg));
        }
        let mut push = |a: usize, b: usize| {
            if a < nx && b < ny && free_grid[a + b * nx] && dist[a + b * nx] == usize::MAX {
                dist[a + b * nx] = d + 1;
                queue.push_back((a, b));
            }
        };
        push(i + 1, j);
        push(i.wrapping_sub(1), j);
        push(i, j + 1);
        push(i, j.wrapping_sub(1));
    }
    None
}

fn regular_polygon(c: [f64; 2], r: f64, k: usize, phase: f64) -> Shape {
    let vertices = (0..k)
        .map(|i| {
            let a = phase + std::f64::consts::TAU * i as f64 / k as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect();
    Shape::Polygon { vertices }
}

/// A random obstacle across the straight line from (0, 0) to (length, 0).
fn obstacle(kind: u8, x: f64, y: f64, size: f64, aspect: f64, phase: f64, k: usize) -> Shape {
    match kind % 3 {
        0 => Shape::Ball { center: vec![x, y], radius: size },
        1 => Shape::Box { lo: vec![x - size * aspect, y - size], hi: vec![x + size * aspect, y + size] },
        _ => regular_polygon([x, y], size, k, phase),
    }
}

#[test]
fn a_slalom_goes_round_each_pylon_at_the_clearance() {
    // Pylons alternating from the top and the bottom; the straight way crosses all three.
    let pylons = [
        Shape::Box { lo: vec![1.5, -0.5], hi: vec![2.0, 3.0] },
        Shape::Box { lo: vec![3.5, -3.0], hi: vec![4.0, 0.5] },
        Shape::Box { lo: vec![5.5, -0.5], hi: vec![6.0, 3.0] },
    ];
    let obstacles: Vec<Obstacle> = pylons.iter().map(ob).collect();
    let r = route(&obstacles, &[0.0, 0.0], &[8.0, 0.0], 0.3).unwrap();
    assert_eq!(r.method, Method::TangentGraph);
    assert!(r.kept >= 0.3 - 1e-9, "{r:?}");
    assert!(sampled_clearance(&obstacles, &r.points, 1e-3) >= 0.3 - 1e-9);
    // Below the first pylon (y < −0.8), above the second (y > 0.8), below the third.
    let ys = |x0: f64, x1: f64| r.points.iter().filter(|p| p[0] >= x0 && p[0] <= x1).map(|p| p[1]).collect::<Vec<_>>();
    assert!(ys(1.5, 2.0).iter().all(|y| *y <= -0.8 + 1e-9), "{:?}", r.points);
    assert!(ys(3.5, 4.0).iter().all(|y| *y >= 0.8 - 1e-9), "{:?}", r.points);
    assert!(ys(5.5, 6.0).iter().all(|y| *y <= -0.8 + 1e-9), "{:?}", r.points);
    assert!(r.length <= r.polyline_length() + 1e-12 && r.polyline_length() <= r.length * 1.001);
}

#[test]
fn a_circle_detour_is_the_exact_tangent_arc_tangent_length() {
    // Start and goal at distance 2 from the centre of a disc of radius 1 (grown by 0.5 to 1.5):
    // two tangents of length √(4 − 2.25) and the arc between the tangent points.
    let disc = Shape::Ball { center: vec![2.0, 0.0], radius: 1.0 };
    let obstacles = [ob(&disc)];
    let r = route(&obstacles, &[0.0, 0.0], &[4.0, 0.0], 0.5).unwrap();
    let (d, rr) = (2.0f64, 1.5f64);
    let tangent = (d * d - rr * rr).sqrt();
    let alpha = (rr / d).acos();
    let exact = 2.0 * tangent + rr * (std::f64::consts::PI - 2.0 * alpha);
    assert!((r.length - exact).abs() < 1e-9, "{} vs {exact}", r.length);
}

#[test]
fn a_caged_goal_is_refused_and_an_open_way_is_straight() {
    let cage: Vec<Shape> = (0..8)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 8.0;
            Shape::Ball { center: vec![5.0 + 1.5 * a.cos(), 1.5 * a.sin()], radius: 0.5 }
        })
        .collect();
    let obstacles: Vec<Obstacle> = cage.iter().map(ob).collect();
    assert_eq!(route(&obstacles, &[0.0, 0.0], &[5.0, 0.0], 0.1), Err(NoRoute::Separated));
    assert_eq!(route(&obstacles, &[0.0, 0.0], &[5.0, 0.0], 0.05).map(|r| r.method), Ok(Method::TangentGraph));
    assert_eq!(route(&obstacles, &[0.0, 3.0], &[10.0, 3.0], 0.1).map(|r| r.method), Ok(Method::Straight));
    assert_eq!(route(&obstacles, &[5.0, 1.5], &[0.0, 0.0], 0.1), Err(NoRoute::StartBlocked));
}

#[test]
fn the_lattice_goes_round_a_wall_in_3d() {
    let wall = Shape::Box { lo: vec![1.0, -2.0, -2.0], hi: vec![1.5, 2.0, 2.0] };
    let obstacles = [ob(&wall)];
    let r = route(&obstacles, &[0.0, 0.0, 0.0], &[3.0, 0.0, 0.0], 0.2).unwrap();
    assert_eq!(r.method, Method::Lattice);
    assert!(r.kept >= 0.2 - 1e-9);
    assert!(sampled_clearance(&obstacles, &r.points, 1e-3) >= 0.2 - 1e-9);
    assert_eq!(r.points.first().map(|p| p.as_slice()), Some(&[0.0, 0.0, 0.0][..]));
    assert_eq!(r.points.last().map(|p| p.as_slice()), Some(&[3.0, 0.0, 0.0][..]));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Random scenes with obstacles across the straight line from the start to the goal (and,
    /// for some, a cage of discs round the goal whose gaps may or may not close at the
    /// clearance): a route keeps the clearance at every point sampled 1 mm apart (exact
    /// distances of geometry.rs), runs from the start to the goal and is no longer than a
    /// brute-force grid path; a refusal comes with no grid path either.
    #[test]
    fn routes_keep_the_clearance_and_refusals_have_no_grid_path(
        length in 4.0f64..9.0,
        clearance in 0.05f64..0.4,
        across in proptest::collection::vec((0u8..3, 0.15f64..0.85, -0.6f64..0.6, 0.2f64..1.4, 0.3f64..2.0, 0.0f64..6.3, 3usize..7), 1..5),
        cage in proptest::option::of((6usize..10, 0.9f64..1.6, 0.25f64..0.7)),
    ) {
        let mut shapes: Vec<Shape> = across.iter().map(|&(kind, at, y, size, aspect, phase, k)| obstacle(kind, at * length, y, size, aspect, phase, k)).collect();
        if let Some((k, ring, radius)) = cage {
            for i in 0..k {
                let a = std::f64::consts::TAU * i as f64 / k as f64 + 0.3;
                shapes.push(Shape::Ball { center: vec![length + ring * a.cos(), ring * a.sin()], radius });
            }
        }
        let obstacles: Vec<Obstacle> = shapes.iter().map(ob).collect();
        let (start, goal) = ([0.0, 0.0], [length, 0.0]);
        let free = |p: [f64; 2]| obstacles.iter().all(|o| o.shape.signed_distance(&p) >= clearance);
        prop_assume!(free(start) && free(goal));
        let grid = grid_search(&obstacles, start, goal, clearance, [-4.0, -5.0], [length + 4.0, 5.0], 0.04);
        match route(&obstacles, &start, &goal, clearance) {
            Ok(r) => {
                prop_assert!(r.kept >= clearance - 1e-9, "stated {} < {}", r.kept, clearance);
                let sampled = sampled_clearance(&obstacles, &r.points, 1e-3);
                prop_assert!(sampled >= clearance - 1e-9, "sampled clearance {} < {}", sampled, clearance);
                prop_assert_eq!(r.points.first().cloned(), Some(start.to_vec()));
                prop_assert_eq!(r.points.last().cloned(), Some(goal.to_vec()));
                prop_assert!(r.length <= r.polyline_length() + 1e-9);
                if let Some(g) = grid {
                    prop_assert!(r.length <= g + 1e-9, "route {} longer than a grid path {}", r.length, g);
                }
            }
            Err(e) => {
                prop_assert_eq!(e, NoRoute::Separated);
                prop_assert!(grid.is_none(), "refused, but a grid path of length {:?} exists", grid);
            }
        }
    }
}
