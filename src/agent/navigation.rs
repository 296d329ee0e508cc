//! The hierarchical navigator acting in a world, as a process of the framework's run loop.

use crate::Result;
use crate::generative::GenerativeModel;
use crate::generative::location::LocationModel;
use crate::planning::hierarchical::{GoalConditioned, HierarchicalAgent, NavStep};
use crate::planning::{Policy, PolicyEvaluator};
use crate::run::Iterate;
use crate::world::Environment;

/// Perception for the two-level navigator: turns the world's observation into
/// the lower level's belief `Q(s, p)` and the location model's evidence (paper
/// 003 §4.4: SSM filtering and path integration for the experience map). It is
/// told the action that was executed, for models that integrate odometry or
/// filter with the last action.
pub trait NavPerception<M: GenerativeModel, L: LocationModel, O> {
    /// The lower-level belief and the location evidence after `observation`.
    ///
    /// # Errors
    /// Whatever the perception's filters report.
    fn perceive(&mut self, observation: &O) -> Result<(M::Belief, L::Evidence)>;

    /// The action sent to the world after the last perception. Default: ignored.
    ///
    /// # Errors
    /// Whatever the perception's filters report.
    fn acted(&mut self, _action: &M::Action) -> Result<()> {
        Ok(())
    }
}

/// One goal episode of a [`HierarchicalAgent`] in an [`Environment`]: each step the
/// perception reads the world's last observation, the agent localises, plans the route
/// (`G_high`) and the action (`G_low`), and the world applies the action. The episode
/// ends when the agent is at its goal (a step with no action), when the world says
/// `done`, or at the runner's step limit. Its records are the agent's [`NavStep`]s.
pub struct NavEpisode<M: GenerativeModel, L, V: PolicyEvaluator<M>, P, E: Environment> {
    /// The navigator (its goal set with [`HierarchicalAgent::set_goal`]).
    pub agent: HierarchicalAgent<M, L, V>,
    /// The perception.
    pub perception: P,
    /// The world.
    pub world: E,
    observation: E::Observation,
    done: bool,
}

impl<M, L, V, P, E> NavEpisode<M, L, V, P, E>
where
    M: GenerativeModel,
    V: PolicyEvaluator<M>,
    E: Environment<Action = M::Action>,
{
    /// Resets the world with `seed` and takes its first observation.
    ///
    /// # Errors
    /// The world's reset error.
    pub fn start(
        agent: HierarchicalAgent<M, L, V>,
        perception: P,
        mut world: E,
        seed: u64,
    ) -> Result<Self> {
        let observation = world.reset(seed)?;
        Ok(Self {
            agent,
            perception,
            world,
            observation,
            done: false,
        })
    }

    /// True once the agent stopped at its goal or the world ended the episode.
    pub fn finished(&self) -> bool {
        self.done
    }
}

impl<M, L, V, P, E> Iterate for NavEpisode<M, L, V, P, E>
where
    M: GenerativeModel + Sync,
    M::Belief: Sync,
    L: LocationModel,
    V: PolicyEvaluator<M> + GoalConditioned<L::Evidence> + Sync,
    V::Policy: Policy<Action = M::Action> + Sync,
    P: NavPerception<M, L, E::Observation>,
    E: Environment<Action = M::Action>,
{
    type Record = NavStep<M::Action>;

    fn iterate(&mut self, _t: usize) -> Result<Option<Self::Record>> {
        if self.done {
            return Ok(None);
        }
        let (belief, evidence) = self.perception.perceive(&self.observation)?;
        let step = self.agent.step(&belief, &evidence)?;
        match &step.action {
            None => self.done = true,
            Some(a) => {
                self.perception.acted(a)?;
                let r = self.world.step(a)?;
                self.observation = r.observation;
                self.done = r.done;
            }
        }
        Ok(Some(step))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::location::{ExperienceConfig, ExperienceMap, StatePose};
    use crate::generative::with_pose::{NoState, PoseGaussian, StatePoseBelief, WithPose};
    use crate::geometry::Pose2;
    use crate::planning::Planner;
    use crate::planning::hierarchical::{NavigatorConfig, PoseGoalEvaluator, PoseOnly};
    use crate::planning::policies::ActionPlan;
    use crate::run::{ObserverMode, Recorder, Runner};
    use crate::world::StepResult;

    fn low() -> WithPose<NoState> {
        WithPose::new(NoState, 0.5, 1.0, 36.0, [0.01; 3])
    }

    /// A world whose state is the pose, moved exactly by the lower level's kinematics
    /// (eq. 14) and observed as it is.
    struct PoseWorld(PoseGaussian);
    impl Environment for PoseWorld {
        type Observation = [f64; 3];
        type Action = [f64; 2];
        type Info = ();
        fn reset(&mut self, _seed: u64) -> Result<[f64; 3]> {
            self.0 = PoseGaussian::new([0.0; 3], [0.01; 3])?;
            Ok(self.0.mean)
        }
        fn step(&mut self, a: &[f64; 2]) -> Result<StepResult<[f64; 3], ()>> {
            self.0 = low().predict_pose(&self.0, a);
            Ok(StepResult {
                observation: self.0.mean,
                done: false,
                info: (),
            })
        }
    }

    /// Reads the pose off the observation, with a view that is the same everywhere
    /// (pure aliasing: only the pose localises); counts the actions it is told of.
    struct ReadPose(usize, Vec<f64>);
    impl Default for ReadPose {
        fn default() -> Self {
            Self(0, vec![1.0, 0.0])
        }
    }
    impl<L: LocationModel<Evidence = StatePose>> NavPerception<WithPose<NoState>, L, [f64; 3]>
        for ReadPose
    {
        fn perceive(&mut self, o: &[f64; 3]) -> Result<(StatePoseBelief<()>, StatePose)> {
            let pose = PoseGaussian::new(*o, [0.01; 3])?;
            let ev = StatePose {
                state: self.1.clone(),
                pose: *o,
            };
            Ok((StatePoseBelief { state: (), pose }, ev))
        }
        fn acted(&mut self, _a: &[f64; 2]) -> Result<()> {
            self.0 += 1;
            Ok(())
        }
    }

    type Nav<L = ExperienceMap> =
        NavEpisode<WithPose<NoState>, L, PoseGoalEvaluator<PoseOnly>, ReadPose, PoseWorld>;

    /// A straight corridor of five places 2 cells apart, all looking alike.
    fn episode() -> Nav {
        let cfg = ExperienceConfig {
            pose_threshold: 1.0,
            ..ExperienceConfig::default()
        };
        let mut map = ExperienceMap::new(cfg).unwrap();
        for i in 0..5 {
            let e = StatePose {
                state: vec![1.0, 0.0],
                pose: [2.0 * i as f64, 0.0, 0.0],
            };
            map.learn(&e, &Pose2::new(2.0, 0.0, 0.0)).unwrap();
        }
        on(map, 4, ReadPose::default(), 1.0)
    }

    /// The episode of the pose-only navigator on `map` towards `goal`, driving at
    /// `speed` (cells per second, 0.5 s steps, four-step policies).
    fn on<L>(map: L, goal: usize, perception: ReadPose, speed: f64) -> Nav<L>
    where
        L: LocationModel<Evidence = StatePose>,
    {
        let policies = [[speed, 0.0], [0.0, 0.8], [0.0, -0.8]]
            .iter()
            .map(|a| ActionPlan::repeat(*a, 4).unwrap())
            .collect();
        let eval = PoseGoalEvaluator::new(PoseOnly, 1.0);
        let mut agent = HierarchicalAgent::new(
            low(),
            map,
            Planner::new(eval),
            policies,
            NavigatorConfig::default(),
        )
        .unwrap();
        agent.set_goal(goal).unwrap();
        let world = PoseWorld(PoseGaussian::new([0.0; 3], [0.01; 3]).unwrap());
        NavEpisode::start(agent, perception, world, 0).unwrap()
    }

    #[test]
    fn the_runner_drives_the_navigator_to_its_goal_and_stops_there() {
        let mut seen = Recorder::default();
        let out = Runner::new(episode())
            .observe(&mut seen, ObserverMode::Always)
            .max_steps(100)
            .run()
            .unwrap();
        assert!(out.process.finished());
        assert!(out.steps < 100, "{} steps", out.steps);
        let steps = &seen.records;
        assert_eq!(steps.len(), out.steps);
        // the last record is the stop at the goal, every earlier one moved the world
        assert!(steps.last().unwrap().at_goal);
        assert!(steps[..steps.len() - 1].iter().all(|s| s.action.is_some()));
        assert_eq!(out.process.perception.0, steps.len() - 1);
        // high-level steps ended at the route's locations, in order
        let reached: Vec<usize> = steps
            .iter()
            .filter(|s| s.reached_next)
            .map(|s| s.location)
            .collect();
        assert_eq!(reached, vec![1, 2, 3, 4]);
        let end = out.process.world.0.mean;
        assert!((end[0] - 8.0).abs() < 1.5 && end[1].abs() < 0.5, "{end:?}");
    }

    #[test]
    fn a_step_limit_leaves_the_episode_unfinished() {
        let out = Runner::new(episode()).max_steps(3).run().unwrap();
        assert_eq!(out.steps, 3);
        assert!(!out.process.finished());
        assert_eq!(out.process.perception.0, 3);
    }

    /// The same navigator runs on paper 000's topological map (metric poses, nodes
    /// 0.8 m apart, Algorithm 1 built from distinct views) as on the experience map:
    /// nothing in the agent depends on which location model it plans on.
    #[test]
    fn the_same_navigator_runs_on_the_topological_map() {
        use crate::generative::location::{TopologicalConfig, TopologicalMap};
        let mut map = TopologicalMap::new(TopologicalConfig::default()).unwrap();
        for i in 0..5 {
            let mut h = vec![0.0; 5];
            h[i] = 1.0;
            let e = StatePose {
                state: h,
                pose: [0.8 * i as f64, 0.0, 0.0],
            };
            assert!(map.learn(&e, &Pose2::default()).unwrap().created);
        }
        assert_eq!(map.edges().count(), 4);
        let mut goal_view = vec![0.0; 5];
        goal_view[4] = 1.0;
        // every view looks the same to the agent (s = 1/√5 with every node): the
        // distance gate of the soft localisation does the work; 0.2 m steps, so a
        // four-step policy spans one 0.8 m link
        let perception = ReadPose(0, vec![1.0; 5]);
        let mut seen = Recorder::default();
        // the goal is given as a view (paper 000's image goal) and recognised
        let mut episode = on(map, 0, perception, 0.4);
        assert_eq!(episode.agent.set_goal_view(&goal_view).unwrap(), 4);
        let out = Runner::new(episode)
            .observe(&mut seen, ObserverMode::Always)
            .max_steps(60)
            .run()
            .unwrap();
        assert!(out.process.finished(), "{} steps", out.steps);
        assert!(seen.records.last().unwrap().at_goal);
        let route = seen.records[0].route.as_ref().unwrap();
        assert_eq!(route.locations, vec![0, 1, 2, 3, 4]);
        let end = out.process.world.0.mean;
        assert!((end[0] - 3.2).abs() < 0.6 && end[1].abs() < 0.3, "{end:?}");
    }

    /// A location replaced under the navigator (rule b of paper 000) changes the map's
    /// revision, and the navigator then localises afresh: its next step equals a fresh
    /// agent's. A refresh that replaces nothing keeps the history (and differs).
    #[test]
    fn a_replaced_location_resets_the_navigators_location_belief() {
        use crate::generative::location::{TopologicalConfig, TopologicalMap};
        let view = |i: usize| {
            let mut h = vec![0.0; 8];
            h[i] = 1.0;
            h
        };
        let mut map = TopologicalMap::new(TopologicalConfig::default()).unwrap();
        for (i, x) in [0.0, 0.6, 1.2, 2.0].into_iter().enumerate() {
            let e = StatePose {
                state: view(i),
                pose: [x, 0.0, 0.0],
            };
            map.learn(&e, &Pose2::default()).unwrap();
        }
        let belief = |p: [f64; 3]| StatePoseBelief {
            state: (),
            pose: PoseGaussian::new(p, [0.01; 3]).unwrap(),
        };
        let probe = StatePose {
            state: view(1),
            pose: [1.0, 0.1, 0.0],
        };
        let run = |replace: bool| {
            let mut ep = on(map.clone(), 3, ReadPose::default(), 0.4);
            let at_start = StatePose {
                state: view(3),
                pose: [2.0, 0.0, 0.0],
            };
            ep.agent.step(&belief(at_start.pose), &at_start).unwrap();
            let before = ep.agent.high().revision();
            // a crowded new place (replaces node 0) or a view seen again (refreshes node 3)
            let frame = if replace {
                StatePose {
                    state: view(4),
                    pose: [0.6, 0.5, 0.0],
                }
            } else {
                at_start.clone()
            };
            ep.agent
                .high_mut()
                .learn(&frame, &Pose2::default())
                .unwrap();
            assert_eq!(ep.agent.high().revision() - before, u64::from(replace));
            let mut fresh = on(ep.agent.high().clone(), 3, ReadPose::default(), 0.4);
            let a = ep.agent.step(&belief(probe.pose), &probe).unwrap();
            let b = fresh.agent.step(&belief(probe.pose), &probe).unwrap();
            (a.location_prob, b.location_prob)
        };
        let (kept, fresh) = run(true);
        assert_eq!(kept, fresh);
        let (kept, fresh) = run(false);
        assert_ne!(
            kept, fresh,
            "without a replacement the history still counts"
        );
    }
}
