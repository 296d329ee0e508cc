//! Saving and loading the experience map as JSON, atomically, with every
//! field validated on load.

use super::experience::{Experience, ExperienceConfig, ExperienceMap, Link};
use crate::generative::pose::state_norm;
use crate::geometry::Pose2;
use crate::{Error, Result};
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

const FORMAT: &str = "actinf-experience-map";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct LinkRecord {
    from: usize,
    to: usize,
    link: Link,
}

#[derive(Serialize, Deserialize)]
struct MapFile {
    format: String,
    version: u32,
    config: ExperienceConfig,
    current: Option<usize>,
    odometry_since_current: Pose2,
    relaxation_movement: f64,
    nodes: Vec<Experience>,
    links: Vec<LinkRecord>,
}

/// Errors unless a map file's `(format, version)` is the `expected` one.
pub(super) fn check_header(
    source_name: &str,
    found: (&str, u32),
    expected: (&str, u32),
) -> Result<()> {
    let message = if found.0 != expected.0 {
        format!("format is {:?}, expected {:?}", found.0, expected.0)
    } else if found.1 != expected.1 {
        format!(
            "version {} is not supported (expected {})",
            found.1, expected.1
        )
    } else {
        return Ok(());
    };
    Err(Error::Parse {
        source_name: source_name.into(),
        message,
    })
}

impl ExperienceMap {
    /// Serialises the map to a JSON string.
    pub fn to_json(&self) -> Result<String> {
        let file = MapFile {
            format: FORMAT.into(),
            version: VERSION,
            config: self.cfg.clone(),
            current: self.current.map(|c| c.index()),
            odometry_since_current: self.rel,
            relaxation_movement: self.movement,
            nodes: self.graph.node_weights().cloned().collect(),
            links: self
                .graph
                .edge_references()
                .map(|e| LinkRecord {
                    from: e.source().index(),
                    to: e.target().index(),
                    link: *e.weight(),
                })
                .collect(),
        };
        serde_json::to_string(&file).map_err(|e| Error::Parse {
            source_name: "experience map".into(),
            message: e.to_string(),
        })
    }

    /// Parses and validates a map written by [`ExperienceMap::to_json`];
    /// `source_name` names the input in errors.
    pub fn from_json(json: &str, source_name: &str) -> Result<Self> {
        let parse = |message: String| Error::Parse {
            source_name: source_name.into(),
            message,
        };
        let file: MapFile = serde_json::from_str(json).map_err(|e| parse(e.to_string()))?;
        check_header(source_name, (&file.format, file.version), (FORMAT, VERSION))?;
        file.config.validate()?;
        let n = file.nodes.len();
        let mut graph = DiGraph::with_capacity(n, file.links.len());
        let dim = file.nodes.first().map(|e| e.state.len());
        for (i, mut e) in file.nodes.into_iter().enumerate() {
            let what = format!("{source_name}: node {i}");
            if Some(e.state.len()) != dim {
                return Err(Error::Shape {
                    what: format!("{what} state"),
                    expected: format!("{} entries", dim.unwrap_or(0)),
                    found: format!("{} entries", e.state.len()),
                });
            }
            e.state_norm = state_norm(&e.state, &format!("{what} state"))?;
            let finite = e.pose.iter().all(|v| v.is_finite())
                && e.map_pose.is_finite()
                && e.state_sq.is_finite()
                && e.pose_sq.is_finite()
                && e.state_sq >= 0.0
                && e.pose_sq >= 0.0;
            if !finite || e.visits == 0 {
                return Err(Error::InvalidValue {
                    what,
                    index: "pose / map_pose / statistics".into(),
                    value: format!("{:?} {:?} visits {}", e.pose, e.map_pose, e.visits),
                    reason: "must be finite and non-negative, with at least one visit".into(),
                });
            }
            graph.add_node(e);
        }
        for (k, r) in file.links.iter().enumerate() {
            for end in [r.from, r.to] {
                if end >= n {
                    return Err(Error::OutOfRange {
                        what: format!("{source_name}: link {k} endpoint"),
                        index: end,
                        bound: n,
                    });
                }
            }
            if !(r.link.transform.is_finite() && r.link.length.is_finite() && r.link.length >= 0.0)
            {
                return Err(Error::InvalidValue {
                    what: format!("{source_name}: link {k}"),
                    index: String::new(),
                    value: format!("{:?}", r.link),
                    reason: "transform and length must be finite, length ≥ 0".into(),
                });
            }
            graph.add_edge(NodeIndex::new(r.from), NodeIndex::new(r.to), r.link);
        }
        if let Some(c) = file.current
            && c >= n
        {
            return Err(Error::OutOfRange {
                what: format!("{source_name}: current node"),
                index: c,
                bound: n,
            });
        }
        if !file.odometry_since_current.is_finite() {
            return Err(parse(
                "odometry since the current node is not finite".into(),
            ));
        }
        if !(file.relaxation_movement.is_finite() && file.relaxation_movement >= 0.0) {
            return Err(parse(format!(
                "relaxation movement {} must be finite and ≥ 0",
                file.relaxation_movement
            )));
        }
        let mut map = ExperienceMap::new(file.config)?;
        map.graph = graph;
        map.current = file.current.map(NodeIndex::new);
        map.rel = file.odometry_since_current;
        map.movement = file.relaxation_movement;
        Ok(map)
    }

    /// Largest link residual of the current poses (no correction applied).
    pub fn link_residual(&self) -> f64 {
        self.graph
            .edge_references()
            .map(|e| {
                let p = self.graph[e.source()]
                    .map_pose
                    .compose(&e.weight().transform);
                let q = self.graph[e.target()].map_pose;
                p.distance(&q)
                    .max(crate::geometry::wrap_angle(q.theta - p.theta).abs())
            })
            .fold(0.0, f64::max)
    }

    /// Writes the map to `path` atomically: a temporary file in the same
    /// directory is written, flushed to disk and renamed over `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let json = self.to_json()?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path
            .file_name()
            .ok_or_else(|| Error::Config(format!("{} is not a file path", path.display())))?;
        let tmp = dir.join(format!(
            ".{}.tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let write = || -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(json.as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        };
        write().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        })
    }

    /// Reads a map written by [`ExperienceMap::save`]; a corrupt or
    /// inconsistent file is refused with a typed error naming the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let json = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_json(&json, &path.display().to_string())
    }
}
