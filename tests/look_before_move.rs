//! The epistemic point mass (examples/look_before_move.rs) first reduces its
//! uncertainty at the beacon and then reaches the goal at least as well as the
//! pragmatic agent.

#[path = "../examples/common/look_before_move.rs"]
mod look_before_move;

use look_before_move::{PragmaticOnly, full_efe, run};

#[test]
fn the_epistemic_agent_looks_first_and_still_reaches_the_goal() {
    let episodes = 20;
    let (mut full, mut prag) = (Vec::new(), Vec::new());
    for seed in 0..episodes {
        full.push(run(full_efe().unwrap(), seed).unwrap());
        prag.push(run(PragmaticOnly(full_efe().unwrap()), seed).unwrap());
    }
    let mean = |eps: &[look_before_move::Episode],
                f: &dyn Fn(&look_before_move::Episode) -> f64| {
        eps.iter().map(f).sum::<f64>() / eps.len() as f64
    };
    let near = |e: &look_before_move::Episode| e.closest_to_beacon;
    let err = |e: &look_before_move::Episode| e.final_error;
    let berr = |e: &look_before_move::Episode| e.belief_error;
    // It goes to look: a clearly closer approach to the beacon.
    assert!(
        mean(&full, &near) < mean(&prag, &near) - 0.3,
        "closest to beacon: full {:.3}, pragmatic {:.3}",
        mean(&full, &near),
        mean(&prag, &near)
    );
    // ... knows better where it is at the end ...
    assert!(mean(&full, &berr) < mean(&prag, &berr), "belief errors");
    // ... and ends at least as close to the goal, with no episode parked at the beacon.
    assert!(
        mean(&full, &err) <= mean(&prag, &err),
        "final error: full {:.3}, pragmatic {:.3}",
        mean(&full, &err),
        mean(&prag, &err)
    );
    assert!(
        full.iter().all(|e| e.final_error < 1.0),
        "an episode did not reach the goal"
    );
}
