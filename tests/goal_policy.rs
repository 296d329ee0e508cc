//! Paper 000's learned policies end to end: demonstrations recorded from the expert with
//! the map built online, behaviour cloning, the policies driving image-goal episodes, and
//! TMFT as the route planner's policy prior `ln E` (the same agent with and without it).
#![cfg(feature = "neural")]

use actinf::agent::goal_demos::{Executor, record_demos};
use actinf::agent::goal_input::action_index;
use actinf::agent::image_goal::{DIFFICULTIES, GoalPolicy, ImageGoalSuite, run_suite};
use actinf::agent::net_nav::NetNavigator;
use actinf::agent::place_data::place_camera;
use actinf::agent::topo_nav::{PolicyPrior, TopoNavConfig, TopoNavigator};
use actinf::generative::location::TopologicalConfig;
use actinf::generative::neural::goal_net::{
    GoalNet, GoalNetConfig, GoalTrainConfig, MemoryKind, evaluate_goal_net, train_goal_net,
};
use actinf::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig};
use actinf::world::scenes::Split;
use std::sync::Arc;

fn suite(split: Split, seed: u64) -> ImageGoalSuite {
    ImageGoalSuite {
        split,
        episodes_per_difficulty: 2,
        max_steps: 60,
        camera: place_camera(&PlaceEncoderConfig::tiny()),
        ..ImageGoalSuite::paper(2, seed)
    }
}

fn encoder() -> Arc<PlaceEncoder> {
    Arc::new(PlaceEncoder::new(PlaceEncoderConfig::tiny(), 2).unwrap())
}

fn tmft_cfg(enc: &PlaceEncoder) -> GoalNetConfig {
    GoalNetConfig::tiny(MemoryKind::Tmft, enc.config().embedding_dim)
}

#[test]
fn demonstrations_follow_the_expert_and_are_deterministic() {
    let enc = encoder();
    let cfg = tmft_cfg(&enc);
    let s = suite(Split::Train, 3);
    let map = TopologicalConfig::default();
    let demos = record_demos(&s, &enc, &cfg, map, &Executor::Expert { perturb: 0.0 }).unwrap();
    assert_eq!(demos.len(), 6);
    assert_eq!(
        demos,
        record_demos(&s, &enc, &cfg, map, &Executor::Expert { perturb: 0.0 }).unwrap()
    );
    // without perturbation the executed actions are the labels: the expert's episodes
    let expert = run_suite(&s, || Ok(None)).unwrap();
    // demos come scene by scene, difficulty by difficulty; outcomes in episode order
    let mut in_scene_order: Vec<&actinf::agent::image_goal::EpisodeOutcome> = Vec::new();
    for &k in &s.scenes {
        for &d in &DIFFICULTIES {
            in_scene_order.extend(
                expert
                    .iter()
                    .filter(|o| o.episode.scene == k && o.episode.difficulty == d),
            );
        }
    }
    for (d, o) in demos.iter().zip(in_scene_order) {
        d.check(&cfg).unwrap();
        // one labelled step per expert move (the protocol's closing STOP is not one)
        assert!(o.success);
        assert_eq!(d.steps.len() + 1, o.steps);
        for (t, step) in d.steps.iter().enumerate().skip(1) {
            assert_eq!(step.prev_action, d.actions[t - 1] + 1, "executed = label");
        }
        assert!(d.scores.iter().all(|s| (0.0..=1.0).contains(s)));
        // the last step lies within 1.25 m of the goal: s* ≥ 1 − 1.25/3
        assert!(*d.scores.last().unwrap() > 0.58, "{:?}", d.scores);
        // the map grows along the episode and is never empty
        let nodes: Vec<usize> = d
            .steps
            .iter()
            .map(|x| x.node_count(cfg.embedding_dim))
            .collect();
        assert!(
            nodes[0] == 1 && nodes.windows(2).all(|w| w[1] + 1 >= w[0]),
            "{nodes:?}"
        );
    }
    // perturbed demonstrations execute other actions sometimes, labels stay the expert's
    let perturbed = record_demos(&s, &enc, &cfg, map, &Executor::Expert { perturb: 0.5 }).unwrap();
    let deviations: usize = perturbed
        .iter()
        .map(|d| {
            d.steps
                .iter()
                .skip(1)
                .zip(&d.actions)
                .filter(|(st, a)| st.prev_action != **a + 1)
                .count()
        })
        .sum();
    assert!(deviations > 0);
    assert!(record_demos(&s, &enc, &cfg, map, &Executor::Expert { perturb: 1.5 }).is_err());
    assert_eq!(
        action_index(actinf::world::robot::DiscreteAction::Stop),
        None
    );
}

#[test]
fn cloned_policies_drive_episodes_and_tmft_is_the_planners_prior() {
    let enc = encoder();
    let cfg = tmft_cfg(&enc);
    let map = TopologicalConfig::default();
    let demos = record_demos(
        &suite(Split::Train, 4),
        &enc,
        &cfg,
        map,
        &Executor::Expert { perturb: 0.2 },
    )
    .unwrap();
    let net = GoalNet::new(cfg.clone(), 5).unwrap();
    let before = evaluate_goal_net(&net, &demos).unwrap();
    let tc = GoalTrainConfig {
        steps: 60,
        batch: 4,
        lr: 3e-3,
        ..GoalTrainConfig::default()
    };
    train_goal_net(&net, &demos, &tc).unwrap();
    let after = evaluate_goal_net(&net, &demos).unwrap();
    assert!(
        after.cross_entropy < before.cross_entropy,
        "{before:?} → {after:?}"
    );
    let net = Arc::new(net);
    // DAgger: with the learner executing every action the recording follows the learner's
    // own episodes, labelled by the expert
    let train_suite = suite(Split::Train, 4);
    let dagger = record_demos(
        &train_suite,
        &enc,
        &cfg,
        map,
        &Executor::Learner {
            net: net.clone(),
            share: 1.0,
        },
    )
    .unwrap();
    let own = run_suite(&train_suite, || {
        Ok(Some(Box::new(NetNavigator::new(
            net.clone(),
            enc.clone(),
            train_suite.camera,
            map,
        )?) as Box<dyn GoalPolicy>))
    })
    .unwrap();
    let moves: usize = own.iter().map(|o| o.steps - usize::from(o.success)).sum();
    assert_eq!(dagger.iter().map(|d| d.steps.len()).sum::<usize>(), moves);
    let test = suite(Split::Test, 6);
    let policy = || NetNavigator::new(net.clone(), enc.clone(), test.camera, map).unwrap();
    let alone = run_suite(&test, || {
        Ok(Some(Box::new(policy()) as Box<dyn GoalPolicy>))
    })
    .unwrap();
    assert_eq!(
        alone,
        run_suite(&test, || Ok(
            Some(Box::new(policy()) as Box<dyn GoalPolicy>)
        ))
        .unwrap()
    );
    // an untrained F_sim finds every view alike: never take one for the goal, so the
    // planner explores, where the prior may act
    let explorer = TopoNavConfig {
        goal_threshold: 1.01,
        node_goal_threshold: 1.01,
        ..TopoNavConfig::default()
    };
    let nav = |cost: Option<f64>| {
        run_suite(&test, || {
            let n = TopoNavigator::new(explorer, enc.clone(), test.camera)?;
            Ok(Some(Box::new(match cost {
                None => n,
                Some(c) => n.with_prior(PolicyPrior {
                    policy: policy(),
                    deviation_cost: c,
                })?,
            }) as Box<dyn GoalPolicy>))
        })
        .unwrap()
    };
    // a prior that may never override the planner leaves the agent as it was; one that
    // costs nothing to follow while exploring changes what it does
    assert_eq!(nav(None), nav(Some(1e9)));
    assert_ne!(nav(Some(0.0)), nav(None));
    let n = TopoNavigator::new(TopoNavConfig::default(), enc.clone(), test.camera).unwrap();
    assert!(
        n.with_prior(PolicyPrior {
            policy: policy(),
            deviation_cost: -1.0
        })
        .is_err()
    );
}
