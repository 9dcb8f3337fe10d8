//! The argument groups several commands share (`#[command(flatten)]`) and the value parsers.

use std::path::PathBuf;

use clap::Args;
use ergc::pipeline::ParamGrid;

/// `--out DIR --force`: where a command writes its files, and whether it may replace them.
#[derive(Args, Clone, Debug)]
pub(crate) struct Destination {
    /// Output directory (default `runs/<mission>/`; `runs/<mission>_sweep/` for a sweep,
    /// `runs/<mission>/tune/` for tuning).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
}

/// [`Destination`] and `--no-write`.
#[derive(Args, Clone, Debug)]
pub(crate) struct Outputs {
    #[command(flatten)]
    pub destination: Destination,
    /// Do not write any file; print the report or table only.
    #[arg(long)]
    pub no_write: bool,
}

/// `--param NAME=VALUE…`.
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct Params {
    /// Override a `param`: NAME=VALUE (repeatable).
    #[arg(long = "param", value_parser = parse_override)]
    pub params: Vec<(String, f64)>,
}

fn parse_override(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, found `{s}`"))?;
    let v: f64 = value.trim().parse().map_err(|_| format!("`{value}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("`{value}` is not finite"));
    }
    Ok((name.trim().to_string(), v))
}

/// Parses `NAME=LO:HI:STEPS` (STEPS evenly spaced values, ends included) or `NAME=V1,V2,…`.
pub(crate) fn parse_param_grid(s: &str) -> Result<ParamGrid, String> {
    let (name, spec) = s.split_once('=').ok_or_else(|| format!("expected NAME=LO:HI:STEPS or NAME=V1,V2,…, found `{s}`"))?;
    let name = name.trim();
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t.trim().parse().map_err(|_| format!("`{t}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{t}` is not finite"))
        }
    };
    if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("expected LO:HI:STEPS, found `{spec}`"));
        }
        let (lo, hi) = (num(parts[0])?, num(parts[1])?);
        let steps: usize = parts[2].trim().parse().map_err(|_| format!("`{}` is not a whole number of steps", parts[2]))?;
        ParamGrid::linspace(name, lo, hi, steps)
    } else {
        ParamGrid::list(name, spec.split(',').map(num).collect::<Result<Vec<f64>, String>>()?)
    }
}

/// `--shard`: a slice `i/N`, or `auto` (the Slurm array task's, `ergc::pipeline::shard::slurm_shard`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ShardArg {
    /// Slice i of N.
    Slice(usize, usize),
    /// From the Slurm array variables.
    Auto,
}

/// Parses `auto` or `i/N` with i < N.
pub(crate) fn parse_shard(s: &str) -> Result<ShardArg, String> {
    if s.trim() == "auto" {
        return Ok(ShardArg::Auto);
    }
    parse_slice(s).map(|(i, n)| ShardArg::Slice(i, n))
}

/// Parses `i/N` with i < N.
fn parse_slice(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("expected i/N, found `{s}`"))?;
    let i: usize = i.trim().parse().map_err(|_| format!("`{i}` is not a shard index"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("`{n}` is not a shard count (or write `auto`)"))?;
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 ≤ i < N"));
    }
    Ok((i, n))
}

/// A list of class-K gains for `--alpha-grid` (a newtype, so that clap takes it as one value).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AlphaGrid(pub Vec<f64>);

/// Parses `--trace-dt S`: a finite step in seconds, > 0.
pub(crate) fn parse_trace_dt(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a time step in seconds, finite and > 0")),
    }
}

/// `--figure-width`: the SVGs sized for print.
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct FigureArgs {
    /// Draw the SVG figures for print at this width: millimetres (`88`, `88mm`) or inches
    /// (`3.5in`), 60–400 mm; fonts print at 7 pt or more, lines at 0.5 pt or more
    /// (docs/reports.md#figures-for-a-paper). Default: sized for the screen.
    #[arg(long, value_name = "WIDTH", value_parser = parse_figure_width)]
    pub figure_width: Option<f64>,
}

impl FigureArgs {
    /// The figures' size.
    pub fn size(&self) -> crate::plot::figure::Size {
        self.figure_width.map_or(crate::plot::figure::Size::Screen, crate::plot::figure::Size::Print)
    }
}

/// Parses a print width, `88`, `88mm` or `3.5in`, into millimetres within
/// [`crate::plot::figure::PRINT_MM`].
pub(crate) fn parse_figure_width(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (number, per_unit) = if let Some(n) = t.strip_suffix("mm") {
        (n, 1.0)
    } else if let Some(n) = t.strip_suffix("in") {
        (n, 25.4)
    } else {
        (t, 1.0)
    };
    let (lo, hi) = crate::plot::figure::PRINT_MM;
    match number.trim().parse::<f64>() {
        Ok(v) if (v * per_unit).is_finite() && (lo..=hi).contains(&(v * per_unit)) => Ok(v * per_unit),
        Ok(v) if v.is_finite() => Err(format!("`{s}` is {} mm; a figure is {lo}–{hi} mm wide", ergc::number::round(v * per_unit, 2))),
        _ => Err(format!("`{s}` is not a width: millimetres (`88`, `88mm`) or inches (`3.5in`)")),
    }
}

/// Parses a comma-separated list of positive gains.
pub(crate) fn parse_alpha_grid(s: &str) -> Result<AlphaGrid, String> {
    let v: Vec<f64> =
        s.split(',').map(|t| t.trim().parse::<f64>().map_err(|_| format!("`{t}` is not a number"))).collect::<Result<_, _>>()?;
    if v.is_empty() || v.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
        return Err("every alpha must be a finite number > 0".into());
    }
    Ok(AlphaGrid(v))
}

/// `ergc simulate --perturb N` and its magnitudes (docs/method.md#perturbed-runs).
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct PerturbArgs {
    /// Run N perturbed copies of the plant against the compiled controller (start state, gains,
    /// dt, a bounded input disturbance) and report how many stay safe and satisfied, with the
    /// worst margins; writes perturb.csv and perturb.json (default `runs/<mission>_perturb/`).
    #[arg(long, value_name = "N")]
    pub perturb: Option<usize>,
    /// The seed of the perturbations (copy i is the same in every shard and thread layout).
    #[arg(long, requires = "perturb", default_value_t = 0)]
    pub seed: u64,
    /// Largest offset of each start-state component.
    #[arg(long, requires = "perturb", default_value_t = 0.05, value_name = "D")]
    pub perturb_start: f64,
    /// Largest relative change of each entry of the plant's gain K (0.1 = ±10 %).
    #[arg(long, requires = "perturb", default_value_t = 0.1, value_name = "R")]
    pub perturb_gain: f64,
    /// The control period is dt times one of these, drawn uniformly.
    #[arg(long, requires = "perturb", value_parser = parse_alpha_grid, value_name = "F1,F2,…")]
    pub perturb_dt: Option<AlphaGrid>,
    /// Largest |w_i| of the input disturbance, drawn anew every --perturb-hold seconds.
    #[arg(long, requires = "perturb", default_value_t = 0.1, value_name = "W")]
    pub perturb_input: f64,
    /// How long each draw of the input disturbance is held, s.
    #[arg(long, requires = "perturb", default_value_t = 0.5, value_name = "S")]
    pub perturb_hold: f64,
    /// Run only slice i of N of the copies (contiguous), or `auto`: the Slurm array task's.
    #[arg(long, requires = "perturb", value_parser = parse_shard)]
    pub shard: Option<ShardArg>,
    /// Worker threads (default: all cores).
    #[arg(long, requires = "perturb")]
    pub jobs: Option<usize>,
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
        assert!(parse_param_grid("gap").is_err() && parse_param_grid("gap=1:2").is_err() && parse_param_grid("gap=0:1:0").is_err());
        assert_eq!(parse_shard("1/3").unwrap(), ShardArg::Slice(1, 3));
        assert_eq!(parse_shard("auto").unwrap(), ShardArg::Auto);
        assert!(parse_shard("3/3").is_err() && parse_shard("automatic").is_err());
        assert!(parse_alpha_grid("1,0").is_err());
        assert_eq!(parse_override("gap = 0.4").unwrap(), ("gap".into(), 0.4));
    }
}
