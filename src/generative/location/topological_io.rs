//! Saving and loading the topological map as JSON, atomically, with every field
//! validated on load (a corrupt or hand-edited file is a typed error, never a panic).

use super::io::check_header;
use super::topological::{TopologicalConfig, TopologicalMap, TopologicalNode, planar};
use crate::generative::pose::state_norm;
use crate::io::fsio;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;

const FORMAT: &str = "actinf-topological-map";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct TopologicalFile {
    format: String,
    version: u32,
    config: TopologicalConfig,
    current: Option<usize>,
    clock: u64,
    replacements: u64,
    nodes: Vec<TopologicalNode>,
    edges: Vec<(usize, usize)>,
}

impl TopologicalMap {
    /// Serialises the map to a JSON string.
    ///
    /// # Errors
    /// A value JSON cannot hold (not produced by a validated map).
    pub fn to_json(&self) -> Result<String> {
        let file = TopologicalFile {
            format: FORMAT.into(),
            version: VERSION,
            config: self.cfg,
            current: self.current,
            clock: self.clock,
            replacements: self.replacements,
            nodes: self.nodes.clone(),
            edges: self.edges.iter().copied().collect(),
        };
        serde_json::to_string(&file).map_err(|e| Error::Parse {
            source_name: "topological map".into(),
            message: e.to_string(),
        })
    }

    /// Parses and validates a map written by [`TopologicalMap::to_json`]; `source_name`
    /// names the input in errors.
    ///
    /// # Errors
    /// Malformed JSON, another format or version, an invalid configuration, embeddings
    /// of different lengths or zero norm, non-finite poses or statistics, creation
    /// stamps after the clock, edges that are self-loops, out of range, repeated or
    /// longer than `d_th`, a current node out of range.
    pub fn from_json(json: &str, source_name: &str) -> Result<Self> {
        let parse = |message: String| Error::Parse {
            source_name: source_name.into(),
            message,
        };
        let file: TopologicalFile = serde_json::from_str(json).map_err(|e| parse(e.to_string()))?;
        check_header(source_name, (&file.format, file.version), (FORMAT, VERSION))?;
        file.config.check()?;
        check_nodes(&file.nodes, file.clock, source_name)?;
        let n = file.nodes.len();
        let mut edges = BTreeSet::new();
        for (k, &(a, b)) in file.edges.iter().enumerate() {
            let what = format!("{source_name}: edge {k}");
            for end in [a, b] {
                if end >= n {
                    return Err(Error::OutOfRange {
                        what: format!("{what} endpoint"),
                        index: end,
                        bound: n,
                    });
                }
            }
            let d = planar(&file.nodes[a].pose, &file.nodes[b].pose);
            let too_long = file.config.odometry_factor && d > file.config.distance_threshold;
            if a >= b || too_long || !edges.insert((a, b)) {
                return Err(Error::InvalidValue {
                    what,
                    index: format!("({a}, {b})"),
                    value: format!("{d} m"),
                    reason: "edges are (i, j) with i < j, listed once, at most d_th long".into(),
                });
            }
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
        let mut map = TopologicalMap::new(file.config)?;
        map.nodes = file.nodes;
        map.edges = edges;
        map.current = file.current;
        map.clock = file.clock;
        map.replacements = file.replacements;
        Ok(map)
    }

    /// Writes the map to `path` atomically (temporary file, `fsync`, rename).
    ///
    /// # Errors
    /// I/O errors, naming the path.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        fsio::atomic_write(path, self.to_json()?.as_bytes())
    }

    /// Reads a map saved by [`TopologicalMap::save`].
    ///
    /// # Errors
    /// I/O errors and everything [`TopologicalMap::from_json`] rejects.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_json(&fsio::read_string(path)?, &path.display().to_string())
    }
}

/// Every node: an embedding of the common length with a non-zero finite norm, a finite
/// pose, finite non-negative statistics, at least one visit, a stamp within the clock.
fn check_nodes(nodes: &[TopologicalNode], clock: u64, source_name: &str) -> Result<()> {
    let dim = nodes.first().map(|n| n.embedding.len());
    for (i, n) in nodes.iter().enumerate() {
        let what = format!("{source_name}: node {i}");
        if Some(n.embedding.len()) != dim {
            return Err(Error::Shape {
                what: format!("{what} embedding"),
                expected: format!("{} entries", dim.unwrap_or(0)),
                found: format!("{} entries", n.embedding.len()),
            });
        }
        state_norm(&n.embedding, &format!("{what} embedding"))?;
        let sound = n.pose.iter().all(|v| v.is_finite())
            && n.dissimilarity_sq.is_finite()
            && n.dissimilarity_sq >= 0.0
            && n.visits > 0
            && n.created <= clock;
        if !sound {
            return Err(Error::InvalidValue {
                what,
                index: "pose / statistics / created".into(),
                value: format!(
                    "{:?}, (1 − s)² sum {}, {} visits, created {} (clock {clock})",
                    n.pose, n.dissimilarity_sq, n.visits, n.created
                ),
                reason: "must be finite, non-negative, visited, created before the clock".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::location::{LocationModel, StatePose};
    use crate::geometry::Pose2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn drive(seed: u64) -> TopologicalMap {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut m = TopologicalMap::new(TopologicalConfig::default()).unwrap();
        let (mut x, mut y) = (0.0, 0.0);
        for _ in 0..60 {
            x += rng.random_range(-0.5..0.5);
            y += rng.random_range(-0.5..0.5);
            let state: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            let e = StatePose {
                state,
                pose: [x, y, 0.1],
            };
            m.learn(&e, &Pose2::default()).unwrap();
        }
        m
    }

    #[test]
    fn save_and_load_round_trip_exactly() {
        let m = drive(3);
        assert!(m.len() > 5 && m.edges().count() > 3);
        let dir = std::env::temp_dir().join(format!("actinf-topo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("map.json");
        m.save(&path).unwrap();
        let back = TopologicalMap::load(&path).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.to_json().unwrap(), m.to_json().unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn corrupt_files_are_typed_errors() {
        let json = drive(4).to_json().unwrap();
        // every truncation fails cleanly
        for cut in (0..json.len()).step_by(7) {
            assert!(TopologicalMap::from_json(&json[..cut], "cut").is_err());
        }
        // random byte edits never panic (they may still parse: then the map is valid)
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let bytes = json.as_bytes();
        for _ in 0..300 {
            let mut b = bytes.to_vec();
            let i = rng.random_range(0..b.len());
            b[i] = b"0123456789,[]{}\":-e.ax"[rng.random_range(0..22)];
            if let Ok(s) = std::str::from_utf8(&b)
                && let Ok(m) = TopologicalMap::from_json(s, "edit")
            {
                assert!(m.edges().all(|(a, c)| a < c && c < m.len()));
            }
        }
        let edit = |from: &str, to: &str| {
            assert!(json.contains(from), "{from}");
            TopologicalMap::from_json(&json.replacen(from, to, 1), "edit").unwrap_err()
        };
        assert!(matches!(edit(FORMAT, "other"), Error::Parse { .. }));
        assert!(matches!(
            edit("\"version\":1", "\"version\":2"),
            Error::Parse { .. }
        ));
        assert!(matches!(
            edit(
                "\"similarity_threshold\":0.4",
                "\"similarity_threshold\":4.0"
            ),
            Error::Config(_)
        ));
    }

    #[test]
    fn structurally_wrong_maps_are_refused() {
        let m = drive(5);
        let file = |f: &dyn Fn(&mut TopologicalFile)| {
            let mut t: TopologicalFile = serde_json::from_str(&m.to_json().unwrap()).unwrap();
            f(&mut t);
            TopologicalMap::from_json(&serde_json::to_string(&t).unwrap(), "t").unwrap_err()
        };
        let n = m.len();
        assert!(matches!(
            file(&|t| t.edges.push((0, n))),
            Error::OutOfRange { .. }
        ));
        assert!(matches!(
            file(&|t| t.edges.push((1, 1))),
            Error::InvalidValue { .. }
        ));
        let first = m.edges().next().unwrap();
        assert!(matches!(
            file(&|t| t.edges.push(first)),
            Error::InvalidValue { .. }
        ));
        assert!(matches!(
            file(&|t| t.nodes[first.0].pose[0] += 100.0),
            Error::InvalidValue { .. }
        ));
        assert!(matches!(
            file(&|t| {
                t.nodes[0].embedding.pop();
            }),
            Error::Shape { .. }
        ));
        assert!(
            file(&|t| t.nodes[2].embedding.iter_mut().for_each(|v| *v = 0.0))
                .to_string()
                .contains("node 2")
        );
        assert!(matches!(
            file(&|t| t.nodes[0].visits = 0),
            Error::InvalidValue { .. }
        ));
        assert!(matches!(
            file(&|t| t.nodes[0].created = t.clock + 1),
            Error::InvalidValue { .. }
        ));
        assert!(matches!(
            file(&|t| t.current = Some(n)),
            Error::OutOfRange { .. }
        ));
    }
}
