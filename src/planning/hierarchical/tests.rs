use super::*;
use crate::Error;
use crate::generative::GenerativeModel;
use crate::generative::location::{ExperienceConfig, ExperienceMap, LocationModel, StatePose};
use crate::generative::pose::{PoseCellConfig, ViewConfig, ViewMemory};
use crate::generative::with_pose::{NoState, PoseGaussian, StatePoseBelief, WithPose};
use crate::geometry::Pose2;
use crate::inference::path_integration::PathIntegrator;
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, Planner, PolicyEvaluator};
use std::f64::consts::{FRAC_PI_2, TAU};

const DT: f64 = 0.5;

/// An L-shaped corridor: 5 places along +x, then 4 along +y, 2 cells apart,
/// every place looking the same (one latent state for all: pure aliasing).
fn corridor() -> ExperienceMap {
    let cfg = ExperienceConfig {
        pose_threshold: 1.0,
        pose_periods: [None, None, Some(36.0)],
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    let mut poses = Vec::new();
    for i in 0..5 {
        poses.push([2.0 * i as f64, 0.0, 0.0]);
    }
    for j in 1..5 {
        poses.push([8.0, 2.0 * j as f64, 9.0]);
    }
    let mut prev = Pose2::new(0.0, 0.0, 0.0);
    for p in poses {
        let here = Pose2::new(p[0], p[1], p[2] * TAU / 36.0);
        map.learn(
            &StatePose {
                state: vec![1.0, 0.0],
                pose: p,
            },
            &here.relative_to(&prev),
        )
        .unwrap();
        prev = here;
    }
    assert_eq!(map.len(), 9);
    map
}

fn arcs(h: usize) -> Vec<ActionPlan<[f64; 2]>> {
    [[1.0, 0.0], [0.3, 0.8], [0.3, -0.8]]
        .iter()
        .map(|a| ActionPlan::repeat(*a, h).unwrap())
        .collect()
}

fn pose_low() -> WithPose<NoState> {
    WithPose::new(NoState, DT, 1.0, 36.0, [0.01, 0.01, 0.01])
}

/// Drives the true pose with the agent's actions (perfect odometry) until the
/// goal; returns the locations at which high-level steps ended and the steps.
fn drive<V>(
    agent: &mut HierarchicalAgent<WithPose<NoState>, ExperienceMap, V>,
    start: [f64; 3],
    max_steps: usize,
) -> (Vec<usize>, usize, [f64; 3])
where
    V: PolicyEvaluator<WithPose<NoState>, Policy = ActionPlan<[f64; 2]>>
        + GoalConditioned<StatePose>
        + Sync,
{
    let low = pose_low();
    let mut p = PoseGaussian::new(start, [0.01; 3]).unwrap();
    let mut reached = Vec::new();
    for t in 0..max_steps {
        let belief = StatePoseBelief { state: (), pose: p };
        let ev = StatePose {
            state: vec![1.0, 0.0],
            pose: p.mean,
        };
        let s = agent.step(&belief, &ev).unwrap();
        if s.reached_next {
            reached.push(s.location);
        }
        if s.at_goal {
            return (reached, t, p.mean);
        }
        let a = s.action.unwrap();
        p = low.predict_pose(&p, &a);
        p.var = [0.01; 3];
    }
    panic!("goal not reached in {max_steps} steps; at {:?}", p.mean);
}

#[test]
fn pose_only_agent_follows_the_route_round_the_corner() {
    let map = corridor();
    let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
    let mut agent = HierarchicalAgent::new(
        pose_low(),
        map,
        Planner::new(eval),
        arcs(6),
        NavigatorConfig::default(),
    )
    .unwrap();
    agent.set_goal(8).unwrap();
    let (reached, steps, end) = drive(&mut agent, [0.0, 0.0, 0.0], 120);
    // every high-level step ended at the next location of the route, in order
    assert_eq!(reached, (1..=8).collect::<Vec<_>>());
    // ≈ 16 cells of path at 0.5 cells per step, plus the turn
    assert!(steps < 60, "{steps} steps");
    // arrival = the goal is the most probable location: past the half-way
    // point (1 cell) from the previous place, within one 0.5-cell step
    let g = agent.high().expected_evidence(8).unwrap().pose;
    assert!((end[0] - g[0]).hypot(end[1] - g[1]) < 1.5, "{end:?}");
}

#[test]
fn agent_goes_back_along_the_corridor_from_the_far_end() {
    let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
    let mut agent = HierarchicalAgent::new(
        pose_low(),
        corridor(),
        Planner::new(eval),
        arcs(6),
        NavigatorConfig::default(),
    )
    .unwrap();
    agent.set_goal(0).unwrap();
    // start at the last place facing away from the goal (+y)
    let (mut reached, steps, end) = drive(&mut agent, [8.0, 8.0, 9.0], 200);
    // it turns round first, and may re-enter the corner place while turning
    // the corner; the high-level steps still follow the route in order
    reached.dedup();
    assert_eq!(reached, (0..8).rev().collect::<Vec<_>>());
    assert!(steps < 120, "{steps} steps");
    assert!(end[0].hypot(end[1]) < 1.5, "{end:?}");
}

/// A state model whose latent is the metric position `(x, y)` plus the heading,
/// with an evaluator scoring `Σ_τ ‖(x, y)_τ − goal‖²/2` (a unit-variance KL).
#[derive(Clone, Copy)]
struct PositionState;

impl GenerativeModel for PositionState {
    type State = [f64; 3];
    type Observation = [f64; 3];
    type Action = [f64; 2];
    type Belief = [f64; 3];
    type ObservationBelief = [f64; 3];
    fn prior(&self) -> [f64; 3] {
        [0.0; 3]
    }
    fn predict(&self, b: &[f64; 3], a: &[f64; 2]) -> crate::Result<[f64; 3]> {
        let th = b[2] + a[1] * DT;
        Ok([b[0] + a[0] * DT * th.cos(), b[1] + a[0] * DT * th.sin(), th])
    }
    fn predict_observation(&self, b: &[f64; 3]) -> crate::Result<[f64; 3]> {
        Ok(*b)
    }
}

#[derive(Default)]
struct PositionRisk {
    goal: Option<Vec<f64>>,
}

impl PolicyEvaluator<PositionState> for PositionRisk {
    type Policy = ActionPlan<[f64; 2]>;
    fn evaluate(
        &self,
        m: &PositionState,
        b: &[f64; 3],
        p: &Self::Policy,
        _: u64,
    ) -> crate::Result<Efe> {
        let g = self.goal.as_ref().expect("goal set");
        let mut s = *b;
        let mut risk = 0.0;
        for a in p.actions() {
            s = m.predict(&s, a)?;
            risk += 0.5 * ((s[0] - g[0]).powi(2) + (s[1] - g[1]).powi(2));
        }
        Ok(Efe::from_terms(-risk, 0.0, 0.0, 0.0))
    }
}

impl GoalConditioned<[f64]> for PositionRisk {
    fn set_goal(&mut self, g: &[f64]) -> crate::Result<()> {
        self.goal = Some(g.to_vec());
        Ok(())
    }
}

#[test]
fn state_goal_alone_drives_the_lower_level() {
    // nodes store the metric position as their "latent state"; the pose term
    // is switched off, so only the state preference handed down can steer
    let cfg = ExperienceConfig {
        state_threshold: 1e-6,
        pose_threshold: 1.0,
        pose_periods: [None, None, None],
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    let places = [[1.0, 0.0], [3.0, 0.0], [5.0, 0.0], [5.0, 2.0], [5.0, 4.0]];
    let mut prev = Pose2::new(1.0, 0.0, 0.0);
    for p in places {
        let here = Pose2::new(p[0], p[1], 0.0);
        map.learn(
            &StatePose {
                state: vec![p[0], p[1]],
                pose: [p[0], p[1], 0.0],
            },
            &here.relative_to(&prev),
        )
        .unwrap();
        prev = here;
    }
    assert_eq!(map.len(), 5);
    let low = WithPose::new(PositionState, DT, 1.0, TAU, [0.0; 3]);
    let mut eval = PoseGoalEvaluator::new(PositionRisk::default(), 1.0);
    eval.pose_weight = 0.0;
    let mut agent = HierarchicalAgent::new(
        low.clone(),
        map,
        Planner::new(eval),
        arcs(4),
        NavigatorConfig::default(),
    )
    .unwrap();
    agent.set_goal(4).unwrap();
    let mut s = [1.0, 0.0, 0.0];
    let mut reached = Vec::new();
    for _ in 0..100 {
        let belief = StatePoseBelief {
            state: s,
            pose: PoseGaussian::new(s, [1.0; 3]).unwrap(),
        };
        let ev = StatePose {
            state: vec![s[0], s[1]],
            pose: [s[0], s[1], 0.0],
        };
        let st = agent.step(&belief, &ev).unwrap();
        if st.reached_next {
            reached.push(st.location);
        }
        if st.at_goal {
            break;
        }
        // the pose term is off: every G is the inner state risk
        let risk = agent
            .planner()
            .evaluator
            .inner
            .evaluate(&PositionState, &s, &agent.policies()[0], 0)
            .unwrap()
            .risk;
        assert!((st.efe[0].risk - risk).abs() < 1e-12);
        s = low.inner.predict(&s, &st.action.unwrap()).unwrap();
    }
    assert_eq!(reached, vec![1, 2, 3, 4]);
}

#[test]
fn pose_dynamics_match_the_closed_form_of_eq_14() {
    let m = WithPose::new(NoState, 0.2, 0.5, 36.0, [0.1, 0.2, 0.3]);
    let (v, w, k) = (0.4, 0.7, 9);
    let mut p = PoseGaussian::new([3.0, -2.0, 4.0], [1.0; 3]).unwrap();
    for _ in 0..k {
        p = m.predict_pose(&p, &[v, w]);
    }
    // θ_i = θ0 + i α, x = x0 + (vΔt/c) Σ_{i=1..k} cos θ_i  (eq. 14, θ updated first)
    let th0 = 4.0 * TAU / 36.0;
    let a = w * 0.2;
    let amp = (k as f64 * a / 2.0).sin() / (a / 2.0).sin() * v * 0.2 / 0.5;
    let mid = th0 + (k as f64 + 1.0) * a / 2.0;
    assert!((p.mean[0] - (3.0 + amp * mid.cos())).abs() < 1e-12);
    assert!((p.mean[1] - (-2.0 + amp * mid.sin())).abs() < 1e-12);
    let th = (th0 + k as f64 * a) * 36.0 / TAU;
    assert!((p.mean[2] - th).abs() < 1e-12);
    for (j, q) in [0.1, 0.2, 0.3].iter().enumerate() {
        assert!((p.var[j] - (1.0 + k as f64 * q)).abs() < 1e-12);
    }
    // the composed model predicts the same pose
    let b = StatePoseBelief {
        state: (),
        pose: PoseGaussian::new([3.0, -2.0, 4.0], [1.0; 3]).unwrap(),
    };
    let b1 = m.predict(&b, &[v, w]).unwrap();
    assert_eq!(b1.pose, m.predict_pose(&b.pose, &[v, w]));
    assert!(m.predict(&b, &[f64::NAN, 0.0]).is_err());
}

#[test]
fn pose_term_ledger_is_the_closed_form_kl_and_stays_consistent() {
    let m = WithPose::new(NoState, 1.0, 1.0, 36.0, [0.5, 0.5, 0.5]);
    let mut eval = PoseGoalEvaluator::new(PoseOnly, 2.0);
    eval.pose_weight = 3.0;
    eval.goal_var[2] = 400.0;
    eval.set_goal(&StatePose {
        state: vec![1.0],
        pose: [4.0, 0.0, 35.0],
    })
    .unwrap();
    let b = StatePoseBelief {
        state: (),
        pose: PoseGaussian::new([0.0, 0.0, 0.0], [0.5; 3]).unwrap(),
    };
    let pol = ActionPlan::repeat([1.0, 0.0], 1).unwrap();
    let e = eval.evaluate(&m, &b, &pol, 0).unwrap();
    e.check_consistency(1e-12).unwrap();
    // after one step: mean (1, 0, 0), var 1; goal (4, 0, 35) with var (4, 4, 400);
    // heading difference 1 cell the short way round
    let kl = |d: f64, v: f64, gv: f64| 0.5 * ((gv / v).ln() + (v + d * d) / gv - 1.0);
    let expect = 3.0 * (kl(3.0, 1.0, 4.0) + kl(0.0, 1.0, 4.0) + kl(1.0, 1.0, 400.0));
    assert!((e.risk - expect).abs() < 1e-12, "{} vs {expect}", e.risk);
    assert!((e.total() - expect).abs() < 1e-12);
    // a bad preferred variance is a typed error
    eval.goal_var[1] = 0.0;
    assert!(matches!(
        eval.evaluate(&m, &b, &pol, 0),
        Err(Error::InvalidValue { .. })
    ));
}

/// A pose-only belief and corridor evidence, both exactly at `p`.
fn at(p: [f64; 3]) -> (StatePoseBelief<()>, StatePose) {
    (
        StatePoseBelief {
            state: (),
            pose: PoseGaussian::new(p, [0.01; 3]).unwrap(),
        },
        StatePose {
            state: vec![1.0, 0.0],
            pose: p,
        },
    )
}

#[test]
fn relocalising_elsewhere_replans_from_there() {
    let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
    let mut agent = HierarchicalAgent::new(
        pose_low(),
        corridor(),
        Planner::new(eval),
        arcs(3),
        NavigatorConfig::default(),
    )
    .unwrap();
    assert!(
        agent
            .step(
                &StatePoseBelief {
                    state: (),
                    pose: PoseGaussian::new([0.0; 3], [1.0; 3]).unwrap()
                },
                &StatePose {
                    state: vec![1.0, 0.0],
                    pose: [0.0; 3]
                }
            )
            .is_err(),
        "no goal set"
    );
    agent.set_goal(4).unwrap();
    let (b, e) = at([0.0, 0.0, 0.0]);
    let s = agent.step(&b, &e).unwrap();
    assert!(s.replanned && s.location == 0);
    assert_eq!(s.route.unwrap().locations, vec![0, 1, 2, 3, 4]);
    let s = agent.step(&b, &e).unwrap();
    assert!(!s.replanned);
    // the evidence now sits exactly on place 7 (kidnapped robot): the agent
    // relocalises despite the dynamics prior and re-plans back round the corner
    let (b, e) = at([8.0, 6.0, 9.0]);
    let s = agent.step(&b, &e).unwrap();
    assert_eq!(s.location, 7);
    assert!(s.replanned && !s.reached_next);
    assert_eq!(s.route.unwrap().locations, vec![7, 6, 5, 4]);
    // replanned at the latest every `replan_every` steps
    let n = NavigatorConfig::default().replan_every;
    let replans = (0..n)
        .filter(|_| agent.step(&b, &e).unwrap().replanned)
        .count();
    assert_eq!(replans, 1);
}

#[test]
fn bad_navigator_configuration_is_refused() {
    let mk = |cfg: NavigatorConfig, pols: Vec<ActionPlan<[f64; 2]>>| {
        HierarchicalAgent::new(
            pose_low(),
            corridor(),
            Planner::new(PoseGoalEvaluator::new(PoseOnly, 1.0)),
            pols,
            cfg,
        )
        .map(|_| ())
    };
    assert!(mk(NavigatorConfig::default(), vec![]).is_err());
    let c = NavigatorConfig {
        replan_every: 0,
        ..NavigatorConfig::default()
    };
    assert!(mk(c, arcs(2)).is_err());
    let c = NavigatorConfig {
        relocalise: 0.0,
        ..NavigatorConfig::default()
    };
    assert!(mk(c, arcs(2)).is_err());
    let mut a = HierarchicalAgent::new(
        pose_low(),
        corridor(),
        Planner::new(PoseGoalEvaluator::new(PoseOnly, 1.0)),
        arcs(2),
        NavigatorConfig::default(),
    )
    .unwrap();
    assert!(matches!(a.set_goal(9), Err(Error::OutOfRange { .. })));
}

#[test]
fn path_integrator_injects_at_revisited_views_only_when_enabled() {
    let cells = PoseCellConfig {
        dims: [21, 21, 12],
        ..PoseCellConfig::default()
    };
    let views = ViewConfig {
        recent_guard: 2,
        ..ViewConfig::default()
    };
    let mut with = PathIntegrator::new(cells.clone(), Some(views), 0.5).unwrap();
    let mut without = PathIntegrator::new(cells, None, 0.5).unwrap();
    let state = |i: usize| {
        let mut s = vec![0.05; 6];
        s[i % 6] = 1.0;
        s
    };
    let step = Pose2::new(0.5, 0.0, 0.0);
    let mut injected = 0;
    for i in 0..12 {
        let a = with.frame(&state(i), &step).unwrap();
        let b = without.frame(&state(i), &step).unwrap();
        assert!(b.view.is_none());
        let m = a.view.unwrap();
        assert_eq!(m.created, i < 6, "frame {i}");
        if m.injection.is_some() {
            injected += 1;
        }
        // the evidence is the latent state and the decoded packet centre
        assert_eq!(a.evidence.state, state(i));
        assert_eq!(a.evidence.pose, a.pose.cell_pose);
        if i < 6 {
            assert_eq!(a.evidence.pose, b.evidence.pose, "no view matched yet");
        }
    }
    // views 0–3 inject on their revisit; 4 and 5 are among the 2 newest
    assert_eq!(injected, 4);
    assert_eq!(with.views().unwrap().views().len(), 6);
    assert!(with.view_memory_bytes() > 6 * 6 * 8);
    // bad input is refused
    assert!(with.frame(&[0.0; 6], &step).is_err());
    assert!(
        with.frame(&state(0), &Pose2::new(f64::NAN, 0.0, 0.0))
            .is_err()
    );
    assert!(PathIntegrator::new(PoseCellConfig::default(), None, 0.0).is_err());
    // turning on the spot: the twist keeps the sign of the motion
    let t = PathIntegrator::twist_of(&Pose2::new(-0.2, 0.0, FRAC_PI_2 * 0.1), 0.2);
    assert!((t.linear + 1.0).abs() < 1e-12 && (t.angular - FRAC_PI_2 * 0.5).abs() < 1e-12);
}

#[test]
fn pose_kl_wraps_periodic_axes_and_state_weight_zero_skips_the_state_term() {
    let a = PoseGaussian::new([1.0, 0.0, 0.0], [1.0; 3]).unwrap();
    let b = PoseGaussian::new([60.0, 0.0, 0.0], [1.0; 3]).unwrap();
    // 2 cells apart across the edge of a 61-cell cube, 59 without the wrap
    let wrapped = a.kl_to(&b, [Some(61.0), None, Some(36.0)]);
    let flat = a.kl_to(&b, [None, None, Some(36.0)]);
    assert!((wrapped - 0.5 * 4.0).abs() < 1e-12, "{wrapped}");
    assert!((flat - 0.5 * 59.0 * 59.0).abs() < 1e-9, "{flat}");
    // state weight 0: the (panicking-if-called) inner evaluator is skipped
    struct Never;
    impl PolicyEvaluator<NoState> for Never {
        type Policy = ActionPlan<[f64; 2]>;
        fn evaluate(&self, _: &NoState, _: &(), _: &Self::Policy, _: u64) -> crate::Result<Efe> {
            panic!("inner evaluator called with state weight 0")
        }
    }
    let mut eval = PoseGoalEvaluator::new(Never, 1.0);
    eval.state_weight = 0.0;
    eval.goal = Some([3.0, 0.0, 0.0]);
    let m = pose_low();
    let b = StatePoseBelief {
        state: (),
        pose: PoseGaussian::new([0.0; 3], [1.0; 3]).unwrap(),
    };
    let pol = ActionPlan::repeat([1.0, 0.0], 2).unwrap();
    let e = eval.evaluate(&m, &b, &pol, 0).unwrap();
    assert!((e.total() - eval.pose_risk(&m, &b.pose, &pol)).abs() < 1e-12);
    eval.state_weight = f64::NAN;
    assert!(eval.evaluate(&m, &b, &pol, 0).is_err());
}

#[test]
fn progress_along_the_route_ignores_flicker_back_to_an_earlier_location() {
    let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
    let mut agent = HierarchicalAgent::new(
        pose_low(),
        corridor(),
        Planner::new(eval),
        arcs(3),
        NavigatorConfig::default(),
    )
    .unwrap();
    agent.set_goal(4).unwrap();
    let (b, e) = at([0.0, 0.0, 0.0]);
    let s = agent.step(&b, &e).unwrap();
    assert_eq!(s.route.unwrap().locations, vec![0, 1, 2, 3, 4]);
    assert_eq!(s.next, Some(1));
    // localised two places further on the route: progress advances, no re-plan
    let (b, e) = at([4.0, 0.0, 0.0]);
    let s = agent.step(&b, &e).unwrap();
    assert_eq!(s.location, 2);
    assert!(!s.replanned);
    assert_eq!(s.next, Some(3));
    // localisation flickers back to place 1: the agent keeps heading for 3
    let (b, e) = at([2.0, 0.0, 0.0]);
    let s = agent.step(&b, &e).unwrap();
    assert_eq!(s.location, 1);
    assert!(!s.replanned && !s.reached_next);
    assert_eq!(s.next, Some(3));
    // reaching place 3 ends that high-level step
    let (b, e) = at([6.0, 0.0, 0.0]);
    let s = agent.step(&b, &e).unwrap();
    assert!(s.reached_next);
    assert_eq!(s.next, Some(4));
}

#[test]
fn keep_route_holds_the_route_while_enough_belief_stays_on_it() {
    // goal 3: route [0, 1, 2, 3]; the evidence then sits just past place 3
    // towards 4, so the mode (4) is off the route but Q(3) is large (the
    // route mass counts the rest of the route, from place 1 reached)
    let run = |keep: f64| {
        // flat location prior: localisation follows the evidence alone
        let cfg = NavigatorConfig {
            keep_route: keep,
            relocalise: 1.0,
            ..NavigatorConfig::default()
        };
        let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
        let mut agent =
            HierarchicalAgent::new(pose_low(), corridor(), Planner::new(eval), arcs(3), cfg)
                .unwrap();
        agent.set_goal(3).unwrap();
        let (b, e) = at([0.0, 0.0, 0.0]);
        let s = agent.step(&b, &e).unwrap();
        assert_eq!(s.route.unwrap().locations, vec![0, 1, 2, 3]);
        let (b, e) = at([2.0, 0.0, 0.0]);
        agent.step(&b, &e).unwrap();
        let (b, e) = at([7.2, 0.0, 0.0]);
        let s = agent.step(&b, &e).unwrap();
        assert_eq!(s.location, 4);
        let mass: f64 = [1, 2, 3]
            .iter()
            .map(|&l| agent.location_belief().unwrap().probs()[l])
            .sum();
        (s, mass)
    };
    let (s, mass) = run(0.0);
    assert!(s.replanned, "off the route, no hysteresis: re-plan");
    assert_eq!(s.route.unwrap().locations, vec![4, 3]);
    let (s, mass_kept) = run(mass * 0.9);
    assert!((mass - mass_kept).abs() < 1e-12);
    assert!(!s.replanned, "Q(route) = {mass:.3} ≥ keep_route: keep it");
    assert_eq!(s.route.unwrap().locations, vec![0, 1, 2, 3]);
    assert_eq!(s.next, Some(3));
    // above the mass on the route, it re-plans again
    let (s, _) = run((mass * 1.1).min(1.0));
    assert!(s.replanned);
    let bad = NavigatorConfig {
        keep_route: 1.5,
        ..NavigatorConfig::default()
    };
    let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
    assert!(
        HierarchicalAgent::new(pose_low(), corridor(), Planner::new(eval), arcs(3), bad).is_err()
    );
}

#[test]
fn injection_radius_drops_view_injections_far_from_the_packet() {
    let cells = PoseCellConfig {
        dims: [21, 21, 12],
        ..PoseCellConfig::default()
    };
    let state = |i: usize| {
        let mut s = vec![0.05; 6];
        s[i % 6] = 1.0;
        s
    };
    // 6 places 1 cell apart along x, then their views again further on: every
    // revisited view was stored ≥ 6 cells behind the packet
    let poses = |views: Option<ViewConfig>| {
        let mut integ = PathIntegrator::new(cells.clone(), views, 0.5).unwrap();
        let step = Pose2::new(1.0, 0.0, 0.0);
        (0..12)
            .map(|i| integ.frame(&state(i), &step).unwrap().pose.cell_pose)
            .collect::<Vec<_>>()
    };
    let gated = |r: f64| ViewConfig {
        recent_guard: 2,
        injection_radius: r,
        ..ViewConfig::default()
    };
    let odometry = poses(None);
    // a radius below the jump drops every injection: odometry-only path integration
    assert_eq!(poses(Some(gated(3.0))), odometry);
    // unlimited (RatSLAM), the revisits pull the packet
    assert_ne!(poses(Some(gated(f64::INFINITY))), odometry);
    assert!(
        ViewMemory::new(ViewConfig {
            injection_radius: f64::NAN,
            ..ViewConfig::default()
        })
        .is_err()
    );
}

/// The corridor map with a metric evidence distance (its pose cells are
/// unwrapped on x, y), so the lookahead rule applies, and an arrival radius.
struct Metric(ExperienceMap, f64);

impl LocationModel for Metric {
    type Evidence = StatePose;
    type Motion = Pose2;
    type View = [f64];
    fn recognise(&self, v: &[f64]) -> crate::Result<crate::belief::Categorical> {
        self.0.recognise(v)
    }
    fn revision(&self) -> u64 {
        self.0.revision()
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn current(&self) -> Option<usize> {
        self.0.current()
    }
    fn localise(&self, e: &StatePose) -> crate::Result<crate::belief::Categorical> {
        self.0.localise(e)
    }
    fn learn(
        &mut self,
        e: &StatePose,
        m: &Pose2,
    ) -> crate::Result<crate::generative::location::MapUpdate> {
        self.0.learn(e, m)
    }
    fn moves(&self, l: usize) -> crate::Result<Vec<crate::generative::location::Move>> {
        self.0.moves(l)
    }
    fn expected_evidence(&self, l: usize) -> crate::Result<StatePose> {
        self.0.expected_evidence(l)
    }
    fn ambiguity(&self, l: usize) -> crate::Result<f64> {
        self.0.ambiguity(l)
    }
    fn distance(&self, a: usize, b: usize) -> crate::Result<f64> {
        self.0.distance(a, b)
    }
    fn evidence_distance(&self, l: usize, e: &StatePose) -> crate::Result<Option<f64>> {
        let p = self.0.node(l)?.pose;
        Ok(Some((p[0] - e.pose[0]).hypot(p[1] - e.pose[1])))
    }
    fn reached(&self, l: usize, e: &StatePose) -> crate::Result<bool> {
        Ok(self.evidence_distance(l, e)?.is_some_and(|d| d < self.1))
    }
}

/// The pose-only agent on the metric corridor: lookahead 2.5, arrival
/// radius `reach`, heading for place 8.
type CorridorAgent = HierarchicalAgent<WithPose<NoState>, Metric, PoseGoalEvaluator<PoseOnly>>;

fn corridor_agent(reach: f64) -> CorridorAgent {
    let cfg = NavigatorConfig {
        lookahead: 2.5,
        ..NavigatorConfig::default()
    };
    let mut agent = HierarchicalAgent::new(
        pose_low(),
        Metric(corridor(), reach),
        Planner::new(PoseGoalEvaluator::new(PoseOnly, 1.0)),
        arcs(6),
        cfg,
    )
    .unwrap();
    agent.set_goal(8).unwrap();
    agent
}

/// One step of `agent` at pose `p` (cells), which is also the evidence.
fn step_at(agent: &mut CorridorAgent, p: [f64; 3]) -> NavStep<[f64; 2]> {
    let pose = PoseGaussian::new(p, [0.01; 3]).unwrap();
    let ev = StatePose {
        state: vec![1.0, 0.0],
        pose: pose.mean,
    };
    agent
        .step(&StatePoseBelief { state: (), pose }, &ev)
        .unwrap()
}

#[test]
fn lookahead_targets_advance_along_the_route_to_the_goal() {
    let mut agent = corridor_agent(0.5);
    let low = pose_low();
    let mut p = PoseGaussian::new([0.0, 0.0, 0.0], [0.01; 3]).unwrap();
    let mut targets = Vec::new();
    let mut arrived = false;
    for _ in 0..120 {
        let belief = StatePoseBelief { state: (), pose: p };
        let ev = StatePose {
            state: vec![1.0, 0.0],
            pose: p.mean,
        };
        let s = agent.step(&belief, &ev).unwrap();
        if s.at_goal {
            arrived = true;
            break;
        }
        // the route starts at the mode and runs through the target to the goal
        let r = s.route.as_ref().unwrap();
        assert_eq!(r.locations[1], s.next.unwrap());
        assert_eq!(*r.locations.last().unwrap(), 8);
        targets.push(s.next.unwrap());
        p = low.predict_pose(&p, &s.action.unwrap());
        p.var = [0.01; 3];
    }
    assert!(arrived, "goal not reached; at {:?}", p.mean);
    // every place looks the same, so the mode is no guide: the targets come
    // from the pose and only ever move on towards the goal
    assert!(targets.windows(2).all(|w| w[1] >= w[0]), "{targets:?}");
    assert_eq!(targets.first(), Some(&1));
    // a negative lookahead is refused
    let bad = NavigatorConfig {
        lookahead: -1.0,
        ..NavigatorConfig::default()
    };
    assert!(
        HierarchicalAgent::new(
            pose_low(),
            Metric(corridor(), 0.5),
            Planner::new(PoseGoalEvaluator::new(PoseOnly, 1.0)),
            arcs(6),
            bad
        )
        .is_err()
    );
}

#[test]
fn falling_back_from_a_short_lookahead_route_keeps_a_next_location() {
    // Regression: the lookahead rule replaced a long route by a short one but
    // kept the long route's progress, so the next step without a lookahead
    // candidate indexed past the end of the short route (a panic).
    let mut agent = corridor_agent(0.5);
    // poses in cells; the second leg of the corridor heads along θ-cell 9
    let mut step = |p: [f64; 3]| step_at(&mut agent, p);
    // 3 m south of place 2 (nothing within the lookahead): the route 2 → 8
    let s = step([4.0, -3.0, 0.0]);
    assert_eq!(s.route.unwrap().locations, vec![2, 3, 4, 5, 6, 7, 8]);
    // 3 m beside places 3 … 7 (the location filter follows the route's
    // links): still no lookahead candidate, the progress reaches place 7
    for p in [
        [6.0, -3.0, 0.0],
        [8.0, -3.0, 0.0],
        [11.0, 2.0, 9.0],
        [11.0, 4.0, 9.0],
    ] {
        step(p);
    }
    let s = step([11.0, 6.0, 9.0]);
    assert_eq!((s.location, s.next), (7, Some(8)));
    // on place 7: the lookahead rule heads for the goal, route [7, 8]
    let s = step([8.0, 6.0, 9.0]);
    assert_eq!(s.route.unwrap().locations, vec![7, 8]);
    // 4 m beside place 7 (beyond the target's hold of 1.5 × the lookahead):
    // the fallback continues on the short route
    let s = step([12.0, 6.0, 9.0]);
    assert_eq!(s.next, Some(8));
    assert_eq!(*s.route.unwrap().locations.last().unwrap(), 8);
}

#[test]
fn the_lookahead_target_skips_every_location_already_reached() {
    // Regression: when the best candidate was reached, the target was the
    // next location on its route even when that one was reached too — a goal
    // inside the lower level's stride. In the demo, with the true pose given,
    // the robot turned left and right 0.38 m from such a target for nine
    // whole episodes. An arrival radius (3.5) beyond the lookahead (2.5)
    // reproduces it on the corridor: at x = 5, places 2 and 3 are candidates,
    // 3 is best and reached, and so is 4 (3 away); 5 (3.6 away) is not.
    let s = step_at(&mut corridor_agent(3.5), [5.0, 0.0, 0.0]);
    assert_eq!(s.next, Some(5));
    assert_eq!(s.route.unwrap().locations[1..], [5, 6, 7, 8]);
}

#[test]
fn lookahead_candidates_are_counted_from_the_location_nearest_the_pose() {
    // Regression: the candidates were those within `lookahead_hops` moves of
    // the localisation mode. A mode held back by the location filter (its
    // transition prior keeps it among the last mode's neighbours) then
    // offered nodes next to it, across a wall from the agent.
    let mut agent = corridor_agent(0.5);
    let mut step = |p: [f64; 3]| step_at(&mut agent, p);
    // on place 1, then 0.3 m from place 6 (4 moves on): the filter's mode
    // stays behind, near place 1
    assert_eq!(step([2.0, 0.0, 0.0]).location, 1);
    let s = step([8.3, 4.0, 9.0]);
    assert!(s.location < 4, "the mode lags: {}", s.location);
    // places 5, 6 and 7 are within the lookahead; 7 is nearest the goal
    assert_eq!(s.next, Some(7));
}
