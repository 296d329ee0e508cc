//! Simulated indoor worlds, navigation tasks, metrics and datasets.
//!
//! This module knows nothing of inference or planning: an agent talks to a world only
//! through the [`Environment`] trait, and ground truth (true pose, geodesic distance)
//! travels only in a step's `info`.
//!
//! # Contents
//!
//! * Scenes — [`Scene`] ([`scene`]): a floor plan of extruded convex polygons (walls,
//!   racks, furniture), each with a [`SemanticClass`], a [`Material`] and a height range.
//!   [`scenes`] holds the warehouse with four aisles of identical racks (paper 003), the
//!   procedural apartments with a seeded train/test split (papers 000/002) and the
//!   7 × 7 m room with five obstacles (paper 001). [`OccupancyGrid`] rasterises them.
//! * Rendering — [`Renderer`] ([`render`]): a 2.5-D ray caster giving RGB, metric
//!   z-depth and semantic labels ([`Frame`]) for a [`CameraConfig`] (default 64 × 80,
//!   90° HFOV, camera at 0.88 m); [`topdown`] draws maps.
//! * Robot — [`robot`]: unicycle kinematics from twists and Habitat's discrete actions,
//!   collision handling, seeded actuation and odometry noise.
//! * Geodesics — [`fmm`] (= [`crate::math::fmm`]): the Fast Marching Method (first/second order, equal to
//!   scikit-fmm); [`GeodesicField`] on occupancy grids.
//! * Tasks — [`episode`] (image-goal Easy/Medium/Hard, exploration), [`NavEnv`] (the
//!   [`Environment`]), [`metrics`] (success, SPL, Soft-SPL, DTS, coverage), [`explored`],
//!   and the [`ShortestPathExpert`].
//! * Datasets — [`record`] drives a robot and writes a TUM RGB-D sequence ([`tum_writer`];
//!   reading is [`crate::io::tum`]).
//!
//! # Scene file format (JSON)
//!
//! ```text
//! {
//!   "name": "room",
//!   "bounds": [min_x, min_y, max_x, max_y],      // metres; every vertex lies inside
//!   "ceiling_height": 2.6,                        // metres
//!   "floor": "floor", "ceiling": "ceiling",       // material names
//!   "materials": {
//!     "floor":  { "color": [150,140,120], "accent": [120,110,95],
//!                 "pattern": { "kind": "checker", "cell": 0.5 } },
//!     "wall":   { "color": [200,190,170],
//!                 "pattern": { "kind": "noise", "cell": 0.4, "amp": 0.1, "seed": 11 } },
//!     "rack":   { "color": [176,134,82], "accent": [230,110,20],
//!                 "pattern": { "kind": "h_bands", "period": 0.55, "width": 0.07 } }
//!   },
//!   "objects": [
//!     { "class": "wall", "material": "wall", "z": [0.0, 2.6],
//!       "polygon": [[0,0],[7.2,0],[7.2,0.1],[0,0.1]] }
//!   ]
//! }
//! ```
//!
//! * `pattern.kind` is one of `solid`, `h_bands {period, width}`, `v_bands {period, width}`,
//!   `checker {cell}`, `noise {cell, amp, seed}`; `accent` (default black) is the second colour.
//!   Vertical faces evaluate patterns at `(u, z)` = (metres along the face, height), floors
//!   and tops at world `(x, y)`.
//! * `class` is one of `void, floor, ceiling, wall, rack, shelf, table, seat, bed, door,
//!   obstacle` (label values 0–10 in the semantic image).
//! * Polygons must be convex with ≥ 3 vertices (either orientation; stored counter-clockwise);
//!   `0 ≤ z[0] < z[1]`. An object blocks the robot if `z[0] < 0.4` and `z[1] > 0.02`
//!   (rugs do not block, posters above the robot do not block).
//!
//! Loading validates all of this and reports the first violation as a typed
//! [`Error`](crate::Error) naming the object, field and value.
//!
//! # Example
//!
//! ```
//! use actinf::geometry::Pose2;
//! use actinf::world::{Scene, scenes, OccupancyGrid, Renderer, CameraConfig};
//! use actinf::world::{Environment, NavConfig, NavEnv, TaskConfig, Difficulty};
//! use actinf::world::{ShortestPathExpert, robot::Command};
//!
//! // Scenes round-trip through the JSON format; bad poses are typed errors.
//! let room = scenes::room();
//! let back = Scene::from_json_str(&room.to_json(), "room.json")?;
//! assert_eq!(back.objects.len(), 9); // four walls, five obstacles
//! assert!(back.check_pose(&Pose2::unwrapped(2.0, 2.0, 0.0), 0.18).is_err()); // inside the table
//! assert_eq!(OccupancyGrid::from_scene(&back, 0.05, 0.18)?.count_components(), 1);
//!
//! // An egocentric frame: RGB, metric depth, semantic labels.
//! let frame = Renderer::new(&room, CameraConfig::default())?.render(&Pose2::unwrapped(3.0, 3.0, 0.0));
//! assert_eq!((frame.height, frame.width), (64, 80));
//! assert!((frame.depth[31 * 80 + 40] - 4.1).abs() < 1e-4); // east wall 4.1 m ahead
//!
//! // An image-goal episode driven by the shortest-path expert.
//! let mut env = NavEnv::new(room, NavConfig::new(TaskConfig::image_goal(Difficulty::Easy)))?;
//! let obs = env.reset(7)?;
//! assert!(obs.goal_image.is_some());
//! let expert = ShortestPathExpert::new(env.scene(), env.goal_field().unwrap().clone(),
//!                                      env.config().robot, 0.6);
//! let mut pose = env.current_info().pose; // ground truth: for the expert, not an agent
//! loop {
//!     let step = env.step(&Command::Discrete(expert.action(&pose)))?;
//!     pose = step.info.pose;
//!     if step.done { break; }
//! }
//! let m = env.nav_metrics().unwrap()?;
//! assert_eq!(m.success, 1.0);
//! assert!(m.spl > 0.7);
//! # Ok::<(), actinf::Error>(())
//! ```
//!
//! The notes under `papers/` (what each paper claims and which module implements it)
//! are kept by the project, not by this module; this module is the simulation
//! substrate those papers' experiments run on.

pub mod camera;
pub mod drive;
pub mod env;
pub mod episode;
pub mod expert;
pub mod explored;
/// The Fast Marching Method lives in [`crate::math::fmm`] (planners use it too); re-exported
/// here where the geodesics use it.
pub use crate::math::fmm;
pub mod geodesic;
pub mod material;
pub mod metrics;
pub mod nav_env;
pub mod occupancy;
pub mod place_pairs;
pub mod record;
pub mod render;
pub mod robot;
pub mod scene;
pub mod scenes;
pub mod topdown;
pub mod tum_writer;

pub use camera::{CameraConfig, Frame};
pub use env::{Environment, StepResult};
pub use episode::{Difficulty, Episode, TaskConfig};
pub use expert::ShortestPathExpert;
pub use geodesic::GeodesicField;
pub use material::{Material, Pattern, SemanticClass};
pub use nav_env::{NavConfig, NavEnv, NavInfo, NavObservation};
pub use occupancy::OccupancyGrid;
pub use render::Renderer;
pub use robot::{Command, DiscreteAction, Motion, NoiseConfig, RobotConfig, Twist};
pub use scene::{Object, Scene};
