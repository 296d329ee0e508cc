//! Paper 000's topological memory built online from pixels in an unseen apartment.
//!
//! The shortest-path expert drives between random goals in a held-out test apartment with
//! Habitat's actions (forward 0.25 m, turns of 30°) and moderate actuation and odometry
//! noise. Every RGB-D frame is embedded by the shipped `F_sim` (or `--model`), and
//! Algorithm 1 places it at the integrated noisy odometry pose. The same drive is replayed
//! into maps of several configurations — the paper's two-factor map, the similarity-only
//! baseline and an `s_th` sweep — and each is audited against the truth: an edge is wrong
//! when its nodes are in truth more than `d_th` apart or a wall lies between them.
//!
//! Writes `map.png` (the paper's map over the floor plan: nodes black, edges blue, wrong
//! edges red, the true path grey) and `similarity_only.png`, and prints the table.
//!
//! ```text
//! cargo run --release --example topological_map -- [--scene 0] [--steps 600] [--seed 0]
//!     [--model fsim.safetensors] [--out target/topological_map]
//! ```

use actinf::agent::map_audit::{EdgeAudit, WrongEdge, audit_edges, graph_overlay};
use actinf::agent::map_drive::{EmbeddedDrive, MapDriveConfig, embedded_drive};
use actinf::generative::location::{LocationModel, TopologicalConfig};
use actinf::generative::neural::place::{PlaceEncoder, shipped};
use actinf::world::scenes::{Split, apartment};
use actinf::world::topdown::{self, Overlay};
use actinf::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

struct Args {
    scene: usize,
    steps: usize,
    seed: u64,
    model: Option<PathBuf>,
    out: PathBuf,
}

fn args() -> Result<Args> {
    let mut a = Args {
        scene: 0,
        steps: 600,
        seed: 0,
        model: None,
        out: PathBuf::from("target/topological_map"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || {
            it.next()
                .ok_or_else(|| Error::Config(format!("{k} needs a value")))
        };
        let num = |s: String| {
            s.parse::<u64>()
                .map_err(|e| Error::Config(format!("{k}: {e}")))
        };
        match k.as_str() {
            "--scene" => a.scene = num(v()?)? as usize,
            "--steps" => a.steps = num(v()?)? as usize,
            "--seed" => a.seed = num(v()?)?,
            "--model" => a.model = Some(PathBuf::from(v()?)),
            "--out" => a.out = PathBuf::from(v()?),
            other => return Err(Error::Config(format!("unknown argument {other}"))),
        }
    }
    Ok(a)
}

fn row(
    name: &str,
    drive: &EmbeddedDrive,
    cfg: TopologicalConfig,
    scene: &actinf::world::Scene,
) -> Result<(String, EdgeAudit)> {
    let m = drive.build_map(cfg)?;
    let audit = audit_edges(m.map(), m.truth(), scene);
    let count = |k: WrongEdge| audit.wrong.iter().filter(|w| w.2 == k).count();
    let line = format!(
        "| {name} | {} | {} | {} | {} | {} | {} |",
        m.map().len(),
        audit.edges,
        audit.wrong_count(),
        count(WrongEdge::TooLong),
        count(WrongEdge::Blocked),
        m.map().replacements()
    );
    Ok((line, audit))
}

fn main() -> Result<()> {
    let a = args()?;
    let encoder = match &a.model {
        Some(p) => PlaceEncoder::load_bundle(p, None)?,
        None => shipped::apartments()?,
    };
    let scene = apartment(Split::Test, a.scene)?;
    let cfg = MapDriveConfig {
        steps: a.steps,
        seed: a.seed,
        ..MapDriveConfig::default()
    };
    let t0 = Instant::now();
    let drive = embedded_drive(&scene, &encoder, &cfg)?;
    println!(
        "test apartment {} ('{}'): {} frames driven and embedded in {:.1} s",
        a.scene,
        scene.name,
        drive.embeddings.len(),
        t0.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;
    println!(
        "\n| map | nodes | edges | wrong edges | > d_th in truth | through a wall | replacements |"
    );
    println!("|---|---|---|---|---|---|---|");
    let paper = TopologicalConfig::default();
    let similarity_only = TopologicalConfig {
        odometry_factor: false,
        ..paper
    };
    for (name, c, png) in [
        (
            "two-factor (paper: s_th 0.4, d_th 1 m, M 3, B 1.2 m)",
            paper,
            Some("map.png"),
        ),
        (
            "similarity only (no odometry factor)",
            similarity_only,
            Some("similarity_only.png"),
        ),
    ] {
        let (line, audit) = row(name, &drive, c, &scene)?;
        println!("{line}");
        if let Some(file) = png {
            let m = drive.build_map(c)?;
            let ov = Overlay {
                trajectory: drive.trajectory.clone(),
                graph: Some(graph_overlay(m.map(), m.truth(), &audit)),
                ..Overlay::default()
            };
            topdown::save(&scene, &ov, a.out.join(file))?;
        }
    }
    for s_th in [0.3, 0.5, 0.6, 0.7] {
        let c = TopologicalConfig {
            similarity_threshold: s_th,
            ..paper
        };
        println!(
            "{}",
            row(&format!("two-factor, s_th = {s_th}"), &drive, c, &scene)?.0
        );
    }
    println!(
        "\nwrote {} and similarity_only.png",
        a.out.join("map.png").display()
    );
    Ok(())
}
