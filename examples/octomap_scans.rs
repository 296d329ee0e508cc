//! Writes the scans behind the OctoMap conformance fixtures (`tests/fixtures/octomap/`):
//! four labelled frames of the 7 × 7 m room (paper 001's world) back-projected into the world
//! frame, and a hand-made set of edge cases for the ray traversal (points on voxel borders,
//! rays along axes, points beyond the maximum range or outside the map, an endpoint in the
//! sensor's own voxel). `scripts/octomap/generate.sh` runs this, then builds the reference
//! trees with OctoMap itself.
//!
//! ```text
//! cargo run --example octomap_scans -- tests/fixtures/octomap
//! ```

use actinf::agent::metric_map::frame_cloud;
use actinf::generative::map::{
    LabelPalette, OccupancyOctree, PointCloud, ScanFile, SemanticOctree,
};
use actinf::geometry::Pose2;
use actinf::world::scenes::room;
use actinf::world::{CameraConfig, Renderer};

fn room_scans() -> actinf::Result<ScanFile> {
    let camera = CameraConfig::default();
    let renderer = Renderer::new(&room(), camera)?;
    let poses = [
        Pose2::new(0.8, 0.8, 0.5),
        Pose2::new(0.8, 3.5, -0.3),
        Pose2::new(3.5, 3.5, 2.0),
        Pose2::new(3.5, 0.8, 1.2),
    ];
    let scans = poses
        .iter()
        .map(|p| frame_cloud(&renderer.render(p), &camera, p, 10.0, 2))
        .collect::<actinf::Result<Vec<_>>>()?;
    Ok(ScanFile {
        resolution: 0.1,
        max_range: 4.0,
        scans,
    })
}

fn edge_scans() -> ScanFile {
    let scan = |origin: [f32; 3], points: Vec<[f32; 3]>| PointCloud {
        origin,
        labels: Some((0..points.len()).map(|i| (i % 11) as u8).collect()),
        points,
    };
    let mut grid = Vec::new();
    for i in -6..=6 {
        for j in -6..=6 {
            // Endpoints on exact multiples of the resolution (voxel borders).
            grid.push([i as f32 * 0.3, j as f32 * 0.2, 1.0]);
        }
    }
    // A 2 × 2 × 2 block of endpoints, seen twice so that pruning merges it.
    let block = scan(
        [-1.0, 2.0, 0.5],
        (0..8)
            .map(|i| {
                [
                    0.8 + 0.1 * (i & 1) as f32,
                    0.8 + 0.1 * ((i >> 1) & 1) as f32,
                    0.8 + 0.1 * (i >> 2) as f32,
                ]
            })
            .collect(),
    );
    let scans = vec![
        // Origin on a voxel corner, rays along each axis and the diagonals.
        scan(
            [0.0, 0.0, 0.0],
            vec![
                [2.0, 0.0, 0.0],
                [0.0, -2.0, 0.0],
                [0.0, 0.0, 1.5],
                [1.0, 1.0, 1.0],
                [-1.0, -1.0, 0.0],
                [0.5, 0.5, 0.5],
                [0.05, 0.02, 0.03],
            ],
        ),
        // Grid of border endpoints from an origin inside a voxel.
        scan([0.05, 0.05, 0.05], grid),
        // Beyond max range (4 m): truncated rays, no endpoint; one point outside the map.
        scan(
            [0.25, -0.35, 0.45],
            vec![
                [6.0, 0.1, 0.2],
                [-5.5, -3.0, 1.0],
                [4.25, -0.35, 0.45],
                [4.2500005, -0.35, 0.45],
                [2.0, 3000.0, 0.0],
                [-1.25, -0.75, -0.3],
            ],
        ),
        block.clone(),
        block,
    ];
    ScanFile {
        resolution: 0.1,
        max_range: 4.0,
        scans,
    }
}

/// Writes a case's scans, then our trees built from the file as read back (so that the
/// reference sees exactly the same floats): `ours.ot`, `ours.bt`, `ours_color.ot`.
fn write_case(dir: &str, scans: ScanFile) -> actinf::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| actinf::Error::io(dir, e))?;
    let path = format!("{dir}/scans.txt");
    scans.write(&path)?;
    let scans = ScanFile::read(&path)?;
    let mut tree = OccupancyOctree::with_resolution(scans.resolution)?;
    let mut semantic = SemanticOctree::new(*tree.coder(), *tree.params());
    for c in &scans.scans {
        tree.insert_point_cloud(&c.points, c.origin, scans.max_range)?;
        semantic.insert_labelled_cloud(c, scans.max_range)?;
    }
    tree.write_ot(format!("{dir}/ours.ot"))?;
    tree.write_bt(format!("{dir}/ours.bt"))?;
    semantic.write_color_ot(format!("{dir}/ours_color.ot"), &LabelPalette::hashed())?;
    println!(
        "{dir}: {} scans, {} nodes, {} leaves",
        scans.scans.len(),
        tree.size(),
        tree.num_leaves()
    );
    Ok(())
}

fn main() -> actinf::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "tests/fixtures/octomap".into());
    write_case(&format!("{dir}/room"), room_scans()?)?;
    write_case(&format!("{dir}/edge"), edge_scans())?;
    Ok(())
}
