//! RK4's step against the plant (`flexarm_sim::step_check`): the stable bound against the closed
//! form of a spring-mass oscillator, every shipped scenario within its bound, the refusal naming
//! `h` and the bound, the override, and the run the override allows blowing up.

use flexarm_sim::step_check::rk4_stable_step;

/// On one flexible link on a hub, hub locked (a pure spring-mass mode omega), RK4's bound is
/// 2 sqrt(2) / omega, the point where |R(i h omega)| = 1; with the hub free the loop has the same
/// structure with the free mode's omega.
#[test]
fn the_bound_is_rk4s_on_an_oscillator() {
    use flexarm_model::beam::BeamRule;
    let m = flexarm_model::generate::beam_on_hub(1, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.0, 0.0).unwrap();
    let x = nalgebra::DVector::zeros(m.nv());
    let (h, fastest) = rk4_stable_step(&m, &x);
    let hz = flexarm_timescale::modes::modes(&m, &x, flexarm_timescale::modes::Joints::Free).unwrap();
    let omega = hz.omega.iter().copied().fold(0.0, f64::max);
    assert!((fastest - omega).abs() < 1e-6 * omega, "{fastest} vs {omega}");
    let want = 2.0 * 2f64.sqrt() / omega;
    assert!((h - want).abs() < 1e-9 * want, "{h} vs {want}");
}

#[test]
fn every_shipped_scenario_is_within_its_bound_and_a_doubled_step_is_refused_or_allowed() {
    let dir = crate::sim::scenario_path("noncollocated").parent().unwrap().to_path_buf();
    let mut checked = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            flexarm_sim::Case::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            checked += 1;
        }
    }
    assert!(checked >= 60);
    // The eight-segment tube PUMA at twice its step: refused, naming h and the bound.
    let path = crate::sim::scenario_path("puma560_tubes_pd_servo_fine");
    let text = std::fs::read_to_string(&path).unwrap();
    let (sc, _) = flexarm_sim::Scenario::load(&path).unwrap();
    let doubled = flexarm_sim::edit::apply(&text, "h", &format!("{:?}", 2.0 * sc.h)).unwrap();
    let doubled = flexarm_sim::edit::apply(&doubled, "T", &format!("{:?}", sc.T)).unwrap();
    let Err(e) = flexarm_sim::Case::load_str(&doubled, &path) else { panic!("an unstable step was accepted") };
    let e = e.to_string();
    assert!(e.contains("`h`") || e.contains("h:") || e.contains(" h "), "{e}");
    assert!(e.contains("RK4's stable step") && e.contains("allow_unstable_step"), "{e}");
    // Allowed: it runs, and the errors grow far beyond the stable run's.
    let allowed = flexarm_sim::edit::apply(&doubled, "allow_unstable_step", "true").unwrap();
    let mut case = flexarm_sim::Case::load_str(&allowed, &path).unwrap();
    assert!(case.scenario().allow_unstable_step);
    let tr = case.run().unwrap();
    let base = flexarm_sim::Case::load(&path).unwrap().run().unwrap();
    let err = |tr: &flexarm_sim::Trace| {
        flexarm_sim::RunMetrics::of(tr, &sc.trajectory, flexarm_model::TaskSpace::PositionYawPitchRoll).max_pos_err_m
    };
    println!("tube PUMA: stable h {:.2e} s error {:.3e} m; doubled {:.3e} m", sc.h, err(&base), err(&tr));
    assert!(tr.divergence.is_some() || err(&tr) > 10.0 * err(&base));
}
