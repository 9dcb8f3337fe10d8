//! The CSV files of ergc, written with the `csv` crate (fields quoted when they need it, `\n`
//! line ends) and numbers by [`crate::number`]'s rule: Rust's shortest round-trip form when
//! finite, `nan`, `inf`, `-inf` otherwise; an absent value is an empty field.
//!
//! - [`trace_csv`]: `trace.csv`, one row per sample. The columns `t`, `y0`, `y1` (`y2`), `g0`,
//!   `g1` (`g2`) and `dsm` have exactly these names so other tools can read a trace without
//!   guessing.
//! - [`vehicle_csv`]: `vehicle.csv`, a quadrotor run's rigid body per governor sample.
//! - [`sweep_csv`]: `sweep.csv`, one row per run of a sweep.
//! - `tune.csv` is `crate::tune::table::tune_csv` (one row per tuning iteration).
//! - [`signal_csv`]: the robustness signal `ergc monitor --signal` prints.

use std::fmt::Write as _;

use crate::compile::Program;
use crate::number::Plain;
use crate::report::sweep::{Row, Sweep};
use crate::sim::quadrotor::VehicleTrace;
use crate::sim::trace::Trace;

/// A CSV document being written into memory.
pub(crate) struct Table {
    writer: csv::Writer<Vec<u8>>,
    cell: String,
}

impl Table {
    pub(crate) fn new() -> Table {
        Table { writer: csv::WriterBuilder::new().from_writer(Vec::new()), cell: String::new() }
    }

    /// One text field (quoted when it holds a comma, a quote or a line break).
    pub(crate) fn text(&mut self, s: &str) {
        // Writing into a `Vec` cannot fail: the writer's errors are its sink's IO errors.
        let _ = self.writer.write_field(s);
    }

    /// One number by [`crate::number`]'s rule.
    pub(crate) fn num(&mut self, v: f64) {
        self.cell.clear();
        let _ = write!(self.cell, "{}", Plain(v));
        let _ = self.writer.write_field(self.cell.as_bytes());
    }

    /// A number, or an empty field.
    pub(crate) fn opt(&mut self, v: Option<f64>) {
        match v {
            Some(v) => self.num(v),
            None => self.text(""),
        }
    }

    /// Any `Display` value (counts, flags).
    pub(crate) fn show(&mut self, v: impl std::fmt::Display) {
        self.cell.clear();
        let _ = write!(self.cell, "{v}");
        let _ = self.writer.write_field(self.cell.as_bytes());
    }

    /// Ends the current record.
    pub(crate) fn end(&mut self) {
        let _ = self.writer.write_record(None::<&[u8]>);
    }

    pub(crate) fn header<S: AsRef<str>>(&mut self, names: impl IntoIterator<Item = S>) {
        for n in names {
            self.text(n.as_ref());
        }
        self.end();
    }

    /// The document, without copying it (a copy would double the peak memory of a long
    /// `trace.csv`, which docs/reliability.md#8-limits budgets).
    pub(crate) fn finish(self) -> String {
        let bytes = match self.writer.into_inner() {
            Ok(bytes) => bytes,
            // Flushing into a `Vec` cannot fail; keep what was written if it somehow did.
            Err(e) => e.into_inner().get_ref().clone(),
        };
        // Every field was a `&str` or a formatted number: the bytes are UTF-8.
        String::from_utf8(bytes).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
    }
}

/// `trace.csv`: `t`, the outputs `y*`, governor `g*`, `dsm`, state `x*`, governor direction
/// `ug*`, input `u*`, `v`, `task_barrier`, `governor_clearance`, one `clearance_<obstacle>`
/// each, `slack`, `qp_status`, `active_tasks`. A column the run did not record is `nan` (`0`
/// for slack and active tasks, `none` for the QP status).
pub fn trace_csv(program: &Program, trace: &Trace) -> String {
    trace_csv_rows(program, trace, &Thinning::All.rows(&trace.t))
}

/// Which samples `trace.csv` and `vehicle.csv` keep (`ergc simulate --trace-every N`,
/// `--trace-dt S`); the report is computed from every sample whatever is kept.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Thinning {
    /// Every sample.
    #[default]
    All,
    /// Samples 0, N, 2N, … (N ≥ 1) and the last.
    Every(usize),
    /// The first sample at or after each t₀ + m·S, m = 0, 1, … (S > 0; "at or after" within
    /// 1e-9·S, so a trace on a grid dt = S/k keeps every k-th sample), and the last.
    Dt(f64),
}

impl Thinning {
    /// The indices kept of a trace sampled at `t` (increasing): always the first and the last.
    pub fn rows(self, t: &[f64]) -> Vec<usize> {
        let n = t.len();
        let mut rows: Vec<usize> = match self {
            Thinning::All => (0..n).collect(),
            Thinning::Every(k) => (0..n).step_by(k.max(1)).collect(),
            Thinning::Dt(s) if s.is_finite() && s > 0.0 => {
                let t0 = t.first().copied().unwrap_or(0.0);
                let mut next = f64::NEG_INFINITY;
                let mut out = Vec::new();
                for (k, &tk) in t.iter().enumerate() {
                    if tk >= next - 1e-9 * s {
                        out.push(k);
                        next = t0 + (((tk - t0) / s + 1e-9).floor() + 1.0) * s;
                    }
                }
                out
            }
            Thinning::Dt(_) => (0..n).collect(),
        };
        if n > 0 && rows.last() != Some(&(n - 1)) {
            rows.push(n - 1);
        }
        rows
    }
}

/// `trace.csv` with the samples `rows` only (indices into the trace, increasing), as
/// [`trace_csv`] writes each.
pub fn trace_csv_rows(program: &Program, trace: &Trace, rows: &[usize]) -> String {
    let mut header: Vec<String> = vec!["t".into()];
    header.extend((0..trace.y.len()).map(|i| format!("y{i}")));
    header.extend((0..trace.g.len()).map(|i| format!("g{i}")));
    header.push("dsm".into());
    header.extend((0..trace.x.len()).map(|i| format!("x{i}")));
    header.extend((0..trace.u_g.len()).map(|i| format!("ug{i}")));
    header.extend((0..trace.u.len()).map(|i| format!("u{i}")));
    header.extend(["v", "task_barrier", "governor_clearance"].map(String::from));
    header.extend(program.obstacles.iter().zip(&trace.clearance).map(|(o, _)| format!("clearance_{}", o.name)));
    // A map past limits::CLEARANCE_COLUMNS obstacles: the smallest clearance and its obstacle's
    // index in the mission's order.
    let compact = trace.clearance.is_empty() && !program.obstacles.is_empty();
    if compact {
        header.extend(["clearance_min", "clearance_nearest"].map(String::from));
    }
    header.extend(["slack", "qp_status", "active_tasks"].map(String::from));
    let mut out = Table::new();
    out.header(&header);
    let at = |c: &[f64], k: usize, absent: f64| c.get(k).copied().unwrap_or(absent);
    for &k in rows.iter().filter(|&&k| k < trace.len()) {
        out.num(trace.t[k]);
        for c in &trace.y {
            out.num(c[k]);
        }
        for c in &trace.g {
            out.num(c[k]);
        }
        out.num(at(&trace.dsm, k, f64::NAN));
        for c in trace.x.iter().chain(&trace.u_g).chain(&trace.u) {
            out.num(c[k]);
        }
        out.num(at(&trace.v, k, f64::NAN));
        out.num(at(&trace.task_barrier, k, f64::NAN));
        out.num(at(&trace.governor_clearance, k, f64::NAN));
        for c in &trace.clearance {
            out.num(c[k]);
        }
        if compact {
            out.num(at(&trace.clearance_min, k, f64::NAN));
            match trace.clearance_nearest.get(k) {
                Some(&j) if j != u32::MAX => out.show(j),
                _ => out.text(""),
            }
        }
        out.num(at(&trace.slack, k, 0.0));
        match trace.qp_status.get(k) {
            Some(s) => out.text(&format!("{s:?}").to_lowercase()),
            None => out.text("none"),
        }
        out.show(trace.active_tasks.get(k).copied().unwrap_or(0));
        out.end();
    }
    out.finish()
}

/// `vehicle.csv`: one row per governor sample — t, the vehicle's position (mission frame) and
/// velocity, the reference model's position, thrust, body moment, tilt (rad), tracking error
/// and ‖e_R‖. `trace` is the run's governor-sample trace (whose `y` is the vehicle's position).
pub fn vehicle_csv(trace: &Trace, vehicle: &VehicleTrace) -> String {
    vehicle_csv_rows(trace, vehicle, &Thinning::All.rows(&trace.t))
}

/// `vehicle.csv` with the samples `rows` only (increasing), as [`vehicle_csv`] writes each.
pub fn vehicle_csv_rows(trace: &Trace, vehicle: &VehicleTrace, rows: &[usize]) -> String {
    let mut out = Table::new();
    out.header([
        "t",
        "x0",
        "x1",
        "x2",
        "v0",
        "v1",
        "v2",
        "xd0",
        "xd1",
        "xd2",
        "thrust",
        "m0",
        "m1",
        "m2",
        "tilt",
        "tracking_error",
        "attitude_error",
    ]);
    let v = vehicle;
    let n = v.thrust.len().min(trace.len()).min(trace.y.first().map_or(0, Vec::len));
    if trace.y.len() < 3 || v.velocity.len() < 3 || v.reference.len() < 3 || v.moment.len() < 3 {
        return out.finish();
    }
    for &k in rows.iter().filter(|&&k| k < n) {
        out.num(trace.t[k]);
        let row = (0..3)
            .map(|i| trace.y[i][k])
            .chain((0..3).map(|i| v.velocity[i][k]))
            .chain((0..3).map(|i| v.reference[i][k]))
            .chain(std::iter::once(v.thrust[k]))
            .chain((0..3).map(|i| v.moment[i][k]))
            .chain([v.tilt[k], v.tracking_error[k], v.attitude_error[k]]);
        for x in row {
            out.num(x);
        }
        out.end();
    }
    out.finish()
}

/// A robustness signal (`ergc monitor --signal`): `t,robustness,satisfied`, one row per sample.
pub fn signal_csv(times: &[f64], robustness: &[f64], satisfied: &[bool]) -> String {
    let mut out = Table::new();
    out.header(["t", "robustness", "satisfied"]);
    for ((t, r), b) in times.iter().zip(robustness).zip(satisfied) {
        out.num(*t);
        out.num(*r);
        out.show(b);
        out.end();
    }
    out.finish()
}

/// The columns of `sweep.csv` after the swept params'.
pub const SWEEP_COLUMNS: [&str; 17] = [
    "controller",
    "alpha1",
    "alpha2",
    "status",
    "safe",
    "satisfied",
    "robustness",
    "t_a",
    "min_clearance",
    "min_dsm",
    "dsm_negative",
    "max_slack",
    "max_input",
    "max_speed",
    "qp_failures",
    "qp_infeasible",
    "qp_solver_trouble",
];

/// `sweep.csv`: for a shard, first its [`crate::report::sweep::shard_line`] (the grid's
/// fingerprint, so that `ergc sweep merge` can check the shards belong together); the column
/// header; then one row per run: the params' values, the controller, the HOCBF gains, the status
/// (`ok`, `failed CODES` for a run that stopped early — non-finite or diverged —,
/// `check_error CODES`, `compile_error CODES`, `run_error WHY`)
/// and the run's summary (empty fields when it did not run).
pub fn sweep_csv(sweep: &Sweep) -> String {
    let mut header = Table::new();
    header.header(sweep.params.iter().map(String::as_str).chain(SWEEP_COLUMNS));
    let mut rows = Table::new();
    for r in &sweep.rows {
        sweep_row(&mut rows, r);
    }
    let rows = rows.finish();
    // A shard's first line carries the digest of its rows (`sweep merge` checks every row).
    let first = sweep.shard_line(&rows).map(|l| l + "\n").unwrap_or_default();
    first + &header.finish() + &rows
}

fn sweep_row(out: &mut Table, r: &Row) {
    for v in &r.job.values {
        out.num(*v);
    }
    out.text(r.job.controller.name());
    out.opt(r.alphas.map(|a| a.0));
    out.opt(r.alphas.map(|a| a.1));
    out.show(&r.status);
    match &r.summary {
        Some(s) => {
            out.show(s.safe);
            out.show(s.satisfied);
            out.num(s.robustness);
            out.opt(s.t_a);
            out.num(s.min_clearance);
            out.opt(s.min_dsm);
            out.show(s.dsm_negative_samples);
            out.num(s.max_slack);
            out.num(s.max_input);
            out.num(s.max_speed);
            out.show(s.qp_infeasible + s.qp_solver_trouble);
            out.show(s.qp_infeasible);
            out.show(s.qp_solver_trouble);
        }
        None => {
            for _ in 0..13 {
                out.text("");
            }
        }
    }
    out.end();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_that_need_it_are_quoted_and_numbers_follow_the_rule() {
        let mut t = Table::new();
        t.header(["a", "b"]);
        t.text("run_error the trace, it failed");
        t.num(f64::NAN);
        t.end();
        t.num(f64::NEG_INFINITY);
        t.opt(None);
        t.end();
        assert_eq!(t.finish(), "a,b\n\"run_error the trace, it failed\",nan\n-inf,\n");
    }
}
