//! Setting blocks as a user writes them: times with units, and misspelled keys reported once.

use ergc::pipeline::{front_end, load};

const REST: &str = "region goal = circle((3, 0), 0.5)\nspec F[5, 10] in(goal)\n";

fn codes(text: &str) -> Vec<String> {
    front_end(0, text, &Default::default()).diagnostics.iter().map(|d| d.code.to_string()).collect()
}

#[test]
fn times_in_settings_take_the_units_of_interval_bounds() {
    let plant = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n";
    let seconds = load(0, &format!("{plant}simulate {{ dt = 0.01, horizon = 20 }}\n{REST}"), &Default::default()).unwrap();
    for written in
        ["dt = 10ms, horizon = 20 s", "dt = 10 ms, horizon = 20000ms", "dt = 10000us, horizon = 20s", "dt = 1e7 ns, horizon = 20"]
    {
        let text = format!("{plant}simulate {{ {written} }}\n{REST}");
        let with_units = load(0, &text, &Default::default()).unwrap_or_else(|e| panic!("{written}: {e:?}"));
        assert_eq!(with_units.program.simulate.steps, seconds.program.simulate.steps, "{written}");
        assert!((with_units.program.simulate.dt - 0.01).abs() < 1e-15, "{written}: dt = {}", with_units.program.simulate.dt);
    }
    // A unit on something that is not a time is refused with the reason, not a parse error.
    let c = codes(&format!("plant double_integrator {{ kp = -4, kd = -4, start = (0, 0), u_max = 3 s }}\n{REST}"));
    assert_eq!(c, ["E0205"], "{c:?}");
}

#[test]
fn a_misspelled_required_key_is_one_error_not_two() {
    let c = codes(&format!("plant double_integrator {{ kpp = -4, kdd = -4, start = (0, 0) }}\n{REST}"));
    assert_eq!(c, ["E0206", "E0206"], "{c:?}");
    // `kx` is as close to `kp` as to `kd`: which one was meant is not known, so both missing
    // keys are still reported (nothing missing is ever left unsaid).
    let c = codes(&format!("plant double_integrator {{ kx = -4, start = (0, 0) }}\n{REST}"));
    assert_eq!(c.iter().filter(|c| *c == "E0207").count(), 2, "{c:?}");
    assert!(c.contains(&"E0206".to_string()), "{c:?}");
    // A key missing with no misspelling in sight is still E0207.
    let c = codes(&format!("plant double_integrator {{ kp = -4, start = (0, 0) }}\n{REST}"));
    assert_eq!(c, ["E0207"], "{c:?}");
}
