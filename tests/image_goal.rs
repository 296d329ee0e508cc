//! The image-goal benchmark protocol: deterministic episodes in the difficulty ranges, the
//! expert's upper bound, a map-based navigator that runs reproducibly, and the table.
#![cfg(feature = "neural")]

use actinf::agent::image_goal::{GoalPolicy, ImageGoalSuite, run_suite};
use actinf::agent::image_goal_table::{markdown_table, summarise};
use actinf::agent::place_data::place_camera;
use actinf::agent::topo_nav::{TopoNavConfig, TopoNavigator};
use actinf::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig};
use std::sync::Arc;

fn suite() -> ImageGoalSuite {
    ImageGoalSuite {
        episodes_per_difficulty: 2,
        camera: place_camera(&PlaceEncoderConfig::tiny()),
        ..ImageGoalSuite::paper(2, 7)
    }
}

#[test]
fn episodes_are_deterministic_and_in_range() {
    let s = suite();
    let eps = s.episodes().unwrap();
    assert_eq!(eps.len(), 6);
    assert_eq!(eps, s.episodes().unwrap());
    for e in &eps {
        let (lo, hi) = e.difficulty.range();
        assert!(e.episode.geodesic >= lo && e.episode.geodesic < hi, "{e:?}");
    }
    let other = ImageGoalSuite { seed: 8, ..s };
    assert_ne!(other.episodes().unwrap(), eps);
}

#[test]
fn expert_reaches_every_goal_and_the_navigator_is_reproducible() {
    let s = suite();
    let expert = run_suite(&s, || Ok(None)).unwrap();
    assert_eq!(expert.len(), 6);
    for o in &expert {
        assert!(o.success, "{o:?}");
        assert_eq!(o.dts, 0.0);
        assert!(o.spl > 0.5 && o.spl <= 1.0, "{o:?}");
        assert!(o.steps <= s.max_steps);
    }
    let enc = Arc::new(PlaceEncoder::new(PlaceEncoderConfig::tiny(), 2).unwrap());
    let make = || {
        Ok(Some(Box::new(TopoNavigator::new(
            TopoNavConfig::default(),
            enc.clone(),
            s.camera,
        )?) as Box<dyn GoalPolicy>))
    };
    let a = run_suite(&s, make).unwrap();
    let b = run_suite(&s, make).unwrap();
    assert_eq!(a, b);
    for o in &a {
        assert!(o.steps <= s.max_steps);
        assert!(
            o.success || o.steps == s.max_steps,
            "a failure runs to the limit: {o:?}"
        );
        assert!(o.dts >= 0.0 && o.spl <= 1.0);
    }
    let (per, total) = summarise(&expert);
    assert_eq!(total.sr.mean, 1.0);
    assert!(per.iter().all(|g| g.n == 2));
    let table = markdown_table(&[("expert".into(), expert), ("navigator".into(), a)]);
    assert_eq!(table.lines().count(), 4);
    assert!(table.contains("| expert | 100.0%"));
    // A camera the encoder does not take is refused.
    let wrong = actinf::world::camera::CameraConfig::default();
    assert!(TopoNavigator::new(TopoNavConfig::default(), enc, wrong).is_err());
}

#[test]
fn a_goal_reached_on_the_last_allowed_move_is_a_success() {
    let s = ImageGoalSuite {
        max_steps: 300,
        ..suite()
    };
    let first = run_suite(&s, || Ok(None)).unwrap()[0];
    let moves = first.steps - 1; // the closing STOP is not a move
    let exact = ImageGoalSuite {
        max_steps: moves,
        ..s.clone()
    };
    let o = run_suite(&exact, || Ok(None)).unwrap()[0];
    assert!(o.success, "{o:?}");
    assert_eq!(o.steps, first.steps);
    let short = ImageGoalSuite {
        max_steps: moves - 1,
        ..s
    };
    let o = run_suite(&short, || Ok(None)).unwrap()[0];
    assert!(!o.success);
    assert_eq!(o.steps, moves - 1);
}
