//! Map building on a recorded drive, in three variants (full model and two
//! ablations), with the map-quality metrics of the report.

use super::drive::{Recording, robot_config};
use actinf::Result;
use actinf::generative::location::{
    ExperienceConfig, ExperienceMap, LocationModel, Similarity2, align_similarity,
};
use actinf::generative::pose::{PoseCellConfig, Scan, ScanMatchConfig, ViewConfig, match_scans};
use actinf::geometry::Pose2;
use actinf::inference::path_integration::PathIntegrator;

use serde::Serialize;
use std::time::Instant;

/// Which parts of the model build the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Variant {
    /// Latent states and pose cells with view-memory injection, re-localisation
    /// offsets from range-scan alignment (the model).
    Full,
    /// Ablation: the full model with RatSLAM's heading-only re-localisation
    /// offset (no scan alignment).
    NoScan,
    /// Ablation: pose cells from odometry alone (no view injection).
    OdometryOnly,
    /// Ablation: latent similarity alone (the pose plays no part in matching).
    LatentOnly,
}

impl Variant {
    /// Its name in the report.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Full => "full model (latent + pose cells + view injection + scan offsets)",
            Variant::NoScan => "without scan alignment (heading-only offsets)",
            Variant::OdometryOnly => "odometry only (no view injection)",
            Variant::LatentOnly => "latent similarity only (no pose)",
        }
    }
}

/// Map-quality figures of one variant.
#[derive(Debug, Clone, Serialize)]
pub struct MapStats {
    /// The variant.
    pub variant: Variant,
    /// Locations (experience nodes).
    pub nodes: usize,
    /// Links.
    pub links: usize,
    /// Loop-closure links added.
    pub loop_closures: usize,
    /// Shortcut links added after the drive ([`ExperienceMap::link_nearby`]).
    pub shortcuts: usize,
    /// Of those, how many join nodes created more than 1 m apart in truth.
    pub wrong_shortcuts: usize,
    /// Frames re-assigned to an existing node other than the current one.
    pub relocalisations: usize,
    /// Of those, how many put the robot on a node created > 1 m from where it truly is.
    pub wrong_closures: usize,
    /// Distinct nodes that were ever wrongly merged with a place > 1 m away.
    pub wrong_nodes: usize,
    /// RMS error (m) of the node positions after the best similarity transform.
    pub map_rmse: f64,
    /// Scale of that transform.
    pub align_scale: f64,
    /// Map memory (bytes).
    pub memory_bytes: usize,
    /// Map memory per node (bytes).
    pub bytes_per_node: f64,
    /// View-memory bytes (0 without views).
    pub view_bytes: usize,
    /// Re-localisations whose offset came from an accepted scan alignment.
    pub scan_offsets: usize,
    /// Seconds in the pose cells and view memory.
    pub pose_s: f64,
    /// Seconds in the experience map (matching, linking, relaxation).
    pub map_s: f64,
}

/// A built map with what evaluation needs.
#[derive(Debug, Clone)]
pub struct MapRun {
    /// The figures.
    pub stats: MapStats,
    /// The map.
    pub map: ExperienceMap,
    /// The path integrator in its final state (to continue navigating with).
    pub integrator: PathIntegrator,
    /// True pose `(x, y, θ)` (m, rad) where each node was created.
    pub node_truth: Vec<[f64; 3]>,
    /// The alignment map frame → world.
    pub align: Similarity2,
    /// The range scan taken where each node was created.
    pub node_scans: Vec<Scan>,
}

/// The demo's shortcut radius (m): links join nodes less than this far apart
/// in the relaxed map frame when a stored scan saw the path between them
/// free; about two pose cells, within the 1 m a wrong closure is counted beyond.
pub const SHORTCUT_RADIUS: f64 = 0.75;

/// Half the camera's 90° field of view, less 5° of margin (rad): a shortcut
/// is seen free only inside what the scan covered.
pub const SCAN_HALF_FOV: f64 = 40.0 * std::f64::consts::PI / 180.0;

/// The pose-cell configuration of the demo: the paper's 61 × 61 × 36 cube
/// (§5.2) with 0.30 m cells, so the cube (18.3 m) just spans the 18.2 × 13.2 m
/// warehouse without the wrap-around aliasing two places.
pub fn pose_cell_config() -> PoseCellConfig {
    PoseCellConfig {
        cell_size: 0.30,
        ..PoseCellConfig::default()
    }
}

/// The demo's pose threshold δ_p (pose cells, 1.2 m at the
/// [`pose_cell_config`] cell size): tighter than paper 003 §5.2's 6 cells,
/// because the rack aisles repeat and a looser threshold merges distinct
/// places along an aisle.
pub const POSE_THRESHOLD: f64 = 4.0;

/// The radius (pose cells, 1.8 m) within which a view match may inject
/// energy into the pose cells.
pub const INJECTION_RADIUS: f64 = 6.0;

/// The view memory of the demo: OpenRatSLAM's constants with a stricter
/// match threshold (cosine 0.015 instead of 0.04) — the racks alias, and a
/// loose view match injects energy at the wrong place — and injections gated
/// to [`INJECTION_RADIUS`] (paper 003's δ_p of 6 cells): a view corrects
/// drift within that radius, but cannot teleport the packet to an aliased
/// aisle.
pub fn view_config() -> ViewConfig {
    ViewConfig {
        match_threshold: 0.015,
        injection_radius: INJECTION_RADIUS,
        ..ViewConfig::default()
    }
}

/// The experience-map configuration of a variant: δ_s = 0.04 (paper 003
/// §5.2) and δ_p = [`POSE_THRESHOLD`]; the latent-only ablation ignores the pose.
pub fn experience_config(v: Variant) -> ExperienceConfig {
    let mut c = ExperienceConfig {
        pose_threshold: POSE_THRESHOLD,
        ..ExperienceConfig::default()
    };
    if v == Variant::LatentOnly {
        c.pose_threshold = 1e9;
    }
    c
}

/// Builds the map of `variant` from the recording, then adds the shortcut
/// links within `shortcut_radius` (m; 0 adds none, see [`SHORTCUT_RADIUS`]).
pub fn build(rec: &Recording, variant: Variant, dt: f64, shortcut_radius: f64) -> Result<MapRun> {
    let views = matches!(variant, Variant::Full | Variant::NoScan).then(view_config);
    let use_scans = variant == Variant::Full;
    let scan_cfg = ScanMatchConfig::default();
    let mut node_scans: Vec<Scan> = Vec::new();
    let mut scan_offsets = 0usize;
    let mut integ = PathIntegrator::new(pose_cell_config(), views, dt)?;
    let mut map = ExperienceMap::new(experience_config(variant))?;
    let mut node_truth = Vec::new();
    let (mut pose_s, mut map_s) = (0.0, 0.0);
    let (mut reloc, mut wrong, mut closures) = (0, 0, 0);
    let mut wrong_node = Vec::new();
    for (t, latent) in rec.latents.iter().enumerate() {
        let truth = rec.true_poses[t];
        let t0 = Instant::now();
        let fe = integ.frame(latent, &rec.odometry[t])?;
        pose_s += t0.elapsed().as_secs_f64();
        let prev = map.current();
        let t0 = Instant::now();
        let up = if use_scans {
            let scan = &rec.scans[t];
            map.learn_refined(
                &fe.evidence,
                &rec.odometry[t],
                |i, guess| match match_scans(scan, &node_scans[i], guess, &scan_cfg) {
                    Some(m) => {
                        scan_offsets += 1;
                        m.pose
                    }
                    None => guess,
                },
            )?
        } else {
            map.learn(&fe.evidence, &rec.odometry[t])?
        };
        map_s += t0.elapsed().as_secs_f64();
        if up.created {
            node_scans.push(rec.scans[t].clone());
            node_truth.push([truth.x, truth.y, truth.theta]);
            wrong_node.push(false);
        } else if prev != Some(up.location) {
            reloc += 1;
            let n = node_truth[up.location];
            if (n[0] - truth.x).hypot(n[1] - truth.y) > 1.0 {
                wrong += 1;
                wrong_node[up.location] = true;
            }
        }
        closures += usize::from(up.loop_closure);
    }
    let (shortcuts, wrong_shortcuts) =
        add_shortcuts(&mut map, &node_scans, &node_truth, shortcut_radius)?;
    let (align, map_rmse) = align_to_truth(&map, &node_truth)?;
    let stats = MapStats {
        variant,
        nodes: map.len(),
        links: map.link_count(),
        loop_closures: closures,
        shortcuts,
        wrong_shortcuts,
        relocalisations: reloc,
        wrong_closures: wrong,
        wrong_nodes: wrong_node.iter().filter(|w| **w).count(),
        map_rmse,
        align_scale: align.scale,
        memory_bytes: map.memory_bytes(),
        bytes_per_node: map.memory_per_node(),
        view_bytes: integ.view_memory_bytes(),
        scan_offsets,
        pose_s,
        map_s,
    };
    Ok(MapRun {
        stats,
        map,
        integrator: integ,
        node_truth,
        align,
        node_scans,
    })
}

/// Adds the shortcut links within `radius` (m, map frame) between nodes whose stored
/// scans saw the straight path between them free, from either end
/// ([`ExperienceMap::link_nearby`]); returns how many were added and how many of those
/// join nodes created more than 1 m apart in truth.
fn add_shortcuts(
    map: &mut ExperienceMap,
    node_scans: &[Scan],
    node_truth: &[[f64; 3]],
    radius: f64,
) -> Result<(usize, usize)> {
    let clearance = robot_config().radius + 0.05;
    let mut wrong_shortcuts = 0;
    let shortcuts = map.link_nearby(radius, |i, j, t| {
        let back = Pose2::default().relative_to(t);
        let free = node_scans[i].path_seen_free([t.x, t.y], SCAN_HALF_FOV, clearance)
            || node_scans[j].path_seen_free([back.x, back.y], SCAN_HALF_FOV, clearance);
        let (a, b) = (node_truth[i], node_truth[j]);
        wrong_shortcuts += usize::from(free && (a[0] - b[0]).hypot(a[1] - b[1]) > 1.0);
        free
    })?;
    Ok((shortcuts, wrong_shortcuts))
}

/// The least-squares similarity transform from the map frame to the true positions where
/// the nodes were created ([`align_similarity`]), and the RMS error (m) of the node
/// positions after it.
fn align_to_truth(map: &ExperienceMap, node_truth: &[[f64; 3]]) -> Result<(Similarity2, f64)> {
    let pts: Vec<[f64; 2]> = (0..map.len())
        .map(|i| map.node(i).map(|n| [n.map_pose.x, n.map_pose.y]))
        .collect::<Result<_>>()?;
    let truth_xy: Vec<[f64; 2]> = node_truth.iter().map(|t| [t[0], t[1]]).collect();
    let align = align_similarity(&pts, &truth_xy, true)?;
    let se: f64 = pts
        .iter()
        .zip(&truth_xy)
        .map(|(p, q)| {
            let a = align.apply(*p);
            (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2)
        })
        .sum();
    Ok((align, (se / pts.len() as f64).sqrt()))
}

/// The navigated map's nodes as CSV (`node,true_x,true_y,true_theta,map_x,map_y,map_theta`):
/// where each node was created in truth beside its relaxed map pose (evaluation
/// and teaching: which nodes a route passes through, and how far the map bent).
pub fn nodes_csv(run: &MapRun) -> Result<String> {
    let mut s = String::from("node,true_x,true_y,true_theta,map_x,map_y,map_theta\n");
    for (i, t) in run.node_truth.iter().enumerate() {
        let m = run.map.node(i)?.map_pose;
        s.push_str(&format!(
            "{i},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
            t[0], t[1], t[2], m.x, m.y, m.theta
        ));
    }
    Ok(s)
}
