//! Paper 001's mapping and planning, end to end, in the 7 × 7 m room:
//!
//! 1. a robot drives a loop and records a TUM RGB-D sequence (RGB, z-depth, labels, poses);
//! 2. every frame's depth is back-projected (eq. 1–3) with its labels and fused into an
//!    OctoMap-compatible semantic octree (log-odds occupancy, label histograms);
//! 3. the map is written as `room.bt` and `room.ot` (a ColorOcTree: open it in octovis) and
//!    projected to a top-down grid for the robot's height band, pictured by label;
//! 4. A* plans a path on the projected grid with the robot's radius inflated, and a
//!    pure-pursuit controller drives it in the simulator, checked against the true scene.
//!
//! ```text
//! cargo run --release --example semantic_map -- [OUT_DIR]
//! ```

use actinf::agent::metric_map::{SequenceMapConfig, class_palette, grid_picture, map_sequence};
use actinf::geometry::{Pose2, Vec2};
use actinf::io::image::{ImageData, write_png};
use actinf::io::tum::TumSequence;
use actinf::planning::metric::{GridPlanner, PurePursuit};
use actinf::world::record::{DrivePolicy, RecordConfig, record};
use actinf::world::{OccupancyGrid, scenes::room};

fn main() -> actinf::Result<()> {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/semantic_map".into()),
    );
    std::fs::create_dir_all(&out).map_err(|e| actinf::Error::io(&out, e))?;
    let scene = room();
    // 1. Record a loop round the room.
    let seq_dir = out.join("room_drive");
    if !seq_dir.exists() {
        let cfg = RecordConfig {
            frames: 300,
            policy: DrivePolicy::Loop,
            ..RecordConfig::default()
        };
        let s = record(&scene, &cfg, &seq_dir)?;
        println!("recorded {} frames to {}", s.frames, seq_dir.display());
    }
    // 2. Fuse it into a semantic octree (5 cm voxels, 4 m range).
    let seq = TumSequence::open(&seq_dir, 0.02)?;
    let (tree, report) = map_sequence(&seq, &SequenceMapConfig::default(), |_, _| {})?;
    println!(
        "octree: {} frames, {} points -> {} nodes, {} leaves (labels fused: {})",
        report.frames,
        report.points,
        tree.size(),
        tree.num_leaves(),
        report.labelled
    );
    // 3. Files and the top-down picture of the robot's band: above the floor and below the
    //    camera (0.88 m), so that rays grazing over a low obstacle's top (the sofa's, at
    //    0.85 m) cannot clear its column.
    let palette = class_palette();
    tree.write_bt(out.join("room.bt"))?;
    tree.write_color_ot(out.join("room.ot"), &palette)?;
    let grid = tree.project(0.05, 0.7, |d| d.label())?;
    // 4. A* across the room, 0.2 m robot radius, unknown cells blocked.
    let planner = GridPlanner::new(&grid, 0.2, false)?;
    let (start, goal) = ([0.6, 0.6], [6.2, 4.5]);
    let path = planner
        .plan(start, goal)?
        .ok_or_else(|| actinf::Error::Config("no path on the projected map".into()))?;
    println!("A*: {} cells, {:.2} m", path.cells.len(), path.length);
    let (w, h, mut rgb) = grid_picture(&grid, &palette);
    for &(c, r) in &path.cells {
        let i = 3 * ((h - 1 - r) * w + c);
        rgb[i..i + 3].copy_from_slice(&[0, 0, 0]);
    }
    write_png(out.join("room_topdown.png"), w, h, &ImageData::Rgb8(rgb))?;
    // Drive it: pure pursuit on the true scene's geometry.
    let truth = OccupancyGrid::from_scene(&scene, 0.02, 0.15)?;
    let pp = PurePursuit::default();
    let mut pose = Pose2::new(start[0], start[1], 0.0);
    let (mut steps, mut collisions) = (0, 0);
    while let Some(twist) = pp.command(&pose, &path.points) {
        pose = pose.integrate(&twist, 0.1);
        collisions += usize::from(!truth.is_free(Vec2::new(pose.x, pose.y)));
        steps += 1;
        if steps > 5000 {
            break;
        }
    }
    let miss = ((pose.x - goal[0]).powi(2) + (pose.y - goal[1]).powi(2)).sqrt();
    println!(
        "pure pursuit: {steps} steps of 0.1 s, {:.2} m from the goal, {collisions} steps in collision (true scene, 0.15 m radius)",
        miss
    );
    println!(
        "wrote {0}/room.bt, {0}/room.ot, {0}/room_topdown.png",
        out.display()
    );
    Ok(())
}
