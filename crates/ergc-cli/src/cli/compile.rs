//! `ergc compile`: the compiled program as text, JSON or YAML.

use std::path::Path;
use std::process::ExitCode;

use ergc::compile::Program;
use ergc::number::{fixed, scientific, Plain};
use ergc::pipeline::LoadOptions;

use super::session::Session;
use super::Emit;

pub(crate) fn compile(session: &mut Session, file: &Path, emit: Emit, params: &[(String, f64)]) -> ExitCode {
    let Some(loaded) = session.load(file, LoadOptions { overrides: params.to_vec(), ..LoadOptions::default() }) else {
        return ExitCode::from(1);
    };
    let program = &loaded.program;
    let text = match emit {
        Emit::Json => serde_json::to_string_pretty(program).map_err(|e| e.to_string()),
        Emit::Yaml => serde_yaml_ng::to_string(program).map_err(|e| e.to_string()),
        Emit::Text => Ok(program_text(program)),
    };
    match text {
        Ok(t) => {
            outln!("{t}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            errln!("error: cannot serialise the program: {e}");
            ExitCode::from(1)
        }
    }
}

/// A readable summary of a compiled program (numbers by [`ergc::number`]).
fn program_text(p: &Program) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let pl = &p.plant;
    let _ = writeln!(s, "program `{}` (schema {})", p.name, p.schema);
    let _ = writeln!(s, "plant {}: n = {}, m = {}, p = {}, K from {}", pl.kind, pl.n, pl.m, pl.p, pl.k_source);
    let _ = writeln!(s, "  K = {:?}", pl.k.data.chunks(pl.k.cols).collect::<Vec<_>>());
    if let Some(d) = &pl.gain_design {
        let _ = writeln!(
            s,
            "  gains auto (docs/method.md#automatic-gains): [{}], poles of magnitude omega = {} with damping zeta = {}, chosen among {} pole placements as {}",
            d.gains.iter().map(|v| fixed(*v, 4).to_string()).collect::<Vec<_>>().join(", "),
            fixed(d.omega, 4),
            fixed(d.zeta, 2),
            d.candidates,
            d.criterion
        );
        let bang = d.bang_bang.map_or_else(String::new, |b| format!(" (bang-bang bound {} s)", fixed(b, 2)));
        let _ = writeln!(
            s,
            "  predicted move: {} over d = {} within {} ({}){bang}; best per damping: {}",
            if d.predicted_time.is_finite() { format!("{} s", fixed(d.predicted_time, 2)) } else { "none".to_string() },
            fixed(d.distance, 3),
            fixed(d.tolerance, 3),
            d.move_source,
            d.per_damping
                .iter()
                .map(|(z, w, t)| format!(
                    "zeta {} -> {}",
                    fixed(*z, 2),
                    t.map_or_else(|| "none".to_string(), |t| format!("{} s at omega {}", fixed(t, 2), fixed(*w, 3)))
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let eig: Vec<String> = pl
        .closed_loop_eigenvalues
        .iter()
        .map(|(r, i)| {
            if *i == 0.0 {
                fixed(*r, 4).to_string()
            } else {
                format!("{}{}{}i", fixed(*r, 4), if *i > 0.0 { "+" } else { "" }, fixed(*i, 4))
            }
        })
        .collect();
    let _ = writeln!(s, "  eig(A + BK) = [{}]", eig.join(", "));
    let _ = writeln!(
        s,
        "  kappa = lambda_max(C P^-1 C^T) = {} (Lyapunov residual {})",
        fixed(pl.kappa, 6),
        scientific(pl.lyapunov_residual, 1)
    );
    if !pl.input_kappa.is_empty() {
        let _ = writeln!(
            s,
            "  input terms (u_max = {}): K_i P^-1 K_i^T = [{}]",
            pl.u_max.map_or_else(|| "none".to_string(), |u| Plain(u).to_string()),
            pl.input_kappa.iter().map(|v| fixed(*v, 4).to_string()).collect::<Vec<_>>().join(", ")
        );
        if pl.input_margin.is_empty() {
            let _ = writeln!(s, "  input margin: ellipsoid (the DSM's P alone: r_i|r_i| - K_i P^-1 K_i^T V)");
        } else {
            let _ = writeln!(
                s,
                "  input margin: family (default with u_max): r_i|r_i| - min_j e^T W_ij e over [{}] invariant ellipsoids per input, the DSM's P and the largest through the offset-to-ramp directions (docs/method.md#dynamic-safety-margin)",
                pl.input_margin.iter().map(|f| f.len().to_string()).collect::<Vec<_>>().join(", ")
            );
        }
    }
    match &pl.lyapunov_design {
        None => {
            let _ = writeln!(s, "  P: lyapunov = {}, from (A+BK)^T P + P(A+BK) = -I", pl.lyapunov.name());
        }
        Some(d) => {
            let _ = writeln!(
                s,
                "  P: lyapunov = {} (docs/method.md#optimized-lyapunov-matrix), lambda_max((A+BK)^T P + P(A+BK)) = {}, correction {}",
                pl.lyapunov.name(),
                scientific(d.lyapunov_max_eigenvalue, 2),
                scientific(d.correction, 1)
            );
            let input = if d.reference_input_kappa.is_empty() {
                "none (no u_max on the plant)".to_string()
            } else {
                format!("{} -> {}", fixed(d.input_brake.reference, 4), fixed(d.input_brake.optimized, 4))
            };
            let _ = writeln!(
                s,
                "  brakes k_j*tau, Q_V = I -> optimized: obstacle {} -> {} (floor {}), input {input}",
                fixed(d.obstacle_brake.reference, 4),
                fixed(d.obstacle_brake.optimized, 4),
                fixed(d.obstacle_floor, 4),
            );
            let _ = writeln!(
                s,
                "  with Q_V = I: kappa = {}, K_i P^-1 K_i^T = [{}]",
                fixed(d.reference_kappa, 6),
                d.reference_input_kappa.iter().map(|v| fixed(*v, 4).to_string()).collect::<Vec<_>>().join(", ")
            );
        }
    }
    if let Some(r) = &p.resolution {
        let _ = writeln!(s, "spec as compiled (the monitor checks the spec as written; docs/method.md#choices):");
        for w in &r.rewrites {
            let kinds: Vec<&str> = w
                .kinds
                .iter()
                .map(|k| match k {
                    ergc::compile::rewrite::RewriteKind::Choice => "choice",
                    ergc::compile::rewrite::RewriteKind::Dwell => "dwell",
                    ergc::compile::rewrite::RewriteKind::Patrol => "patrol",
                })
                .collect();
            let _ = writeln!(s, "  {}: {}", kinds.join(" + "), w.tasks.join(" & "));
            let _ = writeln!(s, "      because: {}", w.reason);
        }
        let _ = writeln!(s, "  chosen: alternative {} of {}: {}", r.chosen + 1, r.alternatives.len(), r.reason);
        for (i, a) in r.alternatives.iter().enumerate() {
            let travel = if a.travel.is_finite() { format!("planned route {} m", fixed(a.travel, 2)) } else { "no planned route".into() };
            let _ = writeln!(
                s,
                "  {} {}. {} ({travel}{}): {}",
                if i == r.chosen { "*" } else { " " },
                i + 1,
                a.tasks.join(" & "),
                if a.too_slow { ", misses a window at the governor's largest speed" } else { "" },
                a.outcome
            );
        }
        let _ = writeln!(s, "  rule: {}", r.rule);
    }
    let c = &p.construction;
    let _ = writeln!(
        s,
        "tasks (eta = {} ({}{}), margin = {}, safety factor = {}, min smooth-min barrier along the nominal trajectory = {}):",
        Plain(p.eta),
        c.eta_source,
        if c.eta_range.is_empty() { String::new() } else { format!(" from {:?}", c.eta_range) },
        Plain(p.margin),
        Plain(c.safety_factor),
        if c.nominal_min_barrier.is_finite() { fixed(c.nominal_min_barrier, 4).to_string() } else { "inf".into() }
    );
    for (i, t) in p.tasks.iter().enumerate() {
        let f = &t.funnel;
        let _ = writeln!(
            s,
            "  b{i}: {:?} window [{}, {}], h(g0) = {}, gamma0 = {} -> gamma_inf = {} rising on [{}, {}], active until {}",
            t.kind,
            Plain(t.window.0),
            Plain(t.window.1),
            fixed(t.h0, 4),
            fixed(f.gamma0, 4),
            fixed(f.gamma_inf, 4),
            Plain(f.rise_start),
            Plain(f.t_star),
            Plain(t.active_until)
        );
        if !f.profile.is_empty() {
            let _ = writeln!(
                s,
                "      rises along a profile: {} knots, steepest {} /s (the nominal trajectory's h − margin; docs/method.md#funnel-construction)",
                f.profile.len(),
                fixed(f.steepest(), 4)
            );
        }
        let _ = writeln!(
            s,
            "      agent tube: L = {} times sqrt(kappa V + eps^2), weight 0 -> 1 on [{}, {}] (docs/method.md#agent-level-task-barriers){}",
            fixed(t.tube, 4),
            Plain(t.tube_ramp.0.min(t.tube_ramp.1)),
            Plain(t.tube_ramp.1),
            t.released_by.map(|r| format!("; released when b{r} is done")).unwrap_or_default()
        );
        if let Some(f) = &t.feasibility {
            let _ = writeln!(s, "      {}: {}", if f.verified { "verified on the nominal model" } else { "relies on slack" }, f.reason);
        }
    }
    for st in &c.stages {
        let _ = writeln!(
            s,
            "  stage b{}: target ({}), {} duration {} s, earliest {} s, t* = {} ({})",
            st.task,
            st.target.iter().map(|v| fixed(*v, 3).to_string()).collect::<Vec<_>>().join(", "),
            if st.route.is_some() { "route-following" } else { "full-authority" },
            fixed(st.duration, 2),
            fixed(st.earliest, 2),
            fixed(st.t_star, 2),
            st.t_star_source
        );
        if let Some(r) = &st.route {
            let _ = writeln!(
                s,
                "    planned route ({}): {} m through {} points, clearance {} m, followed at {} m/s (docs/method.md#planning)",
                match r.route.method {
                    ergc::plan::Method::Straight => "straight",
                    ergc::plan::Method::TangentGraph => "tangent graph, shortest",
                    ergc::plan::Method::Lattice => "lattice, resolution-complete",
                },
                fixed(r.route.length, 3),
                r.route.points.len(),
                fixed(r.route.clearance, 2),
                fixed(r.speed, 3)
            );
        }
    }
    // A planned order other than the window order (docs/method.md#planning) is said.
    let order: Vec<usize> = c.stages.iter().map(|st| st.task).collect();
    let mut by_window = order.clone();
    by_window.sort_by(|&a, &b| {
        let (wa, wb) = ((p.tasks[a].window, a), (p.tasks[b].window, b));
        wa.partial_cmp(&wb).unwrap_or(std::cmp::Ordering::Equal)
    });
    if order != by_window {
        let names = |o: &[usize]| o.iter().map(|i| format!("b{i}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "  stage order: {} (the shortest planned route among the orders the windows allow; window order {}; docs/method.md#planning)",
            names(&order),
            names(&by_window)
        );
    }
    let _ = writeln!(s, "  sequencing: {}", p.sequencing);
    let _ = writeln!(s, "obstacles: {}", p.obstacles.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", "));
    let g = &p.governor;
    let _ = writeln!(
        s,
        "governor QP: alpha = {}, u_max = {}, gain = {} ({}), clearance = {} (range {}), slack weight = {}, solver = {:?}",
        Plain(g.alpha),
        Plain(g.u_max),
        Plain(g.gain),
        g.gain_source,
        Plain(g.clearance),
        Plain(g.clearance_range),
        Plain(g.slack_weight),
        g.solver
    );
    if let Some(guide) = &p.guide {
        let _ = writeln!(
            s,
            "governor guide: tracks the nominal trajectory ({} samples over [{}, {}] s, gain k = {} /s): objective ½‖u_g − u_ref‖², u_ref = (ġ_nom + k (g_nom − g)) / (gain·Δ)",
            guide.t.len(),
            Plain(guide.t.first().copied().unwrap_or(0.0)),
            Plain(guide.t.last().copied().unwrap_or(0.0)),
            Plain(guide.gain)
        );
    } else if g.guide == ergc::check::typed::GuideMode::None {
        let _ = writeln!(s, "governor guide: none (set in the file): the paper's minimum-norm governor, objective ½‖u_g‖²");
    }
    let _ = write!(s, "simulate: dt = {}, horizon = {}, {} steps", Plain(p.simulate.dt), Plain(p.simulate.horizon), p.simulate.steps);
    s
}
