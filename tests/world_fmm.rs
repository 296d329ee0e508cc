//! Conformance of `actinf::world::fmm::distance` with scikit-fmm's `distance`
//! (fixtures from `scripts/gen_fmm_fixtures.py`, scikit-fmm 2025.06.23): open and
//! cluttered grids, point sources and a signed level set, isotropic and anisotropic
//! spacing, first and second order. Our marcher mirrors skfmm's update scheme, so
//! the tolerance is rounding-level: |Δ| ≤ 1e-12 m (absolute; distances are ≤ ~30).

use actinf::world::fmm::{FmmOrder, distance};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    name: String,
    rows: usize,
    cols: usize,
    dx: [f64; 2],
    order: u8,
    phi: Vec<f64>,
    mask: Vec<bool>,
    distance: Vec<Option<f64>>,
}

#[test]
fn fmm_matches_scikit_fmm() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/fmm");
    let mut n = 0;
    let mut worst = 0.0f64;
    let mut bad: Vec<String> = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let fx: Fixture = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let order = if fx.order == 1 {
            FmmOrder::First
        } else {
            FmmOrder::Second
        };
        let got = distance(&fx.phi, &fx.mask, fx.rows, fx.cols, fx.dx, order).unwrap();
        assert_eq!(got.len(), fx.distance.len());
        for (i, (g, e)) in got.iter().zip(&fx.distance).enumerate() {
            match (g, e) {
                (Some(g), Some(e)) => {
                    let d = (g - e).abs();
                    worst = worst.max(d);
                    if d > 1e-12 {
                        bad.push(format!(
                            "{} o{} cell {i}: ours {g} skfmm {e}",
                            fx.name, fx.order
                        ));
                    }
                }
                (None, None) => {}
                _ => panic!(
                    "{} o{} cell {i}: reachability differs: ours {g:?} skfmm {e:?}",
                    fx.name, fx.order
                ),
            }
        }
        n += 1;
    }
    assert_eq!(n, 10, "expected 5 cases x 2 orders");
    let mut names: Vec<&str> = bad.iter().map(|b| &b[..b.find(" cell").unwrap()]).collect();
    names.dedup();
    assert!(
        bad.is_empty(),
        "{:?} {} cells differ, first: {:?}",
        names,
        bad.len(),
        &bad[..bad.len().min(8)]
    );
    eprintln!("max |ours - skfmm| over all fixtures: {worst:e}");
}
