//! Image-goal navigation with the deep state-space model and G_low (paper 003, eq. 12):
//! in held-out warehouse situations (random start poses; a goal 1.5–3 m away), the model
//! filters the current view, takes a goal image's posterior as the preferred state, scores
//! the three lower-level policies (turn left, straight, turn right; 10 steps of 0.2 s,
//! N = 10 samples) and picks the lowest G_low. Reports how often that agrees with the
//! shortest-path expert's first action (src/world/expert.rs), against uniform chance and the
//! "always straight" baseline.
//!
//! `cargo run --example ssm_agreement -- [situations] [seed] [model|shipped] [pref_var|-]
//! [mode] [goal_steps]` (defaults 100, 1000, shipped, the goal posterior's own variance,
//! `settle`, 100). The goal's preferred state is its posterior after filtering the goal view
//! six times in place (`settle`: the state a stored experience would carry), from a fresh
//! start (`fresh`), or with the current belief as the previous state (`cond`).
//!
//! Two protocols for the goal image (report both):
//! * `goal_steps = 100` (the original one): the view where the expert's twist controller
//!   arrives at the goal, within 100 steps of 0.2 s (20 s). That pose is usually far beyond
//!   what any policy reaches in G_low's 10-step horizon (0.5 m straight or a 115° turn).
//! * `goal_steps = 10` (the horizon protocol): the view after the expert has driven for
//!   exactly G_low's horizon (10 steps of 0.2 s) toward the same goal. This is the situation
//!   eq. 12 is made for: in paper 003 the preferred state is the next location's expected
//!   state on the higher level's route, a short-term goal (§3.3, §4.4), not a far one. The label
//!   is still the expert's first action from the start.
//!
//! Also reports a self-consistency check: the goal is the true outcome of executing one of
//! the three policies for the horizon (independent of `goal_steps`).
//!
//! A model path may be a bundle (`--bundle` of `actinf train ssm`) or a training checkpoint
//! with its `.config.json` sidecar.

use actinf::generative::neural::ssm::SsmBelief;
use actinf::generative::neural::ssm::{DeepSsm, SsmImage, shipped};
use actinf::geometry::Pose2;
use actinf::planning::PolicyEvaluator;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::policies::repeated;
use actinf::world::episode::{Difficulty, sample_free_pose, sample_goal_from};
use actinf::world::fmm::FmmOrder;
use actinf::world::render::Renderer;
use actinf::world::robot::{self, Command, DiscreteAction, RobotConfig};
use actinf::world::{CameraConfig, GeodesicField, OccupancyGrid, ShortestPathExpert, scenes};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn main() -> actinf::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = a.first().and_then(|s| s.parse().ok()).unwrap_or(100);
    let seed: u64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let model = match a.get(2).map(String::as_str) {
        None | Some("shipped") => shipped::warehouse()?,
        Some(p) => {
            let p = std::path::Path::new(p);
            let sidecar = std::path::PathBuf::from(format!("{}.config.json", p.display()));
            if sidecar.exists() {
                DeepSsm::load(p)?
            } else {
                DeepSsm::load_bundle(p, None)?
            }
        }
    };
    // Preference variance: the goal posterior's own (default) or a constant.
    let pref_var: Option<f64> = a.get(3).and_then(|s| s.parse().ok());
    let mode = a.get(4).cloned().unwrap_or("settle".into());
    let goal_steps: usize = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(100);
    let goal_pref =
        |m: &DeepSsm, b: &SsmBelief, goal: &SsmImage| -> actinf::Result<StatePreference> {
            let q = match mode.as_str() {
                "fresh" => return StatePreference::from_goal(m, goal),
                "cond" => m.filter_posterior(Some(b), &[0.0, 0.0], goal)?,
                _ => {
                    let mut q = m.filter_posterior(None, &[0.0, 0.0], goal)?;
                    for _ in 0..5 {
                        q = m.filter_posterior(Some(&q), &[0.0, 0.0], goal)?;
                    }
                    q
                }
            };
            Ok(StatePreference::from_belief(&q))
        };
    let (w, h, hfov, ch) = shipped::WAREHOUSE_CAMERA;
    let scene = scenes::warehouse();
    let r = Renderer::new(
        &scene,
        CameraConfig {
            width: w,
            height: h,
            hfov_deg: hfov,
            height_m: ch,
        },
    )?;
    let view = |p: &Pose2| -> actinf::Result<SsmImage> {
        let f = r.render(p);
        SsmImage::from_rgb8(f.width, f.height, &f.rgb)
    };
    let rc = RobotConfig::default();
    let grid = OccupancyGrid::from_scene(&scene, 0.05, rc.radius)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let twists = [[0.0, 1.0], [0.25, 0.0], [0.0, -1.0]];
    let names = ["left", "straight", "right"];
    let policies = repeated(&twists, 10)?;
    let mut confusion = [[0usize; 3]; 3]; // [expert][model]
    let mut plan_ms = 0.0;
    let mut own = [[0usize; 3]; 3]; // [executed policy][model]
    let mut done = 0;
    while done < n {
        let start = sample_free_pose(&scene, &grid, rc.radius, &mut rng)?;
        let ep = sample_goal_from(
            &scene,
            &grid,
            rc.radius,
            start,
            Difficulty::Easy.range(),
            &mut rng,
        )?;
        let Some(g) = ep.goal else { continue };
        let field = GeodesicField::new(&grid, g.position(), FmmOrder::Second)?;
        let ex = ShortestPathExpert::new(&scene, field, rc, 0.3);
        let label = match ex.action(&start) {
            DiscreteAction::TurnLeft => 0,
            DiscreteAction::MoveForward => 1,
            DiscreteAction::TurnRight => 2,
            DiscreteAction::Stop => continue,
        };
        // The goal pose: where the expert is after `goal_steps` steps of 0.2 s (arriving,
        // with its final heading, if that is sooner). The expert always drives its full
        // 100 steps, so both protocols draw the same random numbers: same situations.
        let (mut p, mut at) = (start, None);
        for k in 0..100 {
            if k == goal_steps {
                at = Some(p);
            }
            match ex.twist(&p, 0.2) {
                Some(t) => p = robot::apply(&scene, &rc, &p, &Command::Twist(t), &mut rng).pose,
                None => break,
            }
        }
        let p = at.unwrap_or(p);
        let b = model.filter_posterior(None, &[0.0, 0.0], &view(&start)?)?;
        let mut pref = goal_pref(&model, &b, &view(&p)?)?;
        if let Some(v) = pref_var {
            pref.var.iter_mut().for_each(|x| *x = v);
        }
        let ev = GLow {
            samples: 10,
            seed: done as u64,
            preference: pref,
        };
        let t0 = Instant::now();
        let g = ev.evaluate_all(&model, &b, &policies)?;
        plan_ms += t0.elapsed().as_secs_f64() * 1e3;
        let choice = (0..3)
            .min_by(|&i, &j| g[i].total().total_cmp(&g[j].total()))
            .expect("three policies");
        confusion[label][choice] += 1;
        // Self-consistency: the goal is the view after actually executing policy k for
        // 10 steps from the start; does G_low pick k?
        let k = done % 3;
        let mut q = start;
        for _ in 0..10 {
            let t = actinf::world::robot::Twist {
                v: twists[k][0],
                omega: twists[k][1],
                dt: 0.2,
            };
            q = robot::apply(&scene, &rc, &q, &Command::Twist(t), &mut rng).pose;
        }
        let mut pref = goal_pref(&model, &b, &view(&q)?)?;
        if let Some(v) = pref_var {
            pref.var.iter_mut().for_each(|x| *x = v);
        }
        let ev = GLow {
            samples: 10,
            seed: done as u64,
            preference: pref,
        };
        let g = ev.evaluate_all(&model, &b, &policies)?;
        let c2 = (0..3)
            .min_by(|&i, &j| g[i].total().total_cmp(&g[j].total()))
            .expect("three policies");
        own[k][c2] += 1;
        done += 1;
    }
    let agree: usize = (0..3).map(|i| confusion[i][i]).sum();
    let straight: usize = confusion[1].iter().sum();
    println!(
        "{n} held-out situations (seed {seed}), goal 1.5–3 m away; goal view after at most \
         {goal_steps} expert steps of 0.2 s; preferred state '{mode}'{}",
        pref_var.map_or(String::new(), |v| format!(", variance {v}"))
    );
    println!("expert \\ model   left  straight  right");
    for (i, row) in confusion.iter().enumerate() {
        println!("{:>14} {:>6} {:>9} {:>6}", names[i], row[0], row[1], row[2]);
    }
    println!("executed \\ model left  straight  right");
    for (i, row) in own.iter().enumerate() {
        println!("{:>14} {:>6} {:>9} {:>6}", names[i], row[0], row[1], row[2]);
    }
    println!(
        "goal = outcome of an executed policy: G_low picks it in {:.1} %",
        100.0 * (0..3).map(|i| own[i][i]).sum::<usize>() as f64 / n as f64
    );
    println!(
        "agreement with the shortest-path expert: {:.1} % (always-straight baseline {:.1} %, \
         uniform chance 33.3 %); mean G_low time {:.2} ms",
        100.0 * agree as f64 / n as f64,
        100.0 * straight as f64 / n as f64,
        plan_ms / n as f64
    );
    Ok(())
}
