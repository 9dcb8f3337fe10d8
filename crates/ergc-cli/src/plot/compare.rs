//! The plot of a comparison: every controller's agent (and the ERG's governor) over the scene.

use ergc::check::typed::Controller;
use ergc::check::Mission;
use ergc::compile::Program;
use ergc::pipeline::Run;
use plotters::style::RGBColor;

/// Colours of the agents in a comparison plot.
pub fn agent_color(c: Controller) -> RGBColor {
    match c {
        Controller::Erg => RGBColor(20, 20, 20),
        Controller::Hocbf => RGBColor(30, 110, 220),
    }
}

/// Every agent's path (and the ERG governor's) over the scene.
pub fn compare_svg(mission: &Mission, program: &Program, runs: &[Run]) -> Result<String, String> {
    use super::run::{trajectory_svg, Path};
    let regions: Vec<(String, ergc::geometry::Shape, bool)> =
        mission.regions.iter().map(|r| (r.name.clone(), r.shape.clone(), r.obstacle)).collect();
    let labels: Vec<(String, String)> =
        runs.iter().map(|o| (format!("{} governor g", o.controller.name()), format!("{} agent y", o.controller.name()))).collect();
    let mut paths = Vec::new();
    for (o, (gl, yl)) in runs.iter().zip(&labels) {
        if o.trace.g.len() >= 2 {
            paths.push(Path { label: gl, color: RGBColor(230, 130, 0), xy: (&o.trace.g[0], &o.trace.g[1]), dashed: true });
        }
        if o.trace.y.len() >= 2 {
            paths.push(Path { label: yl, color: agent_color(o.controller), xy: (&o.trace.y[0], &o.trace.y[1]), dashed: false });
        }
    }
    trajectory_svg(&format!("{}: ERG vs HOCBF", program.name), &regions, &paths)
}
