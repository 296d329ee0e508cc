//! What a learned image-goal policy ([`GoalNet`](crate::generative::neural::goal_net::GoalNet))
//! sees, built from observations alone: the `F_sim` embedding of the view, a depth profile
//! (the free range in equal column bins, from [`free_rays`]), the previous action and the
//! bump sensor, and — for TMFT — the topological map built online from the embeddings and
//! odometry (Algorithm 1), exactly as at test time. Recording demonstrations and running a
//! policy use the same builder.

use super::free_space::{OPEN_RANGE, free_rays};
use super::map_drive::OnlineTopologicalMap;
use super::place_data::{check_camera, embed_frame};
use crate::generative::location::{LocationModel, TopologicalConfig};
use crate::generative::neural::goal_net::{GoalNetConfig, GoalStep, MemoryKind};
use crate::generative::neural::place::PlaceEncoder;
use crate::world::NavObservation;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::robot::DiscreteAction;
use crate::{Error, Result};
use std::sync::Arc;

/// The policy's action index of a movement (0 forward, 1 left, 2 right); `None` for STOP.
pub fn action_index(a: DiscreteAction) -> Option<usize> {
    (a.code() as usize).checked_sub(1)
}

/// The movement of a policy's action index.
pub fn action_of_index(i: usize) -> DiscreteAction {
    DiscreteAction::from_code(i as u8 + 1).unwrap_or(DiscreteAction::MoveForward)
}

/// Builds [`GoalStep`]s from observations (module docs).
#[derive(Debug)]
pub struct GoalInput {
    net: GoalNetConfig,
    encoder: Arc<PlaceEncoder>,
    camera: CameraConfig,
    map_cfg: TopologicalConfig,
    map: OnlineTopologicalMap,
    prev_action: usize,
}

impl GoalInput {
    /// A builder for policies of configuration `net`, embedding frames of `camera` with
    /// `encoder` and building maps with `map_cfg`.
    ///
    /// # Errors
    /// An embedding width other than the encoder's, a camera of another size than its
    /// input, or an invalid map configuration.
    pub fn new(
        net: GoalNetConfig,
        encoder: Arc<PlaceEncoder>,
        camera: CameraConfig,
        map_cfg: TopologicalConfig,
    ) -> Result<Self> {
        let e = encoder.config();
        if net.embedding_dim != e.embedding_dim {
            return Err(Error::Config(format!(
                "the goal policy takes embeddings of {}, F_sim gives {}",
                net.embedding_dim, e.embedding_dim
            )));
        }
        check_camera(&camera, e)?;
        Ok(Self {
            map: OnlineTopologicalMap::new(map_cfg)?,
            net,
            encoder,
            camera,
            map_cfg,
            prev_action: 0,
        })
    }

    /// The map built so far.
    pub fn map(&self) -> &OnlineTopologicalMap {
        &self.map
    }

    fn embed(&self, frame: &Frame) -> Result<Vec<f32>> {
        let h = embed_frame(&self.encoder, frame)?;
        Ok(h.into_iter().map(|x| x as f32).collect())
    }

    /// Starts an episode: a fresh map and no previous action; returns the goal embedding.
    ///
    /// # Errors
    /// A goal image of the wrong size.
    pub fn begin(&mut self, goal: &Frame) -> Result<Vec<f32>> {
        self.map = OnlineTopologicalMap::new(self.map_cfg)?;
        self.prev_action = 0;
        self.embed(goal)
    }

    /// The free range in `bins` equal groups of columns, left to right, over [`OPEN_RANGE`].
    fn depth_profile(&self, frame: &Frame) -> Vec<f32> {
        let rays = free_rays(frame, &self.camera);
        let bins = self.net.depth_bins;
        (0..bins)
            .map(|b| {
                let (lo, hi) = (b * rays.len() / bins, (b + 1) * rays.len() / bins);
                let r = rays[lo..hi.max(lo + 1).min(rays.len())]
                    .iter()
                    .map(|r| r.range)
                    .fold(OPEN_RANGE, f64::min);
                (r / OPEN_RANGE) as f32
            })
            .collect()
    }

    /// The inputs of this step; for TMFT the map first takes the view (Algorithm 1).
    ///
    /// # Errors
    /// A frame of the wrong size or the map's errors.
    pub fn step(&mut self, obs: &NavObservation) -> Result<GoalStep> {
        let embedding = self.embed(&obs.frame)?;
        self.step_embedded(obs, embedding)
    }

    /// [`Self::step`] with the view's `F_sim` embedding already computed.
    ///
    /// # Errors
    /// The map's errors.
    pub fn step_embedded(&mut self, obs: &NavObservation, embedding: Vec<f32>) -> Result<GoalStep> {
        let (nodes, edges) = if self.net.kind == MemoryKind::Tmft {
            let h = embedding.iter().map(|&x| x as f64).collect();
            self.map.observe(h, &obs.odometry, None)?;
            let m = self.map.map();
            let nodes = (0..m.len())
                .flat_map(|i| {
                    m.node(i)
                        .expect("a node")
                        .embedding
                        .iter()
                        .map(|&x| x as f32)
                })
                .collect();
            let edges = m.edges().map(|(i, j)| (i as u32, j as u32)).collect();
            (nodes, edges)
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(GoalStep {
            depth: self.depth_profile(&obs.frame),
            embedding,
            prev_action: self.prev_action,
            bumped: obs.collided,
            nodes,
            edges,
        })
    }

    /// Records the action taken after the last step.
    pub fn acted(&mut self, a: DiscreteAction) {
        self.prev_action = a.code() as usize;
    }
}
