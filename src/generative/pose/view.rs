//! Episodic memory of (latent state, pose-cell) pairs that injects energy into
//! the pose cells when the current state matches a stored one (paper 003 §4.2,
//! "an extra excitatory link based on the current belief state"), with the
//! decay / restore behaviour of RatSLAM's view cells.

use super::cells::Injection;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Cosine distance `1 − a·b / (‖a‖ ‖b‖)` (paper 003 §5.2), in `[0, 2]`.
///
/// Errors when the lengths differ, when a vector has zero norm, or on
/// non-finite entries.
pub fn cosine_distance(a: &[f64], b: &[f64]) -> Result<f64> {
    if a.len() != b.len() {
        return Err(Error::Shape {
            what: "cosine distance of states".into(),
            expected: format!("{} entries", a.len()),
            found: format!("{} entries", b.len()),
        });
    }
    let (na, nb) = (state_norm(a, "state")?, state_norm(b, "state")?);
    Ok(cosine_distance_with_norms(a, na, b, nb))
}

/// Cosine distance when both norms are already known (hot paths).
#[inline]
pub fn cosine_distance_with_norms(a: &[f64], na: f64, b: &[f64], nb: f64) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    (1.0 - dot / (na * nb)).max(0.0)
}

/// The Euclidean norm of a latent state; errors on an empty, zero or
/// non-finite vector, for which the cosine distance is undefined.
pub fn state_norm(s: &[f64], what: &str) -> Result<f64> {
    if let Some(i) = s.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: what.into(),
            index: format!("[{i}]"),
            value: s[i].to_string(),
            reason: "latent states must be finite".into(),
        });
    }
    let n = s.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n == 0.0 {
        return Err(Error::InvalidValue {
            what: what.into(),
            index: "[..]".into(),
            value: "0".into(),
            reason: "a latent state with zero norm has no cosine distance".into(),
        });
    }
    Ok(n)
}

/// Parameters of the view memory; defaults are paper 003's matching threshold
/// and OpenRatSLAM's view-cell constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewConfig {
    /// A stored view matches when the cosine distance is below this (δ = 0.04).
    pub match_threshold: f64,
    /// Injection energy scale (OpenRatSLAM `pc_vt_inject_energy` = 0.15).
    pub inject_energy: f64,
    /// Decay added each consecutive frame the same view stays active, and the
    /// floor of every decay (`vt_active_decay` = 1.0).
    pub active_decay: f64,
    /// Decay removed from every view each frame (`pc_vt_restore` = 0.05).
    pub restore: f64,
    /// Views among the most recently created this many inject nothing, so the
    /// network is not pulled back onto the place it has just left (10).
    pub recent_guard: usize,
    /// A matched view injects only when its stored cell lies within this many
    /// x–y cells (shortest way round the cube) of the current packet centre;
    /// `f64::INFINITY` (the default) is RatSLAM's unlimited re-localisation.
    /// A finite radius makes view matches correct odometric drift locally but
    /// never teleport the packet to an aliased place (applied by
    /// [`PathIntegrator`](crate::inference::path_integration::PathIntegrator),
    /// which knows the cube).
    #[serde(default = "unlimited_radius")]
    pub injection_radius: f64,
}

fn unlimited_radius() -> f64 {
    f64::INFINITY
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            match_threshold: 0.04,
            inject_energy: 0.15,
            active_decay: 1.0,
            restore: 0.05,
            recent_guard: 10,
            injection_radius: f64::INFINITY,
        }
    }
}

/// One stored view: a latent state and the pose cell where it was first seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewTemplate {
    /// The latent state `s`.
    pub state: Vec<f64>,
    /// Its norm (cached).
    pub norm: f64,
    /// Pose-cell coordinates at creation.
    pub cell: [f64; 3],
    /// Current decay; the injected energy falls as it grows.
    pub decay: f64,
}

/// The outcome of presenting one latent state to the memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewMatch {
    /// Index of the matched (or newly created) view.
    pub view: usize,
    /// True when no stored view matched and a new one was created.
    pub created: bool,
    /// Cosine distance to the matched view (0 for a new view).
    pub distance: f64,
    /// Energy to inject into the pose cells, if any.
    pub injection: Option<Injection>,
}

/// RatSLAM-style view cells over latent states.
///
/// For each frame: the closest stored view (cosine distance) matches if it is
/// below the threshold, otherwise a new view is stored at the current packet
/// centre. A matched view that is not among the `recent_guard` newest injects
/// `E = e · (30 − exp(1.2 d)) / 30` at its pose cell (nothing when `E ≤ 0`),
/// where its decay `d` grows by `active_decay` every consecutive frame it stays
/// the active view; every frame all decays shrink by `restore`, down to
/// `active_decay`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ViewMemory {
    cfg: ViewConfig,
    views: Vec<ViewTemplate>,
    current: Option<usize>,
}

impl ViewMemory {
    /// An empty memory.
    pub fn new(cfg: ViewConfig) -> Result<Self> {
        for (name, v) in [
            ("match_threshold", cfg.match_threshold),
            ("inject_energy", cfg.inject_energy),
            ("active_decay", cfg.active_decay),
            ("restore", cfg.restore),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidValue {
                    what: format!("view config {name}"),
                    index: String::new(),
                    value: v.to_string(),
                    reason: "must be finite and ≥ 0".into(),
                });
            }
        }
        if cfg.injection_radius.is_nan() || cfg.injection_radius < 0.0 {
            return Err(Error::InvalidValue {
                what: "view config injection_radius".into(),
                index: String::new(),
                value: cfg.injection_radius.to_string(),
                reason: "must be ≥ 0 (infinity for no limit)".into(),
            });
        }
        Ok(Self {
            cfg,
            views: Vec::new(),
            current: None,
        })
    }

    /// The stored views.
    pub fn views(&self) -> &[ViewTemplate] {
        &self.views
    }

    /// The configuration.
    pub fn config(&self) -> &ViewConfig {
        &self.cfg
    }

    /// Presents the current latent state; `cell` is the current packet centre
    /// (used when a new view is stored).
    pub fn observe(&mut self, state: &[f64], cell: [f64; 3]) -> Result<ViewMatch> {
        let norm = state_norm(state, "view state")?;
        if let Some(v) = self.views.first()
            && v.state.len() != state.len()
        {
            return Err(Error::Shape {
                what: "view state".into(),
                expected: format!("{} entries", v.state.len()),
                found: format!("{} entries", state.len()),
            });
        }
        let best = self
            .views
            .iter()
            .enumerate()
            .map(|(i, v)| (i, cosine_distance_with_norms(state, norm, &v.state, v.norm)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let mut out = match best {
            Some((i, d)) if d < self.cfg.match_threshold => ViewMatch {
                view: i,
                created: false,
                distance: d,
                injection: None,
            },
            _ => {
                self.views.push(ViewTemplate {
                    state: state.to_vec(),
                    norm,
                    cell,
                    decay: self.cfg.active_decay,
                });
                ViewMatch {
                    view: self.views.len() - 1,
                    created: true,
                    distance: 0.0,
                    injection: None,
                }
            }
        };
        if !out.created && out.view + self.cfg.recent_guard < self.views.len() {
            let v = &mut self.views[out.view];
            if self.current == Some(out.view) {
                v.decay += self.cfg.active_decay;
            }
            let energy = self.cfg.inject_energy * (30.0 - (1.2 * v.decay).exp()) / 30.0;
            if energy > 0.0 {
                out.injection = Some(Injection {
                    cell: v.cell,
                    energy,
                });
            }
        }
        for v in &mut self.views {
            v.decay = (v.decay - self.cfg.restore).max(self.cfg.active_decay);
        }
        self.current = Some(out.view);
        Ok(out)
    }
}
