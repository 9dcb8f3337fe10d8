//! State formulas ψ as predicate functions h(g), and a small maximiser for the static checks.

use super::program::{Atom, StateFunction};
use crate::check::typed::{CmpOp, FormulaId, Mission, Op};
use crate::smooth::SmoothMin;

/// Builds h for the state formula `id`: the conjunction's atoms, combined by smooth minimum.
///
/// `μ: e ⋈ c` gives `e − c` for `>`/`>=` and `c − e` for `<`/`<=`; `in(R)` gives `−sd_R`,
/// `out(R)` gives `sd_R`; `!μ` negates; `true` contributes no atom.
pub(crate) fn state_function(mission: &Mission, id: FormulaId, eta: f64) -> StateFunction {
    let f = &mission.formulas;
    let p = mission.signals.len();
    let mut atoms = Vec::new();
    let mut stack = vec![(id, false)];
    while let Some((node, negated)) = stack.pop() {
        match &f.node(node).op {
            Op::True => {}
            Op::And(children) => stack.extend(children.iter().rev().map(|c| (*c, negated))),
            Op::Not(inner) => stack.push((*inner, !negated)),
            Op::Compare { diff, op } => {
                let sign = match op {
                    CmpOp::Gt | CmpOp::Ge => 1.0,
                    CmpOp::Lt | CmpOp::Le => -1.0,
                    CmpOp::Eq | CmpOp::Ne => unreachable!("the checker refuses `==` and `!=` in a mission (E0314)"),
                } * if negated { -1.0 } else { 1.0 };
                let mut coefficients = vec![0.0; p];
                for (s, c) in &diff.terms {
                    coefficients[*s] = sign * c;
                }
                let strict = matches!(op, CmpOp::Gt | CmpOp::Lt) != negated;
                atoms.push(Atom::Affine { coefficients, constant: sign * diff.constant, strict });
            }
            Op::Region { region, negated: out } => {
                let r = &mission.regions[*region];
                let out = *out != negated;
                atoms.push(Atom::Region { name: r.name.clone(), shape: r.shape.clone(), negated: out, strict: out });
            }
            other => unreachable!("the checker guarantees a state formula, found {other:?}"),
        }
    }
    let h_max = atoms.iter().map(atom_max).fold(f64::INFINITY, f64::min);
    StateFunction { atoms, eta, h_max }
}

fn atom_max(a: &Atom) -> f64 {
    match a {
        Atom::Affine { coefficients, constant, .. } if coefficients.iter().all(|c| *c == 0.0) => *constant,
        Atom::Affine { .. } => f64::INFINITY,
        Atom::Region { shape, negated: false, .. } => shape.max_depth(),
        Atom::Region { negated: true, .. } => f64::INFINITY,
    }
}

impl Atom {
    /// The atom's value at `g`, with its gradient added into `grad` scaled by `weight`.
    pub fn eval(&self, g: &[f64], grad: Option<(&mut [f64], f64)>) -> f64 {
        match self {
            Atom::Affine { coefficients, constant, .. } => {
                if let Some((out, w)) = grad {
                    for (o, c) in out.iter_mut().zip(coefficients) {
                        *o += w * c;
                    }
                }
                coefficients.iter().zip(g).map(|(c, x)| c * x).sum::<f64>() + constant
            }
            Atom::Region { shape, negated, .. } => {
                let sign = if *negated { 1.0 } else { -1.0 };
                match grad {
                    Some((out, w)) => {
                        let mut local = [0.0f64; 3];
                        let sd = shape.signed_distance_grad(g, Some(&mut local[..g.len()]));
                        for (o, l) in out.iter_mut().zip(&local) {
                            *o += w * sign * l;
                        }
                        sign * sd
                    }
                    None => sign * shape.signed_distance(g),
                }
            }
        }
    }
}

impl StateFunction {
    /// Boolean satisfaction of ψ at `g` (the monitor's semantics: every atom holds, `in`
    /// closed, `out` open, strict comparisons strict).
    pub fn holds(&self, g: &[f64]) -> bool {
        self.atoms.iter().all(|a| {
            let v = a.eval(g, None);
            let strict = match a {
                Atom::Affine { strict, .. } | Atom::Region { strict, .. } => *strict,
            };
            if strict {
                v > 0.0
            } else {
                v >= 0.0
            }
        })
    }

    /// The exact minimum of the atoms' values at `g` (≥ the smooth minimum; ψ holds where it is
    /// positive, and, for non-strict atoms, where it is 0).
    pub fn exact_min(&self, g: &[f64]) -> f64 {
        self.atoms.iter().map(|a| a.eval(g, None)).fold(f64::INFINITY, f64::min)
    }

    /// The smooth minimum of the atoms' values at `g` ([`crate::smooth::SmoothMin`]).
    pub fn smooth_min(&self, g: &[f64]) -> SmoothMin {
        if self.atoms.len() <= 16 {
            let mut values = [0.0f64; 16];
            for (v, a) in values.iter_mut().zip(&self.atoms) {
                *v = a.eval(g, None);
            }
            SmoothMin::of(values[..self.atoms.len()].iter().copied(), self.eta)
        } else {
            let many: Vec<f64> = self.atoms.iter().map(|a| a.eval(g, None)).collect();
            SmoothMin::of(many.iter().copied(), self.eta)
        }
    }

    /// h(g) = smin_η(h_1(g), …, h_n(g)) = −(1/η) ln Σ_j exp(−η h_j(g)) ([`crate::smooth`]);
    /// with one atom, h = h₁.
    pub fn eval_value(&self, g: &[f64]) -> f64 {
        if self.atoms.len() == 1 {
            return self.atoms[0].eval(g, None);
        }
        self.smooth_min(g).value()
    }

    /// h(g) and ∇h(g) (written into `grad`, length p): ∇h = Σ_j w_j ∇h_j with the softmax
    /// weights of [`crate::smooth`].
    pub fn eval_grad(&self, g: &[f64], grad: &mut [f64]) -> f64 {
        grad.iter_mut().for_each(|x| *x = 0.0);
        if self.atoms.len() == 1 {
            return self.atoms[0].eval(g, Some((grad, 1.0)));
        }
        let s = self.smooth_min(g);
        for a in &self.atoms {
            let w = s.weight(a.eval(g, None));
            a.eval(g, Some((grad, w)));
        }
        s.value()
    }

    /// A Lipschitz constant L of h: `|h(a) − h(b)| ≤ L‖a − b‖₂` for all a, b. A region atom's
    /// ±sd_R is 1-Lipschitz (an exact signed distance), an affine atom `cᵀg + d` is
    /// ‖c‖₂-Lipschitz, and the smooth minimum's gradient is a convex combination of the atoms'
    /// (weights summing to 1), so the largest atom constant bounds h's. 0 for no atom.
    pub fn lipschitz(&self) -> f64 {
        self.atoms
            .iter()
            .map(|a| match a {
                Atom::Affine { coefficients, .. } => coefficients.iter().map(|c| c * c).sum::<f64>().sqrt(),
                Atom::Region { .. } => 1.0,
            })
            .fold(0.0, f64::max)
    }

    /// Points where h is likely large (region centres), to start searches from.
    pub fn anchor_points(&self) -> Vec<Vec<f64>> {
        self.atoms
            .iter()
            .filter_map(|a| match a {
                Atom::Region { shape, negated: false, .. } => {
                    let (lo, hi) = shape.bounds();
                    Some(lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect())
                }
                _ => None,
            })
            .collect()
    }
}
