//! `trace.csv`: one row per sample. The columns `t`, `y0`, `y1` (`y2`), `g0`, `g1` (`g2`) and
//! `dsm` have exactly these names so other tools can read a trace without guessing.

use std::fmt::Write;

use crate::compile::Program;
use crate::sim::trace::Trace;

/// The trace as CSV text. Numbers use Rust's shortest round-trip formatting (deterministic).
pub fn trace_csv(program: &Program, trace: &Trace) -> String {
    let p = trace.y.len();
    let mut header: Vec<String> = vec!["t".into()];
    header.extend((0..p).map(|i| format!("y{i}")));
    header.extend((0..trace.g.len()).map(|i| format!("g{i}")));
    header.push("dsm".into());
    header.extend((0..trace.x.len()).map(|i| format!("x{i}")));
    header.extend((0..trace.u_g.len()).map(|i| format!("ug{i}")));
    header.extend((0..trace.u.len()).map(|i| format!("u{i}")));
    header.extend(["v", "task_barrier", "governor_clearance"].map(String::from));
    header.extend(program.obstacles.iter().map(|o| format!("clearance_{}", o.name)));
    header.extend(["slack", "qp_status", "active_tasks"].map(String::from));
    let mut out = header.join(",");
    out.push('\n');
    let num = |out: &mut String, v: f64| {
        if v.is_finite() {
            let _ = write!(out, ",{v}");
        } else if v > 0.0 {
            out.push_str(",inf");
        } else if v < 0.0 {
            out.push_str(",-inf");
        } else {
            out.push_str(",nan");
        }
    };
    for k in 0..trace.len() {
        let _ = write!(out, "{}", trace.t[k]);
        for c in &trace.y {
            num(&mut out, c[k]);
        }
        for c in &trace.g {
            num(&mut out, c[k]);
        }
        num(&mut out, trace.dsm.get(k).copied().unwrap_or(f64::NAN));
        for c in trace.x.iter().chain(&trace.u_g).chain(&trace.u) {
            num(&mut out, c[k]);
        }
        num(&mut out, trace.v.get(k).copied().unwrap_or(f64::NAN));
        num(&mut out, trace.task_barrier.get(k).copied().unwrap_or(f64::NAN));
        num(&mut out, trace.governor_clearance.get(k).copied().unwrap_or(f64::NAN));
        for c in &trace.clearance {
            num(&mut out, c[k]);
        }
        num(&mut out, trace.slack.get(k).copied().unwrap_or(0.0));
        let status = trace.qp_status.get(k).map_or("none".to_string(), |s| format!("{s:?}").to_lowercase());
        let _ = write!(out, ",{status},{}", trace.active_tasks.get(k).copied().unwrap_or(0));
        out.push('\n');
    }
    out
}
