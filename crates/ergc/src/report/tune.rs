//! The terminal table of `ergc tune` (its CSV is `crate::report::csv::tune_csv`).

use crate::number::fixed;
use crate::tune::TuneResult;

/// One line per iteration (the best iterate marked `*`, [`crate::tune::best_iteration`]): θ (4 decimals), the loss and Δ figures (5), t_g, t_a and their gap
/// (2, `never` when absent), satisfaction; non-finite numbers spelled by [`crate::number`].
pub fn table(result: &TuneResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = write!(s, "{:>4}", "it");
    for n in &result.names {
        let _ = write!(s, " {n:>9}");
    }
    let _ = writeln!(
        s,
        " {:>10} {:>9} {:>7} {:>7} {:>7} {:>9} {:>5} {:>9}",
        "loss", "mean Δ", "t_g", "t_a", "|gap|", "min Δ", "safe", "satisfied"
    );
    let opt = |v: Option<f64>| v.map_or("never".to_string(), |x| fixed(x, 2).to_string());
    for (i, r) in result.iterations.iter().enumerate() {
        let _ = write!(s, "{:>3}{}", r.iteration, if i == result.best { "*" } else { " " });
        for v in &r.theta {
            let _ = write!(s, " {:>9}", fixed(*v, 4));
        }
        let _ = writeln!(
            s,
            " {:>10} {:>9} {:>7} {:>7} {:>7} {:>9} {:>5} {:>9}",
            fixed(r.loss, 5),
            fixed(r.dsm_mean, 5),
            opt(r.t_g),
            opt(r.t_a),
            opt(r.gap()),
            fixed(r.dsm_min, 5),
            if r.safe { "yes" } else { "NO" },
            if r.satisfied { "yes" } else { "NO" }
        );
    }
    s
}

/// The tuned gains: `best: iteration 7 (loss 1.23456 from 2.34567; safe, satisfied): kp = -6.1234, kd = -4.5678`.
pub fn best_line(result: &TuneResult) -> String {
    let best = result.best_iterate();
    let first = &result.iterations[0];
    let gains: Vec<String> = result.names.iter().zip(&best.theta).map(|(n, v)| format!("{n} = {}", fixed(*v, 4))).collect();
    format!(
        "best: iteration {} (loss {} from {}; {}, {}): {}",
        best.iteration,
        fixed(best.loss, 5),
        fixed(first.loss, 5),
        if best.safe { "safe" } else { "UNSAFE" },
        if best.satisfied { "satisfied" } else { "VIOLATES the spec" },
        gains.join(", ")
    )
}
