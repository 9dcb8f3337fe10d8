//! The CSV files of [`super::csv`] as typed columns, for front ends that hand arrays to their
//! users (the Python package's numpy columns): the same names, in the same order, with the same
//! values. A test writes these columns back as CSV and requires the very bytes of
//! [`super::csv::trace_csv`], [`super::csv::sweep_csv`] and `crate::tune::table::tune_csv`.
//!
//! Absent values: a number the CSV leaves empty is NaN; a flag or count of a sweep run that
//! did not run is `None` (front ends that need a plain array write it as `false` / −1, never as
//! a verdict more favourable than "did not run").

use crate::compile::Program;
use crate::report::sweep::Sweep;
use crate::sim::trace::Trace;

/// One column.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Numbers (NaN for an empty CSV field).
    Float(Vec<f64>),
    /// Counts (`None`: empty field).
    Int(Vec<Option<u64>>),
    /// Flags (`None`: empty field).
    Bool(Vec<Option<bool>>),
    /// Text.
    Text(Vec<String>),
}

impl Column {
    /// The number of entries.
    pub fn len(&self) -> usize {
        match self {
            Column::Float(v) => v.len(),
            Column::Int(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }

    /// Whether it has no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Named columns, in CSV order.
pub type Columns = Vec<(String, Column)>;

/// The columns of `trace.csv` ([`super::csv::trace_csv`]).
pub fn trace_columns(program: &Program, trace: &Trace) -> Columns {
    let n = trace.len();
    let or = |c: &[f64], absent: f64| (0..n).map(|k| c.get(k).copied().unwrap_or(absent)).collect::<Vec<f64>>();
    let mut out: Columns = vec![("t".into(), Column::Float(trace.t[..n].to_vec()))];
    let named = |out: &mut Columns, prefix: &str, cols: &[Vec<f64>]| {
        for (i, c) in cols.iter().enumerate() {
            out.push((format!("{prefix}{i}"), Column::Float(c[..n].to_vec())));
        }
    };
    named(&mut out, "y", &trace.y);
    named(&mut out, "g", &trace.g);
    out.push(("dsm".into(), Column::Float(or(&trace.dsm, f64::NAN))));
    named(&mut out, "x", &trace.x);
    named(&mut out, "ug", &trace.u_g);
    named(&mut out, "u", &trace.u);
    out.push(("v".into(), Column::Float(or(&trace.v, f64::NAN))));
    out.push(("task_barrier".into(), Column::Float(or(&trace.task_barrier, f64::NAN))));
    out.push(("governor_clearance".into(), Column::Float(or(&trace.governor_clearance, f64::NAN))));
    for (o, c) in program.obstacles.iter().zip(&trace.clearance) {
        out.push((format!("clearance_{}", o.name), Column::Float(c[..n].to_vec())));
    }
    if trace.clearance.is_empty() && !program.obstacles.is_empty() {
        // A map past limits::CLEARANCE_COLUMNS obstacles: the smallest clearance and its obstacle.
        out.push(("clearance_min".into(), Column::Float(or(&trace.clearance_min, f64::NAN))));
        let nearest = (0..n).map(|k| trace.clearance_nearest.get(k).filter(|&&j| j != u32::MAX).map(|&j| j as u64));
        out.push(("clearance_nearest".into(), Column::Int(nearest.collect())));
    }
    out.push(("slack".into(), Column::Float(or(&trace.slack, 0.0))));
    let status = (0..n).map(|k| trace.qp_status.get(k).map_or_else(|| "none".to_string(), |s| format!("{s:?}").to_lowercase()));
    out.push(("qp_status".into(), Column::Text(status.collect())));
    let active = (0..n).map(|k| Some(trace.active_tasks.get(k).copied().unwrap_or(0) as u64));
    out.push(("active_tasks".into(), Column::Int(active.collect())));
    out
}

/// The columns of `sweep.csv` ([`super::csv::sweep_csv`]): the swept params, then
/// [`super::csv::SWEEP_COLUMNS`].
pub fn sweep_columns(sweep: &Sweep) -> Columns {
    let rows = &sweep.rows;
    let float =
        |f: &dyn Fn(&crate::report::sweep::Row) -> Option<f64>| Column::Float(rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect());
    let int = |f: &dyn Fn(&crate::report::summary::Summary) -> usize| {
        Column::Int(rows.iter().map(|r| r.summary.as_ref().map(|s| f(s) as u64)).collect())
    };
    let flag =
        |f: &dyn Fn(&crate::report::summary::Summary) -> bool| Column::Bool(rows.iter().map(|r| r.summary.as_ref().map(f)).collect());
    let mut out: Columns = Vec::new();
    for (i, name) in sweep.params.iter().enumerate() {
        out.push((name.clone(), float(&|r| r.job.values.get(i).copied())));
    }
    let columns: [(&str, Column); super::csv::SWEEP_COLUMNS.len()] = [
        ("controller", Column::Text(rows.iter().map(|r| r.job.controller.name().to_string()).collect())),
        ("alpha1", float(&|r| r.alphas.map(|a| a.0))),
        ("alpha2", float(&|r| r.alphas.map(|a| a.1))),
        ("status", Column::Text(rows.iter().map(|r| r.status.to_string()).collect())),
        ("safe", flag(&|s| s.safe)),
        ("satisfied", flag(&|s| s.satisfied)),
        ("robustness", float(&|r| r.summary.as_ref().map(|s| s.robustness))),
        ("t_a", float(&|r| r.summary.as_ref().and_then(|s| s.t_a))),
        ("min_clearance", float(&|r| r.summary.as_ref().map(|s| s.min_clearance))),
        ("min_dsm", float(&|r| r.summary.as_ref().and_then(|s| s.min_dsm))),
        ("dsm_negative", int(&|s| s.dsm_negative_samples)),
        ("max_slack", float(&|r| r.summary.as_ref().map(|s| s.max_slack))),
        ("max_input", float(&|r| r.summary.as_ref().map(|s| s.max_input))),
        ("max_speed", float(&|r| r.summary.as_ref().map(|s| s.max_speed))),
        ("qp_failures", int(&|s| s.qp_infeasible + s.qp_solver_trouble)),
        ("qp_infeasible", int(&|s| s.qp_infeasible)),
        ("qp_solver_trouble", int(&|s| s.qp_solver_trouble)),
    ];
    debug_assert!(columns.iter().zip(super::csv::SWEEP_COLUMNS).all(|((a, _), b)| *a == b));
    out.extend(columns.into_iter().map(|(n, c)| (n.to_string(), c)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::number::Plain;

    /// The columns written back as CSV by the CSV writers' rules (a NaN that stands for an
    /// empty field is written empty when `empty_nan`).
    fn to_csv(columns: &Columns, skip_lines: usize, expected: &str, empty_nan: &[&str]) -> String {
        let n = columns.first().map_or(0, |c| c.1.len());
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        w.write_record(columns.iter().map(|c| c.0.as_str())).unwrap();
        for k in 0..n {
            let cells: Vec<String> = columns
                .iter()
                .map(|(name, c)| match c {
                    Column::Float(v) if v[k].is_nan() && empty_nan.contains(&name.as_str()) => String::new(),
                    Column::Float(v) => Plain(v[k]).to_string(),
                    Column::Int(v) => v[k].map_or(String::new(), |x| x.to_string()),
                    Column::Bool(v) => v[k].map_or(String::new(), |x| x.to_string()),
                    Column::Text(v) => v[k].clone(),
                })
                .collect();
            w.write_record(&cells).unwrap();
        }
        let prefix: String = expected.split_inclusive('\n').take(skip_lines).collect();
        prefix + &String::from_utf8(w.into_inner().unwrap()).unwrap()
    }

    const SMALL: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0) }
simulate { dt = 0.05, horizon = 6 }
param off = 0.3
obstacle rock = circle((1.0, -1.0), 0.3)
region goal = circle((2.0, off), 0.5)
spec F[2, 6] in(goal)
";

    #[test]
    fn the_columns_are_the_csv_files() {
        use crate::check::typed::Controller;
        use crate::pipeline::{self, sweep};
        let loaded = pipeline::load(0, SMALL, &Default::default()).unwrap();
        let run = pipeline::simulate(&loaded, Controller::Erg).unwrap();
        let csv = super::super::csv::trace_csv(&loaded.program, &run.trace);
        assert_eq!(to_csv(&trace_columns(&loaded.program, &run.trace), 0, &csv, &[]), csv);

        let grid = sweep::Grid {
            params: vec![sweep::ParamGrid::list("off", vec![0.0, 0.6]).unwrap()],
            controllers: sweep::ControllerSet::Both,
            alphas: None,
        };
        let empty = ["alpha1", "alpha2", "robustness", "t_a", "min_clearance", "min_dsm", "max_slack", "max_input", "max_speed"];
        for shard in [None, Some((1, 2))] {
            let s =
                pipeline::sweep(SMALL, &loaded.mission, &grid, &sweep::SweepOptions { shard, ..Default::default() }, &|_| {}, &|| false)
                    .unwrap();
            let csv = super::super::csv::sweep_csv(&s);
            assert_eq!(to_csv(&sweep_columns(&s), usize::from(shard.is_some()), &csv, &empty), csv);
        }

        let options = pipeline::tune_options(&loaded.mission, Some(2), None);
        let tuned = pipeline::tune(&loaded, &options, &mut |_| {}, &|| false).unwrap();
        let csv = crate::tune::table::tune_csv(&tuned.result);
        assert_eq!(to_csv(&crate::tune::table::tune_columns(&tuned.result), 0, &csv, &["t_g", "t_a", "gap"]), csv);
    }
}
