//! The terminal table of `ergc sweep` (its CSV is `crate::report::csv::sweep_csv`).

use crate::check::typed::Controller;
use crate::number::{fixed, round, Plain};
use crate::pipeline::sweep::Row;

/// The best run per grid point and controller (`crate::pipeline::sweep::best`): the params'
/// values (rounded to 4 decimals), the HOCBF gains, success, robustness and clearance (3
/// decimals), t_a (2), Δ < 0 samples and QP failures; a run that did not happen shows its status.
pub fn best_table(params: &[String], best: &[&Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for p in params {
        let _ = write!(s, "{p:>8} ");
    }
    let _ = writeln!(
        s,
        "{:<6} {:>11} {:>7} {:>10} {:>7} {:>9} {:>6} {:>7}",
        "ctrl", "best α1,α2", "success", "robustness", "t_a", "min clear", "Δ<0", "QP fail"
    );
    for r in best {
        for v in &r.job.values {
            let _ = write!(s, "{:>8} ", Plain(round(*v, 4)));
        }
        let alphas = r
            .alphas
            .filter(|_| r.job.controller == Controller::Hocbf)
            .map_or("-".to_string(), |(a, b)| format!("{},{}", Plain(a), Plain(b)));
        match &r.summary {
            Some(o) => {
                let _ = writeln!(
                    s,
                    "{:<6} {:>11} {:>7} {:>10} {:>7} {:>9} {:>6} {:>7}",
                    r.job.controller.name(),
                    alphas,
                    if o.success() { "yes" } else { "NO" },
                    fixed(o.robustness, 3),
                    o.t_a.map_or("never".into(), |t| fixed(t, 2).to_string()),
                    fixed(o.min_clearance, 3),
                    o.dsm_negative_samples,
                    format!("{}/{}", o.qp_infeasible, o.qp_solver_trouble)
                );
            }
            None => {
                let _ = writeln!(s, "{:<6} {:>11} {}", r.job.controller.name(), alphas, r.status);
            }
        }
    }
    s
}
