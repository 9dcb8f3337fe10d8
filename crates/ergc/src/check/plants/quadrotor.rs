//! `plant quadrotor { mass, inertia, arm, kx, kv, kR, kOmega, kp, kd, start, yaw }`: the
//! rigid body of `sim/quadrotor.rs` under Lee's geometric controller, tracking a 3-D
//! double-integrator reference model (gains `kp`, `kd`) that the ERG loop runs on. Obstacles are
//! inflated by the arm. Only the reference model's `kp`, `kd` are tunable: the vehicle is not the
//! linear loop the sensitivities differentiate.

use super::Parsed;
use crate::check::error::CheckError;
use crate::check::items::positive;
use crate::check::typed::PlantKind;
use crate::check::values::{Entries, Numbers};
use crate::syntax::ast::Block;

/// Reads the `plant quadrotor { … }` entries (the keys it accepts are returned with the kind).
pub(super) fn parse(n: &Numbers, entries: &mut Entries, body: &Block, problems: &mut Vec<CheckError>) -> Parsed {
    let mass = positive(n, entries, "mass", 4.34, problems);
    let inertia = match entries.get("inertia") {
        None => Some([0.0820, 0.0845, 0.1377]),
        Some(e) => n.numbers(&e.value, Some(3), problems).and_then(|v| {
            if v.iter().all(|x| *x > 0.0) {
                Some([v[0], v[1], v[2]])
            } else {
                problems.push(CheckError::OutOfRange {
                    span: e.value.span(),
                    key: "inertia".into(),
                    allowed: "all > 0".into(),
                    value: v.iter().cloned().fold(f64::INFINITY, f64::min),
                });
                None
            }
        }),
    };
    let arm = positive(n, entries, "arm", 0.315, problems);
    // Lee 2010's force gains: k_x = 16 m (N/m), k_v = 5.6 m (N·s/m).
    let kx = positive(n, entries, "kx", 16.0 * mass, problems);
    let kv = positive(n, entries, "kv", 5.6 * mass, problems);
    let k_r = positive(n, entries, "kR", 8.81, problems);
    let k_omega = positive(n, entries, "kOmega", 2.54, problems);
    let kp = entries.get("kp").and_then(|e| n.number(&e.value, problems)).unwrap_or(-6.0);
    let kd = entries.get("kd").and_then(|e| n.number(&e.value, problems)).unwrap_or(-4.0);
    let yaw = entries.get("yaw").and_then(|e| n.number(&e.value, problems)).unwrap_or(0.0);
    let start = entries.require("start", problems);
    let start_span = start.map_or(body.span, |e| e.value.span());
    let start = start.and_then(|e| n.numbers(&e.value, Some(3), problems));
    let k = match (inertia, start) {
        (Some(inertia), Some(s)) => {
            Some(PlantKind::Quadrotor { mass, inertia, arm, kx, kv, k_r, k_omega, kp, kd, start: [s[0], s[1], s[2]], yaw })
        }
        _ => None,
    };
    Parsed {
        kind: k,
        start_span,
        keys: &["mass", "inertia", "arm", "kx", "kv", "kR", "kOmega", "kp", "kd", "start", "yaw", "u_max"],
        auto_gains: false,
    }
}
