//! Input bounds (docs/method.md#dynamic-safety-margin, the input terms):
//!
//! - every bounded spec under `specs/` (a plant with `u_max`) runs safe at every sample and
//!   between samples, and its input |u_i| stays within the bound at every sample and at ten
//!   sub-samples per step, re-integrated independently (RK4 of the continuous closed loop with
//!   g held);
//! - the input family's quadratic forms bound `(K_i e)²` on their ellipsoids' boundaries
//!   (sampled, an independent computation) and do not increase along the held-g flow;
//! - the compiler's full-authority estimate of a reach stage (W0311's "at the earliest") is not
//!   beaten by the run on random bounded missions, and its help offers a faster governor only
//!   where one helps.

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::sim::erg::simulate;
use ergc::sim::trace::EventKind;
use rand_core::{Rng, SeedableRng};

fn front(text: &str, name: &str) -> Option<(ergc::check::Mission, Program)> {
    let fe = ergc::pipeline::front_end(0, text, &CheckOptions { name: name.into(), overrides: vec![] });
    let mission = fe.mission?;
    let (program, _) = compile(&mission).ok()?;
    Some((mission, program))
}

fn specs() -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "stl") {
                out.push(path);
            }
        }
    }
    let mut out = Vec::new();
    walk(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs"), &mut out);
    out.sort();
    out
}

/// `ẋ = A x + B (K (x − M_x g) + M_u g)` and the input `u = K (x − M_x g) + M_u g`.
fn input(pl: &ergc::compile::PlantProgram, x: &[f64], g: &[f64]) -> Vec<f64> {
    let (n, m, p) = (pl.n, pl.m, pl.p);
    let e: Vec<f64> = (0..n).map(|i| x[i] - (0..p).map(|j| pl.mx.data[i * p + j] * g[j]).sum::<f64>()).collect();
    (0..m)
        .map(|i| (0..n).map(|j| pl.k.data[i * n + j] * e[j]).sum::<f64>() + (0..p).map(|j| pl.mu.data[i * p + j] * g[j]).sum::<f64>())
        .collect()
}

fn derivative(pl: &ergc::compile::PlantProgram, x: &[f64], g: &[f64]) -> Vec<f64> {
    let (n, m) = (pl.n, pl.m);
    let u = input(pl, x, g);
    (0..n)
        .map(|i| (0..n).map(|j| pl.a.data[i * n + j] * x[j]).sum::<f64>() + (0..m).map(|j| pl.b.data[i * m + j] * u[j]).sum::<f64>())
        .collect()
}

fn rk4(pl: &ergc::compile::PlantProgram, x: &[f64], g: &[f64], h: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], s: f64| a.iter().zip(b).map(|(a, b)| a + s * b).collect::<Vec<f64>>();
    let k1 = derivative(pl, x, g);
    let k2 = derivative(pl, &add(x, &k1, 0.5 * h), g);
    let k3 = derivative(pl, &add(x, &k2, 0.5 * h), g);
    let k4 = derivative(pl, &add(x, &k3, h), g);
    (0..x.len()).map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect()
}

#[test]
fn every_bounded_spec_is_safe_and_within_its_bound_at_every_sample_and_between_samples() {
    let mut checked = 0;
    for path in specs() {
        if path.components().any(|c| c.as_os_str() == "errors") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let known_unsafe = text.lines().take_while(|l| l.starts_with("//")).any(|l| l.trim() == "// run: unsafe");
        let what = path.display().to_string();
        let Some((mission, program)) = front(&text, "input_bounds") else { continue };
        let pl = &program.plant;
        let Some(u_max) = pl.u_max else { continue };
        let trace = simulate(&program);
        let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
        if !known_unsafe {
            assert!(report.verdict.safe, "{what}: {}", report.text());
            assert!(trace.find(EventKind::DsmNegative).is_none(), "{what}: Δ < 0 at a sample");
            let fine = ergc::report::fine_dsm(&program, &trace).expect("a bounded Δ");
            assert!(fine.min >= 0.0, "{what}: Δ = {} between samples at {} s", fine.min, fine.at);
        }
        assert!(trace.find(EventKind::InputBoundExceeded).is_none(), "{what}: {:?}", trace.find(EventKind::InputBoundExceeded));
        let samples = trace.t.len();
        let dt = program.simulate.dt;
        let mut worst = 0.0f64;
        for k in 0..samples {
            let x: Vec<f64> = trace.x.iter().map(|c| c[k]).collect();
            let g: Vec<f64> = trace.g.iter().map(|c| c[k]).collect();
            for (i, u) in input(pl, &x, &g).iter().enumerate() {
                assert!((u - trace.u[i][k]).abs() <= 1e-9 * (1.0 + u.abs()), "{what}: recorded u differs at sample {k}");
                worst = worst.max(u.abs());
            }
            if k + 1 == samples {
                break;
            }
            let mut xs = x.clone();
            for _ in 0..10 {
                xs = rk4(pl, &xs, &g, dt / 10.0);
                worst = worst.max(input(pl, &xs, &g).iter().fold(0.0f64, |a, u| a.max(u.abs())));
            }
        }
        assert!(worst <= u_max * (1.0 + 1e-6), "{what}: max |u| = {worst} above u_max = {u_max}");
        eprintln!("{what}: max |u| = {worst:.4} of {u_max}");
        checked += 1;
    }
    // Not vacuous: the paper narrow passage, three examples and the two of input bounds.
    assert!(checked >= 5, "{checked} bounded specs");
}

const STRAIGHT_LINE: &str = include_str!("../../../specs/examples/bounded_straight_line.stl");

/// Each member `W` of the input family, sampled on its ellipsoid's boundary `eᵀWe = 1`: never
/// `(K_i e)² > 1` (the bound), and the sampled maximum comes close to 1 (the ellipsoid touches
/// the strip: the bound is not loose); `eᵀ(A_clᵀW + WA_cl)e ≤ 0` at every sample (V_W does not
/// increase with g held).
#[test]
fn the_input_family_bounds_the_input_on_its_ellipsoids() {
    let (_, program) = front(STRAIGHT_LINE, "straight_line").unwrap();
    let pl = &program.plant;
    let n = pl.n;
    assert_eq!(pl.input_margin.len(), pl.m);
    let mut a_cl = pl.a.data.clone();
    for i in 0..n {
        for j in 0..n {
            a_cl[i * n + j] += (0..pl.m).map(|r| pl.b.data[i * pl.m + r] * pl.k.data[r * n + j]).sum::<f64>();
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(28);
    let mut uniform = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    for (i, family) in pl.input_margin.iter().enumerate() {
        assert!(family.len() > 1, "input {i}: a family beyond the DSM's P");
        for (j, w) in family.iter().enumerate() {
            let quad = |e: &[f64], m: &[f64]| (0..n).map(|r| e[r] * (0..n).map(|c| m[r * n + c] * e[c]).sum::<f64>()).sum::<f64>();
            let mut best = 0.0f64;
            for _ in 0..20_000 {
                let z: Vec<f64> = (0..n).map(|_| uniform()).collect();
                let s = quad(&z, &w.data).sqrt();
                let e: Vec<f64> = z.iter().map(|v| v / s).collect();
                let ke: f64 = (0..n).map(|c| pl.k.data[i * n + c] * e[c]).sum();
                assert!(ke * ke <= 1.0 + 1e-9, "input {i}, member {j}: (K_i e)² = {} on the boundary", ke * ke);
                best = best.max(ke * ke);
                let ae: Vec<f64> = (0..n).map(|r| (0..n).map(|c| a_cl[r * n + c] * e[c]).sum::<f64>()).collect();
                let we: Vec<f64> = (0..n).map(|r| (0..n).map(|c| w.data[r * n + c] * e[c]).sum::<f64>()).collect();
                let rate = 2.0 * ae.iter().zip(&we).map(|(a, b)| a * b).sum::<f64>();
                assert!(rate <= 1e-9, "input {i}, member {j}: d/dt eᵀWe = {rate} > 0");
            }
            assert!(best > 0.9, "input {i}, member {j}: sampled max (K_i e)² = {best}: the ellipsoid should touch the strip");
        }
    }
}

/// On random bounded rest-to-rest missions (double integrator, random gains, bound, distance and
/// step): the run's agent completion t_a is never before the compiler's full-authority earliest
/// completion of the stage (what W0311 prints as "at the earliest"), up to one step.
#[test]
fn a_run_never_beats_the_full_authority_estimate() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(311);
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut compared = 0;
    for case in 0..24 {
        let wn = 0.7 + 2.0 * unit();
        let zeta = 0.7 + 0.6 * unit();
        let (kp, kd) = (-(wn * wn), -2.0 * zeta * wn);
        let u_max = [0.3, 0.5, 1.0, 2.0][case % 4];
        let d = 2.0 + 10.0 * unit();
        let dt = [0.01, 0.02, 0.05][case % 3];
        let obstacle = if case % 2 == 1 { format!("obstacle rock = circle(({:.3}, 1.2), 0.6)\n", 0.5 * d) } else { String::new() };
        let text = format!(
            "plant double_integrator {{ kp = {kp:.4}, kd = {kd:.4}, start = (0, 0), u_max = {u_max} }}\n\
             simulate {{ dt = {dt}, horizon = 400 }}\n\
             region goal = circle(({d:.3}, 0), 0.3)\n{obstacle}\
             spec F[0, 380] in(goal)\n"
        );
        let Some((mission, program)) = front(&text, "estimate") else { panic!("case {case} compiles:\n{text}") };
        let Some(stage) = program.construction.stages.first() else { continue };
        let trace = simulate(&program);
        let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
        let Some(t_a) = report.completion.t_a else { panic!("case {case}: not completed\n{text}\n{}", report.text()) };
        assert!(t_a >= stage.earliest - dt - 1e-9, "case {case}: t_a = {t_a} before the estimate {}\n{text}", stage.earliest);
        eprintln!("case {case}: d = {d:.2}, u_max = {u_max}: estimate {:.2} s, run t_a = {t_a:.2} s", stage.earliest);
        compared += 1;
    }
    assert!(compared >= 20, "{compared} cases compared");
}

/// The same comparison with the gains the checker chooses (`kp = auto, kd = auto`,
/// docs/method.md#automatic-gains) on random bounded missions, with and without an obstacle and
/// with windows too short for some (where W0311's "at the earliest", the agent's first entry in
/// the full-authority runs, is the number compared: the agent at depth came later than a run's
/// first entry, 11.85 s against 9.95 s in case 14 before it was split off): the
/// run's agent completion is never before the compiler's full-authority estimate (up to one
/// step), every run is safe and within its bound, and the program says its K is the chosen one.
#[test]
fn a_run_never_beats_the_estimate_with_auto_gains() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2811);
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let (mut compared, mut warned) = (0, 0);
    for case in 0..16 {
        let u_max = [0.3, 0.5, 1.0, 2.0][case % 4];
        let d = 2.0 + 12.0 * unit();
        let dt = [0.01, 0.02, 0.05][case % 3];
        let bang = 2.0 * (d / u_max).sqrt();
        // Every third window is shorter than the bang-bang bound's 1.6 times: often unreachable.
        let window = if case % 3 == 2 { (1.6 * bang).ceil() } else { (10.0 * bang + 10.0).ceil() };
        let obstacle = if case % 2 == 1 { format!("obstacle rock = circle(({:.3}, 1.2), 0.6)\n", 0.5 * d) } else { String::new() };
        let text = format!(
            "plant double_integrator {{ kp = auto, kd = auto, start = (0, 0), u_max = {u_max} }}\n\
             simulate {{ dt = {dt}, horizon = {h} }}\n\
             region goal = circle(({d:.3}, 0), 0.3)\n{obstacle}\
             spec F[0, {window}] in(goal)\n",
            h = 10.0 * bang + 40.0
        );
        let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "auto".into(), overrides: vec![] });
        let mission = fe.mission.unwrap_or_else(|| panic!("case {case} checks:\n{text}"));
        let (program, warnings) = compile(&mission).unwrap_or_else(|e| panic!("case {case} compiles: {e:?}\n{text}"));
        assert_eq!(program.plant.k_source, "auto", "case {case}");
        let design = program.plant.gain_design.as_ref().expect("the choice is recorded");
        assert_eq!(program.plant.k.data[0], design.gains[0]);
        let earliest = warnings
            .iter()
            .find_map(|w| match w {
                ergc::compile::CompileWarning::Unreachable { first_entry: Some(e), .. } => Some(*e),
                _ => None,
            })
            .or_else(|| program.construction.stages.first().map(|s| s.earliest));
        let trace = simulate(&program);
        assert!(trace.find(EventKind::InputBoundExceeded).is_none(), "case {case}");
        assert!(trace.find(EventKind::DsmNegative).is_none(), "case {case}");
        let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
        assert!(report.verdict.safe, "case {case}\n{}", report.text());
        let (Some(earliest), Some(t_a)) = (earliest, report.completion.t_a) else { continue };
        assert!(t_a >= earliest - dt - 1e-9, "case {case}: t_a = {t_a} before the estimate {earliest}\n{text}");
        eprintln!(
            "case {case}: d = {d:.2}, u_max = {u_max}, window {window}: predicted move {:.2} s, estimate {earliest:.2} s, run t_a = {t_a:.2} s",
            design.predicted_time
        );
        compared += 1;
        warned += usize::from(warnings.iter().any(|w| matches!(w, ergc::compile::CompileWarning::Unreachable { .. })));
    }
    assert!(compared >= 12, "{compared} cases compared");
    eprintln!("{warned} of them with W0311's estimate");
}

/// A tuner or a sweep that changes a bounded plant's gains (`PlantKind::set_tunable`, what
/// `ergc tune` applies before it compiles) keeps the bounded defaults: the input family is rebuilt
/// for the new K (its members still bound `(K_i e)²` for the new K), and k_g stays 1/u_max².
#[test]
fn changed_gains_keep_the_bounded_defaults() {
    let (mission, base) = front(STRAIGHT_LINE, "straight_line").unwrap();
    let mut tuned = mission.clone();
    let plant = tuned.plant.as_mut().unwrap();
    plant.kind.set_tunable("kp", -3.0);
    plant.kind.set_tunable("kd", -2.5);
    let (program, _) = compile(&tuned).expect("compiles");
    let pl = &program.plant;
    assert_eq!(pl.k.data[0], -3.0);
    assert_eq!(program.governor.gain, base.governor.gain);
    assert_eq!(program.governor.gain, 1.0 / (0.5 * 0.5));
    assert!(program.governor.gain_source.contains("u_max"));
    assert!(pl.input_margin.iter().all(|f| f.len() > 1));
    assert_ne!(pl.input_margin[0][1].data, base.plant.input_margin[0][1].data, "the family is rebuilt for the new K");
    let n = pl.n;
    for (i, family) in pl.input_margin.iter().enumerate() {
        for w in family {
            // (K_i e)² ≤ eᵀWe for e along K_i W⁻¹-extremal directions: check at K_iᵀ itself and
            // at the unit vectors.
            for e in (0..n)
                .map(|j| (0..n).map(|c| if c == j { 1.0 } else { 0.0 }).collect::<Vec<f64>>())
                .chain([pl.k.data[i * n..(i + 1) * n].to_vec()])
            {
                let ke: f64 = (0..n).map(|c| pl.k.data[i * n + c] * e[c]).sum();
                let q: f64 = (0..n).map(|r| e[r] * (0..n).map(|c| w.data[r * n + c] * e[c]).sum::<f64>()).sum();
                assert!(ke * ke <= q * (1.0 + 1e-9) + 1e-12, "input {i}: (K_i e)² = {} > eᵀWe = {q}", ke * ke);
            }
        }
    }
    let trace = simulate(&program);
    assert!(trace.find(EventKind::InputBoundExceeded).is_none());
    assert!(trace.find(EventKind::DsmNegative).is_none());
}

/// W0311's help offers the governor's `u_max` / `gain` only when a faster governor helps: not
/// for the straight-line mission with the input terms from the DSM's P alone (the plant's bound
/// limits: 175 s at the earliest), and still for specs/errors/W0311-unreachable-deadline.stl.
#[test]
fn w0311_offers_the_governor_levers_only_where_they_help() {
    let help_of = |text: &str| -> String {
        let fe = ergc::pipeline::front_end(0, text, &CheckOptions { name: "levers".into(), overrides: vec![] });
        let (_, warnings) = compile(&fe.mission.expect("checks")).expect("compiles");
        let w = warnings.iter().find(|w| matches!(w, ergc::compile::CompileWarning::Unreachable { .. })).expect("W0311");
        let d = ergc::diagnostics::Diagnostic::from(w);
        format!("{d:?}")
    };
    let limited = STRAIGHT_LINE.replacen("plant double_integrator", "governor { input_margin = ellipsoid }\n\nplant double_integrator", 1);
    let help = help_of(&limited);
    assert!(!help.contains("raise the governor"), "{help}");
    assert!(help.contains("a faster governor does not help here"), "{help}");
    let deadline = include_str!("../../../specs/errors/W0311-unreachable-deadline.stl");
    let help = help_of(deadline);
    assert!(help.contains("raise the governor's `u_max` / `gain`"), "{help}");
}
