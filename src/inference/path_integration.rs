//! Per-frame perception for the experience-map instantiation: view memory →
//! pose cells → the evidence `(s, p)` of the location model (paper 003 §4.2–4.3).

use crate::generative::location::StatePose;
use crate::generative::pose::{
    PoseCellConfig, PoseCells, PoseStep, ViewConfig, ViewMatch, ViewMemory,
};
use crate::geometry::{Pose2, Twist};
use crate::{Error, Result};

/// What one frame of path integration produced.
#[derive(Debug, Clone)]
pub struct FrameEvidence {
    /// The evidence for the location model: the latent state and the decoded
    /// pose-cell centre.
    pub evidence: StatePose,
    /// The pose-cell update (with its eq. 10 pose-estimation term).
    pub pose: PoseStep,
    /// The view-memory outcome (`None` when views are disabled).
    pub view: Option<ViewMatch>,
}

/// Odometry → pose cells (with view-memory energy injection) → evidence.
///
/// Each [`frame`](PathIntegrator::frame): the latent state is presented to
/// the [`ViewMemory`] at the current packet centre; a matched, non-recent view
/// injects energy at its stored pose cell; the pose cells integrate the
/// odometry (as the twist `(‖Δxy‖/Δt · sign Δx, Δθ/Δt)`, eq. 14) and run the
/// attractor dynamics (eq. 15); the decoded packet centre is the pose `p_t`.
/// Injections farther than [`ViewConfig::injection_radius`] x–y cells from
/// the packet centre are dropped (a local-correction gate; unlimited by default).
/// With views disabled this is odometry-only path integration (the
/// ablation). Non-finite activity is refused every frame
/// ([`PoseCells::step`] checks it).
#[derive(Debug, Clone)]
pub struct PathIntegrator {
    cells: PoseCells,
    views: Option<ViewMemory>,
    dt: f64,
}

impl PathIntegrator {
    /// A path integrator; `views = None` disables view injection.
    pub fn new(cells: PoseCellConfig, views: Option<ViewConfig>, dt: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidValue {
                what: "path-integration dt".into(),
                index: String::new(),
                value: dt.to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        Ok(Self {
            cells: PoseCells::new(cells)?,
            views: views.map(ViewMemory::new).transpose()?,
            dt,
        })
    }

    /// The pose cells.
    pub fn cells(&self) -> &PoseCells {
        &self.cells
    }

    /// The view memory, if enabled.
    pub fn views(&self) -> Option<&ViewMemory> {
        self.views.as_ref()
    }

    /// Bytes held by the stored views (states and poses).
    pub fn view_memory_bytes(&self) -> usize {
        self.views.as_ref().map_or(0, |v| {
            v.views()
                .iter()
                .map(|t| t.state.capacity() * size_of::<f64>() + size_of_val(t))
                .sum()
        })
    }

    /// The twist that reproduces a body-frame odometry increment over `dt`.
    pub fn twist_of(odometry: &Pose2, dt: f64) -> Twist {
        let d = odometry.x.hypot(odometry.y);
        Twist::new(d.copysign(odometry.x) / dt, odometry.theta / dt)
    }

    /// One frame: `state` is the lower level's latent (e.g. the posterior
    /// mean), `odometry` the body-frame increment since the previous frame.
    pub fn frame(&mut self, state: &[f64], odometry: &Pose2) -> Result<FrameEvidence> {
        if !odometry.is_finite() {
            return Err(Error::InvalidValue {
                what: "odometry increment".into(),
                index: String::new(),
                value: format!("{odometry:?}"),
                reason: "must be finite".into(),
            });
        }
        let view = match self.views.as_mut() {
            Some(v) => Some(v.observe(state, self.cells.cell_pose())?),
            None => {
                crate::generative::pose::state_norm(state, "latent state")?;
                None
            }
        };
        let radius = self
            .views
            .as_ref()
            .map_or(f64::INFINITY, |v| v.config().injection_radius);
        let here = self.cells.cell_pose();
        let dims = self.cells.config().dims;
        let inj: Vec<_> = view
            .iter()
            .filter_map(|m| m.injection)
            .filter(|i| {
                let d = |a: usize| {
                    let p = dims[a] as f64;
                    let x = (i.cell[a] - here[a]).rem_euclid(p);
                    x.min(p - x)
                };
                radius.is_infinite() || d(0).hypot(d(1)) <= radius
            })
            .collect();
        let pose = self
            .cells
            .step(&Self::twist_of(odometry, self.dt), self.dt, &inj)?;
        if pose.cell_pose.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(format!(
                "pose-cell centre {:?} is not finite",
                pose.cell_pose
            )));
        }
        Ok(FrameEvidence {
            evidence: StatePose {
                state: state.to_vec(),
                pose: pose.cell_pose,
            },
            pose,
            view,
        })
    }
}
