//! Paper 002's task, explored by active inference: a robot with noisy actuation and odometry
//! explores an unseen apartment for 1000 steps. Every 25 steps it picks the long-term goal of
//! least expected free energy on its occupancy belief — the expected information gain of the
//! best view from a frontier, minus the path cost in nats — and the Fast-Marching planner and
//! the turn-then-go local policy take it there. The nearest-frontier baseline runs from the
//! same start with the same noise seed.
//!
//! Writes `explore.png`: the belief map at the end with the true path (blue) and the chosen
//! goals (red) for both agents, and the coverage curves.
//!
//! ```text
//! cargo run --release --example explore_apartment -- [OUT_DIR] [TEST_APARTMENT] [STEPS]
//! ```

use actinf::agent::explore::{ExploreSettings, Explorer, ExplorerConfig, explore_episode};
use actinf::agent::metric_map::{class_palette, grid_picture};
use actinf::generative::map::ProjectedGrid;
use actinf::io::chart::{LineChart, PALETTE, Series};
use actinf::io::image::{ImageData, write_png};
use actinf::planning::exploration::{GlobalPolicy, InformationGainGoal, NearestFrontier};
use actinf::world::scenes::{Split, apartment};

/// An RGB picture.
struct Picture {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Picture {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }
}

/// The belief at `scale` pixels per cell, with the path and the goals drawn on it.
fn belief_picture<P: GlobalPolicy>(
    grid: &ProjectedGrid,
    agent: &Explorer<P>,
    path: &[[f64; 2]],
    scale: usize,
) -> Picture {
    let (w, h, base) = grid_picture(grid, &class_palette());
    let mut pic = Picture {
        width: w * scale,
        height: h * scale,
        rgb: vec![0; 3 * w * h * scale * scale],
    };
    for y in 0..pic.height {
        for x in 0..pic.width {
            let i = 3 * ((y / scale) * w + x / scale);
            pic.put(x as i64, y as i64, [base[i], base[i + 1], base[i + 2]]);
        }
    }
    let ph = pic.height as i64;
    let to_px = |p: [f64; 2]| {
        let fx = (p[0] - grid.origin[0]) / grid.resolution * scale as f64;
        let fy = (p[1] - grid.origin[1]) / grid.resolution * scale as f64;
        (fx as i64, ph - 1 - fy as i64)
    };
    for p in path {
        let (x, y) = to_px(*p);
        pic.put(x, y, [31, 119, 180]);
    }
    for g in &agent.goals {
        let (x, y) = to_px(g.choice.point);
        for d in -3..=3 {
            pic.put(x + d, y, [214, 39, 40]);
            pic.put(x, y + d, [214, 39, 40]);
        }
    }
    pic
}

/// Pictures side by side on a white canvas.
fn side_by_side(panels: &[Picture]) -> Picture {
    let width = panels.iter().map(|p| p.width + 10).sum::<usize>();
    let height = panels.iter().map(|p| p.height).max().unwrap_or(1);
    let mut out = Picture {
        width,
        height,
        rgb: vec![255; 3 * width * height],
    };
    let mut x0 = 0;
    for p in panels {
        for y in 0..p.height {
            for x in 0..p.width {
                let i = 3 * (y * p.width + x);
                out.put(
                    (x0 + x) as i64,
                    y as i64,
                    [p.rgb[i], p.rgb[i + 1], p.rgb[i + 2]],
                );
            }
        }
        x0 += p.width + 10;
    }
    out
}

fn main() -> actinf::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/explore".into()));
    let index: usize = args
        .next()
        .map_or(Ok(0), |s| s.parse())
        .map_err(|e| actinf::Error::Config(format!("TEST_APARTMENT must be an index: {e}")))?;
    let steps: usize = args
        .next()
        .map_or(Ok(1000), |s| s.parse())
        .map_err(|e| actinf::Error::Config(format!("STEPS must be a count: {e}")))?;
    std::fs::create_dir_all(&out).map_err(|e| actinf::Error::io(&out, e))?;
    let scene = apartment(Split::Test, index)?;
    let settings = ExploreSettings {
        steps,
        ..ExploreSettings::default()
    };
    let cfg = ExplorerConfig::default();
    let seed = 1;
    let (ig, ig_agent) =
        explore_episode(&scene, InformationGainGoal::default(), &settings, cfg, seed)?;
    let (fr, fr_agent) = explore_episode(&scene, NearestFrontier::default(), &settings, cfg, seed)?;
    println!(
        "{} ({:.1} m² explorable), {} steps, seed {seed}",
        scene.name, ig.explorable_m2, steps
    );
    println!("method      coverage m²  fraction  map IoU occ/free  pose error  goals  steps/s");
    for (name, o) in [("info-gain", &ig), ("frontier", &fr)] {
        let iou = o.map_iou.map_or("-".to_string(), |i| {
            format!("{:.3}/{:.3}", i.occupied, i.free)
        });
        println!(
            "{name:<11} {:>11.2}  {:>8.3}  {iou:>16}  {:>8.2} m  {:>5}  {:>7.1}",
            o.coverage.area_m2,
            o.coverage.fraction,
            o.pose_error_m,
            o.goals,
            o.steps_per_second()
        );
    }
    let mut panels = Vec::new();
    if let Some(g) = ig_agent.belief()? {
        panels.push(belief_picture(&g, &ig_agent, &ig.trajectory, 2));
    }
    if let Some(g) = fr_agent.belief()? {
        panels.push(belief_picture(&g, &fr_agent, &fr.trajectory, 2));
    }
    let chart = LineChart {
        title: format!("coverage, {}", scene.name),
        x_label: "step".into(),
        log_y: false,
        series: [("info-gain", &ig), ("frontier", &fr)]
            .iter()
            .enumerate()
            .map(|(k, (name, o))| Series {
                name: format!("{name} (m2)"),
                color: PALETTE[k],
                points: o
                    .curve
                    .iter()
                    .map(|(s, c)| (*s as f64, c.area_m2))
                    .collect(),
            })
            .collect(),
    };
    let (cw, ch) = (480, 360);
    panels.push(Picture {
        width: cw,
        height: ch,
        rgb: chart.render(cw, ch)?,
    });
    let pic = side_by_side(&panels);
    let path = out.join("explore.png");
    write_png(&path, pic.width, pic.height, &ImageData::Rgb8(pic.rgb))?;
    println!("wrote {}", path.display());
    Ok(())
}
