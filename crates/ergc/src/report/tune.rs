//! The terminal table of `ergc tune` (its CSV is `crate::report::csv::tune_csv`).

use crate::number::fixed;
use crate::tune::TuneResult;

/// One line per iteration: θ (4 decimals), the loss and Δ figures (5), t_g, t_a and their gap
/// (2, `never` when absent), satisfaction; non-finite numbers spelled by [`crate::number`].
pub fn table(result: &TuneResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = write!(s, "{:>4}", "it");
    for n in &result.names {
        let _ = write!(s, " {n:>9}");
    }
    let _ = writeln!(s, " {:>10} {:>9} {:>7} {:>7} {:>7} {:>9} {:>9}", "loss", "mean Δ", "t_g", "t_a", "|gap|", "min Δ", "satisfied");
    let opt = |v: Option<f64>| v.map_or("never".to_string(), |x| fixed(x, 2).to_string());
    for r in &result.iterations {
        let _ = write!(s, "{:>4}", r.iteration);
        for v in &r.theta {
            let _ = write!(s, " {:>9}", fixed(*v, 4));
        }
        let _ = writeln!(
            s,
            " {:>10} {:>9} {:>7} {:>7} {:>7} {:>9} {:>9}",
            fixed(r.loss, 5),
            fixed(r.dsm_mean, 5),
            opt(r.t_g),
            opt(r.t_a),
            opt(r.gap()),
            fixed(r.dsm_min, 5),
            if r.satisfied { "yes" } else { "NO" }
        );
    }
    s
}
