//! Map-building diagnostics on the demo's mapping drive: dead-reckoning drift
//! and, for the map variants without scan alignment, the per-node error and
//! the wrong relocalisations (where, how similar).
//!
//! `cargo run --release -- demo-lab --frames N` (default 9000).

use super::drive::{self, Recording};
use super::mapping;
use actinf::generative::location::LocationModel;
use actinf::generative::pose::cosine_distance;
use actinf::geometry::Pose2;
use actinf::world::{CameraConfig, OccupancyGrid, Renderer, scenes};
use std::fmt::Write as _;

/// Replays the demo's mapping drive of `frames` frames and reports the diagnostics.
pub fn run(frames: usize) -> actinf::Result<String> {
    let model = actinf::generative::neural::ssm::shipped::warehouse()?;
    let scene = scenes::warehouse();
    let camera = CameraConfig {
        width: model.config().width,
        height: model.config().height,
        ..CameraConfig::default()
    };
    let renderer = Renderer::new(&scene, camera)?;
    let robot = drive::robot_config();
    let grid = OccupancyGrid::from_scene(&scene, 0.05, robot.radius)?;
    let experts = drive::WaypointExperts::new(&scene, &grid, robot)?;
    let rec = drive::record(&scene, &renderer, &experts, &model, frames, 0.2, 1, 32)?;
    let mut out = dead_reckoning(&rec);
    // the replay uses `learn` (no scan refinement): the variants without scans
    for v in [mapping::Variant::NoScan, mapping::Variant::OdometryOnly] {
        variant_report(&rec, v, &mut out)?;
    }
    Ok(out)
}

/// Dead-reckoning error from the true start, every 1000 frames.
fn dead_reckoning(rec: &Recording) -> String {
    let mut out = String::new();
    let s = rec.true_poses[0];
    let mut est = Pose2::new(s.x, s.y, s.theta);
    let mut worst = 0.0f64;
    for (t, o) in rec.odometry.iter().enumerate() {
        est = est.compose(o);
        let p = rec.true_poses[t];
        let e = (est.x - p.x).hypot(est.y - p.y);
        worst = worst.max(e);
        if t % 1000 == 999 {
            let _ = writeln!(
                out,
                "dead reckoning t={t}: error {e:.2} m (max so far {worst:.2})"
            );
        }
    }
    out
}

/// One map variant: its figures, the per-node error after alignment and the wrong
/// re-localisations of a replay.
fn variant_report(rec: &Recording, v: mapping::Variant, out: &mut String) -> actinf::Result<()> {
    {
        let run = mapping::build(rec, v, 0.2, mapping::SHORTCUT_RADIUS)?;
        let _ = writeln!(
            out,
            "{:?}: nodes {} wrong {} rmse {:.2}",
            v, run.stats.nodes, run.stats.wrong_closures, run.stats.map_rmse
        );
        // per-node error after alignment (position and heading)
        let mut created = Vec::new();
        {
            let mut m2 =
                actinf::generative::location::ExperienceMap::new(mapping::experience_config(v))?;
            let mut i2 = actinf::inference::path_integration::PathIntegrator::new(
                mapping::pose_cell_config(),
                (v == mapping::Variant::NoScan).then(mapping::view_config),
                0.2,
            )?;
            for (t, l) in rec.latents.iter().enumerate() {
                let fe = i2.frame(l, &rec.odometry[t])?;
                if m2.learn(&fe.evidence, &rec.odometry[t])?.created {
                    created.push(t);
                }
            }
        }
        for (i, &t) in created.iter().enumerate() {
            let n = run.map.node(i)?;
            let a = run.align.apply([n.map_pose.x, n.map_pose.y]);
            let p = rec.true_poses[t];
            let dth = actinf::geometry::wrap_angle(n.map_pose.theta + run.align.rotation - p.theta);
            if i % 3 == 0 {
                let _ = writeln!(
                    out,
                    "  node {i} t={t} true ({:.1},{:.1},{:.0}°) map ({:.1},{:.1}) err {:.2} dθ {:.0}°",
                    p.x,
                    p.y,
                    p.theta.to_degrees(),
                    a[0],
                    a[1],
                    (a[0] - p.x).hypot(a[1] - p.y),
                    dth.to_degrees()
                );
            }
        }
        // replay to list wrong relocalisations
        let mut prev = None;
        let mut integ = actinf::inference::path_integration::PathIntegrator::new(
            mapping::pose_cell_config(),
            (v == mapping::Variant::NoScan).then(mapping::view_config),
            0.2,
        )?;
        let mut map =
            actinf::generative::location::ExperienceMap::new(mapping::experience_config(v))?;
        let mut truth: Vec<[f64; 2]> = Vec::new();
        let mut shown = 0;
        for (t, l) in rec.latents.iter().enumerate() {
            let fe = integ.frame(l, &rec.odometry[t])?;
            let up = map.learn(&fe.evidence, &rec.odometry[t])?;
            let p = rec.true_poses[t];
            if up.created {
                truth.push([p.x, p.y]);
            } else if prev != Some(up.location) {
                let n = truth[up.location];
                let d = (n[0] - p.x).hypot(n[1] - p.y);
                if d > 1.0 && shown < 40 {
                    shown += 1;
                    let node = map.node(up.location)?;
                    let ds = cosine_distance(&fe.evidence.state, &node.state)?;
                    let _ = writeln!(
                        out,
                        "  t={t} at ({:.1},{:.1}) -> node {} made at ({:.1},{:.1}) d={d:.1} ds={ds:.4} closure={}",
                        p.x, p.y, up.location, n[0], n[1], up.loop_closure
                    );
                }
            }
            prev = Some(up.location);
        }
    }
    Ok(())
}
