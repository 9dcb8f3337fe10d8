//! Automatic pre-stabilising gains (docs/method.md#automatic-gains): when a plant that declares
//! `u_max` leaves its gains out or writes `auto` (`kp = auto, kd = auto` for a double integrator,
//! `gains = auto` for an integrator chain), the checker chooses them by a search over pole
//! placements that minimises the **predicted time of a rest-to-rest move** of the mission's
//! length under the input terms of the dynamic safety margin. The prediction is one axis of the
//! governor and plant at full authority, simulated with the same discretisation, safe step and
//! input family (`linalg::input_family`) the compiled controller uses; it is an estimate on the
//! mission at hand, not a claim about the run. Soundness does not depend on the choice: the
//! DSM, the safe step and the between-sample check hold for any K with `A + BK` Hurwitz.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::super::error::CheckError;
use super::super::values::Entries;
use crate::check::model::integrator_chain;
use crate::linalg;
use crate::span::Span;
use crate::syntax::ast::{Expr, Value};

/// The word that asks for automatic gains.
pub const AUTO: &str = "auto";

/// The damping ratios ζ of the searched pole placements (each quadratic factor
/// `s² + 2ζω s + ω²`), for chains of order ≥ 2.
pub const DAMPINGS: [f64; 4] = [0.7, 0.85, 1.0, 1.2];
/// The natural frequencies searched, as `ω₀·2^(j/2)` for j in this range, `ω₀ = √(u_max/d)` (the
/// bang-bang move's own rate: it takes `2/ω₀`); the best is refined by `2^(±1/4)`.
pub const FREQUENCY_STEPS: std::ops::RangeInclusive<i32> = -6..=6;
/// Input-family directions per output direction in the prediction (as the compiler's).
const ANGLES: usize = 6;
/// The move ends when the governor is within this fraction of the tolerance of the target…
const GOVERNOR_DEPTH: f64 = 0.2;
/// … and the agent's tube bound `√(κV)` within this fraction (the compiler's full-authority
/// run ends at about these depths for a round region: docs/method.md#funnel-construction).
const AGENT_DEPTH: f64 = 0.3;

/// How a plant entry gives a gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum GainEntry {
    /// A number.
    Given,
    /// The word `auto`, at its span.
    Auto(Span),
    /// Left out.
    Missing,
}

/// Whether `key` is given, `auto`, or left out (a wrong value is reported by the caller's read).
pub(crate) fn gain_entry(entries: &mut Entries, key: &str) -> GainEntry {
    match entries.get(key) {
        None => GainEntry::Missing,
        Some(e) => match &e.value {
            Value::Expr(Expr::Name(id)) if id.name == AUTO => GainEntry::Auto(id.span),
            _ => GainEntry::Given,
        },
    }
}

/// Reads the gain entries `keys` of a plant kind: `Some(None)` when they are to be chosen (every
/// one `auto` or left out, and the block declares `u_max`), `Some(Some(values))` when every one
/// is a number, None after reporting what is wrong (a gain left out without `u_max`: missing;
/// `auto` without `u_max`, or `auto` beside a given gain: a wrong value). `read` reads one
/// given entry.
pub(crate) fn read_gains<T>(
    entries: &mut Entries,
    keys: &[&str],
    bounded: bool,
    problems: &mut Vec<CheckError>,
    mut read: impl FnMut(&mut Entries, &str, &mut Vec<CheckError>) -> Option<T>,
) -> Option<Option<Vec<T>>> {
    let kinds: Vec<GainEntry> = keys.iter().map(|k| gain_entry(entries, k)).collect();
    let all_auto = kinds.iter().all(|k| *k != GainEntry::Given);
    if all_auto && bounded {
        return Some(None);
    }
    let mut ok = true;
    let mut out = Vec::new();
    for (key, kind) in keys.iter().zip(&kinds) {
        match kind {
            GainEntry::Auto(span) => {
                let expected = if bounded {
                    format!("a number: `auto` chooses {} together, so write `auto` for each or leave them all out", names(keys))
                } else {
                    "a number: `auto` gains are chosen for the plant's input bound, and this plant declares no `u_max`".to_string()
                };
                problems.push(CheckError::WrongValue { span: *span, expected, found: format!("`{AUTO}`") });
                ok = false;
            }
            GainEntry::Missing | GainEntry::Given => match read(entries, key, problems) {
                Some(v) => out.push(v),
                None => ok = false,
            },
        }
    }
    ok.then_some(Some(out))
}

fn names(keys: &[&str]) -> String {
    keys.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(" and ")
}

/// What the checker chose for a plant's `auto` gains, and why (printed by `compile --emit
/// text`, kept in the program and the report's program).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GainDesign {
    /// The chosen gains `k_0 … k_{r−1}` per axis (`kp, kd` for a double integrator).
    pub gains: Vec<f64>,
    /// The chosen natural frequency ω, rad/s.
    pub omega: f64,
    /// The chosen damping ratio ζ (1 for a first-order chain).
    pub zeta: f64,
    /// The criterion, in words.
    pub criterion: String,
    /// The move the prediction is for: its length d (output units)…
    pub distance: f64,
    /// … the tolerance it ends within…
    pub tolerance: f64,
    /// … and where d and the tolerance come from.
    pub move_source: String,
    /// The predicted time of that move with the chosen gains, s.
    pub predicted_time: f64,
    /// The bang-bang bound `2√(d/u_max)` (order 2; `d/…` is not defined for other orders: None).
    pub bang_bang: Option<f64>,
    /// How many pole placements were compared.
    pub candidates: usize,
    /// Per damping ratio, its best `(ζ, ω, predicted time)` (time None: no candidate of that ζ
    /// completed the move within the search's limit).
    pub per_damping: Vec<(f64, f64, Option<f64>)>,
}

/// What the prediction depends on besides the gains.
#[derive(Clone, Copy, Debug)]
pub struct MoveModel {
    /// The order r of the chain (2 for a double integrator).
    pub order: usize,
    /// The plant's input bound.
    pub u_max: f64,
    /// The governor gain k_g the program will run with.
    pub k_g: f64,
    /// The governor's box bound on u_g (its speed at Δ·k_g = 1).
    pub box_speed: f64,
    /// The control period.
    pub dt: f64,
    /// The move's length.
    pub distance: f64,
    /// The tolerance it ends within.
    pub tolerance: f64,
}

/// The gains `k_0 … k_{r−1}` of `y^(r) = Σ k_i y^(i)` whose characteristic polynomial
/// `s^r − Σ k_i s^i` is `(s² + 2ζω s + ω²)^⌊r/2⌋ (s + ω)^(r mod 2)`: every pole has magnitude ω.
pub fn pole_placement(order: usize, omega: f64, zeta: f64) -> Vec<f64> {
    // Monic polynomial coefficients, lowest degree first.
    let mut poly = vec![1.0];
    let mul = |poly: &Vec<f64>, f: &[f64]| {
        let mut out = vec![0.0; poly.len() + f.len() - 1];
        for (i, a) in poly.iter().enumerate() {
            for (j, b) in f.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        out
    };
    for _ in 0..order / 2 {
        poly = mul(&poly, &[omega * omega, 2.0 * zeta * omega, 1.0]);
    }
    if order % 2 == 1 {
        poly = mul(&poly, &[omega, 1.0]);
    }
    poly[..order].iter().map(|c| -c).collect()
}

/// The predicted time of the rest-to-rest move of [`MoveModel`] with gains `gains` on one axis:
/// from rest at 0 with g = 0, each sample `x_{k+1} = Φ x_k + Γ g_k` (exact) and
/// `g_{k+1} = min(g_k + λ·dt·k_g·max(Δ(x_k, g_k), 0)·box_speed, d)` with λ the first of 1, ½, …,
/// 2⁻²⁰ for which `Δ(x_{k+1}, g_{k+1}) ≥ 0` (else 0) — the safe step — and
/// `Δ = u_max² − min_j eᵀW_j e` over the input family of the DSM's P (`Q_V = I`). The move ends at
/// the first sample where `|d − g| ≤ 0.2·tol` and `√(κV) ≤ 0.3·tol`. None: not within `limit` s
/// (or the closed loop is not Hurwitz).
pub fn predicted_time(m: &MoveModel, gains: &[f64], limit: f64) -> Option<f64> {
    let model = integrator_chain(m.order, 1, gains);
    let k = model.k.clone()?;
    let a_cl = &model.a + &model.b * &k;
    linalg::is_hurwitz(&a_cl).ok()?;
    let n = m.order;
    let mut mx = DMatrix::zeros(n, 1);
    mx[(0, 0)] = 1.0;
    let e = -(&model.b * (&k * &mx));
    let (phi, gamma) = linalg::zoh(&a_cl, &e, m.dt).ok()?;
    let p = linalg::lyapunov(&a_cl, &DMatrix::identity(n, n)).ok()?;
    let kappa = linalg::kappa(&p, &model.c).ok()?;
    let ik = linalg::quad_form_inv(&p, &k.row(0).transpose().into_owned()).ok()?;
    let family = linalg::input_family(&a_cl, &k, &mx, &p, &p, &[ik], ANGLES).into_iter().next()?;
    let u2 = m.u_max * m.u_max;
    let dsm = |x: &DVector<f64>, g: f64| {
        let mut e = x.clone();
        e[0] -= g;
        u2 - family.iter().map(|w| (e.transpose() * w * &e)[(0, 0)]).fold(f64::INFINITY, f64::min)
    };
    let (d, tol) = (m.distance, m.tolerance);
    let mut x = DVector::zeros(n);
    let mut g = 0.0_f64;
    let steps = (limit / m.dt).ceil().min(5.0e6) as usize;
    for step in 0..=steps {
        let t = step as f64 * m.dt;
        let mut err = x.clone();
        err[0] -= g;
        let v = (err.transpose() * &p * &err)[(0, 0)].max(0.0);
        if (d - g).abs() <= GOVERNOR_DEPTH * tol && (kappa * v).sqrt() <= AGENT_DEPTH * tol {
            return Some(t);
        }
        let proposal = m.dt * m.k_g * dsm(&x, g).max(0.0) * m.box_speed;
        let next = &phi * &x + &gamma * g;
        let mut lambda = 1.0;
        let mut g_next = g;
        for _ in 0..=20 {
            let trial = (g + lambda * proposal).min(d);
            if dsm(&next, trial) >= 0.0 {
                g_next = trial;
                break;
            }
            lambda *= 0.5;
        }
        x = next;
        g = g_next;
    }
    None
}

/// The search (docs/method.md#automatic-gains): every [`pole_placement`] with ζ in [`DAMPINGS`]
/// (ζ = 1 alone for r = 1) and `ω = ω₀·2^(j/2)`, j in [`FREQUENCY_STEPS`], `ω₀ = √(u_max/d)`, then
/// the best refined by `2^(±1/4)`; the gains with the least [`predicted_time`] win (ties: the
/// first, i.e. the smaller ζ and ω). None when no candidate completes the move within
/// `20·2√(d/u_max) + 60` s.
pub fn design(m: &MoveModel, move_source: &str) -> Option<GainDesign> {
    let omega0 = (m.u_max / m.distance).sqrt();
    let dampings: &[f64] = if m.order >= 2 { &DAMPINGS } else { &[1.0] };
    let limit = 20.0 * 2.0 / omega0 + 60.0;
    let mut best: Option<(f64, f64, f64)> = None;
    let mut per_damping = Vec::new();
    let mut candidates = 0;
    for &zeta in dampings {
        // Each damping's own best (the runs are cut at it, so a time is exact when it is a new best).
        let mut own: Option<(f64, f64)> = None;
        for j in FREQUENCY_STEPS {
            let omega = omega0 * 2f64.powf(j as f64 / 2.0);
            candidates += 1;
            let bound = own.map_or(limit, |o| o.1);
            if let Some(t) = predicted_time(m, &pole_placement(m.order, omega, zeta), bound) {
                if own.is_none_or(|o| t < o.1) {
                    own = Some((omega, t));
                }
            }
        }
        per_damping.push((zeta, own.map_or(f64::NAN, |o| o.0), own.map(|o| o.1)));
        if let Some((omega, t)) = own {
            if best.is_none_or(|b| t < b.2) {
                best = Some((zeta, omega, t));
            }
        }
    }
    let (zeta, omega, t0) = best?;
    for f in [2f64.powf(-0.25), 2f64.powf(0.25)] {
        candidates += 1;
        let bound = best.map_or(t0, |b| b.2);
        if let Some(t) = predicted_time(m, &pole_placement(m.order, omega * f, zeta), bound) {
            if best.is_none_or(|b| t < b.2) {
                best = Some((zeta, omega * f, t));
            }
        }
    }
    let (zeta, omega, time) = best?;
    Some(GainDesign {
        gains: pole_placement(m.order, omega, zeta),
        omega,
        zeta,
        criterion: "the least predicted time of a rest-to-rest move along one axis, the governor and plant at full \
                    authority under the DSM's input terms (the compiled controller's discretisation, safe step and input \
                    family)"
            .into(),
        distance: m.distance,
        tolerance: m.tolerance,
        move_source: move_source.into(),
        predicted_time: time,
        bang_bang: (m.order == 2).then(|| 2.0 * (m.distance / m.u_max).sqrt()),
        candidates,
        per_damping,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(u_max: f64, d: f64) -> MoveModel {
        MoveModel { order: 2, u_max, k_g: 1.0 / (u_max * u_max), box_speed: 3.0, dt: 0.01, distance: d, tolerance: 0.1 }
    }

    /// The placement's polynomial has its poles where asked: kp = −ω², kd = −2ζω for r = 2, and
    /// (s + ω)³ for r = 3 at ζ = 1.
    #[test]
    fn pole_placement_coefficients() {
        assert_eq!(pole_placement(2, 2.0, 0.75), vec![-4.0, -3.0]);
        assert_eq!(pole_placement(3, 1.0, 1.0), vec![-1.0, -3.0, -3.0]);
        assert_eq!(pole_placement(1, 0.5, 1.0), vec![-0.5]);
    }

    /// The chosen gains predict no slower a move than any searched candidate, the prediction is
    /// never below the bang-bang bound (no controller with |u| ≤ u_max beats it; the prediction
    /// keeps |u| ≤ u_max by the DSM's input terms), and the file's gains of the bounded example
    /// (kp = −2, kd = −3) predict a slower move than the chosen ones.
    #[test]
    fn design_is_the_least_predicted_time() {
        for (u, d) in [(0.5, 9.2), (0.3, 2.0), (2.0, 20.0)] {
            let m = model(u, d);
            let chosen = design(&m, "test").expect("a design");
            let bang = chosen.bang_bang.unwrap();
            assert!(chosen.predicted_time >= bang, "{u} {d}: {} < {bang}", chosen.predicted_time);
            for &(zeta, omega, t) in &chosen.per_damping {
                if let Some(t) = t {
                    assert!(t + 1e-12 >= chosen.predicted_time, "ζ {zeta} ω {omega}: {t}");
                }
            }
            let given = predicted_time(&m, &[-2.0, -3.0], 1e4).unwrap();
            assert!(given >= chosen.predicted_time, "{u} {d}: given {given} chosen {}", chosen.predicted_time);
        }
    }

    fn front(plant: &str) -> crate::pipeline::FrontEnd {
        let text = format!("plant {plant}\nregion goal = circle((5, 0), 0.2)\nspec F[0, 60] in(goal)\n");
        crate::pipeline::front_end(0, &text, &crate::check::CheckOptions::default())
    }

    /// `auto` or left-out gains with `u_max` are chosen (the same for both spellings), with the
    /// record of the choice; given gains are kept as written and have no record; `auto` without
    /// `u_max`, or beside a given gain, is E0205 at the word; left out without `u_max` is still
    /// the missing key (E0207).
    #[test]
    fn auto_gains_in_the_checker() {
        let chosen = |plant: &str| {
            let fe = front(plant);
            let m = fe.mission.unwrap_or_else(|| panic!("{plant}: {:?}", fe.diagnostics));
            let p = m.plant.unwrap();
            (p.kind.chain_gains(), p.gain_design)
        };
        let (auto, design) = chosen("double_integrator { kp = auto, kd = auto, start = (0, 0), u_max = 0.5 }");
        let (left_out, _) = chosen("double_integrator { start = (0, 0), u_max = 0.5 }");
        assert_eq!(auto, left_out);
        let design = design.expect("a record");
        assert_eq!(design.gains, auto);
        assert!((design.distance - 5.0).abs() < 1e-12 && (design.tolerance - 0.2).abs() < 1e-12, "{design:?}");
        assert!(auto.iter().all(|k| *k < 0.0), "{auto:?}");
        let (given, none) = chosen("double_integrator { kp = -2, kd = -3, start = (0, 0), u_max = 0.5 }");
        assert_eq!((given, none), (vec![-2.0, -3.0], None));
        let (chain, design) = chosen("integrator_chain { order = 3, gains = auto, start = (0, 0), u_max = 1 }");
        assert_eq!(chain.len(), 3);
        assert!(design.is_some());
        let code = |plant: &str| {
            let fe = front(plant);
            assert!(fe.mission.is_none(), "{plant}");
            fe.diagnostics.iter().map(|d| d.code.to_string()).collect::<Vec<_>>()
        };
        assert_eq!(code("double_integrator { kp = auto, kd = auto, start = (0, 0) }"), ["E0205", "E0205"]);
        assert_eq!(code("double_integrator { kp = auto, kd = -3, start = (0, 0), u_max = 1 }"), ["E0205"]);
        assert_eq!(code("double_integrator { kd = -3, start = (0, 0) }"), ["E0207"]);
    }
}
