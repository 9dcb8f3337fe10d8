//! The plot of a comparison: every controller's agent (and the ERG's governor) over the scene,
//! in the views of [`super::run::trajectory_svg`].

use ergc::check::Mission;
use ergc::compile::Program;
use ergc::pipeline::Run;

use super::figure::Size;
use super::palette;
use super::run::{scene_regions, trajectory_svg, Path, Scene, ScenePlan};

/// Every agent's path (and the ERG governor's) over the scene; the agents in their
/// controllers' colours ([`palette::controller`]), the start and time marks on the first run's,
/// which is drawn on top; for the screen or for print (`size`).
pub fn compare_svg(mission: &Mission, program: &Program, runs: &[Run], size: Size) -> Result<String, String> {
    let mut paths = Vec::new();
    for o in runs {
        if !o.trace.g.is_empty() {
            let label = format!("{} governor g", o.controller.name());
            paths.push(Path {
                label,
                color: palette::GOVERNOR,
                cols: &o.trace.g,
                dash: Some(palette::GOVERNOR_DASH),
                width: 2,
                marks: false,
            });
        }
    }
    // The first run (the ERG) is drawn last, on top: a baseline that wanders must not hide it.
    for (k, o) in runs.iter().enumerate().rev() {
        let label = format!("{} agent y", o.controller.name());
        paths.push(Path { label, color: palette::controller(o.controller), cols: &o.trace.y, dash: None, width: 2, marks: k == 0 });
    }
    let t = runs.first().map_or(&[][..], |r| &r.trace.t[..]);
    // The plan the ERG governor was guided by, when the ERG ran.
    let plan = if runs.iter().any(|r| !r.trace.g.is_empty()) { ScenePlan::of(program) } else { None };
    let scene = Scene { regions: scene_regions(mission, program), program, paths, t, plan, size };
    trajectory_svg(&format!("{}: ERG vs HOCBF", program.name), program.plant.p, &scene)
}
