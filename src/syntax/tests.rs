use super::*;

#[test]
fn parses_paper_like_file() {
    let src = "plant double_integrator { dim = 2, kp = -6.0\n kd = -4.0 start = (0, 0) }\nregion g = circle((1, 2), 0.5)\nspec F[5, 30] in(g) & G[0:80] x - 2 * y >= 0.5";
    let f = parse(0, src).unwrap();
    assert_eq!(f.items.len(), 3);
}
