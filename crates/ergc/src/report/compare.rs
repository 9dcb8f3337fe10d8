//! The outputs of `ergc compare`: `compare.json` ([`CompareReport`], schema
//! `docs/schema/compare.schema.json`) and the side-by-side table ([`table`]).

use serde::Serialize;

use crate::compile::Program;
use crate::number::rounded;
use crate::report::summary::Summary;
use crate::report::vehicle::VehicleReport;
use crate::report::Report;

/// The schema version of `compare.json` (`docs/schema/compare.schema.json`).
pub const COMPARE_SCHEMA: u32 = 1;

/// `compare.json`: every run's summary, settings and full report.
#[derive(Clone, Debug, Serialize)]
pub struct CompareReport<'a> {
    /// [`COMPARE_SCHEMA`].
    pub schema: u32,
    /// The mission's name.
    pub mission: &'a str,
    /// One entry per controller, ERG first.
    pub runs: Vec<CompareRun<'a>>,
}

/// One run of a comparison.
#[derive(Clone, Debug, Serialize)]
pub struct CompareRun<'a> {
    /// The summary row (controller, verdicts, robustness, t_a, clearances, Δ, slack, QP counts).
    #[serde(flatten)]
    pub summary: &'a Summary,
    /// The controller's settings.
    pub settings: Settings,
    /// The run's full report (as `report.json` holds it, without the vehicle section).
    pub report: &'a Report,
    /// A quadrotor run's vehicle section (as in its `report.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<&'a VehicleReport>,
}

/// A controller's settings in `compare.json`.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Settings {
    /// The ERG: governor gain k_g, class-K gain α and the agent's input bound.
    Erg {
        /// k_g.
        #[serde(serialize_with = "crate::number::json::f64")]
        gain: f64,
        /// α.
        #[serde(serialize_with = "crate::number::json::f64")]
        alpha: f64,
        /// The plant's `u_max` (`None`: unbounded).
        #[serde(serialize_with = "crate::number::json::opt_f64")]
        agent_u_max: Option<f64>,
    },
    /// The HOCBF baseline: its class-K gains, input bound and relative degree.
    Hocbf {
        /// α₁, …, α_r.
        #[serde(serialize_with = "crate::number::json::f64s")]
        alphas: Vec<f64>,
        /// Its input bound (`None`: unbounded).
        #[serde(serialize_with = "crate::number::json::opt_f64")]
        u_max: Option<f64>,
        /// Where the bound comes from (`hocbf`, `plant`, …).
        u_max_source: String,
        /// The relative degree r.
        order: usize,
    },
}

impl Settings {
    /// The ERG's settings in `program`.
    pub fn erg(program: &Program) -> Settings {
        Settings::Erg { gain: program.governor.gain, alpha: program.governor.alpha, agent_u_max: program.plant.u_max }
    }

    /// The HOCBF baseline's settings in `baseline`.
    pub fn hocbf(baseline: &crate::compile::hocbf::HocbfProgram) -> Settings {
        Settings::Hocbf {
            alphas: baseline.alphas.clone(),
            u_max: baseline.u_max,
            u_max_source: baseline.u_max_source.clone(),
            order: baseline.order,
        }
    }
}

/// The side-by-side table of `ergc compare`: one line per summary, numbers rounded to 3
/// decimals (t_a to 2, wall time to 1), non-finite ones spelled by [`crate::number`].
pub fn table(rows: &[&Summary]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10} {:>5} {:>9} {:>10} {:>8} {:>13} {:>8} {:>9} {:>9} {:>9} {:>15} {:>9}",
        "controller",
        "safe",
        "satisfied",
        "robustness",
        "t_a",
        "min clearance",
        "min Δ",
        "max slack",
        "max |u|",
        "max speed",
        "QP fail (inf/x)",
        "wall ms"
    );
    for r in rows {
        let t_a = r.t_a.map_or("never".to_string(), |t| rounded(t, 2).to_string());
        let dsm = r.min_dsm.map_or("-".to_string(), |d| rounded(d, 3).to_string());
        let _ = writeln!(
            s,
            "{:<10} {:>5} {:>9} {:>10} {:>8} {:>13} {:>8} {:>9} {:>9} {:>9} {:>15} {:>9}",
            r.controller.name(),
            if r.failed {
                "FAIL"
            } else if r.safe {
                "yes"
            } else {
                "NO"
            },
            if r.satisfied { "yes" } else { "NO" },
            rounded(r.robustness, 3),
            t_a,
            rounded(r.min_clearance, 3),
            dsm,
            rounded(r.max_slack, 3),
            rounded(r.max_input, 3),
            rounded(r.max_speed, 3),
            format!("{}/{}", r.qp_infeasible, r.qp_solver_trouble),
            rounded(r.wall_ms, 1),
        );
    }
    s
}
