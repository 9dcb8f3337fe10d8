//! `ergc compare`: every controller a mission supports on the same mission, side by side
//! ([`ergc::pipeline::compare`]: the ERG row is `ergc simulate`'s run, the rigid body included
//! for a quadrotor).

use std::path::Path;
use std::process::ExitCode;

use ergc::pipeline::{self, LoadOptions};
use ergc::report::compare::table;

use crate::plot::figure::Size;
use crate::plot::html::PageRun;

use super::args::Outputs;
use super::output::{default_dir, OutputSet};
use super::session::{verdict, Session};

pub(crate) fn compare(session: &mut Session, file: &Path, outputs: Outputs, params: &[(String, f64)], figure: Size) -> ExitCode {
    let options = LoadOptions { overrides: params.to_vec(), with_baseline: true, ..LoadOptions::default() };
    let Some(loaded) = session.load(file, options) else {
        return ExitCode::from(1);
    };
    // The output directory is checked, created and locked before the runs (E0106 now, not after
    // the computation).
    let mut set = None;
    if !outputs.no_write {
        let dir = outputs.destination.out.clone().unwrap_or_else(|| default_dir(&loaded.mission.name));
        match OutputSet::open_for(session, &dir, &["compare.json", "trajectory.svg", "report.html"], outputs.destination.force) {
            Some(s) => set = Some(s),
            None => return ExitCode::from(1),
        }
    }
    let comparison = match pipeline::compare(&loaded) {
        Ok(c) => c,
        Err(e) => {
            session.run_error(&e);
            return ExitCode::from(1);
        }
    };
    session.emit(&comparison.warnings);
    let runs = &comparison.runs;
    if runs.len() < 2 {
        errln!("note: the HOCBF baseline does not support this plant (E0413); only the ERG ran");
    } else if loaded.hocbf_defaulted {
        errln!("note: `{}` has no `hocbf` block; the HOCBF runs with alpha1 = alpha2 = 1 and the plant's u_max", file.display());
    }
    if runs.iter().any(|r| r.vehicle.is_some()) {
        errln!("note: the ERG flies the rigid-body quadrotor on the ERG loop of its reference model, as `ergc simulate` does");
    }
    if let Some(set) = &mut set {
        match serde_json::to_string_pretty(&comparison.report(&loaded)) {
            Ok(j) => set.add("compare.json", j + "\n"),
            Err(e) => {
                errln!("error: cannot serialise the comparison: {e}");
                return ExitCode::from(1);
            }
        }
        match crate::plot::compare::compare_svg(&loaded.mission, &loaded.program, runs, figure) {
            Ok(svg) => set.add("trajectory.svg", svg),
            Err(e) => errln!("warning: plot not drawn: {e}"),
        }
        match page(&loaded, runs) {
            Ok(html) => set.add("report.html", html),
            Err(e) => errln!("warning: report.html not written: {e}"),
        }
        if !set.commit(session, outputs.destination.force, false) {
            return ExitCode::from(1);
        }
    }
    outln!("mission `{}`: {} controllers on the same mission", loaded.mission.name, runs.len());
    out!("{}", table(&runs.iter().map(|r| &r.summary).collect::<Vec<_>>()));
    for r in runs {
        for e in &r.report.events {
            outln!("  {} [{}]: {}", r.controller.name(), e.code, e.message);
        }
    }
    verdict(comparison.success())
}

/// `report.html` of a comparison: every controller's run on one page.
fn page(loaded: &pipeline::Loaded, runs: &[pipeline::Run]) -> Result<String, String> {
    let mut shown = Vec::new();
    for r in runs {
        let reference = r.vehicle.as_ref().map(|v| &v.trace.reference[..]);
        let switching = reference.unwrap_or(&r.trace.y);
        let conjuncts = ergc::report::conjuncts::conjunct_series(&loaded.mission, &loaded.program, &loaded.source, &r.trace, switching)
            .unwrap_or_default();
        let report = r.report_json().and_then(|j| serde_json::from_str(&j)).map_err(|e| e.to_string())?;
        shown.push(PageRun { controller: r.controller, trace: &r.trace, reference, conjuncts, report, trace_rows: None });
    }
    crate::plot::html::run_page(&format!("{}: ERG vs HOCBF", loaded.program.name), &loaded.mission, &loaded.program, &shown)
}
