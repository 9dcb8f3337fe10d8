//! `ergc sweep`: a mission over a grid of its `param` values (and, for the HOCBF, of its class-K
//! gains), in parallel, with one CSV row per run in a fixed order.
//!
//! Order: grid points with the first `--param` outermost; at each point the ERG run, then the
//! HOCBF runs with α₁ outer and α₂ inner over `--alpha-grid`. `--shard i/N` runs the i-th of N
//! contiguous slices of that list; shard 0 writes the header, the others none, so
//! `cat shard0/sweep.csv shard1/sweep.csv …` is the unsharded file byte for byte. Rows depend
//! only on the inputs (no timing), so the file is the same whatever the thread count.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ergc::check::typed::Controller;
use ergc::check::CheckOptions;
use ergc::compile::compile;
use ergc::diagnostics::Diagnostic;
use ergc::pipeline::front_end;
use rayon::prelude::*;

use super::compare::{controller_name, run_controller, Outcome};
use super::output::{default_dir, OutputSet};
use super::Session;

/// One swept parameter and its values.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ParamGrid {
    pub name: String,
    pub values: Vec<f64>,
}

/// Parses `NAME=LO:HI:STEPS` (STEPS evenly spaced values, ends included) or `NAME=V1,V2,…`.
pub(crate) fn parse_param_grid(s: &str) -> Result<ParamGrid, String> {
    let (name, spec) = s.split_once('=').ok_or_else(|| format!("expected NAME=LO:HI:STEPS or NAME=V1,V2,…, found `{s}`"))?;
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t.trim().parse().map_err(|_| format!("`{t}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{t}` is not finite"))
        }
    };
    let values = if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("expected LO:HI:STEPS, found `{spec}`"));
        }
        let (lo, hi) = (num(parts[0])?, num(parts[1])?);
        let steps: usize = parts[2].trim().parse().map_err(|_| format!("`{}` is not a whole number of steps", parts[2]))?;
        if steps == 0 || steps > 100_000 {
            return Err("STEPS must be between 1 and 100000".into());
        }
        if steps == 1 {
            vec![lo]
        } else {
            (0..steps).map(|i| lo + (hi - lo) * i as f64 / (steps - 1) as f64).collect()
        }
    } else {
        spec.split(',').map(num).collect::<Result<Vec<f64>, String>>()?
    };
    if values.is_empty() {
        return Err(format!("no values for `{name}`"));
    }
    Ok(ParamGrid { name: name.trim().to_string(), values })
}

/// Parses `i/N` with i < N.
pub(crate) fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("expected i/N, found `{s}`"))?;
    let i: usize = i.trim().parse().map_err(|_| format!("`{i}` is not a shard index"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("`{n}` is not a shard count"))?;
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 ≤ i < N"));
    }
    Ok((i, n))
}

/// A list of class-K gains for `--alpha-grid` (a newtype, so that clap takes it as one value).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AlphaGrid(pub Vec<f64>);

/// Parses a comma-separated list of positive gains.
pub(crate) fn parse_alpha_grid(s: &str) -> Result<AlphaGrid, String> {
    let v: Vec<f64> =
        s.split(',').map(|t| t.trim().parse::<f64>().map_err(|_| format!("`{t}` is not a number"))).collect::<Result<_, _>>()?;
    if v.is_empty() || v.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
        return Err("every alpha must be a finite number > 0".into());
    }
    Ok(AlphaGrid(v))
}

/// Which controllers a sweep runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ControllerSet {
    /// The ERG only.
    Erg,
    /// The HOCBF only.
    Hocbf,
    /// Both.
    Both,
}

/// One run of the sweep.
#[derive(Clone, Debug)]
struct Job {
    point: usize,
    values: Vec<f64>,
    controller: Controller,
    alphas: Option<(f64, f64)>,
}

/// One CSV row.
#[derive(Clone, Debug)]
struct Row {
    job: Job,
    /// `ok`, or why the run did not happen (the diagnostic codes).
    status: String,
    alphas: Option<(f64, f64)>,
    outcome: Option<Summary>,
}

#[derive(Clone, Debug)]
struct Summary {
    safe: bool,
    satisfied: bool,
    robustness: f64,
    t_a: Option<f64>,
    min_clearance: f64,
    min_dsm: Option<f64>,
    dsm_negative: usize,
    max_slack: f64,
    qp_infeasible: usize,
    qp_trouble: usize,
}

impl Summary {
    fn of(o: &Outcome) -> Self {
        let r = &o.report;
        Summary {
            safe: r.verdict.safe,
            satisfied: r.verdict.satisfied,
            robustness: r.agent.robustness,
            t_a: r.completion.t_a,
            min_clearance: o.min_clearance(),
            min_dsm: r.dsm.as_ref().map(|d| d.min),
            dsm_negative: o.dsm_negative(),
            max_slack: r.slack.max,
            qp_infeasible: o.qp_infeasible,
            qp_trouble: o.qp_trouble,
        }
    }

    fn success(&self) -> bool {
        self.safe && self.satisfied
    }
}

fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        let _ = write!(out, ",{v}");
    } else if v.is_nan() {
        out.push_str(",nan");
    } else if v > 0.0 {
        out.push_str(",inf");
    } else {
        out.push_str(",-inf");
    }
}

fn header(params: &[ParamGrid]) -> String {
    let mut h: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
    h.extend(
        [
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
            "qp_failures",
            "qp_infeasible",
            "qp_solver_trouble",
        ]
        .map(String::from),
    );
    h.join(",") + "\n"
}

fn row_csv(r: &Row) -> String {
    let mut out = String::new();
    for (i, v) in r.job.values.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{v}");
    }
    let _ = write!(out, ",{}", controller_name(r.job.controller));
    match r.alphas {
        Some((a1, a2)) => {
            num(&mut out, a1);
            num(&mut out, a2);
        }
        None => out.push_str(",,"),
    }
    let _ = write!(out, ",{}", r.status);
    match &r.outcome {
        Some(s) => {
            let _ = write!(out, ",{},{}", s.safe, s.satisfied);
            num(&mut out, s.robustness);
            match s.t_a {
                Some(t) => num(&mut out, t),
                None => out.push(','),
            }
            num(&mut out, s.min_clearance);
            match s.min_dsm {
                Some(d) => num(&mut out, d),
                None => out.push(','),
            }
            let _ = write!(out, ",{}", s.dsm_negative);
            num(&mut out, s.max_slack);
            let _ = write!(out, ",{},{},{}", s.qp_infeasible + s.qp_trouble, s.qp_infeasible, s.qp_trouble);
        }
        None => out.push_str(",,,,,,,,,,,"),
    }
    out.push('\n');
    out
}

/// Runs one job from the source text (no IO; safe to call from any thread).
fn run_job(source: &str, name: &str, params: &[ParamGrid], job: &Job) -> Row {
    let overrides: Vec<(String, f64)> = params.iter().zip(&job.values).map(|(p, v)| (p.name.clone(), *v)).collect();
    let fe = front_end(0, source, &CheckOptions { name: name.to_string(), overrides });
    let fail = |status: String| Row { job: job.clone(), status, alphas: job.alphas, outcome: None };
    let Some(mut mission) = fe.mission else {
        let codes: Vec<String> =
            fe.diagnostics.iter().filter(|d| d.severity == ergc::diagnostics::Severity::Error).map(|d| d.code.to_string()).collect();
        return fail(format!("check_error {}", codes.join(" ")));
    };
    if job.controller == Controller::Hocbf {
        mission.simulate.controller = Controller::Hocbf;
        if let Some((a1, a2)) = job.alphas {
            let mut h = ergc::compile::hocbf::settings(&mission).unwrap_or_else(|| unreachable!("a checked mission with a plant"));
            h.alpha1 = a1;
            h.alpha2 = a2;
            mission.hocbf = Some(h);
        }
    }
    let program = match compile(&mission) {
        Ok((p, _)) => p,
        Err(errors) => {
            let codes: Vec<String> = errors.iter().map(|e| Diagnostic::from(e).code.to_string()).collect();
            return fail(format!("compile_error {}", codes.join(" ")));
        }
    };
    let alphas = program
        .hocbf
        .as_ref()
        .filter(|_| job.controller == Controller::Hocbf)
        .map(|h| (h.alphas[0], h.alphas.get(1).copied().unwrap_or(h.alphas[0])));
    match run_controller(&mission, source, &program, job.controller, 0.0) {
        Ok(o) => Row { job: job.clone(), status: "ok".into(), alphas, outcome: Some(Summary::of(&o)) },
        Err(e) => fail(format!("run_error {}", e.replace(',', ";"))),
    }
}

/// The grid points (first parameter outermost).
fn grid(params: &[ParamGrid]) -> Vec<Vec<f64>> {
    let mut points = vec![vec![]];
    for p in params {
        let mut next = Vec::with_capacity(points.len() * p.values.len());
        for pt in &points {
            for v in &p.values {
                let mut q: Vec<f64> = pt.clone();
                q.push(*v);
                next.push(q);
            }
        }
        points = next;
    }
    points
}

fn jobs(params: &[ParamGrid], set: ControllerSet, alpha_grid: &Option<Vec<f64>>) -> Vec<Job> {
    let mut jobs = Vec::new();
    for (point, values) in grid(params).into_iter().enumerate() {
        if set != ControllerSet::Hocbf {
            jobs.push(Job { point, values: values.clone(), controller: Controller::Erg, alphas: None });
        }
        if set != ControllerSet::Erg {
            match alpha_grid {
                Some(grid) => {
                    for a1 in grid {
                        for a2 in grid {
                            jobs.push(Job { point, values: values.clone(), controller: Controller::Hocbf, alphas: Some((*a1, *a2)) });
                        }
                    }
                }
                None => jobs.push(Job { point, values: values.clone(), controller: Controller::Hocbf, alphas: None }),
            }
        }
    }
    jobs
}

/// The best row per (grid point, controller): a success first, then the largest robustness;
/// ties keep the earlier row (the smaller α₁, then α₂).
fn best(rows: &[Row]) -> Vec<&Row> {
    let mut out: Vec<&Row> = Vec::new();
    for r in rows {
        let key = (r.job.point, r.job.controller);
        let score = |r: &Row| r.outcome.as_ref().map(|s| (s.success(), s.robustness));
        match out.iter_mut().find(|b| (b.job.point, b.job.controller) == key) {
            Some(b) => {
                let better = match (score(r), score(b)) {
                    (Some((s1, r1)), Some((s2, r2))) => (s1 && !s2) || (s1 == s2 && r1 > r2),
                    (Some(_), None) => true,
                    _ => false,
                };
                if better {
                    *b = r;
                }
            }
            None => out.push(r),
        }
    }
    out
}

fn best_table(params: &[ParamGrid], best: &[&Row]) -> String {
    let mut s = String::new();
    for p in params {
        let _ = write!(s, "{:>8} ", p.name);
    }
    let _ = writeln!(
        s,
        "{:<6} {:>11} {:>7} {:>10} {:>7} {:>9} {:>6} {:>7}",
        "ctrl", "best α1,α2", "success", "robustness", "t_a", "min clear", "Δ<0", "QP fail"
    );
    for r in best {
        for v in &r.job.values {
            let _ = write!(s, "{:>8} ", format!("{}", ergc::report::round(*v, 4)));
        }
        let alphas = r.alphas.filter(|_| r.job.controller == Controller::Hocbf).map_or("-".to_string(), |(a, b)| format!("{a},{b}"));
        match &r.outcome {
            Some(o) => {
                let _ = writeln!(
                    s,
                    "{:<6} {:>11} {:>7} {:>10.3} {:>7} {:>9.3} {:>6} {:>7}",
                    controller_name(r.job.controller),
                    alphas,
                    if o.success() { "yes" } else { "NO" },
                    o.robustness,
                    o.t_a.map_or("never".into(), |t| format!("{t:.2}")),
                    o.min_clearance,
                    o.dsm_negative,
                    format!("{}/{}", o.qp_infeasible, o.qp_trouble)
                );
            }
            None => {
                let _ = writeln!(s, "{:<6} {:>11} {}", controller_name(r.job.controller), alphas, r.status);
            }
        }
    }
    s
}

/// Success (best over α for the HOCBF) and best robustness against the first parameter, one
/// series per controller and combination of the other parameters.
fn sweep_svg(title: &str, params: &[ParamGrid], best: &[&Row]) -> Result<String, String> {
    use plotters::prelude::*;
    type Series = (String, RGBColor, Vec<(f64, f64, bool)>);
    let mut series: Vec<Series> = Vec::new();
    let palette = [
        RGBColor(20, 20, 20),
        RGBColor(30, 110, 220),
        RGBColor(220, 60, 40),
        RGBColor(40, 160, 70),
        RGBColor(150, 60, 190),
        RGBColor(230, 130, 0),
        RGBColor(0, 150, 160),
        RGBColor(120, 120, 120),
    ];
    for r in best {
        let Some(o) = &r.outcome else { continue };
        let others: Vec<String> =
            params.iter().zip(&r.job.values).skip(1).map(|(p, v)| format!("{}={}", p.name, ergc::report::round(*v, 4))).collect();
        let label = if others.is_empty() {
            controller_name(r.job.controller).to_string()
        } else {
            format!("{} {}", controller_name(r.job.controller), others.join(" "))
        };
        let x = r.job.values.first().copied().unwrap_or(0.0);
        match series.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.2.push((x, o.robustness, o.success())),
            None => {
                let c = palette[series.len() % palette.len()];
                series.push((label, c, vec![(x, o.robustness, o.success())]));
            }
        }
    }
    let xs = series.iter().flat_map(|s| s.2.iter().map(|p| p.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.03 * (x1 - x0);
    let rs = series.iter().flat_map(|s| s.2.iter().map(|p| p.1)).filter(|v| v.is_finite());
    let (mut r0, mut r1) = rs.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if r1 <= r0 {
        r1 = r0 + 1.0;
    }
    let rpad = 0.05 * (r1 - r0);
    (r0, r1) = (r0 - rpad, r1 + rpad);
    let n = series.len().max(1) as f64;
    let xname = params.first().map_or("point", |p| p.name.as_str()).to_string();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (top, bottom) = root.split_vertically(330);
        let mut chart = ChartBuilder::on(&top)
            .caption(format!("{title}: success (safe and satisfied; HOCBF at its best alpha)"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), -0.2f64..(1.0 + 0.1 * n + 0.1))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(xname.as_str()).y_desc("success").y_labels(3).draw().map_err(|e| e.to_string())?;
        for (k, (label, color, pts)) in series.iter().enumerate() {
            let color = *color;
            let off = 0.1 * k as f64;
            let line: Vec<(f64, f64)> = pts.iter().map(|(x, _, s)| (*x, if *s { 1.0 + off } else { off })).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            chart.draw_series(line.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::MiddleRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&bottom)
            .caption("agent robustness (filled: success, hollow: failure)", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), r0..r1)
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(xname.as_str()).y_desc("robustness").draw().map_err(|e| e.to_string())?;
        for (_, color, pts) in &series {
            let color = *color;
            let line: Vec<(f64, f64)> = pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, _)| (*x, *r)).collect();
            chart.draw_series(LineSeries::new(line, color.stroke_width(1))).map_err(|e| e.to_string())?;
            chart
                .draw_series(pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, s)| {
                    if *s {
                        Circle::new((*x, *r), 4, color.filled())
                    } else {
                        Circle::new((*x, *r), 4, color.stroke_width(2))
                    }
                }))
                .map_err(|e| e.to_string())?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0 - pad, 0.0), (x1 + pad, 0.0)], BLACK.stroke_width(1))))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Options of `ergc sweep`.
pub(crate) struct SweepArgs {
    pub params: Vec<ParamGrid>,
    pub controllers: ControllerSet,
    pub alpha_grid: Option<Vec<f64>>,
    pub shard: Option<(usize, usize)>,
    pub jobs: Option<usize>,
    pub out: Option<PathBuf>,
    pub force: bool,
}

pub(crate) fn sweep(session: &mut Session, file: &Path, args: SweepArgs) -> ExitCode {
    // Check the file once at its default values (diagnostics printed once), and the grid's names.
    let Some((fe, file_id)) = session.front_end(file, &[]) else {
        return ExitCode::from(1);
    };
    let Some(mission) = fe.mission else {
        return ExitCode::from(1);
    };
    for p in &args.params {
        if !mission.params.iter().any(|q| q.name == p.name) {
            let names: Vec<&str> = mission.params.iter().map(|q| q.name.as_str()).collect();
            eprintln!("error: `{}` is not a `param` of `{}` (params: {})", p.name, file.display(), names.join(", "));
            return ExitCode::from(2);
        }
    }
    if args.controllers != ControllerSet::Erg && mission.hocbf.is_none() && args.alpha_grid.is_none() {
        eprintln!("note: `{}` has no `hocbf` block; the HOCBF runs use α₁ = α₂ = 1 and the plant's u_max", file.display());
    }
    let source = session.files.text(file_id).to_string();
    let name = mission.name.clone();
    let all = jobs(&args.params, args.controllers, &args.alpha_grid);
    let (lo, hi) = match args.shard {
        Some((i, n)) => (i * all.len() / n, (i + 1) * all.len() / n),
        None => (0, all.len()),
    };
    let slice = &all[lo..hi];
    let bar =
        if std::io::stderr().is_terminal() { indicatif::ProgressBar::new(slice.len() as u64) } else { indicatif::ProgressBar::hidden() };
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}") {
        bar.set_style(style);
    }
    let work = || -> Vec<Row> {
        slice
            .par_iter()
            .map(|job| {
                let r = run_job(&source, &name, &args.params, job);
                bar.inc(1);
                r
            })
            .collect()
    };
    let rows = match args.jobs {
        Some(n) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
            Ok(pool) => pool.install(work),
            Err(e) => {
                eprintln!("error: cannot start {n} threads: {e}");
                return ExitCode::from(1);
            }
        },
        None => work(),
    };
    bar.finish_and_clear();
    let mut csv = String::new();
    if lo == 0 {
        csv.push_str(&header(&args.params));
    }
    for r in &rows {
        csv.push_str(&row_csv(r));
    }
    let best_rows = best(&rows);
    let dir = args.out.unwrap_or_else(|| default_dir(&format!("{name}_sweep")));
    let mut set = OutputSet::new(dir);
    set.add("sweep.csv", csv);
    match sweep_svg(&name, &args.params, &best_rows) {
        Ok(svg) => set.add("sweep.svg", svg),
        Err(e) => eprintln!("warning: plot not drawn: {e}"),
    }
    if !set.commit(session, args.force, false) {
        return ExitCode::from(1);
    }
    let shard = args.shard.map_or(String::new(), |(i, n)| format!(" (shard {i}/{n}: runs {lo}..{hi} of {})", all.len()));
    println!("sweep of `{name}`: {} runs{shard}; best run per grid point and controller:", rows.len());
    print!("{}", best_table(&args.params, &best_rows));
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_and_shards() {
        let g = parse_param_grid("gap=0.2:2.0:10").unwrap();
        assert_eq!(g.values.len(), 10);
        assert!((g.values[9] - 2.0).abs() < 1e-12 && (g.values[0] - 0.2).abs() < 1e-12);
        assert_eq!(parse_param_grid("umax=10,3,1").unwrap().values, vec![10.0, 3.0, 1.0]);
        assert!(parse_param_grid("gap").is_err() && parse_param_grid("gap=1:2").is_err());
        assert_eq!(parse_shard("1/3").unwrap(), (1, 3));
        assert!(parse_shard("3/3").is_err());
        let params = vec![parse_param_grid("a=1,2").unwrap(), parse_param_grid("b=5,6,7").unwrap()];
        assert_eq!(grid(&params), vec![vec![1.0, 5.0], vec![1.0, 6.0], vec![1.0, 7.0], vec![2.0, 5.0], vec![2.0, 6.0], vec![2.0, 7.0]]);
        let j = jobs(&params, ControllerSet::Both, &Some(vec![0.5, 1.0]));
        assert_eq!(j.len(), 6 * 5);
        assert_eq!(j[1].alphas, Some((0.5, 0.5)));
        assert_eq!(j[2].alphas, Some((0.5, 1.0)));
    }
}
