//! `actinf bench octree`: scan insertion against OctoMap's C++ `insertPointCloud` on the same
//! clouds, in the same run, with a check that both trees are identical.

use actinf::agent::metric_map::{SequenceClouds, SequenceMapConfig, sampled_clouds};
use actinf::generative::map::{OccupancyOctree, ScanFile, compute_update};
use actinf::world::CameraConfig;
use actinf::{Error, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Options of the octree benchmark.
#[derive(Args, Debug)]
pub struct OctreeArgs {
    /// Scene to render (`room` is paper 001's 7 x 7 m room).
    #[arg(long, default_value = "room")]
    scene: String,
    /// Frames (scans) of the sequence.
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Image width (pixels); every pixel is a point.
    #[arg(long, default_value_t = 320)]
    width: usize,
    /// Image height (pixels).
    #[arg(long, default_value_t = 240)]
    height: usize,
    /// Octree resolution (m).
    #[arg(long, default_value_t = 0.05)]
    resolution: f64,
    /// Maximum range (m); negative: unlimited.
    #[arg(long, default_value_t = -1.0)]
    max_range: f64,
    /// Timed repetitions (fresh trees); medians are reported.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Seed of the frame poses.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A TUM RGB-D sequence to take the clouds from (its first `--frames` frames, every
    /// pixel) instead of rendering frames from seeded poses.
    #[arg(long)]
    data: Option<PathBuf>,
    /// The reference tool (`bash scripts/octomap/build.sh` builds it).
    #[arg(long, default_value = "target/octomap_reference")]
    reference: PathBuf,
}

/// Per-scan medians `(insert_ms, discretise_ms)`.
type PerScan = Vec<(f64, f64)>;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Our per-scan medians (insert, discretise) and the total median, over fresh trees.
fn time_ours(scans: &ScanFile, repeats: usize) -> Result<(PerScan, f64, OccupancyOctree)> {
    let n = scans.scans.len();
    let (mut ins, mut disc, mut totals) = (vec![Vec::new(); n], vec![Vec::new(); n], Vec::new());
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut tree = OccupancyOctree::with_resolution(scans.resolution)?;
        let mut total = 0.0;
        for (i, c) in scans.scans.iter().enumerate() {
            let t = Instant::now();
            compute_update(tree.coder(), &c.points, c.origin, scans.max_range)?;
            disc[i].push(ms(t));
            let t = Instant::now();
            tree.insert_point_cloud(&c.points, c.origin, scans.max_range)?;
            let dt = ms(t);
            ins[i].push(dt);
            total += dt;
        }
        totals.push(total);
        last = Some(tree);
    }
    let per = (0..n)
        .map(|i| (median(&mut ins[i]), median(&mut disc[i])))
        .collect();
    Ok((per, median(&mut totals), last.expect("at least one repeat")))
}

/// The reference tool's per-scan medians, total, leaves and memory.
fn time_octomap(tool: &Path, scans: &Path, repeats: usize) -> Result<(PerScan, f64, String)> {
    let out = Command::new(tool)
        .arg("bench")
        .arg(scans)
        .arg(repeats.to_string())
        .output()
        .map_err(|e| Error::io(tool, e))?;
    if !out.status.success() {
        return Err(Error::Config(format!(
            "{} bench failed: {}",
            tool.display(),
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let mut per = Vec::new();
    let mut total = f64::NAN;
    let mut tail = String::new();
    for l in text.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        let num = |k: &str| {
            w.iter()
                .position(|x| *x == k)
                .and_then(|i| w.get(i + 1)?.parse::<f64>().ok())
        };
        match w.first() {
            Some(&"scan") => per.push((
                num("insert_ms").unwrap_or(f64::NAN),
                num("discretize_ms").unwrap_or(f64::NAN),
            )),
            Some(&"total") => total = num("insert_ms").unwrap_or(f64::NAN),
            Some(&"leafs") => tail = l.to_string(),
            _ => {}
        }
    }
    Ok((per, total, tail))
}

/// Whether OctoMap's tree from the same scans is byte-identical to ours (`.ot`).
fn same_tree(tool: &Path, scans: &Path, dir: &Path, ours: &OccupancyOctree) -> Result<bool> {
    let st = Command::new(tool)
        .arg("build")
        .arg(scans)
        .arg(dir)
        .output()
        .map_err(|e| Error::io(tool, e))?;
    if !st.status.success() {
        return Err(Error::Config(format!("{} build failed", tool.display())));
    }
    Ok(
        std::fs::read(dir.join("reference.ot")).map_err(|e| Error::io(dir, e))?
            == ours.to_ot_bytes(),
    )
}

/// The benchmark's clouds: a recorded sequence's first frames, or frames rendered from
/// seeded poses.
fn load_clouds(a: &OctreeArgs) -> Result<Vec<actinf::generative::map::PointCloud>> {
    match &a.data {
        Some(dir) => {
            let seq = actinf::io::tum::TumSequence::open(dir, 0.02)?;
            let cfg = SequenceMapConfig {
                max_depth: 100.0,
                semantic: false,
                ..SequenceMapConfig::default()
            };
            let source = SequenceClouds::new(&seq, &cfg)?;
            let mut clouds = Vec::new();
            for k in source.frames() {
                if clouds.len() == a.frames {
                    break;
                }
                clouds.extend(source.cloud(k)?);
            }
            Ok(clouds)
        }
        None => {
            let scene = actinf::world::scenes::by_name(&a.scene)?;
            let camera = CameraConfig {
                width: a.width,
                height: a.height,
                ..CameraConfig::default()
            };
            sampled_clouds(&scene, camera, a.frames, a.seed, 100.0)
        }
    }
}

/// Runs the benchmark and returns its report.
pub fn run(a: &OctreeArgs) -> Result<String> {
    let clouds = load_clouds(a)?;
    let scans = ScanFile {
        resolution: a.resolution,
        max_range: a.max_range,
        scans: clouds,
    };
    let dir = std::env::temp_dir().join(format!("actinf-bench-octree-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let path = dir.join("scans.txt");
    scans.write(&path)?;
    // Both sides insert the clouds as read back from the file.
    let scans = ScanFile::read(&path)?;
    let points: usize = scans.scans.iter().map(|c| c.points.len()).sum();
    let (ours, total, tree) = time_ours(&scans, a.repeats)?;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# actinf bench octree: {} scans from {} ({} points), resolution {} m, max range {}, median of {} repeats",
        scans.scans.len(),
        match &a.data {
            Some(d) => format!("the sequence {}", d.display()),
            None => format!(
                "{} x {} frames rendered in '{}'",
                a.width, a.height, a.scene
            ),
        },
        points,
        a.resolution,
        a.max_range,
        a.repeats
    );
    let leaves = tree.num_leaves();
    let reference = a
        .reference
        .exists()
        .then(|| time_octomap(&a.reference, &path, a.repeats))
        .transpose()?;
    let _ = writeln!(
        r,
        "scan  points  ours_insert_ms  ours_discretize_ms  octomap_insert_ms  octomap_discretize_ms  ratio"
    );
    for (i, (ins, disc)) in ours.iter().enumerate() {
        let (oi, od) = reference
            .as_ref()
            .and_then(|(p, _, _)| p.get(i).copied())
            .unwrap_or((f64::NAN, f64::NAN));
        let _ = writeln!(
            r,
            "{i:>4}  {:>6}  {ins:>14.1}  {disc:>18.1}  {oi:>17.1}  {od:>21.1}  {:>5.2}",
            scans.scans[i].points.len(),
            oi / ins
        );
    }
    let _ = writeln!(
        r,
        "total ours {total:.1} ms; {leaves} leaves, {} nodes, {:.1} bytes per leaf",
        tree.size(),
        tree.memory_usage() as f64 / leaves as f64
    );
    match reference {
        Some((_, ref_total, tail)) => {
            let same = same_tree(&a.reference, &path, &dir, &tree)?;
            let _ = writeln!(
                r,
                "total octomap {ref_total:.1} ms ({tail}); ours is {:.2}x faster; trees identical: {same}",
                ref_total / total
            );
        }
        None => {
            let _ = writeln!(
                r,
                "OctoMap side skipped: {} not found (bash scripts/octomap/build.sh)",
                a.reference.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(r)
}
