//! The ergc side of `bench/run.sh` (not a user command): times ergc's library on the same work
//! the Python tools get, and prints one JSON object per call on standard output.
//!
//! ```text
//! bench_ergc traces DIR                 write the monitor traces (CSV) the tools all read
//! bench_ergc monitor SPEC CSV REPS      library evaluation at t_0 (CSV parsed once, untimed)
//! bench_ergc simulate SPEC REPS         whole ERG-CBF runs (every control step recorded)
//! bench_ergc filter-problem SPEC        the point-mass safety-filter problem as JSON
//! bench_ergc filter SPEC STEPS REPS     that filter with ergc's exact QP: rollouts and single calls
//! bench_ergc scaling SPEC SVG           steps/s against obstacles, monitor time against length
//! bench_ergc scaling-run SPEC N REPS    REPS untimed runs with N obstacles (for `perf stat`, callgrind)
//! bench_ergc tune SPEC REPS             one simulation, one sensitivity gradient, central differences
//! ```
//!
//! Method, for every timed quantity: one untimed warm-up call, then REPS timed calls; the median
//! (and the minimum) of the REPS wall times is reported.

use std::time::Instant;

use ergc::check::typed::Mission;
use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::geometry::Shape;
use ergc::monitor::{evaluate_nodes, parse_trace, TraceView, Workspace};
use ergc::sim::qp::{ExactSolver, QpProblem, QpSolution, QpSolver};
use plotters::prelude::*;
use serde_json::json;

/// Sample counts of the monitor traces.
const SIZES: [usize; 3] = [8_001, 80_001, 800_001];
/// Sampling period of the monitor traces (s).
const DT: f64 = 0.01;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| args.get(i).map(String::as_str).unwrap_or_else(|| usage());
    let number = |i: usize| arg(i).parse::<usize>().unwrap_or_else(|_| usage());
    let out = match arg(0) {
        "traces" => traces(arg(1)),
        "monitor" => monitor(arg(1), arg(2), number(3)),
        "simulate" => simulate(arg(1), number(2)),
        "filter-problem" => FilterProblem::from_program(&program(arg(1))).to_json(),
        "filter" => filter(arg(1), number(2), number(3)),
        "scaling" => scaling(arg(1), arg(2)),
        "scaling-run" => scaling_run(arg(1), number(2), number(3)),
        "tune" => tune(arg(1), number(2)),
        "online" => online(arg(1), number(2), number(3)),
        _ => usage(),
    };
    println!("{out}");
}

fn usage() -> ! {
    eprintln!(
        "usage: bench_ergc traces DIR | monitor SPEC CSV REPS | simulate SPEC REPS | filter-problem SPEC | filter SPEC STEPS REPS | scaling SPEC SVG | scaling-run SPEC N REPS | tune SPEC REPS | online FORMULA SAMPLES REPS"
    );
    std::process::exit(2)
}

fn fail(what: &str) -> ! {
    eprintln!("bench_ergc: {what}");
    std::process::exit(1)
}

/// Median and minimum of `reps` timed calls of `f` after one warm-up call, in seconds.
fn time(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let mut times: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], times[0])
}

fn mission(path: &str) -> Mission {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| fail(&format!("{path}: {e}")));
    mission_text(&text, path)
}

fn mission_text(text: &str, name: &str) -> Mission {
    let fe = ergc::pipeline::front_end(0, text, &CheckOptions { name: name.into(), overrides: vec![] });
    fe.mission.unwrap_or_else(|| fail(&format!("{name} does not check")))
}

fn program(path: &str) -> Program {
    program_of(&mission(path))
}

fn program_of(m: &Mission) -> Program {
    compile(m).unwrap_or_else(|_| fail("the mission does not compile")).0
}

// ---------------------------------------------------------------------------------------------
// Monitor

/// The signals of the monitor traces: `sin(0.37·t + phase) − 0.2` (as `benches/monitor.rs`).
fn signal(n: usize, phase: f64) -> Vec<f64> {
    (0..n).map(|k| (0.37 * k as f64 * DT + phase).sin() - 0.2).collect()
}

/// Writes `reach_avoid_N.csv` (columns r1, r2, r3) and `nested_N.csv` (column a) for every size;
/// numbers in Rust's shortest round-trip form, so every tool reads the same doubles.
fn traces(dir: &str) -> String {
    std::fs::create_dir_all(dir).unwrap_or_else(|e| fail(&format!("{dir}: {e}")));
    let mut written = vec![];
    for n in SIZES {
        for (name, columns) in [
            ("reach_avoid", vec![("r1", signal(n, 0.0)), ("r2", signal(n, 1.0)), ("r3", signal(n, 2.0))]),
            ("nested", vec![("a", signal(n, 0.5))]),
        ] {
            let mut text = String::from("time");
            for (c, _) in &columns {
                text.push(',');
                text.push_str(c);
            }
            text.push('\n');
            for k in 0..n {
                text.push_str(&format!("{}", k as f64 * DT));
                for (_, v) in &columns {
                    text.push_str(&format!(",{}", v[k]));
                }
                text.push('\n');
            }
            let path = format!("{dir}/{name}_{n}.csv");
            std::fs::write(&path, text).unwrap_or_else(|e| fail(&format!("{path}: {e}")));
            written.push(path);
        }
    }
    json!({ "written": written }).to_string()
}

/// Library evaluation of SPEC's formula at t_0 on a parsed CSV: `evaluate_nodes` with a reused
/// workspace (what `ergc monitor` does after reading the file).
fn monitor(spec: &str, csv: &str, reps: usize) -> String {
    let m = mission(spec);
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| fail(&format!("{csv}: {e}")));
    let wanted: Vec<(&str, &[&str])> = m.signals.iter().map(|s| (s.name.as_str(), &[][..])).collect();
    let trace = parse_trace(&text, &wanted).unwrap_or_else(|e| fail(&format!("{csv}: {e:?}")));
    let slices = trace.column_slices();
    let view = TraceView { times: &trace.times, columns: &slices, position: None };
    let mut ws = Workspace::new();
    let mut value = f64::NAN;
    let (median, min) = time(reps, || {
        evaluate_nodes(&m.formulas, &m.regions, view, m.spec, &[], &mut ws).unwrap_or_else(|e| fail(&format!("{e:?}")));
        value = ws.value(m.spec, 0).map_or(f64::NAN, |v| v.robustness);
    });
    let start = Instant::now();
    let parsed = parse_trace(&text, &wanted).map(|t| t.len()).unwrap_or(0);
    let parse_s = start.elapsed().as_secs_f64();
    json!({ "value": value, "median_s": median, "min_s": min, "samples": parsed, "parse_s": parse_s }).to_string()
}

/// The streaming monitor's cost per sample: FORMULA over signal `a` (the `nested` trace's
/// signal), SAMPLES samples fed one `update` at a time (verdicts drained after each), per rep a
/// `reset` first. Median and minimum seconds per sample.
fn online(formula: &str, samples: usize, reps: usize) -> String {
    use ergc::monitor::{Final, MonitorOptions};
    let mut monitor = ergc::pipeline::monitor::formula_monitor(0, formula, &["a"], &MonitorOptions::default())
        .unwrap_or_else(|d| fail(&format!("{d:?}")));
    let a = signal(samples, 0.5);
    let mut finals: Vec<Final> = Vec::new();
    let mut last = f64::NAN;
    let mut count = 0;
    let (median, min) = time(reps, || {
        monitor.reset();
        count = 0;
        for (k, &v) in a.iter().enumerate() {
            monitor.update(k as f64 * DT, &[v]).unwrap_or_else(|e| fail(&format!("{e:?}")));
            monitor.take_finalized(&mut finals);
            count += finals.len();
            if let Some(f) = finals.last() {
                last = f.verdict.robustness;
            }
        }
    });
    let n = samples as f64;
    json!({ "median_s_per_sample": median / n, "min_s_per_sample": min / n, "finals": count, "last": last }).to_string()
}

// ---------------------------------------------------------------------------------------------
// Control loop

/// Whole runs of SPEC's ERG-CBF loop: median time per run and per control step.
fn simulate(spec: &str, reps: usize) -> String {
    let p = program(spec);
    let mut summary = (0, 0.0, 0.0);
    let (median, min) = time(reps, || {
        let trace = ergc::sim::erg::simulate(std::hint::black_box(&p));
        let last = trace.len() - 1;
        summary = (trace.len(), trace.g[0][last], trace.g[1][last]);
    });
    let steps = p.simulate.steps as f64;
    json!({
        "samples": summary.0, "final_g": [summary.1, summary.2],
        "median_s": median, "min_s": min, "per_step_s": median / steps, "steps_per_s": steps / median,
    })
    .to_string()
}

/// Tuning's unit of work on the whole mission (loss over the whole run): one plain simulation
/// with its loss, one forward-sensitivity gradient (plant derivatives included), and the
/// 2·|θ| + 1 simulations of central differences (relative step 1e-6), with the two gradients'
/// relative difference as the check that both compute the same thing.
fn tune(spec: &str, reps: usize) -> String {
    use ergc::tune::{self, plant, Parameters};
    let text = std::fs::read_to_string(spec).unwrap_or_else(|e| fail(&format!("{spec}: {e}")));
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions::default());
    let m = fe.mission.unwrap_or_else(|| fail("the spec does not check"));
    let params = Parameters::of(&m).unwrap_or_else(|_| fail("the plant cannot be tuned"));
    let prog = tune::program_at(&params, &m, &params.values).unwrap_or_else(|_| fail("does not compile"));
    let (sim_median, sim_min) = time(reps, || {
        let trace = ergc::sim::erg::simulate(std::hint::black_box(&prog));
        std::hint::black_box(tune::trace_loss(&prog, &trace, None));
    });
    let mut gradient = Vec::new();
    let (grad_median, grad_min) = time(reps, || {
        let derivs = plant::plant_derivatives(std::hint::black_box(&prog), &params.directions).unwrap_or_else(|_| fail("derivatives"));
        gradient = tune::simulate_with_sensitivities(&prog, &derivs).gradient(None);
    });
    let q = params.values.len();
    let steps: Vec<f64> = params.values.iter().map(|v| 1e-6 * v.abs().max(1.0)).collect();
    let progs: Vec<Program> = (0..2 * q + 1)
        .map(|i| {
            let mut v = params.values.clone();
            if i > 0 {
                v[(i - 1) / 2] += if i % 2 == 0 { -steps[(i - 1) / 2] } else { steps[(i - 1) / 2] };
            }
            tune::program_at(&params, &m, &v).unwrap_or_else(|_| fail("does not compile at a perturbed θ"))
        })
        .collect();
    let mut losses = vec![0.0; progs.len()];
    let (fd_median, fd_min) = time(reps, || {
        for (l, p) in losses.iter_mut().zip(&progs) {
            *l = tune::trace_loss(p, &ergc::sim::erg::simulate(p), None);
        }
    });
    let fd: Vec<f64> = (0..q).map(|i| (losses[2 * i + 1] - losses[2 * i + 2]) / (2.0 * steps[i])).collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff: Vec<f64> = gradient.iter().zip(&fd).map(|(a, b)| a - b).collect();
    json!({
        "parameters": params.names, "simulation_median_s": sim_median, "simulation_min_s": sim_min,
        "gradient_median_s": grad_median, "gradient_min_s": grad_min, "fd_median_s": fd_median, "fd_min_s": fd_min,
        "fd_simulations": 2 * q + 1, "gradient": gradient, "fd_gradient": fd,
        "relative_difference": norm(&diff) / norm(&fd).max(1e-300),
    })
    .to_string()
}

/// A plain CBF safety filter on a point mass `ẋ = u` with the mission's obstacles (discs):
///
/// ```text
/// u*(x) = argmin ½‖u − u_nom(x)‖²  s.t.  ∇h_j(x)ᵀu ≥ −α h_j(x) (every obstacle j),  |u_i| ≤ u_max
/// u_nom(x) = k (goal − x),  h_j(x) = ‖x − c_j‖ − r_j,  x_{k+1} = x_k + dt · u*(x_k)
/// ```
///
/// with α and u_max from the mission's governor, dt from its `simulate`, goal the centre of the
/// first task's region and k = 1. Every tool of `bench/run.sh` solves exactly this.
struct FilterProblem {
    centers: Vec<[f64; 2]>,
    radii: Vec<f64>,
    alpha: f64,
    u_max: f64,
    gain: f64,
    goal: [f64; 2],
    x0: [f64; 2],
    dt: f64,
}

impl FilterProblem {
    fn from_program(p: &Program) -> FilterProblem {
        let mut centers = vec![];
        let mut radii = vec![];
        for ob in &p.obstacles {
            match &ob.shape {
                Shape::Ball { center, radius } if center.len() == 2 => {
                    centers.push([center[0], center[1]]);
                    radii.push(radius + ob.inflation);
                }
                _ => fail("the point-mass filter takes planar discs only"),
            }
        }
        let goal = match p.tasks.first().map(|t| serde_json::to_value(&t.h).unwrap_or_default()) {
            Some(h) => find_center(&h).unwrap_or_else(|| fail("no goal centre in the first task")),
            None => fail("the mission has no task"),
        };
        FilterProblem {
            centers,
            radii,
            alpha: p.governor.alpha,
            u_max: p.governor.u_max,
            gain: 1.0,
            goal,
            x0: [p.plant.g0[0], p.plant.g0[1]],
            dt: p.simulate.dt,
        }
    }

    fn to_json(&self) -> String {
        json!({
            "centers": self.centers, "radii": self.radii, "alpha": self.alpha, "u_max": self.u_max,
            "gain": self.gain, "goal": self.goal, "x0": self.x0, "dt": self.dt,
        })
        .to_string()
    }

    /// Writes the QP at `x` into `qp` in place (H = I stays, rows rebuilt).
    fn build(&self, x: [f64; 2], qp: &mut QpProblem) {
        for ((q, goal), xi) in qp.q.iter_mut().zip(self.goal).zip(x) {
            *q = -self.gain * (goal - xi);
        }
        qp.clear_rows();
        for (c, r) in self.centers.iter().zip(&self.radii) {
            let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
            let norm = (dx * dx + dy * dy).sqrt();
            let h = norm - r;
            qp.push_row(&[dx / norm, dy / norm], -self.alpha * h);
        }
    }
}

/// The first `"center"` array of two numbers in a serialised predicate.
fn find_center(v: &serde_json::Value) -> Option<[f64; 2]> {
    match v {
        serde_json::Value::Object(map) => {
            if let Some(serde_json::Value::Array(c)) = map.get("center") {
                if let (Some(a), Some(b)) = (c.first().and_then(|x| x.as_f64()), c.get(1).and_then(|x| x.as_f64())) {
                    return Some([a, b]);
                }
            }
            map.values().find_map(find_center)
        }
        serde_json::Value::Array(items) => items.iter().find_map(find_center),
        _ => None,
    }
}

fn filter(spec: &str, steps: usize, reps: usize) -> String {
    let f = FilterProblem::from_program(&program(spec));
    let mut qp = QpProblem::with_capacity(2, f.centers.len());
    qp.lo = vec![-f.u_max; 2];
    qp.hi = vec![f.u_max; 2];
    let mut solver = ExactSolver::with_capacity(2, f.centers.len());
    let mut sol = QpSolution::with_capacity(2, f.centers.len());
    let mut rollout = |qp: &mut QpProblem| {
        let mut x = f.x0;
        let mut failures = 0;
        for _ in 0..steps {
            f.build(x, qp);
            if !solver.solve(qp, &mut sol).is_solved() {
                failures += 1;
            }
            x[0] += f.dt * sol.z[0];
            x[1] += f.dt * sol.z[1];
        }
        (x, failures)
    };
    let mut result = ([0.0; 2], 0);
    let (median, min) = time(reps, || result = rollout(&mut qp));
    // Single calls: build + solve at x0, repeated 10,000 times per timed call.
    let calls = 10_000;
    let mut u0 = [0.0; 2];
    let (single, _) = time(reps, || {
        for _ in 0..calls {
            f.build(std::hint::black_box(f.x0), &mut qp);
            solver.solve(&qp, &mut sol);
        }
        u0 = [sol.z[0], sol.z[1]];
    });
    json!({
        "steps": steps, "final_x": result.0, "failures": result.1, "u0": u0,
        "rollout_median_s": median, "rollout_min_s": min, "per_step_s": median / steps as f64,
        "single_call_s": single / calls as f64,
    })
    .to_string()
}

// ---------------------------------------------------------------------------------------------
// Scaling

/// The compiled paper mission `paper` with `total` obstacles: the wall's first `total` circles
/// for `total` < 8, else the wall plus a forest of `total − 8` random discs, boxes and pentagons
/// (radius 0.05 to 0.3 m, a third of each, a fixed seed) at one per m², scattered uniformly
/// over a square round the arena's centre outside the arena (centres more than 7.5 m + r from
/// its centre; the square's side grows as √N), added to the compiled program. The agent's run is the paper mission's at every size (it
/// stays in the arena, some 3 m or more from the forest's edge, within the governor's 4.2 m
/// reach of its QP rows): what grows is the map the step has to search. The forest is added
/// after compiling because the compiler's planner is superlinear in the obstacles
/// (docs/performance.md#obstacles-in-a-spatial-index); the simulator is what is measured.
fn with_obstacles(paper: &Program, total: usize) -> Program {
    let mut p = paper.clone();
    if total < 8 {
        p.obstacles.truncate(total);
        return p;
    }
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let template = p.obstacles[0].clone();
    // One obstacle per m² outside the arena's disc (radius 7.5 m with the margin): the square's
    // side grows as √N, so the forest round the agent is the same at every size.
    let side = ((total - 8) as f64 + std::f64::consts::PI * 7.5 * 7.5).sqrt();
    while p.obstacles.len() < total {
        let (x, y, r) = (4.0 + side * (next() - 0.5), 1.5 + side * (next() - 0.5), 0.05 + 0.25 * next());
        if (x - 4.0).hypot(y - 1.5) <= 7.5 + r {
            continue;
        }
        let shape = match p.obstacles.len() % 3 {
            0 => Shape::Ball { center: vec![x, y], radius: r },
            1 => Shape::Box { lo: vec![x - r, y - 0.6 * r], hi: vec![x + r, y + 0.6 * r] },
            _ => {
                let phase = std::f64::consts::TAU * next();
                let vertices = (0..5)
                    .map(|i| {
                        let a = phase + std::f64::consts::TAU * i as f64 / 5.0;
                        [x + r * a.cos(), y + r * a.sin()]
                    })
                    .collect();
                Shape::Polygon { vertices }
            }
        };
        let name = format!("tree{}", p.obstacles.len());
        p.obstacles.push(ergc::compile::ObstacleBarrier { name, shape, ..template.clone() });
    }
    p
}

/// The 1-minute load average (`/proc/loadavg`; NaN where there is none).
fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next()?.parse().ok()).unwrap_or(f64::NAN)
}

/// Least-squares slope of log y against log x.
fn exponent(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points.iter().map(|(x, y)| (x.ln(), y.ln())).collect();
    let n = logs.len() as f64;
    let (mx, my) = (logs.iter().map(|p| p.0).sum::<f64>() / n, logs.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// `reps` runs of the scaling table's program with `total` obstacles, untimed: the work to
/// count instructions of (`perf stat -e instructions`, `valgrind --tool=callgrind`).
fn scaling_run(spec: &str, total: usize, reps: usize) -> String {
    let p = with_obstacles(&program(spec), total);
    let mut samples = 0;
    for _ in 0..reps {
        samples += ergc::sim::erg::simulate(std::hint::black_box(&p)).len();
    }
    json!({ "obstacles": p.obstacles.len(), "runs": reps, "samples": samples }).to_string()
}

fn scaling(spec: &str, svg: &str) -> String {
    let paper = program(spec);
    let load_start = load_average();
    let mut obstacles = vec![];
    let mut trees = vec![];
    for total in [1, 3, 8, 30, 100, 300, 1000, 3000, 10_000] {
        let p = with_obstacles(&paper, total);
        let counts = |kind: fn(&Shape) -> bool| p.obstacles.iter().filter(|o| kind(&o.shape)).count();
        trees.push((
            counts(|s| matches!(s, Shape::Ball { .. })),
            counts(|s| matches!(s, Shape::Box { .. })),
            counts(|s| matches!(s, Shape::Polygon { .. })),
        ));
        let (median, _) = time(7, || {
            std::hint::black_box(ergc::sim::erg::simulate(&p));
        });
        obstacles.push((total as f64, p.simulate.steps as f64 / median));
    }
    let load_end = load_average();
    let monitor_spec = "signal r1, r2, r3\nspec F[5, 30](r1 > 0) & F[30, 80](r2 > 0) & G[0, 80](r3 > 0)";
    let nested_spec = "signal a\nspec G[0, 10] F[0, 2] (a > 0)";
    let mut lengths = vec![];
    for (label, text) in
        [("reach-avoid, every node at every sample", monitor_spec), ("G[0,10] F[0,2], every node at every sample", nested_spec)]
    {
        let m = mission_text(text, "scaling");
        let all: Vec<usize> = (0..m.formulas.nodes.len()).collect();
        let mut points = vec![];
        for n in [1_001, 3_001, 10_001, 30_001, 100_001, 300_001, 1_000_001] {
            let columns: Vec<Vec<f64>> = (0..m.signals.len()).map(|i| signal(n, i as f64)).collect();
            let slices: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
            let times: Vec<f64> = (0..n).map(|k| k as f64 * DT).collect();
            let view = TraceView { times: &times, columns: &slices, position: None };
            let mut ws = Workspace::new();
            let reps = if n >= 300_000 { 5 } else { 11 };
            let (median, _) = time(reps, || {
                evaluate_nodes(&m.formulas, &m.regions, view, m.spec, &all, &mut ws).unwrap_or_else(|e| fail(&format!("{e:?}")));
            });
            points.push((n as f64, median));
        }
        lengths.push((label, points));
    }
    let obstacle_exponent = exponent(&obstacles);
    let length_exponents: Vec<f64> = lengths.iter().map(|(_, p)| exponent(p)).collect();
    if let Err(e) = plot(svg, &obstacles, obstacle_exponent, &lengths, &length_exponents) {
        fail(&format!("{svg}: {e}"));
    }
    let at = |n: f64| obstacles.iter().find(|p| p.0 == n).map_or(f64::NAN, |p| p.1);
    json!({
        "obstacles": obstacles, "obstacle_exponent": obstacle_exponent,
        "ratio_1000_to_8": at(1000.0) / at(8.0), "shapes": trees,
        "load_start": load_start, "load_end": load_end,
        "monitor": lengths.iter().map(|(l, p)| json!({ "label": l, "points": p })).collect::<Vec<_>>(),
        "monitor_exponents": length_exponents,
    })
    .to_string()
}

type Series<'a> = [(&'a str, Vec<(f64, f64)>)];

fn plot(
    path: &str,
    obstacles: &[(f64, f64)],
    obstacle_exponent: f64,
    lengths: &Series,
    exps: &[f64],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1100, 450)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(550);
    let range = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, 0.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
        (lo / 1.5)..(hi * 1.5)
    };
    let (ylo, yhi) = {
        let r = range(&mut obstacles.iter().map(|p| p.1));
        (r.start, r.end)
    };
    let mut chart = ChartBuilder::on(&left)
        .caption(format!("ERG-CBF paper run: steps/s vs obstacles (exponent {obstacle_exponent:.2})"), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d((0.7f64..15_000.0).log_scale(), (ylo..yhi).log_scale())?;
    chart.configure_mesh().x_desc("obstacles").y_desc("control steps / s").draw()?;
    chart.draw_series(LineSeries::new(obstacles.iter().copied(), &BLUE))?;
    chart.draw_series(obstacles.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))?;
    let r = range(&mut lengths.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
    let mut chart = ChartBuilder::on(&right)
        .caption("monitor: time vs trace length", ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d((500.0f64..2_000_000.0).log_scale(), r.log_scale())?;
    chart.configure_mesh().x_desc("samples").y_desc("seconds (median)").draw()?;
    for (i, ((label, points), e)) in lengths.iter().zip(exps).enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color))?
            .label(format!("{label} (exponent {e:.2})"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).position(SeriesLabelPosition::UpperLeft).draw()?;
    root.present()?;
    Ok(())
}
