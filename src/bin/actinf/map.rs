//! `actinf map octree`: a semantic OctoMap from any TUM RGB-D sequence.

use actinf::agent::metric_map::{
    PoseConvention, SequenceMapConfig, class_palette, grid_picture, map_sequence,
};
use actinf::generative::map::Intrinsics;
use actinf::io::image::{ImageData, write_png};
use actinf::io::tum::TumSequence;
use actinf::{Error, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Metric maps.
#[derive(Subcommand, Debug)]
pub enum MapCommand {
    /// Builds an OctoMap-compatible octree from a TUM RGB-D sequence (depth PNGs at 5000 /
    /// m, groundtruth.txt poses, optional semantic labels) and writes it as .bt or .ot.
    Octree(OctreeArgs),
}

/// Pose conventions on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Poses {
    /// Robot body (x forward, z up): actinf's recordings.
    Body,
    /// Camera optical frame (z forward, y down): TUM RGB-D.
    Optical,
}

/// Options of `actinf map octree`.
#[derive(Args, Debug)]
pub struct OctreeArgs {
    /// The sequence directory.
    #[arg(long)]
    data: PathBuf,
    /// Output: `.bt` (binary occupancy) or `.ot` (full tree; a ColorOcTree coloured by label
    /// when the sequence has labels).
    #[arg(long)]
    out: PathBuf,
    /// Voxel size (m).
    #[arg(long, default_value_t = 0.05)]
    resolution: f64,
    /// Sensor range for the insertion (m); negative: unlimited.
    #[arg(long, default_value_t = 4.0)]
    max_range: f64,
    /// Depths beyond this are dropped (m).
    #[arg(long, default_value_t = 4.0)]
    max_depth: f64,
    /// Every N-th pixel in both directions.
    #[arg(long, default_value_t = 1)]
    stride: usize,
    /// Every N-th frame.
    #[arg(long, default_value_t = 1)]
    frame_step: usize,
    /// Pose convention (default: body for actinf recordings, optical otherwise).
    #[arg(long, value_enum)]
    poses: Option<Poses>,
    /// Intrinsics `fx,fy,cx,cy` (default: camera.txt, else TUM's 525, 525, 319.5, 239.5).
    #[arg(long, value_delimiter = ',', num_args = 4)]
    intrinsics: Option<Vec<f64>>,
    /// Ignore the sequence's semantic labels.
    #[arg(long)]
    no_semantic: bool,
    /// Also write a top-down PNG of the band `--band` coloured by label.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Height band of the top-down picture (m).
    #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [0.05, 2.0])]
    band: Vec<f64>,
}

/// Runs the command.
pub fn run(cmd: &MapCommand) -> Result<String> {
    let MapCommand::Octree(a) = cmd;
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "bt" && ext != "ot" {
        return Err(Error::Config(format!(
            "--out {} must end in .bt or .ot",
            a.out.display()
        )));
    }
    let seq = TumSequence::open(&a.data, 0.02)?;
    let size = seq.frame(0)?;
    let intrinsics = a.intrinsics.as_ref().map(|v| Intrinsics {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        width: size.width,
        height: size.height,
    });
    let cfg = SequenceMapConfig {
        resolution: a.resolution,
        max_range: a.max_range,
        max_depth: a.max_depth,
        stride: a.stride,
        frame_step: a.frame_step,
        poses: a.poses.map(|p| match p {
            Poses::Body => PoseConvention::Body,
            Poses::Optical => PoseConvention::Optical,
        }),
        intrinsics,
        semantic: !a.no_semantic,
    };
    let bar = indicatif::ProgressBar::new(seq.len() as u64);
    let (tree, report) = map_sequence(&seq, &cfg, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    let palette = class_palette();
    match (ext, report.labelled) {
        ("bt", _) => tree.write_bt(&a.out)?,
        (_, true) => tree.write_color_ot(&a.out, &palette)?,
        (_, false) => tree.to_occupancy().write_ot(&a.out)?,
    }
    let mut out = format!(
        "{}: {} frames ({} without pose), {} points, {:?} poses, labels {}; {} nodes, {} leaves at {} m -> {}",
        a.data.display(),
        report.frames,
        report.without_pose,
        report.points,
        report.poses,
        if report.labelled { "fused" } else { "none" },
        tree.size(),
        tree.num_leaves(),
        a.resolution,
        a.out.display()
    );
    if let Some(png) = &a.png {
        let grid = tree.project(a.band[0], a.band[1], |d| d.label())?;
        let (w, h, rgb) = grid_picture(&grid, &palette);
        write_png(png, w, h, &ImageData::Rgb8(rgb))?;
        out.push_str(&format!("; top-down {} x {} -> {}", w, h, png.display()));
    }
    Ok(out)
}
