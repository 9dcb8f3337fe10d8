//! The control loop and the monitor allocate nothing per step/sample once their buffers exist
//! (`docs/ARCHITECTURE.md`). A counting global allocator measures it; the counts are
//! per thread, so tests running in parallel do not disturb each other.

// A global allocator is an `unsafe impl`; it only forwards to `System`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ergc::check::CheckOptions;
use ergc::compile::compile;
use ergc::monitor::{evaluate_nodes, TraceView, Workspace};
use ergc::sim::erg::Simulator;
use ergc::sim::trace::Trace;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // `try_with`: the counter may be gone while a thread is torn down.
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `spec` step by step; returns (allocations during the run, event kinds recorded, steps).
fn run_counting(spec: &str) -> (usize, usize, usize) {
    let text = std::fs::read_to_string(format!("{}/../../specs/{spec}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions::default());
    let program = compile(&fe.mission.unwrap()).unwrap().0;
    let mut sim = Simulator::new(&program);
    let mut trace = Trace::with_capacity(&program);
    let dt = program.simulate.dt;
    let steps = program.simulate.steps;
    let before = allocations();
    for k in 0..=steps {
        sim.step(k as f64 * dt, &mut trace).expect("the run stays finite");
        if k < steps {
            sim.advance();
        }
    }
    let during = allocations() - before;
    assert_eq!(trace.len(), steps + 1);
    (during, trace.events.len(), steps)
}

#[test]
fn the_paper_run_allocates_nothing_per_step() {
    // Allowed: recording an event kind for the first time (`events` may grow, the detail is
    // copied: two per kind), and the QP workspace and solution growing to the largest row count
    // seen (a few buffers, each a few times). Not allowed: anything per step (8,000 here).
    // The paper mission runs with a guide and no slack; the stalled governor records slack at
    // thousands of samples, so the event path is counted too.
    for (spec, events) in [("paper/double_integrator.stl", false), ("examples/stalled_governor.stl", true)] {
        let (during, kinds, steps) = run_counting(spec);
        assert_eq!(kinds > 0, events, "{spec}: {kinds} event kinds");
        assert!(during <= 2 * kinds + 24, "{spec}: {during} allocations over {steps} steps with {kinds} event kinds");
    }
}

#[test]
fn a_reused_monitor_workspace_allocates_independently_of_the_trace_length() {
    let text = "signal a, b\nspec G[0, 10] F[0, 2] (a > 0) & (a > 0 U[0, 5] b > 0)";
    let fe = ergc::pipeline::front_end(0, text, &CheckOptions::default());
    let mission = fe.mission.unwrap();
    let mut counts = vec![];
    for n in [2_001, 20_001] {
        let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let a: Vec<f64> = times.iter().map(|t| (0.37 * t).sin() - 0.2).collect();
        let b: Vec<f64> = times.iter().map(|t| (0.21 * t).cos()).collect();
        let columns: [&[f64]; 2] = [&a, &b];
        let view = TraceView { times: &times, columns: &columns, position: None };
        let all: Vec<usize> = (0..mission.formulas.nodes.len()).collect();
        let mut ws = Workspace::new();
        evaluate_nodes(&mission.formulas, &mission.regions, view, mission.spec, &all, &mut ws).unwrap();
        let before = allocations();
        evaluate_nodes(&mission.formulas, &mission.regions, view, mission.spec, &all, &mut ws).unwrap();
        counts.push(allocations() - before);
    }
    // A few small per-node buffers (predicate terms), the same for 2,001 and 20,001 samples.
    assert_eq!(counts[0], counts[1], "allocations per evaluation: {counts:?}");
    assert!(counts[0] <= 8, "allocations per evaluation: {counts:?}");
}

#[test]
fn the_hocbf_loop_allocates_nothing_per_step() {
    // The paper mission under the HOCBF baseline (its default α₁ = α₂ = 1), flown for a short
    // and a four times longer horizon: the allocations of a whole run (buffers, the trace's
    // columns, the QP workspace, the first event of each kind) must not grow with the number
    // of steps.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl")).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions::default());
    let mission = fe.mission.unwrap();
    let mut program = compile(&mission).unwrap().0;
    let hocbf = ergc::compile::hocbf::compile_hocbf(&mission, &program, &mut Vec::new()).unwrap();
    let total = program.simulate.steps;
    let mut runs = vec![];
    for steps in [total / 4, total] {
        program.simulate.steps = steps;
        let before = allocations();
        let trace = ergc::sim::hocbf::simulate(&program, &hocbf);
        let during = allocations() - before;
        assert_eq!(trace.len(), steps + 1, "the HOCBF run stays finite");
        runs.push((steps, during, trace.events.len()));
    }
    let ((short, a, kinds_a), (long, b, kinds_b)) = (runs[0], runs[1]);
    // Allowed: an event kind first seen in the longer run (the event and its detail).
    assert!(b <= a + 2 * kinds_b.saturating_sub(kinds_a), "{a} allocations over {short} steps, {b} over {long}");
}

/// The streaming monitor's memory stays flat on a long `--follow` run: after the windows have
/// filled once, ten million more samples allocate nothing (every ring buffer, deque and the
/// until queue has reached the size of its window).
#[test]
fn the_streaming_monitor_allocates_nothing_after_its_windows_fill() {
    use ergc::monitor::{Final, Monitor, MonitorOptions};
    let formula = "G[0, 1] F[0, 0.5] (x > 0) & (x > -0.5 U[0, 0.3] y < 0.5) & H[0, 0.2] (y > -1.5) \
                   & (x > -1 S[0, 1] y > 0) & (prev (x > 0) -> abs(y) <= 1.5) & O (x > 0.99)";
    let mut monitor = ergc::pipeline::monitor::formula_monitor(0, formula, &["x", "y"], &MonitorOptions::default()).unwrap();
    let mut finals: Vec<Final> = Vec::new();
    let mut last = 0.0;
    let mut feed = |monitor: &mut Monitor, finals: &mut Vec<Final>, from: usize, to: usize| {
        for k in from..to {
            let t = k as f64 * 0.01;
            let x = (0.37 * t).sin();
            let y = (0.21 * t).cos() * 1.2;
            monitor.update(t, &[x, y]).unwrap();
            monitor.take_finalized(finals);
            if let Some(f) = finals.last() {
                last = f.verdict.robustness;
            }
        }
    };
    feed(&mut monitor, &mut finals, 0, 100_000);
    let before = allocations();
    feed(&mut monitor, &mut finals, 100_000, 10_100_000);
    let during = allocations() - before;
    // G[0, 1] F[0, 0.5] is final 1.5 s = 150 samples later, plus the one sample past the
    // window's end that shows the window is complete.
    assert_eq!(monitor.finalized_samples(0), 10_100_000 - 151, "a delay of 151 samples");
    assert!(last.is_finite());
    assert_eq!(during, 0, "{during} allocations over 10,000,000 samples");
}

/// A user's loop stepping `ergc::sim::Controller` with its own integration of the plant (here
/// the model's exact step) allocates nothing per step either.
#[test]
fn a_users_controller_loop_allocates_nothing_per_step() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl")).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions::default());
    let program = compile(&fe.mission.unwrap()).unwrap().0;
    let pl = &program.plant;
    let mut ctrl = ergc::sim::Controller::new(&program);
    let (mut x, mut next) = (pl.x0.clone(), vec![0.0; pl.n]);
    let before = allocations();
    for k in 0..=program.simulate.steps {
        ctrl.step(k as f64 * ctrl.dt(), &x).expect("the loop stays finite");
        for (i, o) in next.iter_mut().enumerate() {
            let row = |m: &ergc::check::typed::Matrix, v: &[f64]| (0..m.cols).map(|j| m.data[i * m.cols + j] * v[j]).sum::<f64>();
            *o = row(&pl.phi, &x) + row(&pl.gamma, ctrl.governor());
        }
        std::mem::swap(&mut x, &mut next);
    }
    let during = allocations() - before;
    let kinds = ctrl.events().len();
    assert!(during <= 2 * kinds + 24, "{during} allocations over {} steps with {kinds} event kinds", program.simulate.steps);
}
