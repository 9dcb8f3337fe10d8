//! How a tuning run is shown: the terminal table of `ergc tune`, its best line, `tune.csv` and
//! its columns (Python's `tune(...)["columns"]`). Here, not in `report`, so that `report` does not
//! depend on the tuner that uses it (docs/ARCHITECTURE.md#module-layering).

use crate::number::fixed;
use crate::report::columns::{Column, Columns};
use crate::report::csv::Table;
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

/// `tune.csv`: `iteration`, θ by parameter name, `loss`, `dsm_mean`, `t_g`, `t_a`, `gap`,
/// `dsm_min`, `satisfied`, `safe`, `halvings`.
pub fn tune_csv(result: &TuneResult) -> String {
    let mut out = Table::new();
    out.header(std::iter::once("iteration").chain(result.names.iter().map(String::as_str)).chain([
        "loss",
        "dsm_mean",
        "t_g",
        "t_a",
        "gap",
        "dsm_min",
        "satisfied",
        "safe",
        "halvings",
    ]));
    for r in &result.iterations {
        out.show(r.iteration);
        for v in &r.theta {
            out.num(*v);
        }
        out.num(r.loss);
        out.num(r.dsm_mean);
        out.opt(r.t_g);
        out.opt(r.t_a);
        out.opt(r.gap());
        out.num(r.dsm_min);
        out.show(r.satisfied);
        out.show(r.safe);
        out.show(r.halvings);
        out.end();
    }
    out.finish()
}

/// The columns of `tune.csv` ([`tune_csv`]): `iteration`, θ by parameter name,
/// `loss`, `dsm_mean`, `t_g`, `t_a`, `gap`, `dsm_min`, `satisfied`, `safe`, `halvings`.
pub fn tune_columns(result: &TuneResult) -> Columns {
    let it = &result.iterations;
    let float = |f: &dyn Fn(&crate::tune::Iteration) -> f64| Column::Float(it.iter().map(f).collect());
    let mut out: Columns = vec![("iteration".into(), Column::Int(it.iter().map(|r| Some(r.iteration as u64)).collect()))];
    for (i, name) in result.names.iter().enumerate() {
        out.push((name.clone(), float(&|r| r.theta.get(i).copied().unwrap_or(f64::NAN))));
    }
    out.push(("loss".into(), float(&|r| r.loss)));
    out.push(("dsm_mean".into(), float(&|r| r.dsm_mean)));
    out.push(("t_g".into(), float(&|r| r.t_g.unwrap_or(f64::NAN))));
    out.push(("t_a".into(), float(&|r| r.t_a.unwrap_or(f64::NAN))));
    out.push(("gap".into(), float(&|r| r.gap().unwrap_or(f64::NAN))));
    out.push(("dsm_min".into(), float(&|r| r.dsm_min)));
    out.push(("satisfied".into(), Column::Bool(it.iter().map(|r| Some(r.satisfied)).collect())));
    out.push(("safe".into(), Column::Bool(it.iter().map(|r| Some(r.safe)).collect())));
    out.push(("halvings".into(), Column::Int(it.iter().map(|r| Some(r.halvings as u64)).collect())));
    out
}
