//! Paper 000's map built online along a drive: frames, odometry and truth stay in step,
//! the audit of wrong edges is consistent with noise-free odometry, and a drive is
//! reproducible from its seed.
#![cfg(feature = "neural")]

use actinf::agent::map_audit::{WrongEdge, audit_edges};
use actinf::agent::map_drive::{MapDriveConfig, embedded_drive};
use actinf::generative::location::{LocationModel, TopologicalConfig};
use actinf::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig};
use actinf::world::robot::NoiseConfig;
use actinf::world::scenes::{Split, apartment};

#[test]
fn drive_builds_an_audited_map_reproducibly() {
    let scene = apartment(Split::Test, 2).unwrap();
    let enc = PlaceEncoder::new(PlaceEncoderConfig::tiny(), 1).unwrap();
    let cfg = MapDriveConfig {
        steps: 120,
        noise: NoiseConfig::default(),
        seed: 4,
        ..MapDriveConfig::default()
    };
    let drive = embedded_drive(&scene, &enc, &cfg).unwrap();
    assert_eq!(drive.embeddings.len(), cfg.steps + 1);
    assert_eq!(drive.poses.len(), drive.odometry.len());
    assert_eq!(drive.trajectory.len(), cfg.steps + 1);

    // A perfect place code (the true 1 m cell and 90° heading sector, one-hot) instead of
    // F_sim: with noise-free odometry no edge can be longer than d_th in truth, and every
    // node's odometry position is as far from the origin as its true one from the start.
    let mut perfect = drive.clone();
    let start = drive.poses[0];
    for (h, p) in perfect.embeddings.iter_mut().zip(&drive.poses) {
        let cell = |v: f64| (v.floor() as i64).rem_euclid(16) as usize;
        let sector = ((p.theta + std::f64::consts::PI) / std::f64::consts::FRAC_PI_2) as usize % 4;
        *h = vec![0.0; 16 * 16 * 4];
        h[(cell(p.x) * 16 + cell(p.y)) * 4 + sector] = 1.0;
    }
    let m = perfect.build_map(TopologicalConfig::default()).unwrap();
    assert!(m.map().len() > 3, "{} nodes", m.map().len());
    let audit = audit_edges(m.map(), m.truth(), &scene);
    assert!(audit.edges > 0);
    assert!(
        audit.wrong.iter().all(|w| w.2 != WrongEdge::TooLong),
        "{audit:?}"
    );
    for i in 0..m.map().len() {
        let truth = m
            .truth()
            .position(i)
            .expect("every node has a true position");
        let l = m.map().node(i).unwrap().pose;
        let d = (start.position() - truth).norm();
        let dl = (l[0] * l[0] + l[1] * l[1]).sqrt();
        assert!(
            (d - dl).abs() < 1e-6,
            "node {i}: odometry {dl} vs truth {d}"
        );
    }

    // Same seed, same drive; another seed, another drive.
    let again = embedded_drive(&scene, &enc, &cfg).unwrap();
    assert_eq!(again.embeddings, drive.embeddings);
    assert_eq!(again.poses, drive.poses);
    let other = embedded_drive(
        &scene,
        &enc,
        &MapDriveConfig {
            seed: 5,
            ..cfg.clone()
        },
    )
    .unwrap();
    assert_ne!(other.poses, drive.poses);
}
