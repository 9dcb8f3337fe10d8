fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &Default::default());
    for d in &fe.diagnostics {
        eprintln!("{:?}", d.message);
    }
    let m = fe.mission.unwrap();
    let (prog, w) = match ergc::compile::compile(&m) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e:?}");
            return;
        }
    };
    eprintln!("warnings {w:?}");
    eprintln!("kappa {} resid {:e}", prog.plant.kappa, prog.plant.lyapunov_residual);
    for t in &prog.tasks {
        eprintln!("{:?} win {:?} h0 {:.3} hmax {:.3} funnel {:?}", t.kind, t.window, t.h0, t.h.h_max, t.funnel);
    }
    let t0 = std::time::Instant::now();
    let tr = ergc::sim::erg::simulate(&prog);
    eprintln!("sim {:?} samples {}", t0.elapsed(), tr.len());
    for e in &tr.events {
        eprintln!("{e:?}");
    }
    for (i, t) in prog.tasks.iter().enumerate() {
        let first = (0..tr.len()).find(|&k| {
            let y: Vec<f64> = tr.y.iter().map(|c| c[k]).collect();
            t.h.holds(&y) && tr.t[k] >= t.window.0
        });
        let firstg = (0..tr.len()).find(|&k| {
            let y: Vec<f64> = tr.g.iter().map(|c| c[k]).collect();
            t.h.holds(&y) && tr.t[k] >= t.window.0
        });
        eprintln!("task {i}: agent first {:?} governor first {:?}", first.map(|k| tr.t[k]), firstg.map(|k| tr.t[k]));
    }
    let mind = tr.dsm.iter().cloned().fold(f64::INFINITY, f64::min);
    let minc = tr.clearance.iter().flatten().cloned().fold(f64::INFINITY, f64::min);
    eprintln!("min dsm {mind:.4} min clearance {minc:.4}");
    for k in (0..tr.len()).step_by(500) {
        eprintln!(
            "t {:.1} y ({:.2},{:.2}) g ({:.2},{:.2}) dsm {:.3} b {:.3} s {:.3} act {}",
            tr.t[k], tr.y[0][k], tr.y[1][k], tr.g[0][k], tr.g[1][k], tr.dsm[k], tr.task_barrier[k], tr.slack[k], tr.active_tasks[k]
        );
    }
}
