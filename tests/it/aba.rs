//! ABA's pick by size and its allocation-freedom (the counting allocator lives in this binary); ABA
//! against CRBA + Cholesky is tested in `crates/flexarm-dynamics/src/tests/aba.rs`.

use crate::common::*;
use flexarm_dynamics::{self as dy, Data, ForwardAlgorithm};
use flexarm_model::{beam::BeamRule, generate, sample};

#[test]
fn forward_dynamics_with_picks_by_size_and_allocates_nothing() {
    let small = sample::bodur_sezer_2link();
    let big = generate::beam_on_hub(32, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap();
    assert!(small.nv() < ForwardAlgorithm::CROSSOVER && big.nv() >= ForwardAlgorithm::CROSSOVER);
    for m in [&small, &big] {
        let mut d = Data::<f64>::new(m);
        let (x, v, u) = (pseudo_random(1, m.nv(), 0.5), pseudo_random(2, m.nv(), 0.5), pseudo_random(3, m.n(), 1.0));
        let auto = dy::forward_dynamics_with(m, &mut d, &x, &v, &u, ForwardAlgorithm::Auto).clone();
        let crba = dy::forward_dynamics_with(m, &mut d, &x, &v, &u, ForwardAlgorithm::Crba).clone();
        assert!((&auto - &crba).amax() < 1e-9 * (1.0 + crba.amax()));
        let (count, _) = crate::alloc::allocations(|| {
            dy::aba(m, &mut d, &x, &v, &u);
        });
        assert_eq!(count, 0, "ABA allocates nothing");
    }
}
