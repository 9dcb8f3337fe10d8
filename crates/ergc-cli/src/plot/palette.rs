//! One colour per thing, in every plot: goals, regions to stay in, regions and obstacles to
//! avoid, the agent, the governor, the reference model, the start, each controller.
//!
//! The hues are the Okabe–Ito palette (readable by viewers with the common colour-vision
//! deficiencies, and distinct in greyscale by lightness), except the agent, which is black.

use ergc::check::typed::Controller;
use ergc::compile::program::{Atom, TaskKind};
use ergc::compile::Program;
use ergc::geometry::Shape;
use plotters::style::RGBColor;

/// A goal: a region the spec asks to reach (`F … in(R)`, the second part of an until).
pub const GOAL: RGBColor = RGBColor(0, 114, 178);
/// A region the spec asks to stay in (`G … in(R)`): grey, the backdrop of the scene.
pub const KEEP_IN: RGBColor = RGBColor(140, 140, 140);
/// An obstacle, and a region the spec asks to avoid (`out(R)`): the same hue, the obstacle
/// filled darker.
pub const AVOID: RGBColor = RGBColor(213, 94, 0);
/// A region the spec does not use.
pub const UNUSED: RGBColor = RGBColor(190, 190, 190);
/// The agent's output y(t).
pub const AGENT: RGBColor = RGBColor(0, 0, 0);
/// The governor g(t) (drawn dashed, [`GOVERNOR_DASH`]).
pub const GOVERNOR: RGBColor = RGBColor(230, 159, 0);
// The dash patterns (dash, gap) in pixels of the dashed things, one per thing: the plots draw
// each with it (`DashedLineSeries::new(_, dash, gap, _)`) and the legends' swatches show the same
// (`stroke-dasharray="dash gap"`).
/// The governor g(t) and a barrier b(g, t) evaluated on it.
pub const GOVERNOR_DASH: (u32, u32) = (6, 4);
/// The plan g_nom(t): dotted.
pub const PLAN_DASH: (u32, u32) = (2, 4);
/// The outline of a region the spec avoids or does not use.
pub const REGION_DASH: (u32, u32) = (5, 4);
/// An obstacle grown by the vehicle's arm.
pub const ARM_DASH: (u32, u32) = (3, 3);
/// The t* line of a conjunct's plot.
pub const T_STAR_DASH: (u32, u32) = (2, 3);
/// The plan: the governor's nominal path g_nom(t) and its waypoints (Okabe–Ito sky blue,
/// drawn dotted on top of the traces so that a governor tracking it does not hide it).
pub const PLAN: RGBColor = RGBColor(86, 180, 233);
/// The plan's labels: a darker sky blue, readable on a goal's fill.
pub const PLAN_TEXT: RGBColor = RGBColor(20, 110, 170);
/// The quadrotor's reference model x_d(t).
pub const REFERENCE: RGBColor = RGBColor(0, 158, 115);
/// The start marker (a ring around y(0)).
pub const START: RGBColor = RGBColor(0, 0, 0);
/// A problem marked on a time axis: Δ ≤ 0, slack in use.
pub const WARNING: RGBColor = RGBColor(213, 94, 0);
/// Grid lines.
pub const GRID: RGBColor = RGBColor(228, 228, 228);

/// The colours of a controller's series when it has several (a sweep over more than one
/// param): the first is [`controller`]'s, the rest keep to the same family (ERG dark and blue,
/// HOCBF purple and warm), so that the two controllers stay apart.
pub fn controller_series(c: Controller, k: usize) -> RGBColor {
    const ERG: [RGBColor; 10] = [
        AGENT,
        RGBColor(0, 114, 178),
        RGBColor(86, 180, 233),
        RGBColor(0, 158, 115),
        RGBColor(120, 120, 120),
        RGBColor(0, 60, 110),
        RGBColor(0, 120, 120),
        RGBColor(110, 150, 210),
        RGBColor(60, 100, 60),
        RGBColor(170, 170, 170),
    ];
    const HOCBF: [RGBColor; 10] = [
        RGBColor(204, 121, 167),
        RGBColor(213, 94, 0),
        RGBColor(230, 159, 0),
        RGBColor(150, 60, 120),
        RGBColor(170, 60, 60),
        RGBColor(240, 180, 140),
        RGBColor(120, 40, 160),
        RGBColor(200, 150, 60),
        RGBColor(230, 120, 170),
        RGBColor(110, 60, 40),
    ];
    match c {
        Controller::Erg => ERG[k % ERG.len()],
        Controller::Hocbf => HOCBF[k % HOCBF.len()],
    }
}

/// The colour of a controller's agent: the ERG agent is [`AGENT`], the HOCBF agent purple.
pub fn controller(c: Controller) -> RGBColor {
    controller_series(c, 0)
}

/// What a region is in the mission.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    /// A goal (reached under `F`).
    Goal,
    /// A goal to reach and stay in: kept in under `G[a, b]` from a time `a > 0`, the start
    /// outside it (a dwell, as `F G` compiles to).
    Dwell,
    /// Kept in under `G`.
    KeepIn,
    /// Avoided (`out(R)`).
    Avoid,
    /// An obstacle (the governor's hard constraint).
    Obstacle,
    /// Named by a disjunct of a choice the compiler did not take (docs/method.md#choices): the
    /// spec as written uses it, the compiled program does not.
    Unchosen,
    /// Not used by the spec.
    Unused,
}

impl Role {
    /// The role's colour.
    pub fn color(self) -> RGBColor {
        match self {
            Role::Goal | Role::Dwell => GOAL,
            Role::KeepIn => KEEP_IN,
            Role::Avoid | Role::Obstacle => AVOID,
            Role::Unused => UNUSED,
            Role::Unchosen => GOAL,
        }
    }

    /// The fill opacity: obstacles solid, avoided regions light, kept-in regions a backdrop.
    pub fn fill(self) -> f64 {
        match self {
            Role::Obstacle => 0.55,
            Role::Avoid => 0.2,
            Role::Goal => 0.25,
            Role::Dwell => 0.4,
            Role::KeepIn => 0.08,
            Role::Unused | Role::Unchosen => 0.0,
        }
    }

    /// The outline's dash pattern: [`REGION_DASH`] for regions of the spec that are not solid
    /// things (avoided, unused), solid otherwise.
    pub fn dash(self) -> Option<(u32, u32)> {
        matches!(self, Role::Avoid | Role::Unused | Role::Unchosen).then_some(REGION_DASH)
    }

    /// The legend's words.
    pub fn label(self) -> &'static str {
        match self {
            Role::Goal => "goal (reach)",
            Role::Dwell => "goal (reach and stay)",
            Role::KeepIn => "stay in",
            Role::Avoid => "avoid (out)",
            Role::Obstacle => "obstacle",
            Role::Unused => "unused region",
            Role::Unchosen => "branch not chosen",
        }
    }
}

/// The role of region `name` (of shape `shape`) in `program`'s tasks: an obstacle if
/// `obstacle`; else avoided if some task uses `out(name)`, a goal if an `F` task uses
/// `in(name)`, a dwell goal if a `G[a, b]` task with `a > 0` does and the start g₀ is outside
/// the region (the agent must get there, then stay), kept in if another `G` task does (the first
/// of avoid, goal, dwell, keep-in that applies); else not chosen if only an alternative of a
/// choice the compiler did not take names it, unused otherwise.
pub fn role(program: &Program, name: &str, shape: &Shape, obstacle: bool) -> Role {
    if obstacle {
        return Role::Obstacle;
    }
    let mut best = Role::Unused;
    for task in &program.tasks {
        for atom in &task.h.atoms {
            if let Atom::Region { name: n, negated, .. } = atom {
                if n != name {
                    continue;
                }
                let r = match (negated, task.kind) {
                    (true, _) => Role::Avoid,
                    (false, TaskKind::Eventually) => Role::Goal,
                    (false, TaskKind::Always)
                        if task.window.0 > 0.0
                            && shape.dim() == program.plant.g0.len()
                            && shape.signed_distance(&program.plant.g0) > 0.0 =>
                    {
                        Role::Dwell
                    }
                    (false, TaskKind::Always) => Role::KeepIn,
                };
                let rank = |r: Role| match r {
                    Role::Avoid => 0,
                    Role::Goal => 1,
                    Role::Dwell => 2,
                    Role::KeepIn => 3,
                    _ => 4,
                };
                if rank(r) < rank(best) {
                    best = r;
                }
            }
        }
    }
    // A region only a disjunct the compiler did not choose names (its words are the
    // alternatives' `in(name)` / `out(name)`).
    if best == Role::Unused {
        let words = [format!("in({name})"), format!("out({name})")];
        let named = program
            .resolution
            .as_ref()
            .is_some_and(|r| r.alternatives.iter().flat_map(|a| &a.tasks).any(|t| words.iter().any(|w| t.contains(w.as_str()))));
        if named {
            return Role::Unchosen;
        }
    }
    best
}
