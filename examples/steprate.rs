fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &Default::default());
    let m = fe.mission.unwrap();
    let (prog, _) = ergc::compile::compile(&m).unwrap();
    let mut times = vec![];
    for _ in 0..15 {
        let t0 = std::time::Instant::now();
        let tr = ergc::sim::erg::simulate(&prog);
        times.push(t0.elapsed().as_secs_f64());
        assert!(tr.len() > 1);
    }
    times.sort_by(f64::total_cmp);
    let med = times[times.len() / 2];
    println!("median {:.3} ms, {:.0} steps/s", med * 1e3, prog.simulate.steps as f64 / med);
}
