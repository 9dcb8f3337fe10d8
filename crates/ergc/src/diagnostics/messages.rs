//! The wording of every diagnostic: structured stage errors → [`Diagnostic`]s.

use super::{Code, Diagnostic};
use crate::check::{CheckError, FragmentViolation, Sort};
use crate::geometry::PolygonDefect;
use crate::span::Span;
use crate::syntax::SyntaxError;

fn sort_name(s: Sort) -> &'static str {
    match s {
        Sort::Region => "region",
        Sort::Let => "formula (`let`)",
        Sort::Signal => "signal",
        Sort::Param => "number (`param`)",
    }
}

fn candidates_help(candidates: &[String]) -> Option<String> {
    match candidates {
        [] => None,
        [one] => Some(format!("did you mean `{one}`?")),
        many => Some(format!("did you mean one of {}?", many.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "))),
    }
}

/// The help of an E0101: the edit that fixes the commonest cause of an error with these
/// `expected` descriptions (read as `expected_text`) before `found` (`None`: the end of the
/// file), and the unclosed `{` to point at when that is the cause. Every E0101 gets one. A help
/// that names an insertion says "insert `X` before `Y`" (or "at the end of the file"): an edit
/// that tests/help_edits.rs applies at the error's position, on every one-character deletion
/// of the spec files' punctuation, and requires to get the parser further.
fn syntax_help(expected: &[String], expected_text: &str, found: Option<&str>, unclosed: Option<Span>) -> (String, Option<Span>) {
    let has = |e: &str| expected.iter().any(|x| x == e);
    let insert = |token: &str| match found {
        Some(f) => format!("insert `{token}` before `{f}`"),
        None => format!("insert `{token}` at the end of the file"),
    };
    let item_keyword = found.is_some_and(|f| {
        ["plant", "governor", "hocbf", "simulate", "tune", "region", "obstacle", "signal", "param", "let", "spec"].contains(&f)
    });
    // Where the item (or the file) ends: a bracket still open is closed here.
    let at_end = item_keyword || found.is_none();
    let value_like = !item_keyword && found.is_some_and(|f| f.starts_with(|c: char| c.is_alphanumeric() || "_.([-".contains(c)));
    let closer = [("`)`", ")"), ("`]`", "]"), ("`}`", "}")].into_iter().find(|(e, _)| has(e)).map(|(_, c)| c);
    match found {
        // Python, shell and YAML users write `#` comments.
        Some(f) if f.starts_with('#') => {
            ("comments start with `//` in a mission file (`// like this`); `#` is not a comment here".into(), None)
        }
        // `kp = -4; kd = -4`: entries (and tuple or argument elements) are separated by commas.
        Some(";") if has("`,`") => ("replace `;` by `,`: entries are separated by commas or line breaks (`kp = -4, kd = -4`)".into(), None),
        Some(";") => ("remove the `;`: an item ends where the next one starts".into(), None),
        _ if unclosed.is_some() && at_end => (format!("{}: close the block with `}}` before what follows it", insert("}")), unclosed),
        Some(f @ (")" | "]" | "}")) => (format!("remove `{f}`, which closes nothing here, or add the bracket it belongs to"), None),
        // `kp -6`: a key without its `=`.
        _ if has("`=`") && has("`{`") => (format!("{}: a block entry is `key = value`", insert("=")), None),
        // `circle((3, 4) 0.5)`: a missing separator.
        _ if has("`,`") && value_like => (format!("{}: elements and arguments are separated by commas", insert(",")), None),
        // `(0, 0, u_max = 3`: the tuple ran into the next entry.
        Some("=") if closer.is_some() => {
            ("a bracket is not closed: close it after its last element, before the `key =` it runs into".into(), None)
        }
        // `F[5, 30 in(goal)`: a window's bound, then not its `]`.
        _ if has("`]`") && expected.iter().any(|e| e.starts_with("a unit")) => (format!("{}: close the window", insert("]")), None),
        _ if at_end && closer.is_some() => (format!("{}: close the bracket", insert(closer.unwrap_or(")"))), None),
        _ if has("`=`") => (insert("="), None),
        _ if has("a formula") => (
            match found {
                Some(f) => format!("write a formula (such as `x > 0` or `in(goal)`) before `{f}`"),
                None => "finish the formula: the file ends after an operator".into(),
            },
            None,
        ),
        _ if has("an expression") || has("a number") => (
            match found {
                Some(f) => format!("write a number or a name before `{f}`"),
                None => "finish the expression: the file ends after an operator".into(),
            },
            None,
        ),
        Some(f) if expected.iter().any(|e| e.starts_with("an item")) => {
            (format!("start each item with its keyword (`plant`, `region`, `spec`, …), or remove `{f}`"), None)
        }
        Some(f) => (format!("write {expected_text} before `{f}`, or remove `{f}`"), None),
        None => (format!("the file ends inside an item: finish it with {expected_text}"), None),
    }
}

fn num(v: f64) -> String {
    crate::number::human(v)
}

/// `v` in as few digits as read back to `v` itself (`1000000.7500000003`, not `1000000.75`):
/// [`num`] when that round-trips, else the shortest exact form.
fn exact_num(v: f64) -> String {
    let human = num(v);
    if human.parse::<f64>() == Ok(v) {
        human
    } else {
        format!("{v:?}")
    }
}

/// A cell's text for a message: itself when short, else its first 24 characters and its length
/// (the source excerpt shows the line already; a 300 MB cell must not be repeated).
fn cell(text: &str) -> String {
    if text.chars().count() <= 32 {
        return text.to_string();
    }
    let head: String = text.chars().take(24).collect();
    format!("{head}… ({} bytes)", text.len())
}

impl From<&SyntaxError> for Diagnostic {
    fn from(e: &SyntaxError) -> Self {
        match e {
            SyntaxError::Unexpected { span, expected, found, unclosed } => {
                let found_text = match found {
                    Some(f) => format!("`{f}`"),
                    None => "end of file".into(),
                };
                let expected_text = match expected.as_slice() {
                    [] => "something else".to_string(),
                    [one] => one.clone(),
                    [init @ .., last] => format!("{} or {}", init.join(", "), last),
                };
                let d = Diagnostic::error(Code::E0101, format!("expected {expected_text}, found {found_text}"))
                    .primary(*span, format!("expected {expected_text}"));
                let (help, unclosed) = syntax_help(expected, &expected_text, found.as_deref(), *unclosed);
                match unclosed {
                    Some(open) => d.secondary(open, "this `{` is not closed"),
                    None => d,
                }
                .help(help)
            }
            SyntaxError::InvalidNumber { span } => Diagnostic::error(Code::E0102, "number literal is not a finite 64-bit float")
                .primary(*span, "this literal overflows")
                .help("write a number of magnitude below 1.8e308"),
            SyntaxError::TooDeep { span, limit } if *limit == 0 => Diagnostic::error(Code::E0103, "input too complex to parse")
                .primary(*span, "the parser gave up here")
                .note("the parser's work limit was reached; split the formula into `let`s"),
            SyntaxError::TooDeep { span, limit } => Diagnostic::error(Code::E0103, "nesting too deep")
                .primary(*span, format!("more than {limit} levels deep here"))
                .help("name sub-formulas with `let` to flatten the nesting"),
            SyntaxError::NotText { span, invalid_utf8 } => {
                let what = if *invalid_utf8 { "invalid UTF-8" } else { "a NUL byte" };
                Diagnostic::error(Code::E0104, format!("input is not text: {what} at byte {}", span.start))
                    .primary(*span, what)
                    .note("mission files are UTF-8 text")
            }
        }
    }
}

impl From<&CheckError> for Diagnostic {
    fn from(e: &CheckError) -> Self {
        use CheckError::*;
        match e {
            UnknownName { span, name, expected, candidates } => {
                let d = Diagnostic::error(Code::E0201, format!("unknown {} `{name}`", sort_name(*expected))).primary(*span, "not declared");
                match candidates_help(candidates) {
                    Some(h) => d.help(h),
                    None => d,
                }
            }
            Duplicate { span, name, first } => Diagnostic::error(Code::E0202, format!("`{name}` is defined twice"))
                .primary(*span, "defined again here")
                .secondary(*first, "first defined here")
                .help("every region, obstacle, signal, param and let needs its own name"),
            Cycle { span, names } => Diagnostic::error(Code::E0203, format!("params depend on each other in a cycle: {}", names.join(" → ")))
                .primary(*span, "part of the cycle")
                .help("give one of them a number"),
            LetBeforeDefinition { span, name, definition } if definition.start < span.start => Diagnostic::error(Code::E0203, format!("`{name}` is used in its own definition"))
                .primary(*span, "used here")
                .secondary(*definition, "defined here")
                .note("a `let` may only use the lets defined above it, so definitions cannot form cycles"),
            LetBeforeDefinition { span, name, definition } => Diagnostic::error(Code::E0203, format!("`{name}` is used before its definition"))
                .primary(*span, "used here")
                .secondary(*definition, "defined later here")
                .note("a `let` may only use the lets defined above it, so definitions cannot form cycles"),
            MissingSpec { span } => Diagnostic::error(Code::E0204, "no `spec` item").primary(*span, "the file needs a specification").help("add `spec <formula>`"),
            DuplicateItem { span, what, first } => Diagnostic::error(Code::E0204, format!("more than one {what}"))
                .primary(*span, "repeated here")
                .secondary(*first, "first one here"),
            WrongValue { span, expected, found } => Diagnostic::error(Code::E0205, format!("expected {expected}, found {found}")).primary(*span, format!("expected {expected}")),
            UnknownKey { span, key, block, candidates } => {
                let d = Diagnostic::error(Code::E0206, format!("`{block}` has no key `{key}`")).primary(*span, "unknown key");
                match candidates_help(candidates) {
                    Some(h) if candidates.len() <= 3 => d.help(h),
                    _ => d.note(format!("the keys of `{block}` are {}", candidates.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "))),
                }
            }
            MissingKey { span, key, block } => Diagnostic::error(Code::E0207, format!("`{block}` needs `{key}`")).primary(*span, format!("`{key}` missing here")),
            DuplicateKey { span, key, first } => Diagnostic::error(Code::E0208, format!("`{key}` is set twice"))
                .primary(*span, "set again here")
                .secondary(*first, "first set here"),
            UnknownWord { span, word, what, candidates } => {
                let d = Diagnostic::error(Code::E0209, format!("unknown {what} `{word}`")).primary(*span, format!("not a {what}"));
                d.note(format!("expected one of {}", candidates.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ")))
            }
            NotAffine { span, reason } => Diagnostic::error(Code::E0210, "comparison is not affine in the signals")
                .primary(*span, reason.clone())
                .note("predicates compare affine expressions: sums of numbers times signals"),
            DimensionMismatch { span, what, expected, found, origin } => {
                let d = Diagnostic::error(Code::E0211, format!("{what} is {found}-D, but the plant's output is {expected}-D"))
                    .primary(*span, format!("{found}-D"));
                match origin {
                    Some(o) => d.secondary(*o, format!("output dimension {expected} set by this plant")),
                    None => d,
                }
            }
            WrongSort { span, name, expected: Sort::Let, found: Sort::Signal, declared } => {
                let d = Diagnostic::error(Code::E0212, format!("signal `{name}` is used as a formula"))
                    .primary(*span, "a formula is needed here");
                let d = if declared.is_empty() { d } else { d.secondary(*declared, "declared here") };
                d.note("a signal is a number, a formula says something about it")
                    .help(format!("compare it: `{name} > 0` has robustness `{name}`, which is what rtamt computes for a bare `{name}`"))
            }
            WrongSort { span, name, expected, found, declared } => {
                let d = Diagnostic::error(Code::E0212, format!("`{name}` is a {}, not a {}", sort_name(*found), sort_name(*expected)))
                    .primary(*span, format!("a {} is needed here", sort_name(*expected)));
                let d = if declared.is_empty() { d } else { d.secondary(*declared, "declared here") };
                match (expected, found) {
                    // `F[5, 30] goal`: a region says where, `in(…)` makes it a formula.
                    (Sort::Let, Sort::Region) => d.help(format!("say where the position must be: `in({name})` (or `out({name})`)")),
                    _ => d,
                }
            }
            NonFinite { span } => Diagnostic::error(Code::E0213, "this arithmetic does not give a finite number")
                .primary(*span, "division by zero or overflow"),
            NoPosition { span } => Diagnostic::error(Code::E0214, "region predicate, but the file has no position signals")
                .primary(*span, "needs a position")
                .help("declare `signal x, y` (and `z`), or add a plant"),
            SignalInMission { span, plant } => Diagnostic::error(Code::E0215, "a mission's signals are its plant's outputs")
                .primary(*span, "not allowed beside a plant")
                .secondary(*plant, "the outputs `x`, `y` (and `z`) come from this plant")
                .help("remove the `signal` item, or the plant to make a monitor-only file"),
            UnknownOverride { name, candidates } => {
                let d = Diagnostic::error(Code::E0216, format!("`--param {name}=…` names no param of the file"));
                match candidates_help(candidates) {
                    Some(h) => d.help(h),
                    None => d,
                }
            }
            Fragment { span, violation, spec } => fragment(*span, *violation, *spec),
            BadInterval { span, lo, .. } if lo.is_infinite() => Diagnostic::error(Code::E0306, "a window cannot start at `inf`")
                .primary(*span, "starts at infinity")
                .note("a window [a, b] needs 0 ≤ a ≤ b with a finite; b may be `inf`"),
            BadInterval { span, lo, hi } => Diagnostic::error(Code::E0306, format!("invalid interval [{}, {}]", num(*lo), num(*hi)))
                .primary(*span, if lo < &0.0 { "starts before 0" } else { "ends before it starts" })
                .note("a window [a, b] needs 0 ≤ a ≤ b"),
            BeyondHorizon { span, end, horizon, horizon_span } => {
                let d = Diagnostic::error(Code::E0307, format!("task window ends at {} s, after the horizon of {} s", num(*end), num(*horizon)))
                    .primary(*span, "this window");
                match horizon_span {
                    Some(h) => d.secondary(*h, "horizon set here"),
                    None => d,
                }
                .help("lengthen `simulate { horizon }` or end the window earlier")
            }
            BadDeadline { span, deadline, lo, hi } => Diagnostic::error(Code::E0309, format!("deadline {} s is outside the window [{}, {}]", num(*deadline), num(*lo), num(*hi)))
                .primary(*span, "outside the window"),
            FalseInTask { span } => Diagnostic::error(Code::E0310, "`false` inside a task can never be satisfied")
                .primary(*span, "no controller can satisfy this"),
            BadRadius { span, radius } => Diagnostic::error(Code::E0401, format!("radius must be positive, found {}", num(*radius))).primary(*span, "not > 0"),
            BadBox { span, axis, lo, hi } => Diagnostic::error(Code::E0402, format!("box corner `lo` must be below `hi` on every axis (axis {axis}: {} ≥ {})", num(*lo), num(*hi)))
                .primary(*span, "empty box")
                .help("write `box((lo_x, lo_y), (hi_x, hi_y))`"),
            BadPolygon { span, vertices, defect, vertex } => polygon_diagnostic(*span, *vertices, *defect, *vertex),
            StartInObstacle { span, obstacle, declared, distance, inflation } => {
                let d = Diagnostic::error(Code::E0404, format!("the start lies inside obstacle `{obstacle}`"))
                    .primary(*span, format!("{} inside", num(-distance)))
                    .secondary(*declared, "obstacle declared here");
                if *inflation > 0.0 {
                    d.note(format!("obstacles are inflated by the arm length {}", num(*inflation)))
                } else {
                    d
                }
            }
            NotControllable { span, rank, n } => Diagnostic::error(Code::E0405, format!("(A, B) is not controllable: rank {rank} < {n}"))
                .primary(*span, "this plant")
                .note("the controllability matrix [B AB … A^(n−1)B] must have full rank"),
            NotHurwitz { span, re, im } => Diagnostic::error(Code::E0406, "the closed loop A + BK is not stable")
                .primary(*span, format!("eigenvalue {} {} {}i has real part ≥ 0", num(*re), if *im < 0.0 { "−" } else { "+" }, num(im.abs())))
                .help("feedback gains are negative: u = kp (y − g) + kd ẏ with kp < 0, kd < 0"),
            MatrixShape { span, name, expected, found } => {
                let dim = |d: Option<usize>| d.map_or("any".to_string(), |d| d.to_string());
                Diagnostic::error(Code::E0407, format!("`{name}` is {}×{}, expected {}×{}", found.0, found.1, dim(expected.0), dim(expected.1)))
                    .primary(*span, "wrong size")
            }
            OutOfRange { span, key, allowed, value } => {
                // A key is quoted; a phrase ("the horizon implied by …") is not.
                let key = if key.contains(' ') { key.clone() } else { format!("`{key}`") };
                Diagnostic::error(Code::E0408, format!("{key} must be {allowed}, found {}", num(*value))).primary(*span, "out of range")
            }
            NonConvexQp { span, clearance } => Diagnostic::error(Code::E0409, format!("`clearance = {}` makes the governor QP non-convex", num(*clearance)))
                .primary(*span, "must be below 1")
                .note("the distance term subtracts clearance·(∇d_sᵀu_g)² from ½‖u_g‖², so its Hessian is I − clearance·∇d_s∇d_sᵀ: positive definite only for clearance < 1"),
            LqrFailed { span, reason } => Diagnostic::error(Code::E0410, format!("LQR has no stabilising solution: {reason}")).primary(*span, "this request"),
            NoEquilibrium { span } => Diagnostic::error(Code::E0411, "the plant cannot rest at every output g")
                .primary(*span, "no x̄, ū with A x̄ + B ū = 0 and C x̄ = g for some g")
                .note("the governor moves g anywhere in the output space; the plant must be able to hold it"),
            NonConcavePredicate { span, until: false } => Diagnostic::warning(Code::W0301, "non-concave predicate inside a task")
                .primary(*span, "the set this allows is not convex")
                .note("the CBF for this task may become infeasible; obstacles are better declared with `obstacle`"),
            NonConcavePredicate { span, until: true } => Diagnostic::warning(Code::W0301, "non-concave predicate inside a task")
                .primary(*span, "the set this allows is not convex")
                .note("the CBF for this task may become infeasible; the planning stage routes the governor around this region until the until's right side is done (docs/method.md#planning)"),
            UnusedRegion { span, name } => Diagnostic::warning(Code::W0201, format!("region `{name}` is never used")).primary(*span, "declared here"),
        }
    }
}

fn fragment(span: crate::span::Span, violation: FragmentViolation, spec: crate::span::Span) -> Diagnostic {
    let tail = "the CBF construction takes G, F and U over state formulas, joined by `&` and `|`, a `|` of state formulas under a G or an F, `F[a, b] G[c, d] ψ` and `G[a, b] F[c, d] ψ`; `ergc monitor` evaluates any STL formula";
    let d = match violation {
        FragmentViolation::Disjunction => Diagnostic::error(Code::E0301, "disjunction is outside the synthesisable fragment")
            .primary(span, "this disjunction")
            .note("the compiler resolves a choice between tasks, or between the state formulas under a G or an F, by choosing one (docs/method.md#choices); it does not choose inside a conjunction of a state formula, inside an until's sides, or for `xor`"),
        FragmentViolation::NegatedNonPredicate => Diagnostic::error(Code::E0302, "only a predicate may be negated in a mission spec")
            .primary(span, "negation of a compound formula")
            .note("¬(φ ∧ ψ) is a disjunction and ¬G is F¬: neither has a barrier function"),
        FragmentViolation::NestedTemporal => Diagnostic::error(Code::E0303, "temporal operator nested inside another")
            .primary(span, "nested here")
            .note("a time-varying barrier h(g) − γ(t) needs a state formula under each temporal operator; the compiler rewrites `F[a, b] G[c, d] ψ` (reach and stay) and `G[a, b] F[c, d] ψ` with c < d (a patrol) into such tasks (docs/method.md#dwell-and-patrol-rewrites), and no other nesting"),
        FragmentViolation::Implication => Diagnostic::error(Code::E0304, "implication is outside the synthesisable fragment")
            .primary(span, "this implication")
            .note("φ → ψ is ¬φ ∨ ψ, a disjunction"),
        FragmentViolation::StateWhereTaskNeeded => {
            Diagnostic::error(Code::E0305, "a mission needs a task: a temporal operator over a state formula")
                .primary(span, "no temporal operator")
                .help("say when it must hold, e.g. `G[0, 10] …` or `F[0, 10] …`")
        }
        FragmentViolation::Unbounded => Diagnostic::error(Code::E0308, "a task needs a bounded window")
            .primary(span, "unbounded")
            .help("give the operator a window, e.g. `G[0, 80]`"),
        FragmentViolation::PastTime => Diagnostic::error(Code::E0313, "past-time and sample-step operators are for monitoring only")
            .primary(span, "not in the synthesisable fragment")
            .note("a barrier constrains what the controller does next; `O`, `H`, `S`, `prev`, `next`, `rise` and `fall` speak about recorded samples")
            .help("monitor this property on the run's trace with `ergc monitor`, in a monitor spec (a file without a plant)"),
        FragmentViolation::NoBarrier => Diagnostic::error(Code::E0314, "this predicate has no barrier function")
            .primary(span, "`==`, `!=` or `abs(…)`")
            .note("a barrier needs an affine comparison with an interior (`<`, `<=`, `>`, `>=`) or a region")
            .help("write `abs(e) < c` as `e < c & e > -c`, and an equality as a tolerance band"),
    };
    d.secondary(spec, "in this mission spec").note(tail)
}

/// E0609: the predicate at `span` has no value within reach at sample `sample` (time `t`), or,
/// with `line`, at that line of a followed trace (docs/errors/E0609.md).
pub fn predicate_out_of_reach(span: crate::span::Span, sample: usize, t: Option<f64>, line: Option<usize>) -> Diagnostic {
    let at = match (line, t) {
        (Some(line), _) => format!("line {line} of the trace"),
        (None, Some(t)) => format!("sample {sample} (t = {t})"),
        (None, None) => format!("sample {sample}"),
    };
    Diagnostic::error(Code::E0609, format!("this predicate's value is out of reach at {at}"))
        .primary(span, "evaluated exactly, its products exceed the range of f64 and cancel")
        .note("a value beyond ±1.8e308 would be ±inf; here the products (coefficient × cell) are beyond 2^1088 and their sum is not, so it cannot be computed exactly")
        .help("rescale the signals or the coefficients so that each product stays within about 1e327")
}

/// E0513: a compiled quadrotor program that the rigid-body simulator cannot fly, labelled at the
/// `plant` item (`span`).
pub fn quadrotor_error(e: &crate::sim::quadrotor::QuadrotorError, span: crate::span::Span) -> Diagnostic {
    use crate::sim::quadrotor::QuadrotorError::*;
    let d = Diagnostic::error(Code::E0513, "the quadrotor cannot be flown");
    match e {
        ReferenceShape { n, m, p } => d
            .primary(span, "this plant")
            .note(format!("its reference model has n = {n}, m = {m}, p = {p}; a quadrotor needs the 3-D double integrator (6, 3, 3)")),
        Parameter { name, value } => d.primary(span, "this plant").note(format!("`{name}` = {value} must be finite and > 0")),
        Linalg(reason) => {
            d.primary(span, "this plant").note(format!("the reference model could not be discretised at the vehicle sub-step: {reason}"))
        }
    }
}

impl From<&crate::compile::CompileError> for Diagnostic {
    fn from(e: &crate::compile::CompileError) -> Self {
        use crate::compile::CompileError::*;
        match e {
            NoPlant { span } => Diagnostic::error(Code::E0412, "not a mission: the file has no `plant`")
                .primary(*span, "a spec without a plant is only monitored")
                .note("a file without a plant is a monitor spec; evaluate it with `ergc monitor FILE --trace TRACE.csv`"),
            NoHorizon { span } => Diagnostic::error(Code::E0307, "the mission has no horizon")
                .primary(*span, "no finite time bound")
                .help("set `simulate { horizon = … }`"),
            RunTooLarge { span, dt, horizon, steps, columns, signals, bytes } => {
                let what = format!("horizon {} s at dt = {} s", num(*horizon), num(*dt));
                if *bytes > 0 {
                    let most = crate::limits::max_steps(*columns, *signals);
                    Diagnostic::error(Code::E0414, "the run needs more memory than a run may use")
                        .primary(*span, format!("{what}: {} steps × {columns} recorded numbers", num(*steps)))
                        .note(format!(
                            "the trace, trace.csv and the monitor's {signals} signals would need about {} MiB; a run may use {} MiB ({} bytes per recorded number, 8 per signal value), so at most {most} steps here",
                            num((*bytes as f64 / 1048576.0).ceil()),
                            crate::limits::MAX_RUN_BYTES >> 20,
                            crate::limits::BYTES_PER_CELL
                        ))
                        .help("raise `dt`, shorten the horizon, or use fewer obstacles")
                } else if *steps < 1.0 || horizon < dt {
                    Diagnostic::error(Code::E0414, "the run is shorter than one step")
                        .primary(*span, format!("{what}: no step fits in the horizon"))
                        .help("make `dt` at most the horizon")
                } else {
                    Diagnostic::error(Code::E0414, "the run has too many steps")
                        .primary(*span, format!("{what}: {} steps", num(*steps)))
                        .note("a run takes at most 10⁸ steps")
                        .help("raise `dt` or shorten the horizon")
                }
            }
            FunnelAtStart { span, h0, needed, gamma_inf, eta, eta_given, others } => {
                let mut d = Diagnostic::error(Code::E0311, "no funnel for this task keeps the smooth-min margin where it cannot rise")
                    .primary(
                        *span,
                        format!("h(g₀) = {}; the largest γ∞ left is {}, below the {} accepted", num(*h0), num(*gamma_inf), num(*needed)),
                    );
                for o in others {
                    d = d.secondary(*o, "active at the same time");
                }
                let active = others.len() + 1;
                d = d.note(if active == 1 {
                    format!("no γ∞ of at least {} keeps this barrier ≥ 0 here; it is the only one active, so η does not change it", num(*needed))
                } else {
                    format!(
                        "the QP enforces the smooth minimum −(1/η) ln Σ exp(−η bᵢ) of the {active} active barriers, up to ln({active})/η = {} below the smallest; with η = {} no γ∞ of at least {} keeps it ≥ 0 here",
                        num((active as f64).ln() / eta),
                        num(*eta),
                        num(*needed)
                    )
                });
                if *eta_given {
                    let tried: Vec<String> = crate::compile::ETA_RANGE.iter().map(|e| num(*e)).collect();
                    d.help(format!(
                        "remove `eta = {}` from the `governor` block so that the compiler chooses η (it tries {}), or start deeper inside ψ",
                        num(*eta),
                        tried.join(", ")
                    ))
                } else {
                    d.help("no η in the range works and no edit of a deadline helps: ψ must hold deeper at the start (move `start` further inside, or widen the region)")
                }
            }
            Unreachable { span, deadline, earliest, first_entry, stall } => {
                unreachable_deadline(*span, *deadline, (*earliest, *first_entry), stall, true)
            }
            Disjoint { span, other, from, to, best, reach } => {
                let (first, second) = if *reach {
                    (format!("this reach must be done inside [{}, {}]", num(*from), num(*to)), "while this `G` holds")
                } else {
                    (format!("this `G` holds on [{}, {}]", num(*from), num(*to)), "and so must this one")
                };
                let d = Diagnostic::error(
                    Code::E0312,
                    format!("these tasks must hold together on [{}, {}] and share no point", num(*from), num(*to)),
                )
                .primary(*span, first)
                .secondary(*other, second)
                .note(format!("the largest value of the smaller of the two predicates found is {}: no output satisfies both", num(*best)));
                if *reach {
                    d.help(
                        "move the reach task's window outside the `G`'s (a reach task is dropped once done), or make the regions overlap",
                    )
                } else {
                    d.help("give the two `G` tasks windows that do not overlap, or make their regions overlap")
                }
            }
            TooFar { span, other, regions, distance, leave, arrive, available, needed, from_start, along_route } => {
                let apart = if *along_route {
                    format!(
                        "at least {} apart along the shortest route round the inflated obstacles (the planner's exact route, docs/method.md#planning; the straight way is shorter)",
                        num(*distance)
                    )
                } else {
                    format!("at least {} apart", num(*distance))
                };
                let (message, secondary, what, order) = if *from_start {
                    (
                        format!("the governor cannot get from the start to `{}` by this window's end", regions.1),
                        "the governor starts here, at t = 0".to_string(),
                        format!("the start and `{}` are", regions.1),
                        "",
                    )
                } else {
                    (
                        format!("the governor cannot get from `{}` to `{}` in the time these windows leave", regions.0, regions.1),
                        format!("lets the governor leave `{}` at {} s at the earliest", regions.0, num(*leave)),
                        "the regions are".to_string(),
                        ", in either order",
                    )
                };
                Diagnostic::error(Code::E0312, message)
                    .primary(*span, format!("must be in `{}` by {} s", regions.1, num(*arrive)))
                    .secondary(*other, secondary)
                    .note(format!(
                        "{what} {apart}, which the governor covers in no less than {} s at its largest speed (gain · Δ · u_max · √p, docs/method.md#funnel-construction); {} {} s{order}",
                        num(*needed),
                        if *from_start { "the window leaves" } else { "the windows leave" },
                        num(*available)
                    ))
                    .help(format!(
                        "no window of {}task ending before {} s can work: end it later (e.g. `…, {}]`), {}; the bound is the governor's largest speed, so a window this long is needed, not sure to be enough",
                        if *from_start { "this " } else { "the second " },
                        num(*leave + *needed),
                        num((*leave + *needed).ceil()),
                        if *from_start { "or move the region, the start or the obstacles" } else { "let the first task finish earlier, or put the regions closer together" }
                    ))
            }
            NoRoute { span, target, samples, obstacles } => {
                let mut d = Diagnostic::error(Code::E0315, "no route from the start reaches this task's region").primary(
                    *span,
                    format!(
                        "no path from the start to the region's deepest point ({}) nor to any of the other {} points of it tried",
                        target.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", "),
                        samples.saturating_sub(1)
                    ),
                );
                for o in obstacles {
                    d = d.secondary(*o, "obstacle");
                }
                d.note("the planner's tangent graph is exact in 2-D: no path from the start keeps any clearance (1e-6 m) from the inflated obstacles to these points, so no governor and no agent path does (docs/method.md#planning)")
                    .help("open a way: move or shrink an obstacle so that a gap leads to the region, or move the region or the start")
            }
            Conflict { span, others, time, best } => {
                let mut d = Diagnostic::error(Code::E0312, format!("at t = {} s no point satisfies every active funnel", num(*time)))
                    .primary(*span, format!("this task (best value found: {})", num(*best)));
                for o in others {
                    d = d.secondary(*o, "active at the same time");
                }
                d.note("only the conjuncts active at the same time must share a point; these do not, with the smooth-min margin")
                    .help("give the conflicting tasks disjoint windows (a reach task is dropped once done), or make their regions overlap")
            }
            Lqr { span, reason } => {
                Diagnostic::error(Code::E0410, "LQR has no stabilising solution").primary(*span, "this plant").note(reason.clone())
            }
            NoEquilibrium { span } => Diagnostic::error(Code::E0411, "the plant cannot rest at every output g")
                .primary(*span, "no x̄, ū with A x̄ + B ū = 0 and C x̄ = g for some g"),
            Linalg { span, reason } => Diagnostic::error(Code::E0406, "the plant's closed loop could not be prepared")
                .primary(*span, "this plant")
                .note(reason.clone()),
            LyapunovDesign { span, plant, n, reason } => {
                let d = Diagnostic::error(Code::E0416, "the optimized Lyapunov matrix could not be computed")
                    .primary(*span, "`lyapunov = optimized`");
                let d = if plant != span { d.secondary(*plant, format!("this plant ({n} states)")) } else { d };
                d.note(reason.clone()).help("use `lyapunov = identity` (P from Q_V = I, the default)")
            }
            HocbfUnsupportedPlant { span, kind } => {
                Diagnostic::error(Code::E0413, format!("the HOCBF baseline does not support a `{kind}` plant"))
                    .primary(*span, "this plant")
                    .note(crate::compile::hocbf::SUPPORTED)
                    .help("use `controller = erg`, or a double_integrator / integrator_chain plant")
            }
        }
    }
}

/// W0311 for a reach task that cannot be completed by its deadline: the deadline, the earliest
/// completion at full authority (the agent's first entry, which a run does not beat, and the
/// agent at depth, which a construction needs) and the window end that would do (or where the
/// governor stops).
fn unreachable_deadline(
    span: crate::span::Span,
    deadline: f64,
    (earliest, first_entry): (Option<f64>, Option<f64>),
    stall: &[f64],
    governor_levers: bool,
) -> Diagnostic {
    let reach = |e: f64| match first_entry {
        Some(f) if num(f) != num(e) => {
            format!("the plant and governor at full authority reach it at {} s at the earliest, and are at depth at {} s", num(f), num(e))
        }
        _ => format!("the plant and governor at full authority complete it at {} s at the earliest", num(e)),
    };
    match earliest {
        Some(e) => Diagnostic::warning(Code::W0311, format!("this task cannot be completed by t = {} s", num(deadline)))
            .primary(span, reach(e))
            .note("the estimate simulates the governor with its direction saturated (|u_g,i| = u_max) and Δ as the only brake, from rest at the previous goal; the default funnels are compiled, and the task leans on slack")
            .help(if governor_levers {
                format!("end the window at {} s or later (e.g. `[…, {}]`), or raise the governor's `u_max` / `gain`", num(e), num((e * 1.1).ceil()))
            } else {
                format!("end the window at {} s or later (e.g. `[…, {}]`); a faster governor does not help here (with its `u_max` and `gain` ten times larger the estimate is not 10 % earlier: the plant's input bound limits it)", num(e), num((e * 1.1).ceil()))
            }),
        None => Diagnostic::warning(Code::W0311, format!("the governor does not complete this task by t = {} s, nor within ten horizons after it", num(deadline)))
            .primary(span, format!("at full authority the governor stops at ({})", stall.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ")))
            .note("the governor is a local method: it can stop in front of an obstacle between the start and the region")
            .help("no edit of the deadline helps: move the region, the start or the obstacle so that the straight way is open"),
    }
}

/// A compile error's one-line message (the diagnostic's; `{:#}` prefixes its code, `E0311: …`):
/// how the compiler words an error in a program field without depending on this module.
impl std::fmt::Display for crate::compile::CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        one_line(&Diagnostic::from(self), f)
    }
}

/// A compile warning's one-line message, as [`crate::compile::CompileError`]'s.
impl std::fmt::Display for crate::compile::CompileWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        one_line(&Diagnostic::from(self), f)
    }
}

fn one_line(d: &Diagnostic, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    if f.alternate() {
        write!(f, "{}: ", d.code.as_str())?;
    }
    f.write_str(&d.message)
}

impl From<&crate::compile::CompileWarning> for Diagnostic {
    fn from(w: &crate::compile::CompileWarning) -> Self {
        match w {
            crate::compile::CompileWarning::ReliesOnSlack { span, from, to, max, samples, eta_given, guide_off } => {
                let d = Diagnostic::warning(Code::W0311, format!("this funnel relies on slack from {} s to {} s (max {})", num(*from), num(*to), num(*max)))
                    .primary(*span, format!("the compiled closed loop relaxes this task at {samples} samples"))
                    .note("the compiler simulates the compiled program once: with slack, \"satisfied\" rests on a soft constraint and the agent-level barrier argument does not apply (docs/method.md#claims)");
                if let Some(guide) = guide_off {
                    d.secondary(*guide, "the guide is turned off here: the paper's minimum-norm governor")
                        .help("removing `guide = none` from the `governor` block lets the compiler add a guide along its reachability run where the linear funnels lean on slack (the default, `guide = auto`); it is not sure to remove the slack, but on the paper's three missions it does (docs/results.md#the-guide-against-the-minimum-norm-governor)")
                } else if *eta_given {
                    d.help("removing `eta` from the `governor` block lets the compiler search its range; that is not sure to remove the slack: the compiler already tried later deadlines in the window and funnels along its reachability run with the governor tracking that run, and when its own search fails, no edit of this kind may exist (the speed the governor reaches near obstacles bounds how fast any funnel may rise)")
                } else {
                    d.help("a longer window, or a faster governor (its `u_max` or `gain`), gives the funnel more room; no edit is sure to remove the slack: the compiler already chose η, tried later deadlines in the window and funnels along its reachability run with the governor tracking that run, and the speed the governor reaches near obstacles bounds how fast any funnel may rise")
                }
            }
            crate::compile::CompileWarning::Unreachable { span, deadline, earliest, first_entry, stall, governor_levers } => {
                unreachable_deadline(*span, *deadline, (*earliest, *first_entry), stall, *governor_levers)
            }
            crate::compile::CompileWarning::HocbfUnbounded { span } => {
                Diagnostic::warning(Code::W0413, "the HOCBF baseline runs without an input bound")
                    .primary(*span, "this plant declares no `u_max`")
                    .note("the HOCBF constrains the agent's own input; with no bound its QP may ask for any |u|, and the report gives the largest |u| and speed it used")
                    .help("declare `u_max` on the plant (both controllers then respect it) or in the `hocbf` block")
            }
            crate::compile::CompileWarning::HocbfStartOutside { span, barrier, index, value } => {
                Diagnostic::warning(Code::W0412, format!("the start is outside the HOCBF set ψ{index} ≥ 0 of `{barrier}` (ψ{index} = {})", num(*value)))
                    .primary(*span, "this barrier")
                    .note("ψ₀ = b, ψᵢ = ψ̇ᵢ₋₁ + αᵢ ψᵢ₋₁; the HOCBF keeps ψ_r ≥ 0 only, so forward invariance of b ≥ 0 needs every ψᵢ ≥ 0 at t = 0")
                    .help("raise alpha1/alpha2 in the `hocbf` block, or start at rest further from the barrier")
            }
        }
    }
}

impl From<&crate::monitor::TraceError> for Diagnostic {
    fn from(e: &crate::monitor::TraceError) -> Self {
        use crate::monitor::TraceError::*;
        fn at(file: crate::span::FileId, l: &crate::monitor::CsvLocation) -> crate::span::Span {
            crate::span::Span::new(file, l.start, l.end.max(l.start))
        }
        // Trace diagnostics point into the CSV file, added to the Files set as file 1 by callers
        // that pass `file`; the span's `file` is patched by [`trace_diagnostic`].
        let f = 0;
        match e {
            Empty => Diagnostic::error(Code::E0601, "the trace is empty"),
            NoSamples { header } => {
                Diagnostic::error(Code::E0601, "the trace has a header but no samples").primary(at(f, header), "header only")
            }
            MissingTimeColumn { header, columns } => Diagnostic::error(Code::E0602, "the trace has no time column `t` or `time`")
                .primary(at(f, header), "header")
                .note(format!("columns: {}", columns.join(", "))),
            AmbiguousTimeColumn { first, second } => Diagnostic::error(Code::E0602, "the trace has both `t` and `time` columns")
                .primary(at(f, second), "second time column")
                .secondary(at(f, first), "first time column"),
            MissingSignal { signal, aliases, header, columns } => {
                let also = if aliases.is_empty() {
                    String::new()
                } else {
                    format!(" (or {})", aliases.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>().join(", "))
                };
                Diagnostic::error(Code::E0603, format!("the trace has no column for signal `{signal}`{also}"))
                    .primary(at(f, header), "header")
                    .note(format!("columns: {}", columns.join(", ")))
            }
            DuplicateColumn { name, first, second } => Diagnostic::error(Code::E0604, format!("column `{name}` appears twice"))
                .primary(at(f, second), "again here")
                .secondary(at(f, first), "first here"),
            WrongCellCount { location, expected, found } => {
                Diagnostic::error(Code::E0605, format!("row has {found} cells, the header has {expected}"))
                    .primary(at(f, location), format!("{found} cells"))
            }
            EmptyCell { location, column_name } => {
                Diagnostic::error(Code::E0605, format!("empty cell in column `{column_name}`")).primary(at(f, location), "empty")
            }
            NotText { offset } => Diagnostic::error(Code::E0104, format!("the trace is not text: invalid UTF-8 at byte {offset}"))
                .primary(crate::span::Span::new(f, *offset, offset + 1), "invalid UTF-8")
                .note("trace files are UTF-8 (or ASCII) CSV text"),
            NotANumber { location, text, column_name } => {
                Diagnostic::error(Code::E0606, format!("`{}` in column `{column_name}` is not a number", cell(text)))
                    .primary(at(f, location), "not a number")
            }
            NonFinite { location, text, column_name } => {
                Diagnostic::error(Code::E0607, format!("`{}` in column `{column_name}` is not finite", cell(text)))
                    .primary(at(f, location), "not finite")
            }
            TimeNotIncreasing { location, value, previous, previous_line, .. } => Diagnostic::error(
                Code::E0608,
                format!("time {} does not increase (previous sample: {} on line {previous_line})", exact_num(*value), exact_num(*previous)),
            )
            .primary(at(f, location), "not after the previous time"),
        }
    }
}

/// A trace error as a diagnostic pointing into the CSV file `file`.
pub fn trace_diagnostic(e: &crate::monitor::TraceError, file: crate::span::FileId) -> Diagnostic {
    let mut d = Diagnostic::from(e);
    for l in &mut d.labels {
        l.span.file = file;
    }
    d
}

/// A formula arena the streaming monitor cannot run (never one from the checker): labelled at
/// the formula `span`.
pub fn monitor_build_error(e: &crate::monitor::BuildError, span: crate::span::Span) -> Diagnostic {
    use crate::monitor::BuildError::*;
    match e {
        MissingSignal { signal, .. } => {
            Diagnostic::error(Code::E0201, format!("the formula reads signal {signal}, which the monitor is not given"))
                .primary(span, "this formula")
        }
        NoPosition { .. } => Diagnostic::error(Code::E0214, "region predicate, but the monitor has no position signals")
            .primary(span, "needs a position")
            .help("give the signals `x, y` (and `z`)"),
        UnknownNode { node } | MalformedArena { node } => {
            Diagnostic::error(Code::E0203, format!("formula node {node} does not precede the nodes that use it"))
                .primary(span, "this formula")
        }
    }
}

/// E0403, worded for what is wrong with the polygon; the offending vertex, when there is one,
/// is a secondary label (vertices are numbered from 1, as a reader counts them).
fn polygon_diagnostic(span: crate::span::Span, vertices: usize, defect: PolygonDefect, vertex: Option<crate::span::Span>) -> Diagnostic {
    let (message, label, help) = match defect {
        PolygonDefect::TooFewVertices => (
            format!("a polygon needs at least 3 vertices, found {vertices}"),
            "too few vertices".to_string(),
            "list at least three corners in order around the polygon",
        ),
        PolygonDefect::RepeatedVertex { index: 0 } => (
            "the polygon's last vertex repeats its first".to_string(),
            "the first vertex again".to_string(),
            "remove the last vertex: a polygon closes itself (its last vertex is joined to its first)",
        ),
        PolygonDefect::RepeatedVertex { index } => (
            format!("vertex {} of the polygon repeats vertex {index}", index + 1),
            format!("the same point as vertex {index}"),
            "remove the repeated vertex",
        ),
        PolygonDefect::CollinearVertex { index, between: true } => (
            format!("vertex {} of the polygon lies on the straight edge between its neighbours", index + 1),
            "in the middle of an edge".to_string(),
            "remove this vertex: the polygon is the same without it",
        ),
        PolygonDefect::CollinearVertex { index, between: false } => (
            format!("the polygon's boundary turns back on itself at vertex {}", index + 1),
            "the edges on either side overlap".to_string(),
            "list the vertices in order around the polygon",
        ),
        PolygonDefect::Reflex { index } => (
            format!("the polygon is not convex: it turns the other way at vertex {}", index + 1),
            "a reflex corner".to_string(),
            "split a concave region into convex ones",
        ),
        PolygonDefect::SelfIntersecting => (
            "the polygon's boundary crosses itself".to_string(),
            "winds around more than once".to_string(),
            "list the vertices in order around the polygon",
        ),
    };
    let d = Diagnostic::error(Code::E0403, message).primary(span, format!("{vertices} vertices, not a convex polygon"));
    match vertex {
        Some(v) => d.secondary(v, label),
        None => d,
    }
    .note("a polygon is convex, with its vertices listed in order around it (either orientation) and no two consecutive ones equal or in line")
    .help(help)
}
