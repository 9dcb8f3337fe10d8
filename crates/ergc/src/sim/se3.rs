//! Rotation-group helpers for the rigid-body quadrotor: the hat and vee maps of so(3), the
//! exponential map, the inverse right Jacobian used by the Runge–Kutta–Munthe-Kaas integrator,
//! and the derivatives of a normalised vector (for the geometric controller's desired attitude).

use nalgebra::{Matrix3, Vector3};

/// `v̂`: the skew-symmetric matrix with `v̂ w = v × w`.
#[inline]
pub fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `S^∨`: the vector of a skew-symmetric matrix (the inverse of [`hat`]). For a matrix that is
/// not exactly skew it returns the vector of its skew part `½(S − Sᵀ)`.
#[inline]
pub fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(0.5 * (s[(2, 1)] - s[(1, 2)]), 0.5 * (s[(0, 2)] - s[(2, 0)]), 0.5 * (s[(1, 0)] - s[(0, 1)]))
}

/// `exp(θ̂) = I + (sin ‖θ‖/‖θ‖) θ̂ + ((1 − cos ‖θ‖)/‖θ‖²) θ̂²` (Rodrigues), with Taylor series
/// of the two coefficients for ‖θ‖ < 1e-4 so that the result is orthogonal to rounding.
pub fn exp_so3(theta: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = theta.norm_squared();
    let (a, b) = if t2 < 1e-8 {
        (1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0)
    } else {
        let t = t2.sqrt();
        (t.sin() / t, (1.0 - t.cos()) / t2)
    };
    let h = hat(theta);
    Matrix3::identity() + h * a + h * h * b
}

/// `θ̇ = J_r(θ)⁻¹ ω` for `R(t) = R₀ exp(θ̂(t))` with body angular velocity ω (`Ṙ = R ω̂`):
/// `J_r⁻¹(θ) = I + ½ θ̂ + (1/‖θ‖² − (1 + cos ‖θ‖)/(2 ‖θ‖ sin ‖θ‖)) θ̂²`, the last coefficient
/// by its series `1/12 + ‖θ‖²/720` for ‖θ‖ < 1e-3.
pub fn dexp_inv_right(theta: &Vector3<f64>, omega: &Vector3<f64>) -> Vector3<f64> {
    let t2 = theta.norm_squared();
    let c = if t2 < 1e-6 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let t = t2.sqrt();
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    let tw = theta.cross(omega);
    omega + tw * 0.5 + theta.cross(&tw) * c
}

/// `‖RᵀR − I‖_F`: how far R is from the rotation group.
pub fn orthogonality_error(r: &Matrix3<f64>) -> f64 {
    (r.transpose() * r - Matrix3::identity()).norm()
}

/// A unit vector `q = a/‖a‖` and its first two time derivatives, from those of `a`:
/// `q̇ = ȧ/n − a (a·ȧ)/n³`, `q̈ = ä/n − 2ȧ (a·ȧ)/n³ − a (ȧ·ȧ + a·ä)/n³ + 3 a (a·ȧ)²/n⁵`,
/// n = ‖a‖ > 0. Returns `None` when ‖a‖ is zero or not finite.
pub fn unit_derivatives(a: &Vector3<f64>, a_dot: &Vector3<f64>, a_ddot: &Vector3<f64>) -> Option<[Vector3<f64>; 3]> {
    let n = a.norm();
    if !(n.is_finite() && n > 0.0) {
        return None;
    }
    let n3 = n * n * n;
    let aad = a.dot(a_dot);
    let q = a / n;
    let q_dot = a_dot / n - a * (aad / n3);
    let q_ddot =
        a_ddot / n - a_dot * (2.0 * aad / n3) - a * ((a_dot.dot(a_dot) + a.dot(a_ddot)) / n3) + a * (3.0 * aad * aad / (n3 * n * n));
    Some([q, q_dot, q_ddot])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hat_and_vee_are_inverse_and_hat_is_the_cross_product() {
        let v = Vector3::new(0.3, -1.2, 2.5);
        let w = Vector3::new(-0.7, 0.4, 1.1);
        assert_eq!(vee(&hat(&v)), v);
        assert!((hat(&v) * w - v.cross(&w)).norm() < 1e-15);
    }

    #[test]
    fn exponential_is_a_rotation_and_matches_its_series() {
        for theta in [Vector3::new(1e-7, -2e-7, 3e-8), Vector3::new(0.3, -0.2, 0.1), Vector3::new(2.0, 1.0, -2.5)] {
            let r = exp_so3(&theta);
            assert!(orthogonality_error(&r) < 1e-15, "{}", orthogonality_error(&r));
            assert!((r.determinant() - 1.0).abs() < 1e-15);
            // Series exp(A) = Σ A^k / k!.
            let a = hat(&theta);
            let mut term = Matrix3::identity();
            let mut sum = Matrix3::identity();
            for k in 1..40 {
                term = term * a / k as f64;
                sum += term;
            }
            assert!((r - sum).norm() < 1e-13);
        }
    }

    #[test]
    fn dexp_inverse_is_the_body_rate_of_the_exponential_curve() {
        // For R(s) = exp(θ̂(s)) with θ(s) = θ₀ + s θ̇, the body rate Rᵀ dR/ds must map back to θ̇.
        let theta = Vector3::new(0.4, -0.9, 0.6);
        let theta_dot = Vector3::new(0.2, 0.5, -0.3);
        let h = 1e-6;
        let r = exp_so3(&theta);
        let dr = (exp_so3(&(theta + theta_dot * h)) - exp_so3(&(theta - theta_dot * h))) / (2.0 * h);
        let omega = vee(&(r.transpose() * dr));
        assert!((dexp_inv_right(&theta, &omega) - theta_dot).norm() < 1e-8);
    }

    #[test]
    fn unit_vector_derivatives_match_finite_differences() {
        let a = |t: f64| Vector3::new(1.0 + t.sin(), 0.3 * t * t, -9.0 + 0.5 * t.cos());
        let a_dot = |t: f64| Vector3::new(t.cos(), 0.6 * t, -0.5 * t.sin());
        let a_ddot = |t: f64| Vector3::new(-t.sin(), 0.6, -0.5 * t.cos());
        let t = 0.7;
        let h = 1e-5;
        let [q, q_dot, q_ddot] = unit_derivatives(&a(t), &a_dot(t), &a_ddot(t)).unwrap();
        let qp = unit_derivatives(&a(t + h), &a_dot(t + h), &a_ddot(t + h)).unwrap();
        let qm = unit_derivatives(&a(t - h), &a_dot(t - h), &a_ddot(t - h)).unwrap();
        assert!((q.norm() - 1.0).abs() < 1e-15);
        assert!(((qp[0] - qm[0]) / (2.0 * h) - q_dot).norm() < 1e-8);
        assert!(((qp[1] - qm[1]) / (2.0 * h) - q_ddot).norm() < 1e-8);
        assert!(unit_derivatives(&Vector3::zeros(), &a_dot(t), &a_ddot(t)).is_none());
    }
}
